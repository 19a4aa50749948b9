//! Raw little-endian binary recordings in: f64, f32, i16, channels interleaved.

use crate::csv::parse_err;
use crate::{IoError, Recording, long_vec};
use std::io::Read;
use std::path::Path;

/// more value each (the Allan engine integrates in place and needs it).
/// Reads raw little-endian f64 samples, `channels` interleaved. `size_hint` (the file's
/// length in bytes, when known) sizes the channels once ([`long_vec`]), with room for one
/// more value each (the Allan engine integrates in place and needs it).
pub fn read_raw_f64<R: Read>(
    input: R,
    path: &Path,
    channels: usize,
    rate_hz: f64,
    size_hint: Option<u64>,
) -> Result<Recording, IoError> {
    read_raw(input, path, channels, RawFormat::F64, rate_hz, size_hint)
}

/// [`read_raw_f64`] for any [`RawFormat`].
pub fn read_raw<R: Read>(
    input: R,
    path: &Path,
    channels: usize,
    format: RawFormat,
    rate_hz: f64,
    size_hint: Option<u64>,
) -> Result<Recording, IoError> {
    let (channels, _) = read_raw_interleaved(input, path, channels, format, size_hint, None)?;
    Ok(named(path, channels, rate_hz))
}

/// Channels read from `path`, named ch1, ch2, ...
fn named(path: &Path, channels: Vec<Vec<f64>>, rate_hz: f64) -> Recording {
    let names = (1..=channels.len()).map(|i| format!("ch{i}")).collect();
    Recording::new(path.to_path_buf(), names, channels, rate_hz)
}

/// Where the reader compared every value with the limit as it read (the direct read of one
/// f64 channel, given a limit): the first sample beyond it in magnitude, or None for none;
/// None where it did not.
type Screened = Option<Option<usize>>;

/// Frames decoded in chunks and dealt to the channels; the first sample beyond `limit` where
/// there is one to look for and the direct f64 read looked for it.
fn read_raw_interleaved<R: Read>(
    input: R,
    path: &Path,
    channels: usize,
    format: RawFormat,
    size_hint: Option<u64>,
    limit: Option<f64>,
) -> Result<(Vec<Vec<f64>>, Screened), IoError> {
    let per_channel = size_hint.map_or(0, |b| (b / format.bytes() as u64 / channels.max(1) as u64) as usize + 1);
    if channels == 1 && format == RawFormat::F64 && cfg!(target_endian = "little") {
        let (r, beyond) = read_f64_direct(input, path, per_channel, limit.unwrap_or(f64::INFINITY))?;
        return Ok((vec![r], limit.map(|_| beyond)));
    }
    let mut out: Vec<Vec<f64>> = (0..channels).map(|_| long_vec(per_channel)).collect();
    for_each_raw_frames(input, path, channels, format, |frames| {
        if let [one] = out.as_mut_slice() {
            one.extend_from_slice(frames);
        } else {
            for f in frames.chunks_exact(channels) {
                for (o, &v) in out.iter_mut().zip(f) {
                    o.push(v);
                }
            }
        }
    })?;
    Ok((out, None))
}

/// One little-endian f64 channel read straight into `out` (on a little-endian target its
/// bytes are the values): one copy of the file instead of three (read into a buffer, decode,
/// append), which was half of the whole run on octave taus. The same checks and errors as
/// [`for_each_raw_frames`]; and the first value beyond `limit` in magnitude, looked for in
/// the same pass (the plausibility check [`crate::read`] would otherwise make in a second
/// pass over the whole record: 3 ms of 80 ms on 1e7 samples).
fn read_f64_direct<R: Read>(
    mut input: R,
    path: &Path,
    len: usize,
    limit: f64,
) -> Result<(Vec<f64>, Option<usize>), IoError> {
    const STEP: usize = 1 << 17;
    let mut scan = DirectRead { path, limit, filled: 0, bad: None, beyond: None };
    // The record the size hint foresees, its pages faulted in just ahead of the read.
    let mut out = gyroarray::memory::filled_record(len, |piece| scan.fill(&mut input, piece))?;
    // Longer than foreseen (no hint, or a file that grew): on in steps.
    while scan.filled == 8 * out.len() {
        let start = out.len();
        out.resize(start + STEP, 0.0);
        if !scan.fill(&mut input, &mut out[start..])? {
            break;
        }
    }
    whole_frames(path, scan.filled as u64, 1, RawFormat::F64)?;
    out.truncate(scan.filled / 8);
    if let Some(e) = scan.bad {
        return Err(e);
    }
    Ok((out, scan.beyond))
}

