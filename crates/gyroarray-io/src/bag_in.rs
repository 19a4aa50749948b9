//! ROS 1 bags (format 2.0): `sensor_msgs/Imu` messages, one topic per IMU.
//!
//! Our own streaming reader of the records this needs (the bag header, the chunks,
//! uncompressed, bz2 or lz4, and in them the connections and messages), after the fuzzer
//! showed the `rosbag` crate panicking on a corrupt bag header (an index position inside
//! the header record made it slice its chunk section backwards). Every length is checked
//! against what is there and bounded; errors name the byte offset of the record. The file is
//! read front to back once, up to the index: a bag on a pipe or compressed (`.bag.zst`) reads
//! as well as one on disk.

use crate::imu::{ImuOptions, Streams, assemble, data_err, decode_imu_ros1, read_full};
use crate::{IoError, Recording};
use std::collections::HashMap;
use std::io::Read;
use std::path::Path;

/// The longest record data (or decompressed chunk) read, bytes. Recorders write chunks of
/// 768 KiB by default (`rosbag record --chunksize`).
pub const MAX_RECORD: usize = 256 << 20;

/// The longest record header read, bytes: a few named fields (a connection's header holds
/// its topic; its message definition is in the record's data).
const MAX_HEADER: usize = 1 << 20;

const MAGIC: &[u8] = b"#ROSBAG V2.0\n";

mod op {
    pub const MESSAGE_DATA: u8 = 0x02;
    pub const BAG_HEADER: u8 = 0x03;
    pub const CHUNK: u8 = 0x05;
    pub const CONNECTION: u8 = 0x07;
}

/// The fields of a record header this reader uses (each `name=value` after its u32
/// length; the others are passed over).
#[derive(Default)]
struct Header<'a> {
    op: Option<u8>,
    conn: Option<u32>,
    /// The message's record time, ns since the epoch (u32 s then u32 ns in the file).
    time: Option<u64>,
    compression: Option<&'a [u8]>,
    size: Option<u32>,
    index_pos: Option<u64>,
    topic: Option<&'a [u8]>,
    /// A connection's message type (in the connection record's data, same encoding).
    kind: Option<&'a [u8]>,
}

impl<'a> Header<'a> {
    /// The fields of `h`, or what is wrong with them.
    fn parse(mut h: &'a [u8]) -> Result<Self, String> {
        let mut out = Self::default();
        while !h.is_empty() {
            let Some((len, rest)) = h.split_first_chunk::<4>() else {
                return Err(format!("a header field's length cut off ({} bytes left)", h.len()));
            };
            let n = u32::from_le_bytes(*len) as usize;
            let Some((field, rest)) = rest.split_at_checked(n) else {
                return Err(format!("a header field of {n} bytes where {} are left", rest.len()));
            };
            h = rest;
            let Some(eq) = field.iter().position(|&b| b == b'=') else {
                return Err(format!("a header field without `=` ({n} bytes)"));
            };
            let (name, value) = (&field[..eq], &field[eq + 1..]);
            let fixed = |k: usize| match value.len() == k {
                true => Ok(value),
                false => Err(format!(
                    "header field `{}` of {} bytes (it has {k})",
                    String::from_utf8_lossy(name),
                    value.len()
                )),
            };
            let le4 = |v: &[u8]| u32::from_le_bytes([v[0], v[1], v[2], v[3]]);
            match name {
                b"op" => out.op = Some(fixed(1)?[0]),
                b"conn" => out.conn = Some(le4(fixed(4)?)),
                b"time" => {
                    let v = fixed(8)?;
                    out.time = Some(1_000_000_000 * u64::from(le4(v)) + u64::from(le4(&v[4..])));
                }
                b"size" => out.size = Some(le4(fixed(4)?)),
                b"index_pos" => out.index_pos = fixed(8)?.try_into().ok().map(u64::from_le_bytes),
                b"compression" => out.compression = Some(value),
                b"topic" => out.topic = Some(value),
                b"type" => out.kind = Some(value),
                _ => {}
            }
        }
        Ok(out)
    }
}

