//! ROS 2 MCAP recordings: `sensor_msgs/msg/Imu` messages in CDR, one topic per IMU.
//!
//! Our own streaming reader of the MCAP records this needs (schemas, channels, messages,
//! chunks, zstd or lz4 compressed), after the fuzzer showed the `mcap` crate panicking on
//! corrupt records (an attachment shorter than its header, a record length sent to the
//! allocator). Every length is checked against what is there and bounded; errors name the
//! byte offset of the record.

use crate::imu::{Bytes, ImuOptions, Streams, assemble, data_err, decode_imu_cdr, read_full};
use crate::{IoError, Recording};
use std::collections::HashMap;
use std::io::Read;
use std::path::Path;

/// The longest record (or decompressed chunk) read, bytes. Recorders write chunks of a few
/// MiB.
pub const MAX_RECORD: usize = 256 << 20;

const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";

mod op {
    pub const SCHEMA: u8 = 0x03;
    pub const CHANNEL: u8 = 0x04;
    pub const MESSAGE: u8 = 0x05;
    pub const CHUNK: u8 = 0x06;
    pub const DATA_END: u8 = 0x0F;
}

/// What the records so far have defined.
#[derive(Default)]
struct State {
    /// Schema id to whether it is `sensor_msgs/msg/Imu`.
    schemas: HashMap<u16, bool>,
    /// Channel id to (topic, whether it carries IMU messages in CDR).
    channels: HashMap<u16, (String, bool)>,
    streams: Streams,
    messages: u64,
}

impl State {
    /// One record (top level, or inside a chunk when `in_chunk`).
    fn record(&mut self, opcode: u8, body: &[u8], in_chunk: bool) -> Result<(), String> {
        let short = || format!("record 0x{opcode:02x} of {} bytes is shorter than its fields", body.len());
        let mut b = Bytes::le(body);
        match opcode {
            op::SCHEMA => {
                let id = b.u16().map_err(|_| short())?;
                let name = b.string().map_err(|_| short())?;
                self.schemas.insert(id, name == "sensor_msgs/msg/Imu");
            }
            op::CHANNEL => {
                let id = b.u16().map_err(|_| short())?;
                let schema = b.u16().map_err(|_| short())?;
                let topic = b.string().map_err(|_| short())?;
                let encoding = b.string().map_err(|_| short())?;
                let imu = self.schemas.get(&schema).copied().unwrap_or(false) && encoding == "cdr";
                self.channels.insert(id, (topic.to_string(), imu));
            }
            op::MESSAGE => {
                let channel = b.u16().map_err(|_| short())?;
                let _sequence = b.u32(false).map_err(|_| short())?;
                let log_time = b.u64().map_err(|_| short())?;
                let _publish_time = b.u64().map_err(|_| short())?;
                self.messages += 1;
                let Some((topic, imu)) = self.channels.get(&channel) else {
                    return Err(format!("a message on channel {channel}, which no channel record defines"));
                };
                if !imu {
                    return Ok(());
                }
                let (stamp, w) = decode_imu_cdr(b.rest()).map_err(|e| format!("topic `{topic}`: {e}"))?;
                let t = if stamp == 0 { i64::try_from(log_time).map_err(|_| "log time out of range")? } else { stamp };
                let topic = topic.clone();
                self.streams.push(&topic, t, w);
            }
            op::CHUNK if !in_chunk => {
                let _start = b.u64().map_err(|_| short())?;
                let _end = b.u64().map_err(|_| short())?;
                let size = b.u64().map_err(|_| short())?;
                let crc = b.u32(false).map_err(|_| short())?;
                let compression = b.string().map_err(|_| short())?;
                let len = b.u64().map_err(|_| short())?;
                let data = usize::try_from(len).ok().and_then(|n| b.take(n).ok()).ok_or_else(short)?;
                if size > MAX_RECORD as u64 {
                    return Err(format!("a chunk of {size} bytes uncompressed, over the {MAX_RECORD}-byte limit"));
                }
                let raw = decompress(compression, data, size as usize)?;
                if crc != 0 && crc32(&raw) != crc {
                    return Err("a chunk whose CRC does not match its contents".into());
                }
                let mut inner = Bytes::le(&raw);
                while !inner.rest().is_empty() {
                    let op = inner.take(1).map_err(|_| "a cut record in a chunk")?[0];
                    let n = inner.u64().map_err(|_| "a cut record length in a chunk")?;
                    let body = usize::try_from(n)
                        .ok()
                        .and_then(|n| inner.take(n).ok())
                        .ok_or("a chunk record longer than its chunk")?;
                    self.record(op, body, true)?;
                }
            }
            _ => {} // header, footer, indexes, attachments, metadata, statistics: not needed
        }
        Ok(())
    }
}