/// The state of [`read_f64_direct`]: the bytes read so far, the first value that is not
/// finite, the first beyond the limit.
struct DirectRead<'a> {
    path: &'a Path,
    limit: f64,
    filled: usize,
    bad: Option<IoError>,
    beyond: Option<usize>,
}

impl DirectRead<'_> {
    /// Reads into `dst`, the values from `filled / 8` on, until it is full (`Ok(true)`) or
    /// the input ends (`Ok(false)`), at most 1 MiB a read, each read's values checked while
    /// they are in the cache.
    fn fill(&mut self, input: &mut impl Read, dst: &mut [f64]) -> Result<bool, IoError> {
        let first = self.filled / 8;
        // SAFETY: the bytes of initialised f64 values; every byte pattern is a valid f64 and
        // u8 needs no alignment.
        let bytes = unsafe { std::slice::from_raw_parts_mut(dst.as_mut_ptr().cast::<u8>(), dst.len() * 8) };
        let (mut at, mut checked) = (0usize, 0usize);
        while at < bytes.len() {
            let end = bytes.len().min(at + (1 << 20));
            let got = input.read(&mut bytes[at..end]).map_err(|e| IoError::io(self.path, e))?;
            if got == 0 {
                break;
            }
            at += got;
            self.filled += got;
            let vals = &dst[checked..at / 8];
            // Finite and within the limit in one test (NaN and infinities fail it); the two
            // apart only where it fails.
            if !vals.iter().fold(true, |ok, v| ok & (v.abs() <= self.limit)) {
                if self.bad.is_none() {
                    self.bad = all_finite(self.path, vals, first + checked, 1, 8).err();
                }
                if self.beyond.is_none() {
                    self.beyond = vals.iter().position(|v| v.abs() > self.limit).map(|i| first + checked + i);
                }
            }
            checked = at / 8;
        }
        Ok(at == bytes.len())
    }
}

/// The input's length checked: not empty, a whole number of frames.
fn whole_frames(path: &Path, total: u64, channels: usize, format: RawFormat) -> Result<(), IoError> {
    let frame = (format.bytes() * channels) as u64;
    if total == 0 {
        return Err(IoError::data(path, "empty file"));
    }
    if !total.is_multiple_of(frame) {
        return Err(IoError::data(
            path,
            format!(
                "{total} bytes is not a whole number of {channels}-channel {} frames ({frame} bytes); the last frame starts at byte offset {}",
                format.name(),
                total / frame * frame
            ),
        ));
    }
    Ok(())
}

/// Decoded values checked finite, `first` the interleaved index of `vals[0]`; the error
/// names the first that is not.
fn all_finite(path: &Path, vals: &[f64], first: usize, channels: usize, size: usize) -> Result<(), IoError> {
    if vals.iter().fold(true, |ok, v| ok & v.is_finite()) {
        return Ok(());
    }
    let i = vals.iter().position(|v| !v.is_finite()).unwrap_or(0);
    Err(not_finite(path, vals[i], first + i, channels, size))
}

/// The error for a non-finite value at `value_index` (interleaved order).
fn not_finite(path: &Path, v: f64, value_index: usize, channels: usize, size: usize) -> IoError {
    IoError::data(
        path,
        format!(
            "value {v} at byte offset {} (sample {}, channel {}) is not finite",
            value_index * size,
            value_index / channels,
            value_index % channels + 1
        ),
    )
}

/// Streams raw little-endian f64 samples, `channels` interleaved: `on_value(channel, value)`
/// for each. See [`for_each_raw_f64_frames`].
pub fn for_each_raw_f64<R: Read>(
    input: R,
    path: &Path,
    channels: usize,
    on_value: impl FnMut(usize, f64),
) -> Result<u64, IoError> {
    for_each_raw(input, path, channels, RawFormat::F64, on_value)
}

/// [`for_each_raw_f64`] for any [`RawFormat`].
pub fn for_each_raw<R: Read>(
    input: R,
    path: &Path,
    channels: usize,
    format: RawFormat,
    mut on_value: impl FnMut(usize, f64),
) -> Result<u64, IoError> {
    for_each_raw_frames(input, path, channels, format, |frames| {
        for f in frames.chunks_exact(channels) {
            for (c, &v) in f.iter().enumerate() {
                on_value(c, v);
            }
        }
    })
}

