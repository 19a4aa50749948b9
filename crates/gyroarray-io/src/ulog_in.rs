//! PX4 ULog: `sensor_gyro` (one instance per IMU) or `sensor_combined`.
//!
//! Our own streaming reader of the ULog framing (definitions, subscriptions, data), after
//! the `px4-ulog` crate was found by the fuzzer to panic on short or inconsistent messages
//! (unchecked indexing into payloads): every length here is checked, and an error names the
//! byte offset of the message.

use crate::imu::{ImuOptions, Streams, assemble, data_err, read_full};
use crate::{IoError, Recording};
use std::collections::HashMap;
use std::io::Read;
use std::path::Path;

const MAGIC: [u8; 7] = *b"ULog\x01\x12\x35";

/// A field of a format: its type name, array length (1 for a scalar) and name.
#[derive(Debug, Clone)]
struct Field {
    ty: String,
    len: usize,
    name: String,
}

/// Size of a primitive ULog type, bytes.
fn primitive(ty: &str) -> Option<usize> {
    Some(match ty {
        "int8_t" | "uint8_t" | "bool" | "char" => 1,
        "int16_t" | "uint16_t" => 2,
        "int32_t" | "uint32_t" | "float" => 4,
        "int64_t" | "uint64_t" | "double" => 8,
        _ => return None,
    })
}

/// `name:type field;type[3] field;...`
fn parse_format(text: &str) -> Result<(String, Vec<Field>), String> {
    let (name, rest) = text.split_once(':').ok_or_else(|| format!("format `{text}` has no `:`"))?;
    let mut fields = Vec::new();
    for f in rest.split(';').filter(|f| !f.trim().is_empty()) {
        let (ty, fname) = f.trim().split_once(' ').ok_or_else(|| format!("field `{f}` of `{name}` has no type"))?;
        let (ty, len) = match ty.split_once('[') {
            Some((t, n)) => {
                let n: usize = n.trim_end_matches(']').parse().map_err(|_| format!("bad array size in `{f}`"))?;
                (t, n)
            }
            None => (ty, 1),
        };
        fields.push(Field { ty: ty.to_string(), len, name: fname.trim().to_string() });
    }
    Ok((name.to_string(), fields))
}

/// The size of format `name` (nested formats included), bytes.
fn size_of(formats: &HashMap<String, Vec<Field>>, name: &str, depth: usize) -> Option<usize> {
    if depth > 16 {
        return None;
    }
    let mut size = 0usize;
    for f in formats.get(name)? {
        let one = match primitive(&f.ty) {
            Some(s) => s,
            None => size_of(formats, &f.ty, depth + 1)?,
        };
        size = size.checked_add(one.checked_mul(f.len)?)?;
    }
    Some(size)
}

/// The byte offset of top-level field `field` (element `index` of an array) in `name`.
fn offset_of(formats: &HashMap<String, Vec<Field>>, name: &str, field: &str, index: usize, ty: &str) -> Option<usize> {
    let mut at = 0usize;
    for f in formats.get(name)? {
        let one = match primitive(&f.ty) {
            Some(s) => s,
            None => size_of(formats, &f.ty, 1)?,
        };
        if f.name == field && f.ty == ty && index < f.len {
            return Some(at + index * one);
        }
        at = at.checked_add(one.checked_mul(f.len)?)?;
    }
    None
}

/// Where a subscription's rates and time are in its data messages.
#[derive(Clone)]
struct Layout {
    name: String,
    size: usize,
    time: usize,
    axes: [usize; 3],
}

fn layout(formats: &HashMap<String, Vec<Field>>, topic: &str, multi: u8) -> Option<Layout> {
    let off = |f: &str, i: usize, ty: &str| offset_of(formats, topic, f, i, ty);
    let (axes, time) = match topic {
        "sensor_gyro" => (
            [off("x", 0, "float")?, off("y", 0, "float")?, off("z", 0, "float")?],
            off("timestamp_sample", 0, "uint64_t").or(off("timestamp", 0, "uint64_t"))?,
        ),
        "sensor_combined" => (
            [off("gyro_rad", 0, "float")?, off("gyro_rad", 1, "float")?, off("gyro_rad", 2, "float")?],
            off("timestamp", 0, "uint64_t")?,
        ),
        _ => return None,
    };
    let name = match (topic, multi) {
        ("sensor_combined", 0) => topic.to_string(),
        (t, k) => format!("{t}.{k}"),
    };
    Some(Layout { name, size: size_of(formats, topic, 0)?, time, axes })
}

