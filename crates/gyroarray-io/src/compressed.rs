//! Compressed inputs, known by their first bytes: gzip (`.csv.gz`, what `gzip` and most
//! loggers' archives write) and zstd (`.csv.zst`). A reader of either gives the plain bytes;
//! any other input passes through untouched.

use std::io::{self, Cursor, Read};

/// What an input's first bytes say it is compressed with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Compression {
    /// gzip (RFC 1952), also several members one after another.
    Gzip,
    /// Zstandard.
    Zstd,
}

impl Compression {
    /// The compression the first bytes `head` announce, if any.
    pub fn sniff(head: &[u8]) -> Option<Self> {
        match head {
            [0x1f, 0x8b, ..] => Some(Self::Gzip),
            [0x28, 0xb5, 0x2f, 0xfd, ..] => Some(Self::Zstd),
            _ => None,
        }
    }
}

/// `r` decompressed when its first bytes are gzip's or zstd's, else `r` itself (its first
/// bytes put back), with the compression found.
pub fn decompressed<'a>(mut r: Box<dyn Read + 'a>) -> io::Result<(Box<dyn Read + 'a>, Option<Compression>)> {
    let mut head = [0u8; 4];
    let mut n = 0;
    while n < head.len() {
        match r.read(&mut head[n..]) {
            Ok(0) => break,
            Ok(k) => n += k,
            Err(e) if e.kind() == io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    let kind = Compression::sniff(&head[..n]);
    let whole: Box<dyn Read + 'a> = Box::new(Cursor::new(head[..n].to_vec()).chain(r));
    Ok(match kind {
        Some(Compression::Gzip) => (Box::new(flate2::read::MultiGzDecoder::new(whole)), kind),
        Some(Compression::Zstd) => (Box::new(zstd::stream::read::Decoder::new(whole)?), kind),
        None => (whole, None),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::io::Write;

    fn read_all(bytes: Vec<u8>) -> (Vec<u8>, Option<Compression>) {
        let (mut r, kind) = decompressed(Box::new(Cursor::new(bytes))).expect("opens");
        let mut out = Vec::new();
        r.read_to_end(&mut out).expect("reads");
        (out, kind)
    }

    #[test]
    fn gzip_zstd_and_plain_inputs_read_as_their_plain_bytes() {
        let text = b"time_s,gx\n0,1.5\n0.01,-2\n".repeat(100);
        let mut gz = flate2::write::GzEncoder::new(Vec::new(), flate2::Compression::default());
        gz.write_all(&text).expect("gzip");
        let gz = gz.finish().expect("gzip");
        // Two gzip members one after the other read as one stream (as `zcat` does).
        let two = [gz.clone(), gz.clone()].concat();
        let zst = zstd::stream::encode_all(Cursor::new(&text), 3).expect("zstd");
        assert_eq!(read_all(gz), (text.clone(), Some(Compression::Gzip)));
        assert_eq!(read_all(two), ([text.clone(), text.clone()].concat(), Some(Compression::Gzip)));
        assert_eq!(read_all(zst), (text.clone(), Some(Compression::Zstd)));
        assert_eq!(read_all(text.clone()), (text, None));
        // Shorter than the magic: passed through.
        assert_eq!(read_all(b"a\n".to_vec()), (b"a\n".to_vec(), None));
        assert_eq!(read_all(Vec::new()), (Vec::new(), None));
    }

    #[test]
    fn a_corrupt_gzip_is_an_error_not_a_panic() {
        let mut bad = vec![0x1f, 0x8b, 8, 0, 0, 0, 0, 0, 0, 3];
        bad.extend_from_slice(&[0xff; 64]);
        let (mut r, _) = decompressed(Box::new(Cursor::new(bad))).expect("opens");
        let mut out = Vec::new();
        assert!(r.read_to_end(&mut out).is_err());
    }
}