/// The sample type of a raw file (little-endian).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum RawFormat {
    /// 8-byte floats.
    F64,
    /// 4-byte floats.
    F32,
    /// 2-byte signed integers (raw LSB; scale them with `--scale`).
    I16,
}

impl RawFormat {
    /// Bytes per value.
    pub fn bytes(self) -> usize {
        match self {
            RawFormat::F64 => 8,
            RawFormat::F32 => 4,
            RawFormat::I16 => 2,
        }
    }

    /// Its name (`f64`, `f32`, `i16`).
    pub fn name(self) -> &'static str {
        match self {
            RawFormat::F64 => "f64",
            RawFormat::F32 => "f32",
            RawFormat::I16 => "i16",
        }
    }

    #[inline]
    fn decode(self, b: &[u8]) -> f64 {
        match self {
            RawFormat::F64 => f64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]),
            RawFormat::F32 => f64::from(f32::from_le_bytes([b[0], b[1], b[2], b[3]])),
            RawFormat::I16 => f64::from(i16::from_le_bytes([b[0], b[1]])),
        }
    }
}

#[inline(always)]
fn decode_into(vals: &mut [f64], bytes: &[u8], format: RawFormat) {
    for (v, b) in vals.iter_mut().zip(bytes.chunks_exact(format.bytes())) {
        *v = format.decode(b);
    }
}

/// Streams raw little-endian f64 samples, `channels` interleaved, in 1 MiB chunks:
/// `on_frames(values)` with a whole number of frames each time. Returns the number of frames.
/// Non-finite values, an empty input and a length that is not a whole number of frames are
/// errors naming the byte offset.
pub fn for_each_raw_f64_frames<R: Read>(
    input: R,
    path: &Path,
    channels: usize,
    on_frames: impl FnMut(&[f64]),
) -> Result<u64, IoError> {
    for_each_raw_frames(input, path, channels, RawFormat::F64, on_frames)
}

/// [`for_each_raw_f64_frames`] for any [`RawFormat`] (values as f64).
pub fn for_each_raw_frames<R: Read>(
    mut input: R,
    path: &Path,
    channels: usize,
    format: RawFormat,
    mut on_frames: impl FnMut(&[f64]),
) -> Result<u64, IoError> {
    if channels == 0 {
        return Err(parse_err(path, 1, 1, "channels must be >= 1".into()));
    }
    let size = format.bytes();
    let frame = size * channels;
    let chunk = (1 << 20) / frame * frame;
    let mut buf = vec![0u8; chunk];
    let mut values = vec![0.0f64; chunk / size];
    let mut have = 0usize; // bytes in buf not yet converted
    let mut done = 0u64; // bytes converted
    loop {
        let got = input.read(&mut buf[have..]).map_err(|e| IoError::io(path, e))?;
        have += got;
        let whole = have / frame * frame;
        if whole > 0 && (have == buf.len() || got == 0) {
            let vals = &mut values[..whole / size];
            // One loop per type (the match outside), so each decodes at memory speed.
            match format {
                RawFormat::F64 => decode_into(vals, &buf[..whole], RawFormat::F64),
                RawFormat::F32 => decode_into(vals, &buf[..whole], RawFormat::F32),
                RawFormat::I16 => decode_into(vals, &buf[..whole], RawFormat::I16),
            }
            all_finite(path, vals, done as usize / size, channels, size)?;
            on_frames(vals);
            buf.copy_within(whole..have, 0);
            done += whole as u64;
            have -= whole;
        }
        if got == 0 {
            break;
        }
    }
    let total = done + have as u64;
    whole_frames(path, total, channels, format)?;
    Ok(total / frame as u64)
}

/// Raw little-endian samples of one type, channels interleaved (never detected: named).
pub(crate) struct RawReader(pub(crate) RawFormat);

