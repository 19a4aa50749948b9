//! The lines of a byte stream, read in blocks (no string per line), and the fields of a line.

use super::options::Delimiter;
use crate::IoError;
use std::io::Read;
use std::path::Path;

/// The longest line read, bytes: a longer one is an error (a binary file, no newlines).
pub const MAX_LINE: usize = 1 << 20;

/// The lines of a byte stream, read in 1 MiB blocks: no string per line.
pub(crate) struct Lines<R> {
    pub(crate) input: R,
    pub(crate) buf: Vec<u8>,
    pub(crate) pos: usize,
    pub(crate) end: usize,
    pub(crate) eof: bool,
}

impl<R: Read> Lines<R> {
    /// Starts with 64 KiB (a short input costs little) and doubles each time a read fills
    /// the buffer, up to 2 MiB (long inputs are read in MiB blocks).
    pub(crate) fn new(input: R) -> Self {
        Self { input, buf: vec![0; 1 << 16], pos: 0, end: 0, eof: false }
    }

    /// The next line, without its `\n` or `\r\n`, as a range of `self.buf`; `Err(None)` for a
    /// line longer than [`MAX_LINE`].
    pub(crate) fn next(&mut self) -> Result<Option<(usize, usize)>, Option<std::io::Error>> {
        loop {
            if let Some(i) = memchr::memchr(b'\n', &self.buf[self.pos..self.end]) {
                let (s, e) = (self.pos, self.pos + i);
                if i > MAX_LINE {
                    return Err(None);
                }
                self.pos = e + 1;
                return Ok(Some((s, if e > s && self.buf[e - 1] == b'\r' { e - 1 } else { e })));
            }
            if self.end - self.pos > MAX_LINE {
                return Err(None);
            }
            if self.eof {
                if self.pos == self.end {
                    return Ok(None);
                }
                let (s, e) = (self.pos, self.end);
                self.pos = e;
                return Ok(Some((s, if self.buf[e - 1] == b'\r' { e - 1 } else { e })));
            }
            if self.pos > 0 {
                self.buf.copy_within(self.pos..self.end, 0);
                self.end -= self.pos;
                self.pos = 0;
            }
            if self.end == self.buf.len() && self.buf.len() < 2 * MAX_LINE + 2 {
                self.buf.resize((self.buf.len() * 2).min(2 * MAX_LINE + 2), 0);
            }
            match self.input.read(&mut self.buf[self.end..]) {
                Ok(0) => self.eof = true,
                Ok(n) => {
                    self.end += n;
                    if self.end == self.buf.len() && self.buf.len() < 2 * MAX_LINE {
                        self.buf.resize(self.buf.len() * 2, 0);
                    }
                }
                Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
                Err(e) => return Err(Some(e)),
            }
        }
    }
}

impl<R> Lines<R> {
    /// Hands the buffer to `spare` (the ranges handed out stay valid there) and goes on in
    /// `spare`'s old storage, made at least as long, with the bytes not yet handed out at
    /// its start: a batch of lines stays where it is while the next is read.
    pub(crate) fn hand_over(&mut self, spare: &mut Vec<u8>) {
        let rest = self.end - self.pos;
        if spare.len() < self.buf.len() {
            spare.resize(self.buf.len(), 0);
        }
        spare[..rest].copy_from_slice(&self.buf[self.pos..self.end]);
        std::mem::swap(&mut self.buf, spare);
        self.pos = 0;
        self.end = rest;
    }

    /// The next line when it is whole in the buffer already (no read, no move of the buffer:
    /// the ranges handed out stay valid until the next [`Lines::next`]); None when
    /// [`Lines::next`] must look (a read, the last line, a line too long).
    #[inline]
    pub(crate) fn next_buffered(&mut self) -> Option<(usize, usize)> {
        let i = memchr::memchr(b'\n', &self.buf[self.pos..self.end])?;
        if i > MAX_LINE {
            return None;
        }
        let (s, e) = (self.pos, self.pos + i);
        self.pos = e + 1;
        Some((s, if e > s && self.buf[e - 1] == b'\r' { e - 1 } else { e }))
    }
}