/// What the records so far have defined.
#[derive(Default)]
struct State {
    /// Connection id to (topic, whether it carries `sensor_msgs/Imu`).
    conns: HashMap<u32, (String, bool)>,
    streams: Streams,
}

impl State {
    /// One record of a chunk (or of the chunk section): connections and messages; the rest
    /// (index data) passed over.
    fn record(&mut self, h: &Header<'_>, data: &[u8]) -> Result<(), String> {
        match h.op {
            Some(op::CONNECTION) => {
                let id = h.conn.ok_or("a connection record without `conn`")?;
                // The topic subscribed to is in the data; the header's is where it was stored.
                let d = Header::parse(data).map_err(|e| format!("connection {id}: {e}"))?;
                let topic = d.topic.or(h.topic).ok_or_else(|| format!("connection {id} without a topic"))?;
                let topic =
                    std::str::from_utf8(topic).map_err(|_| format!("connection {id}: a topic that is not UTF-8"))?;
                self.conns.insert(id, (topic.to_string(), d.kind == Some(b"sensor_msgs/Imu")));
            }
            Some(op::MESSAGE_DATA) => {
                let id = h.conn.ok_or("a message record without `conn`")?;
                let time = h.time.ok_or("a message record without `time`")?;
                let Some((topic, imu)) = self.conns.get(&id) else {
                    return Err(format!("a message of connection {id}, which no connection record before it defines"));
                };
                if !imu {
                    return Ok(());
                }
                let (stamp, w) = decode_imu_ros1(data).map_err(|e| format!("topic `{topic}`: {e}"))?;
                let t = if stamp == 0 { i64::try_from(time).map_err(|_| "record time out of range")? } else { stamp };
                let topic = topic.clone();
                self.streams.push(&topic, t, w);
            }
            None => return Err("a record header without `op`".into()),
            Some(_) => {}
        }
        Ok(())
    }

    /// A chunk record: its records, decompressed.
    fn chunk(&mut self, header: &Header<'_>, data: &[u8]) -> Result<(), String> {
        let size = header.size.ok_or("a chunk without `size`")? as usize;
        let compression = header.compression.ok_or("a chunk without `compression`")?;
        if size > MAX_RECORD {
            return Err(format!("a chunk of {size} bytes uncompressed, over the {MAX_RECORD}-byte limit"));
        }
        let owned;
        let raw = match compression {
            b"none" => data,
            _ => {
                owned = decompress(compression, data, size)?;
                &owned
            }
        };
        if raw.len() != size {
            return Err(format!("a chunk of {} bytes where its header says {size}", raw.len()));
        }
        let mut rest = raw;
        let mut m = 0usize;
        while !rest.is_empty() {
            m += 1;
            let at = raw.len() - rest.len();
            let in_chunk = |e: String| format!("record {m} (at byte {at} of the chunk's {size}): {e}");
            let (h, d, after) = split_record(rest).map_err(in_chunk)?;
            self.record(&Header::parse(h).map_err(in_chunk)?, d).map_err(in_chunk)?;
            rest = after;
        }
        Ok(())
    }
}

/// A record's header, its data, and the bytes after it.
type Split<'a> = (&'a [u8], &'a [u8], &'a [u8]);

/// One record at the start of `b` (u32 header length, header, u32 data length, data): its
/// header, its data and what follows it.
fn split_record(b: &[u8]) -> Result<Split<'_>, String> {
    let cut = || format!("a record cut off ({} bytes left)", b.len());
    let (hl, rest) = b.split_first_chunk::<4>().ok_or_else(cut)?;
    let (h, rest) = rest.split_at_checked(u32::from_le_bytes(*hl) as usize).ok_or_else(cut)?;
    let (dl, rest) = rest.split_first_chunk::<4>().ok_or_else(cut)?;
    let (d, rest) = rest.split_at_checked(u32::from_le_bytes(*dl) as usize).ok_or_else(cut)?;
    Ok((h, d, rest))
}

