//! Numbers in cells: integers and decimals read to the same double as `str::parse`, and the
//! errors that name a cell that is not one.

use super::options::Missing;
use super::parse_err;
use crate::{Hint, IoError};
use std::path::Path;

/// A cell that stands for a missing value: empty, `NaN`, `NA`, `null`, or an infinity (`inf`,
/// `Infinity`, signed or not: loggers write `NaN, Infinity, -Infinity` where a sample was
/// dropped, as Xsens DOT exports do).
pub(crate) fn is_missing(f: &[u8]) -> bool {
    let unsigned = f.strip_prefix(b"-").or_else(|| f.strip_prefix(b"+")).unwrap_or(f);
    f.is_empty()
        || f.eq_ignore_ascii_case(b"nan")
        || f.eq_ignore_ascii_case(b"na")
        || f.eq_ignore_ascii_case(b"null")
        || unsigned.eq_ignore_ascii_case(b"inf")
        || unsigned.eq_ignore_ascii_case(b"infinity")
}

/// An integer, when `f` is one (digits with an optional sign) that i64 holds.
#[inline]
pub(crate) fn parse_i64(f: &[u8]) -> Option<i64> {
    let (neg, digits) = match f.first() {
        Some(b'-') => (true, &f[1..]),
        Some(b'+') => (false, &f[1..]),
        _ => (false, f),
    };
    if digits.is_empty() || digits.len() > 19 {
        return None;
    }
    let mut v: i64 = 0;
    for &d in digits {
        if !d.is_ascii_digit() {
            return None;
        }
        v = v.checked_mul(10)?.checked_add(i64::from(d - b'0'))?;
    }
    Some(if neg { -v } else { v })
}

/// Powers of ten that doubles hold exactly.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19, 1e20,
    1e21, 1e22,
];

/// The finite number at the start of `f` and its length, told by its column's hint. Plain
/// decimals (`-123.456789`, at most 2^53 in their digits) are one exact integer divided by an
/// exact power of ten, which IEEE division rounds correctly: the same double as `str::parse`
/// (Clinger's fast path); any other form goes to `fast_float2`, also correctly rounded.
///
/// The hint: `long` says that the column's last number was
/// long, more digits than the plain path takes (17 significant digits, as numpy's `%.17g`
/// and shortest round-trip writers give), which the plain scan read only to hand it to
/// `fast_float2`. A long column's numbers go to `fast_float2` at once (19 ns for 17 digits
/// against 27-33 ns for the scan and then `fast_float2`); one of 15 characters or fewer
/// sends the column back to the plain path (12 ns for a logger's `-0.30000` against 17 ns).
/// `fast_float2` reads every plain decimal to the same double and length as the plain path
/// (test `fast_float_reads_what_the_plain_path_reads`): the hint changes the time only.
#[inline]
pub(crate) fn parse_f64_hinted(f: &[u8], long: &mut bool) -> Option<(f64, usize)> {
    if !*long {
        if let Some(plain) = plain_prefix(f) {
            return Some(plain);
        }
        *long = true;
    }
    let read = fast_float(f);
    if read.is_some_and(|(_, n)| n <= 15) {
        *long = false;
    }
    read
}

/// The plain path of [`parse_f64_hinted`]: a plain decimal's number and length, None for
/// anything else.
#[inline]
fn plain_prefix(f: &[u8]) -> Option<(f64, usize)> {
    let neg = f.first() == Some(&b'-');
    let mut i = usize::from(matches!(f.first(), Some(b'-' | b'+')));
    let mut w: u64 = 0;
    let mut digits = 0usize;
    let mut frac = 0usize;
    while i < f.len() && f[i].is_ascii_digit() && digits < 17 {
        w = w * 10 + u64::from(f[i] - b'0');
        digits += 1;
        i += 1;
    }
    if i < f.len() && f[i] == b'.' {
        i += 1;
        while i < f.len() && f[i].is_ascii_digit() && digits < 17 {
            w = w * 10 + u64::from(f[i] - b'0');
            digits += 1;
            frac += 1;
            i += 1;
        }
    }
    let plain = digits > 0 && w <= 1 << 53 && frac < POW10.len();
    if plain && (i == f.len() || !(f[i].is_ascii_digit() || matches!(f[i], b'e' | b'E' | b'.'))) {
        let v = w as f64 / POW10[frac];
        return Some((if neg { -v } else { v }, i));
    }
    None
}