/// Reads the gyro topics of a ULog stream: every instance of `sensor_gyro` (sample time
/// `timestamp_sample`), or `sensor_combined` when there is none (or `opts.topics`, named
/// `sensor_gyro.N` and `sensor_combined`). float32 rad/s, microsecond stamps.
pub fn read_ulog<R: Read>(input: R, path: &Path, opts: &ImuOptions) -> Result<Recording, IoError> {
    let mut input = std::io::BufReader::with_capacity(1 << 20, input);
    let io = |e| IoError::io(path, e);
    let mut header = [0u8; 16];
    let got = read_full(&mut input, &mut header).map_err(io)?;
    if got < 16 || header[..7] != MAGIC {
        return Err(data_err(path, "not a ULog file (it does not start with the ULog magic and version)".into()));
    }
    let mut formats: HashMap<String, Vec<Field>> = HashMap::new();
    let mut subs: HashMap<u16, Option<Layout>> = HashMap::new();
    let mut streams = Streams::default();
    let mut at: u64 = 16;
    let mut msg = vec![0u8; u16::MAX as usize];
    loop {
        let mut head = [0u8; 3];
        match read_full(&mut input, &mut head).map_err(io)? {
            0 => break,
            3 => {}
            _ => return Err(data_err(path, format!("truncated: a message header at byte offset {at} is cut off"))),
        }
        let size = usize::from(u16::from_le_bytes([head[0], head[1]]));
        let kind = head[2];
        let body = &mut msg[..size];
        if read_full(&mut input, body).map_err(io)? < size {
            return Err(data_err(
                path,
                format!("truncated: the message at byte offset {at} needs {size} bytes, the file ends first"),
            ));
        }
        let bad = |why: String| data_err(path, format!("message `{}` at byte offset {at}: {why}", kind as char));
        match kind {
            b'B' => {
                // Incompatible flags other than "appended data" (bit 0 of byte 0) are unknown.
                let flags = body.get(8..16).ok_or_else(|| bad("flag bits shorter than 16 bytes".into()))?;
                if flags[0] & !1 != 0 || flags[1..].iter().any(|&b| b != 0) {
                    return Err(bad("incompatible flags this reader does not know".into()));
                }
            }
            b'F' => {
                let text = std::str::from_utf8(body).map_err(|_| bad("a format that is not text".into()))?;
                let (name, fields) = parse_format(text).map_err(bad)?;
                formats.insert(name, fields);
            }
            b'A' => {
                let (multi, id, name) = match body {
                    [m, a, b, name @ ..] => (*m, u16::from_le_bytes([*a, *b]), name),
                    _ => return Err(bad("a subscription shorter than 3 bytes".into())),
                };
                let name = std::str::from_utf8(name).map_err(|_| bad("a topic name that is not text".into()))?;
                if !formats.contains_key(name) {
                    return Err(bad(format!("a subscription to `{name}`, which has no format")));
                }
                subs.insert(id, layout(&formats, name, multi));
            }
            b'D' => {
                let (id, data) = match body {
                    [a, b, data @ ..] => (u16::from_le_bytes([*a, *b]), &*data),
                    _ => return Err(bad("a data message shorter than 2 bytes".into())),
                };
                let Some(sub) = subs.get(&id) else {
                    return Err(bad(format!("data for msg_id {id}, which has no subscription")));
                };
                let Some(l) = sub else { continue };
                if data.len() < l.size {
                    return Err(bad(format!("{} bytes of `{}` data, its format has {}", data.len(), l.name, l.size)));
                }
                // In bounds: every field lies inside the format's size, checked above.
                let word = |o: usize| [data[o], data[o + 1], data[o + 2], data[o + 3]];
                let t = u64::from_le_bytes(std::array::from_fn(|i| data[l.time + i]));
                let t = i64::try_from(t)
                    .ok()
                    .and_then(|t| t.checked_mul(1000))
                    .ok_or_else(|| bad(format!("time stamp {t} us")))?;
                let w = l.axes.map(|o| f64::from(f32::from_le_bytes(word(o))));
                streams.push(&l.name, t, w);
            }
            _ => {} // info, parameters, logged strings, sync, dropouts: not needed here
        }
        at += 3 + size as u64;
    }
    let mut list = streams.list;
    if opts.topics.is_empty() && list.iter().any(|s| s.name.starts_with("sensor_gyro.")) {
        list.retain(|s| s.name.starts_with("sensor_gyro."));
    }
    assemble(path, list, opts)
}

/// PX4 ULog (`sensor_gyro`, `sensor_combined`).
pub(crate) struct UlogReader;

impl crate::Reader for UlogReader {
    fn name(&self) -> &'static str {
        "ulog"
    }

    fn extensions(&self) -> &'static [&'static str] {
        &["ulg", "ulog"]
    }

    fn magic(&self) -> Option<&'static [u8]> {
        Some(b"ULog\x01\x12\x35")
    }

    fn read(&self, source: crate::Source, opts: &crate::ReadOptions) -> Result<Recording, IoError> {
        read_ulog(source.reader, &source.name, &opts.imu())
    }

    fn is_message_log(&self) -> bool {
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn formats_nest_and_offsets_add_up() {
        let mut f = HashMap::new();
        for t in ["vec3:float[3] v;", "outer:uint64_t timestamp;vec3 a;uint8_t[2] pad;float[3] gyro_rad;"] {
            let (n, fields) = parse_format(t).unwrap();
            f.insert(n, fields);
        }
        assert_eq!(size_of(&f, "vec3", 0), Some(12));
        assert_eq!(size_of(&f, "outer", 0), Some(8 + 12 + 2 + 12));
        assert_eq!(offset_of(&f, "outer", "gyro_rad", 2, "float"), Some(8 + 12 + 2 + 8));
        assert_eq!(offset_of(&f, "outer", "gyro_rad", 3, "float"), None);
        // A format that nests itself has no size.
        let (n, fields) = parse_format("loop:loop x;").unwrap();
        f.insert(n, fields);
        assert_eq!(size_of(&f, "loop", 0), None);
        assert!(parse_format("nocolon").is_err());
        assert!(parse_format("a:float[x] y;").is_err());
    }
}