fn decompress(compression: &str, data: &[u8], size: usize) -> Result<Vec<u8>, String> {
    let out = match compression {
        "" => data.to_vec(),
        "zstd" => {
            zstd::bulk::decompress(data, size).map_err(|e| format!("a zstd chunk that does not decompress: {e}"))?
        }
        "lz4" => {
            let mut out = Vec::with_capacity(size.min(1 << 24));
            lz4_flex::frame::FrameDecoder::new(data)
                .take(size as u64 + 1)
                .read_to_end(&mut out)
                .map_err(|e| format!("an lz4 chunk that does not decompress: {e}"))?;
            out
        }
        other => return Err(format!("chunk compression `{other}` (this reader knows zstd and lz4)")),
    };
    if out.len() != size {
        return Err(format!("a chunk of {} bytes where its header says {size}", out.len()));
    }
    Ok(out)
}

/// CRC-32 (IEEE, as MCAP uses), bytewise.
fn crc32(data: &[u8]) -> u32 {
    static TABLE: std::sync::OnceLock<[u32; 256]> = std::sync::OnceLock::new();
    let t = TABLE.get_or_init(|| {
        let mut t = [0u32; 256];
        for (i, e) in t.iter_mut().enumerate() {
            let mut c = i as u32;
            for _ in 0..8 {
                c = if c & 1 != 0 { 0xEDB8_8320 ^ (c >> 1) } else { c >> 1 };
            }
            *e = c;
        }
        t
    });
    !data.iter().fold(!0u32, |c, &b| t[((c ^ u32::from(b)) & 0xFF) as usize] ^ (c >> 8))
}

/// Reads the IMU topics of an MCAP stream (every `sensor_msgs/msg/Imu` topic in CDR, or
/// `opts.topics`), streaming, chunks decompressed (zstd, lz4) one at a time; the data
/// section is read up to its end record. The header stamp is the sample time (the log time
/// when the stamp is zero).
pub fn read_mcap<R: Read>(input: R, path: &Path, opts: &ImuOptions) -> Result<Recording, IoError> {
    let mut input = std::io::BufReader::with_capacity(1 << 20, input);
    let io = |e| IoError::io(path, e);
    let mut magic = [0u8; 8];
    if read_full(&mut input, &mut magic).map_err(io)? < 8 || &magic != MAGIC {
        return Err(data_err(path, "not an MCAP file (it does not start with the MCAP magic)".into()));
    }
    let mut state = State::default();
    let mut at: u64 = 8;
    let mut body = Vec::new();
    loop {
        let mut head = [0u8; 9];
        match read_full(&mut input, &mut head).map_err(io)? {
            0 => {
                return Err(data_err(
                    path,
                    format!("truncated: the file ends at byte offset {at} with no data end record"),
                ));
            }
            9 => {}
            _ => return Err(data_err(path, format!("truncated: a record header at byte offset {at} is cut off"))),
        }
        let opcode = head[0];
        let len = u64::from_le_bytes(head[1..].try_into().unwrap_or([0; 8]));
        if opcode == op::DATA_END {
            break;
        }
        let bad = |why: String| data_err(path, format!("record at byte offset {at}: {why}"));
        if len > MAX_RECORD as u64 {
            return Err(bad(format!("a length of {len} bytes, over the {MAX_RECORD}-byte limit")));
        }
        body.resize(len as usize, 0);
        if read_full(&mut input, &mut body).map_err(io)? < body.len() {
            return Err(data_err(
                path,
                format!("truncated: the record at byte offset {at} needs {len} bytes, the file ends first"),
            ));
        }
        state.record(opcode, &body, false).map_err(bad)?;
        at += 9 + len;
    }
    assemble(path, state.streams.list, opts)
}

/// ROS 2 MCAP (`sensor_msgs/msg/Imu`).
pub(crate) struct McapReader;

impl crate::Reader for McapReader {
    fn name(&self) -> &'static str {
        "mcap"
    }

    fn extensions(&self) -> &'static [&'static str] {
        &["mcap"]
    }

    fn magic(&self) -> Option<&'static [u8]> {
        Some(b"\x89MCAP")
    }

    fn read(&self, source: crate::Source, opts: &crate::ReadOptions) -> Result<Recording, IoError> {
        read_mcap(source.reader, &source.name, &opts.imu())
    }

    fn is_message_log(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn crc32_is_ieee() {
        assert_eq!(crc32(b"123456789"), 0xCBF4_3926);
        assert_eq!(crc32(b""), 0);
    }
}