/// `fast_float2`'s finite number at the start of `f` and its length.
#[inline]
fn fast_float(f: &[u8]) -> Option<(f64, usize)> {
    match fast_float2::parse_partial::<f64, _>(f) {
        Ok((v, n)) if n > 0 && v.is_finite() => Some((v, n)),
        _ => None,
    }
}

/// The integer at the start of `f` (optional sign) and its length, if i64 holds it.
#[inline]
pub(crate) fn parse_i64_prefix(f: &[u8]) -> Option<(i64, usize)> {
    let start = usize::from(matches!(f.first(), Some(b'-' | b'+')));
    let digits = f[start..].iter().take_while(|b| b.is_ascii_digit()).count();
    let end = start + digits;
    if end < f.len() && matches!(f[end], b'.' | b'e' | b'E') {
        return None;
    }
    parse_i64(&f[..end]).map(|v| (v, end))
}

/// A cell's number; a missing value is NaN with [`Missing::Skip`].
#[inline(always)]
pub(crate) fn number(f: &[u8], path: &Path, ln: u64, at: usize, name: &str, missing: Missing) -> Result<f64, IoError> {
    match fast_float2::parse::<f64, _>(f) {
        Ok(v) if v.is_finite() => Ok(v),
        _ => not_a_number(f, path, ln, at, name, missing),
    }
}

/// [`number`] for a cell that is not a finite number: NaN for a missing value with
/// [`Missing::Skip`], else the error.
#[cold]
#[inline(never)]
pub(crate) fn not_a_number(
    f: &[u8],
    path: &Path,
    ln: u64,
    at: usize,
    name: &str,
    missing: Missing,
) -> Result<f64, IoError> {
    let col = at as u64 + 1;
    match fast_float2::parse::<f64, _>(f) {
        _ if missing == Missing::Skip && is_missing(f) => Ok(f64::NAN),
        Ok(v) => Err(parse_err(path, ln, col, format!("column `{name}`: {v} is not a finite number"))),
        Err(_) if f.is_empty() => {
            Err(parse_err(path, ln, col, format!("column `{name}`: empty cell, expected a number")))
        }
        Err(_) => Err(parse_err(
            path,
            ln,
            col,
            format!("column `{name}`: expected a number, found `{}`", String::from_utf8_lossy(f)),
        )),
    }
    .map_err(|e| e.with_hint(hint(missing, f)))
}

/// How to read past a missing value, when the cell is one.
pub(crate) fn hint(missing: Missing, f: &[u8]) -> Option<Hint> {
    (missing == Missing::Error && is_missing(f)).then_some(Hint::MissingValue)
}

/// A date and time as loggers write them (`2026-12-24 10:40:00.123456`, ISO 8601's
/// `2026-12-24T10:40:00.123Z` or with an offset `+01:00`, `/` between the date's fields): the
/// microseconds since 1970-01-01 00:00 UTC (a time without an offset is taken as UTC: what
/// matters to an analysis is the steps between stamps). Digits past the microsecond are
/// dropped. None for anything else.
pub(crate) fn parse_datetime_us(f: &[u8]) -> Option<i64> {
    let num = |s: &[u8]| -> Option<i64> {
        (!s.is_empty() && s.iter().all(u8::is_ascii_digit))
            .then(|| s.iter().fold(0i64, |a, d| a * 10 + i64::from(d - b'0')))
    };
    if f.len() < 19 || !matches!(f[4], b'-' | b'/') || f[7] != f[4] || !matches!(f[10], b' ' | b'T') {
        return None;
    }
    let (y, mo, d) = (num(&f[0..4])?, num(&f[5..7])?, num(&f[8..10])?);
    if f[13] != b':' || f[16] != b':' {
        return None;
    }
    let (h, mi, s) = (num(&f[11..13])?, num(&f[14..16])?, num(&f[17..19])?);
    if !(1..=12).contains(&mo) || !(1..=31).contains(&d) || h > 23 || mi > 59 || s > 60 {
        return None;
    }
    let mut rest = &f[19..];
    let mut micros = 0i64;
    if let Some(b'.' | b',') = rest.first() {
        let digits = rest[1..].iter().take_while(|b| b.is_ascii_digit()).count();
        if digits == 0 {
            return None;
        }
        for k in 0..6 {
            micros = micros * 10 + rest.get(1 + k).filter(|_| k < digits).map_or(0, |b| i64::from(b - b'0'));
        }
        rest = &rest[1 + digits..];
    }
    let offset_s = match rest {
        [] | [b'Z'] => 0,
        [sign @ (b'+' | b'-'), hh @ ..] => {
            let (oh, om) = match hh {
                [a, b, b':', c, e] | [a, b, c, e] => (num(&[*a, *b])?, num(&[*c, *e])?),
                [a, b] => (num(&[*a, *b])?, 0),
                _ => return None,
            };
            let o = oh * 3600 + om * 60;
            if *sign == b'+' { o } else { -o }
        }
        _ => return None,
    };
    // Days from the civil date (H. Hinnant's algorithm, proleptic Gregorian).
    let (y, m) = if mo <= 2 { (y - 1, mo + 9) } else { (y, mo - 3) };
    let era = y.div_euclid(400);
    let yoe = y - era * 400;
    let doy = (153 * m + 2) / 5 + d - 1;
    let doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
    let days = era * 146_097 + doe - 719_468;
    Some((days * 86_400 + h * 3600 + mi * 60 + s - offset_s) * 1_000_000 + micros)
}