/// A chunk's bytes, bz2 or lz4 (`rosbag record --bz2`, `--lz4`), at most `size` + 1 of them.
fn decompress(compression: &[u8], data: &[u8], size: usize) -> Result<Vec<u8>, String> {
    let mut out = Vec::with_capacity(size.min(1 << 24));
    let limit = size as u64 + 1;
    let got = match compression {
        b"bz2" => bzip2::read::BzDecoder::new(data).take(limit).read_to_end(&mut out),
        b"lz4" => lz4_flex::frame::FrameDecoder::new(data).take(limit).read_to_end(&mut out),
        other => {
            return Err(format!(
                "chunk compression `{}` (this reader knows none, bz2 and lz4)",
                String::from_utf8_lossy(other)
            ));
        }
    };
    got.map_err(|e| format!("a {} chunk that does not decompress: {e}", String::from_utf8_lossy(compression)))?;
    Ok(out)
}

/// Reads the IMU topics of a ROS 1 bag (every `sensor_msgs/Imu` topic, or `opts.topics`),
/// streaming: the bag header, then the records of the chunk section up to the index, chunks
/// decompressed one at a time (uncompressed, bz2 or lz4). The header stamp is the sample
/// time (the record time when the stamp is zero).
pub fn read_bag<R: Read>(input: R, path: &Path, opts: &ImuOptions) -> Result<Recording, IoError> {
    let mut input = std::io::BufReader::with_capacity(1 << 20, input);
    let io = |e| IoError::io(path, e);
    let mut magic = [0u8; MAGIC.len()];
    if read_full(&mut input, &mut magic).map_err(io)? < MAGIC.len() || magic != MAGIC {
        return Err(data_err(path, "not a ROS 1 bag: it does not start with `#ROSBAG V2.0`".into()));
    }
    let (mut header, mut data) = (Vec::new(), Vec::new());
    let mut at = MAGIC.len() as u64;
    // The bag header record: where the index starts, which ends the chunk section.
    let start = at;
    if !next_record(&mut input, path, &mut at, &mut header, &mut data)? {
        return Err(data_err(
            path,
            format!("truncated: the file ends at byte offset {at}, before its bag header record"),
        ));
    }
    let bad_header = |why: String| data_err(path, format!("the bag header record at byte offset {start}: {why}"));
    let h = Header::parse(&header).map_err(bad_header)?;
    if h.op != Some(op::BAG_HEADER) {
        return Err(data_err(path, "not a ROS 1 bag: its first record is not a bag header".into()));
    }
    let index = match h.index_pos {
        None => return Err(data_err(path, "not a ROS 1 bag: its header record has no index_pos".into())),
        Some(0) => {
            return Err(data_err(path, "an unfinished bag (index position 0): run `rosbag reindex` on it".into()));
        }
        Some(p) if p < at => {
            return Err(data_err(
                path,
                format!("the index position {p} lies inside the bag header record, which ends at byte offset {at}"),
            ));
        }
        Some(p) => p,
    };
    let mut state = State::default();
    while at < index {
        let record = at;
        if !next_record(&mut input, path, &mut at, &mut header, &mut data)? {
            return Err(data_err(
                path,
                format!(
                    "truncated: the file ends at byte offset {at}, before its index at byte offset {index} (`rosbag reindex` repairs an unfinished bag)"
                ),
            ));
        }
        let bad = |why: String| data_err(path, format!("the record at byte offset {record}: {why}"));
        if at > index {
            return Err(bad(format!("it runs to byte offset {at}, past the index at byte offset {index}")));
        }
        let h = Header::parse(&header).map_err(bad)?;
        match h.op {
            Some(op::CHUNK) => state.chunk(&h, &data).map_err(bad)?,
            _ => state.record(&h, &data).map_err(bad)?,
        }
    }
    assemble(path, state.streams.list, opts)
}