impl crate::Reader for RawReader {
    fn name(&self) -> &'static str {
        self.0.name()
    }

    fn read(&self, source: crate::Source, opts: &crate::ReadOptions) -> Result<Recording, IoError> {
        let name = &source.name;
        if opts.channels == 0 {
            return Err(IoError::parse(name, 1, 1, "a raw file needs at least one channel")
                .with_hint(Some(crate::Hint::Channels)));
        }
        let Some(rate) = opts.rate_hz else {
            return Err(IoError::data(name, format!("raw {} samples carry no time stamps", self.0.name()))
                .with_hint(Some(crate::Hint::NoRate)));
        };
        let scale = opts.total_scale();
        // The values are checked against the plausible rate while they are read where they
        // are the rates as read (no scale), else after the scale, in a pass of their own.
        let limit = Some(opts.max_rate_dps).filter(|_| scale == 1.0);
        let (channels, beyond) = read_raw_interleaved(source.reader, name, opts.channels, self.0, source.size, limit)?;
        let mut rec = named(name, channels, rate);
        if scale != 1.0 {
            rec.channels.iter_mut().flatten().for_each(|v| *v *= scale);
        }
        let first = match beyond {
            Some(k) => k.map(|k| (0, k, rec.channels[0][k])),
            None => rec.first_beyond(opts.max_rate_dps),
        };
        match first {
            Some((c, k, v)) => Err(IoError::implausible(name, v, &self.locate(&rec, c, k), opts.max_rate_dps)),
            None => Ok(rec),
        }
    }

    fn checks_values(&self) -> bool {
        true
    }

    fn locate(&self, rec: &Recording, c: usize, k: usize) -> String {
        format!("at byte offset {} (sample {k}, channel {})", (k * rec.channels.len() + c) * self.0.bytes(), c + 1)
    }

    fn raw(&self) -> Option<RawFormat> {
        Some(self.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn raw_f64() {
        let bytes: Vec<u8> = [1.0f64, 2.0, 3.0, 4.0].iter().flat_map(|v| v.to_le_bytes()).collect();
        let r = read_raw_f64(&bytes[..], Path::new("r.bin"), 2, 10.0, None).unwrap();
        assert_eq!(r.channels, vec![vec![1.0, 3.0], vec![2.0, 4.0]]);
        let e = read_raw_f64(&bytes[..20], Path::new("r.bin"), 1, 10.0, Some(20)).unwrap_err().to_string();
        assert!(e.contains("20 bytes is not a whole number"), "{e}");
        let nan: Vec<u8> = [1.0f64, f64::NAN].iter().flat_map(|v| v.to_le_bytes()).collect();
        assert!(
            read_raw_f64(&nan[..], Path::new("r.bin"), 1, 10.0, None)
                .unwrap_err()
                .to_string()
                .contains("byte offset 8")
        );
    }

    /// The plausibility check made while reading (one f64 channel, no scale) names the same
    /// value as the pass after reading (scaled, several channels, f32): the first beyond the
    /// limit, channel by channel, by its byte offset; a value that is not finite wins over it.
    #[test]
    fn the_value_beyond_the_plausible_rate_is_named_alike_read_either_way() {
        let mut s = gyroarray::rng::Stream::new(41, 0, 0);
        for case in 0..24 {
            let (channels, format, scale) =
                [(1, "f64", 1.0), (1, "f64", 2.0), (2, "f64", 1.0), (1, "f32", 1.0)][case % 4];
            // Past the 1 MiB reads, so that the spikes fall in later reads too.
            let n = 200_000 + (s.uniform() * 100_000.0) as usize;
            let mut vals: Vec<f64> = (0..n * channels).map(|_| 0.25 * s.normal()).collect();
            for _ in 0..(case % 3) {
                let at = (s.uniform() * vals.len() as f64) as usize;
                vals[at] = if at.is_multiple_of(2) { 3e3 } else { -4.5e3 };
            }
            let nan = case % 5 == 4;
            if nan {
                let at = (s.uniform() * vals.len() as f64) as usize;
                vals[at] = f64::NAN;
            }
            let bytes: Vec<u8> = match format {
                "f64" => vals.iter().flat_map(|v| v.to_le_bytes()).collect(),
                _ => vals.iter().flat_map(|&v| (v as f32).to_le_bytes()).collect(),
            };
            let size = bytes.len() as u64;
            let o = crate::ReadOptions {
                format: format.parse().expect("a raw format"),
                channels,
                rate_hz: Some(100.0),
                scale,
                max_rate_dps: 2e3,
                ..Default::default()
            };
            let source = crate::Source::from_reader("r.bin", Box::new(std::io::Cursor::new(bytes)), Some(size));
            let got = crate::read(vec![source], &o).map(|r| r.len());
            // The first implausible value in channel order, by a plain scan.
            let bytes_per = if format == "f64" { 8 } else { 4 };
            let first = (0..channels).find_map(|c| {
                (0..n).map(|k| (k, vals[k * channels + c] * scale)).find(|(_, v)| v.abs() > 2e3).map(|(k, v)| (c, k, v))
            });
            match (nan, first) {
                (true, _) => assert!(got.unwrap_err().to_string().contains("not finite"), "case {case}"),
                (false, None) => assert_eq!(got.expect("plausible"), n),
                (false, Some((c, k, v))) => {
                    let want = format!(
                        "value {:e} at byte offset {} (sample {k}, channel {})",
                        if format == "f64" { v } else { (v / scale) as f32 as f64 * scale },
                        (k * channels + c) * bytes_per,
                        c + 1
                    );
                    let e = got.unwrap_err().to_string();
                    assert!(
                        e.contains(&want) && e.contains("beyond the plausible rate of 2000 deg/s"),
                        "case {case}: {e}"
                    );
                }
            }
        }
    }

    /// A record of several huge pages (the pieces a second thread faults in ahead of the
    /// read): every value, with the right size hint, a short one or none; the first value that
    /// is not finite and the first beyond the limit named wherever they are, by their index in
    /// the whole record.
    #[test]
    fn a_long_f64_record_reads_piece_by_piece() {
        use gyroarray::memory::PIECE;
        let n = 4 * PIECE + PIECE / 2 + 3;
        let seed = crate::clock_seed(5);
        let mut s = gyroarray::rng::Stream::new(seed, 0, 0);
        let vals: Vec<f64> = (0..n).map(|_| s.normal()).collect();
        let le = |v: &[f64]| -> Vec<u8> { v.iter().flat_map(|v| v.to_le_bytes()).collect() };
        let bytes = le(&vals);
        let path = Path::new("r.bin");
        for hint in [None, Some(bytes.len() as u64), Some(bytes.len() as u64 / 3)] {
            let (r, beyond) = read_raw_interleaved(&bytes[..], path, 1, RawFormat::F64, hint, Some(10.0)).unwrap();
            assert!(r.len() == 1 && r[0].len() == n && r[0] == vals, "{hint:?}, seed {seed}");
            assert_eq!(beyond, Some(None));
        }
        let far = 2 * PIECE + (s.uniform() * PIECE as f64) as usize;
        let bad = 3 * PIECE + (s.uniform() * PIECE as f64) as usize;
        let mut v = vals.clone();
        v[far] = 11.0;
        let (_, beyond) =
            read_raw_interleaved(&le(&v)[..], path, 1, RawFormat::F64, Some(8 * n as u64), Some(10.0)).unwrap();
        assert_eq!(beyond, Some(Some(far)), "seed {seed}");
        v[bad] = f64::NAN;
        let e = read_raw_interleaved(&le(&v)[..], path, 1, RawFormat::F64, Some(8 * n as u64), Some(10.0)).unwrap_err();
        assert!(
            e.to_string().contains(&format!("byte offset {} (sample {bad}, channel 1)", 8 * bad)),
            "{e}, seed {seed}"
        );
    }

    /// A reader that hands out at most a few bytes per call, the count varying.
    struct Trickle<'a>(&'a [u8], usize);
    impl Read for Trickle<'_> {
        fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
            self.1 = self.1 * 7 % 13;
            let n = (self.1 + 1).min(buf.len()).min(self.0.len());
            buf[..n].copy_from_slice(&self.0[..n]);
            self.0 = &self.0[n..];
            Ok(n)
        }
    }

    #[test]
    fn one_f64_channel_read_directly_equals_the_frame_decoder() {
        // Past one growth step, with and without a size hint, in whole reads and in torn ones.
        let vals: Vec<f64> = (0..300_007).map(|i| (i as f64 * 0.37).sin() * 1e3).collect();
        let bytes: Vec<u8> = vals.iter().flat_map(|v| v.to_le_bytes()).collect();
        let mut want = Vec::new();
        for_each_raw_frames(&bytes[..], Path::new("r.bin"), 1, RawFormat::F64, |f| want.extend_from_slice(f)).unwrap();
        assert_eq!(want, vals);
        for hint in [None, Some(bytes.len() as u64)] {
            let r = read_raw_f64(&bytes[..], Path::new("r.bin"), 1, 10.0, hint).unwrap();
            assert_eq!(r.channels, vec![vals.clone()]);
            let r = read_raw_f64(Trickle(&bytes[..80_001], 1), Path::new("r.bin"), 1, 10.0, hint).unwrap_err();
            assert!(r.to_string().contains("80001 bytes is not a whole number"), "{r}");
            let r = read_raw_f64(Trickle(&bytes[..80_000], 1), Path::new("r.bin"), 1, 10.0, hint).unwrap();
            assert_eq!(r.channels[0], vals[..10_000]);
        }
        let e = read_raw_f64(&[][..], Path::new("r.bin"), 1, 10.0, None).unwrap_err().to_string();
        assert!(e.contains("empty"), "{e}");
    }
}