#[cfg(test)]
mod datetime_tests {
    use super::parse_datetime_us;

    #[test]
    fn logger_date_times_read_as_microseconds() {
        let at = |s: &str| parse_datetime_us(s.as_bytes());
        assert_eq!(at("1970-01-01 00:00:00"), Some(0));
        assert_eq!(at("2000-03-01T00:00:00Z"), Some(951_868_800_000_000));
        assert_eq!(at("2026-12-24 10:40:00.123456"), Some(1_798_108_800_123_456));
        assert_eq!(at("2026-12-24 10:40:00.1234567"), Some(1_798_108_800_123_456));
        assert_eq!(at("2026/12/24 10:40:00.5"), Some(1_798_108_800_500_000));
        assert_eq!(at("2026-12-24T11:40:00+01:00"), Some(1_798_108_800_000_000));
        assert_eq!(at("2026-12-24T09:10:00-0130"), Some(1_798_108_800_000_000));
        for bad in
            ["2026-12-24", "10:40:00", "2026-13-01 00:00:00", "2026-12-24 10:40:00 PM", "1.5", "2026-12-24 10:4:00"]
        {
            assert_eq!(at(bad), None, "{bad}");
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// What lets the hint choose either path: on fresh seeded strings of digits, points,
    /// signs, exponents and other bytes, 1 to 22 long, `fast_float2` reads every plain
    /// decimal to the plain path's bits and length, and the number read is the same with
    /// either hint.
    #[test]
    fn fast_float_reads_what_the_plain_path_reads() {
        let seed = crate::clock_seed(3);
        let mut rng = gyroarray::rng::Stream::new(seed, 6, 0);
        let bytes = b"0123456789012345678901234567890123456789.-+eE ,x";
        let mut plain = 0;
        for n in 0..400_000u64 {
            let len = 1 + (rng.next_u64() % 22) as usize;
            let mut f: Vec<u8> = (0..len).map(|_| bytes[(rng.next_u64() % bytes.len() as u64) as usize]).collect();
            if n % 2 == 0 {
                // Mostly digits, a point, a sign.
                for c in f.iter_mut().filter(|c| !c.is_ascii_digit()) {
                    if !rng.next_u64().is_multiple_of(4) {
                        *c = b'0' + (rng.next_u64() % 10) as u8;
                    }
                }
                if rng.next_u64().is_multiple_of(2) {
                    f[(rng.next_u64() % len as u64) as usize] = b'.';
                }
                f[0] = [b'-', b'+', f[0]][(rng.next_u64() % 3) as usize];
            }
            let bits = |r: Option<(f64, usize)>| r.map(|(v, n)| (v.to_bits(), n));
            if let Some(p) = plain_prefix(&f) {
                plain += 1;
                assert_eq!(bits(Some(p)), bits(fast_float(&f)), "seed {seed}: {:?}", String::from_utf8_lossy(&f));
            }
            let (mut short, mut long) = (false, true);
            assert_eq!(
                bits(parse_f64_hinted(&f, &mut short)),
                bits(parse_f64_hinted(&f, &mut long)),
                "seed {seed}: {:?}",
                String::from_utf8_lossy(&f)
            );
        }
        assert!(plain > 100_000, "seed {seed}: {plain} plain decimals");
    }
}