/// Reads the record at byte offset `*at` into `header` and `data`, and moves `*at` past it;
/// false at the end of the input (before the record's first byte).
fn next_record<R: Read>(
    input: &mut R,
    path: &Path,
    at: &mut u64,
    header: &mut Vec<u8>,
    data: &mut Vec<u8>,
) -> Result<bool, IoError> {
    let record = *at;
    let truncated =
        |what: &str| data_err(path, format!("truncated: the record at byte offset {record} is cut off in its {what}"));
    for (i, (buf, limit, what)) in
        [(&mut *header, MAX_HEADER, "header"), (&mut *data, MAX_RECORD, "data")].into_iter().enumerate()
    {
        let mut len = [0u8; 4];
        match read_full(input, &mut len).map_err(|e| IoError::io(path, e))? {
            0 if i == 0 => return Ok(false),
            4 => {}
            _ => return Err(truncated(what)),
        }
        let n = u32::from_le_bytes(len) as usize;
        if n > limit {
            return Err(data_err(
                path,
                format!("the record at byte offset {record}: a {what} of {n} bytes, over the {limit}-byte limit"),
            ));
        }
        buf.resize(n, 0);
        if read_full(input, buf).map_err(|e| IoError::io(path, e))? < n {
            return Err(truncated(what));
        }
        *at += 4 + n as u64;
    }
    Ok(true)
}

/// ROS 1 bags (`sensor_msgs/Imu`).
pub(crate) struct BagReader;

impl crate::Reader for BagReader {
    fn name(&self) -> &'static str {
        "bag"
    }

    fn extensions(&self) -> &'static [&'static str] {
        &["bag"]
    }

    fn magic(&self) -> Option<&'static [u8]> {
        Some(b"#ROSBAG")
    }

    fn read(&self, source: crate::Source, opts: &crate::ReadOptions) -> Result<Recording, IoError> {
        read_bag(source.reader, &source.name, &opts.imu())
    }

    fn is_message_log(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A header of `name=value` fields.
    fn fields(fields: &[(&str, &[u8])]) -> Vec<u8> {
        let mut h = Vec::new();
        for (name, value) in fields {
            h.extend_from_slice(&((name.len() + 1 + value.len()) as u32).to_le_bytes());
            h.extend_from_slice(name.as_bytes());
            h.push(b'=');
            h.extend_from_slice(value);
        }
        h
    }

    #[test]
    fn header_fields_are_read_and_bad_ones_named() {
        let time = [7u32.to_le_bytes(), 250u32.to_le_bytes()].concat();
        let h = fields(&[("op", &[2]), ("conn", &3u32.to_le_bytes()), ("time", &time), ("other", b"x=y")]);
        let p = Header::parse(&h).expect("fields");
        assert_eq!((p.op, p.conn, p.time), (Some(2), Some(3), Some(7_000_000_250)));
        let e = |h: &[u8]| Header::parse(h).err().unwrap_or_default();
        assert_eq!(e(&fields(&[("conn", &[1, 2])])), "header field `conn` of 2 bytes (it has 4)");
        assert_eq!(e(&h[..h.len() - 1]), "a header field of 9 bytes where 8 are left");
        assert_eq!(e(&[5, 0, 0, 0, b'a', b'b', b'c', b'd', b'e']), "a header field without `=` (5 bytes)");
        assert_eq!(e(&[1, 0]), "a header field's length cut off (2 bytes left)");
    }

    #[test]
    fn records_split_at_their_lengths_or_are_cut() {
        let mut b = Vec::new();
        for part in [&b"hh"[..], b"ddd"] {
            b.extend_from_slice(&(part.len() as u32).to_le_bytes());
            b.extend_from_slice(part);
        }
        b.push(9);
        assert_eq!(split_record(&b), Ok((&b"hh"[..], &b"ddd"[..], &[9u8][..])));
        assert_eq!(split_record(&b[..10]), Err("a record cut off (10 bytes left)".to_string()));
    }
}