/// Splits `line` into field ranges.
#[inline]
pub(crate) fn split_fields(line: &[u8], delim: Delimiter, out: &mut Vec<(usize, usize)>) {
    out.clear();
    match delim {
        Delimiter::Byte(b) => {
            // Lines are short: a plain scan beats memchr's set-up per call.
            let mut start = 0;
            for (i, &c) in line.iter().enumerate() {
                if c == b {
                    out.push((start, i));
                    start = i + 1;
                }
            }
            out.push((start, line.len()));
        }
        Delimiter::Whitespace => {
            let mut i = 0;
            while i < line.len() {
                while i < line.len() && (line[i] == b' ' || line[i] == b'\t') {
                    i += 1;
                }
                let start = i;
                while i < line.len() && line[i] != b' ' && line[i] != b'\t' {
                    i += 1;
                }
                if i > start {
                    out.push((start, i));
                }
            }
        }
    }
}

/// Splits `line` into field ranges of the text returned: the line itself, or, when it quotes
/// a field, `buf` holding the fields unquoted at the same offsets ([`split_quoted`]).
#[inline]
pub(crate) fn fields<'a>(
    line: &'a [u8],
    delim: Delimiter,
    out: &mut Vec<(usize, usize)>,
    buf: &'a mut Vec<u8>,
) -> &'a [u8] {
    match delim {
        Delimiter::Byte(d) if memchr::memchr(b'"', line).is_some() => {
            split_quoted(line, d, out, buf);
            buf
        }
        _ => {
            split_fields(line, delim, out);
            line
        }
    }
}

/// Splits a line with quoted fields (RFC 4180: a field in double quotes may hold the
/// delimiter, and `""` inside it stands for one quote) with `csv_core`. Each field's text,
/// unquoted, goes to `buf` at the offset where the field starts in `line` (it is never longer
/// than the field as written), so `out`'s ranges index `buf` and their starts are the fields'
/// columns in the line.
pub(crate) fn split_quoted(line: &[u8], delim: u8, out: &mut Vec<(usize, usize)>, buf: &mut Vec<u8>) {
    use csv_core::ReadFieldResult;
    let mut rdr = csv_core::ReaderBuilder::new().delimiter(delim).build();
    out.clear();
    buf.clear();
    buf.resize(line.len(), b' ');
    let mut pos = 0;
    loop {
        let start = pos;
        let mut len = 0;
        let last;
        loop {
            let input = &line[pos..];
            let (res, nin, nout) = rdr.read_field(input, &mut buf[start + len..]);
            pos += nin;
            len += nout;
            match res {
                ReadFieldResult::Field { record_end } => {
                    last = record_end;
                    break;
                }
                // The end of the line ends the field (and the record): read it with no input.
                ReadFieldResult::InputEmpty if !input.is_empty() => continue,
                ReadFieldResult::InputEmpty | ReadFieldResult::OutputFull | ReadFieldResult::End => {
                    last = true;
                    break;
                }
            }
        }
        out.push((start, start + len));
        if last {
            return;
        }
    }
}

#[inline]
pub(crate) fn trim(f: &[u8]) -> &[u8] {
    let s = f.iter().position(|b| !b.is_ascii_whitespace()).unwrap_or(f.len());
    let e = f.iter().rposition(|b| !b.is_ascii_whitespace()).map_or(s, |i| i + 1);
    &f[s..e]
}

/// The next line's range, with the errors named.
pub(crate) fn lines_next<R: Read>(
    lines: &mut Lines<R>,
    path: &Path,
    ln: u64,
) -> Result<Option<(usize, usize)>, IoError> {
    lines.next().map_err(|e| match e {
        Some(e) => IoError::io(path, e),
        None => super::parse_err(path, ln, 1, format!("line longer than {MAX_LINE} bytes: not a text recording")),
    })
}
