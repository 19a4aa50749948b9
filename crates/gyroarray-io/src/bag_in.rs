//! ROS 1 bags: `sensor_msgs/Imu` messages, one topic per IMU.

use crate::imu::{ImuOptions, Streams, assemble, data_err, decode_imu_ros1};
use crate::{IoError, Recording};
use rosbag::{ChunkRecord, MessageRecord, RosBag};
use std::collections::HashMap;
use std::path::Path;

/// Reads the IMU topics of a ROS 1 bag file (every `sensor_msgs/Imu` topic, or
/// `opts.topics`); chunks may be uncompressed, bz2 or lz4. The header stamp is the sample
/// time (the record time when the stamp is zero).
pub fn read_bag(path: &Path, opts: &ImuOptions) -> Result<Recording, IoError> {
    check_header(path)?;
    let bag = RosBag::new(path).map_err(|e| match e.kind() {
        std::io::ErrorKind::InvalidData => data_err(path, format!("not a ROS 1 bag (version 2.0): {e}")),
        _ => IoError::io(path, e),
    })?;
    let mut conns: HashMap<u32, (String, bool)> = HashMap::new();
    let mut streams = Streams::default();
    let mut chunks = 0usize;
    for record in bag.chunk_records() {
        chunks += 1;
        let record = record.map_err(|e| data_err(path, format!("chunk section, record {chunks}: {e}")))?;
        let ChunkRecord::Chunk(chunk) = record else { continue };
        for (m, msg) in chunk.messages().enumerate() {
            let msg = msg.map_err(|e| data_err(path, format!("chunk record {chunks}, record {}: {e}", m + 1)))?;
            match msg {
                MessageRecord::Connection(c) => {
                    conns.insert(c.id, (c.topic.to_string(), c.tp == "sensor_msgs/Imu"));
                }
                MessageRecord::MessageData(d) => {
                    let Some((topic, imu)) = conns.get(&d.conn_id) else {
                        return Err(data_err(
                            path,
                            format!(
                                "chunk record {chunks}, record {}: message of unknown connection {}",
                                m + 1,
                                d.conn_id
                            ),
                        ));
                    };
                    if !imu {
                        continue;
                    }
                    let (stamp, w) = decode_imu_ros1(d.data).map_err(|e| {
                        data_err(path, format!("topic `{topic}`, chunk record {chunks}, record {}: {e}", m + 1))
                    })?;
                    let t = if stamp == 0 { d.time as i64 } else { stamp };
                    streams.push(&topic.clone(), t, w);
                }
            }
        }
    }
    assemble(path, streams.list, opts)
}

/// The checks the `rosbag` crate leaves to its caller (it panics without them): the magic
/// line, a bag header record whose index position lies inside the file (an unfinished
/// recording points past its end) and after the header record itself.
fn check_header(path: &Path) -> Result<(), IoError> {
    use std::io::Read;
    let file = std::fs::File::open(path).map_err(|e| IoError::io(path, e))?;
    let len = file.metadata().map_err(|e| IoError::io(path, e))?.len();
    let mut head = Vec::with_capacity(4096);
    file.take(4096).read_to_end(&mut head).map_err(|e| IoError::io(path, e))?;
    const MAGIC: &[u8] = b"#ROSBAG V2.0\n";
    if !head.starts_with(MAGIC) {
        return Err(data_err(path, "not a ROS 1 bag: it does not start with `#ROSBAG V2.0`".into()));
    }
    let u32_at = |at: usize| head.get(at..at + 4).map(|b| u32::from_le_bytes([b[0], b[1], b[2], b[3]]) as usize);
    let short = || data_err(path, format!("truncated: the bag header record does not fit in the file's {len} bytes"));
    let header_len = u32_at(MAGIC.len()).ok_or_else(short)?;
    let fields = head.get(MAGIC.len() + 4..MAGIC.len() + 4 + header_len).ok_or_else(short)?;
    let mut at = 0;
    let mut index_pos = None;
    while at + 4 <= fields.len() {
        let n = u32::from_le_bytes([fields[at], fields[at + 1], fields[at + 2], fields[at + 3]]) as usize;
        let Some(field) = fields.get(at + 4..at + 4 + n) else { break };
        if let Some(v) = field.strip_prefix(b"index_pos=") {
            index_pos = v.try_into().ok().map(u64::from_le_bytes);
        }
        at += 4 + n;
    }
    // The records start after the bag header record's data (its padding): the index cannot
    // lie before them.
    let data_at = MAGIC.len() + 4 + header_len;
    let start = u32_at(data_at).map(|n| (data_at + 4 + n) as u64);
    match index_pos {
        None => Err(data_err(path, "not a ROS 1 bag: its header record has no index_pos".into())),
        Some(0) => Err(data_err(path, "an unfinished bag (index position 0): run `rosbag reindex` on it".into())),
        Some(p) if start.is_none_or(|s| p < s) => Err(data_err(
            path,
            match start {
                Some(s) => {
                    format!("the index position {p} lies inside the bag header record, which ends at byte offset {s}")
                }
                None => format!(
                    "not a ROS 1 bag: its header record's data length is not within the first 4096 bytes (the file has {len})"
                ),
            },
        )),
        Some(p) if p > len => Err(data_err(
            path,
            format!(
                "truncated: the index is at byte offset {p} but the file has {len} bytes (`rosbag reindex` repairs an unfinished bag)"
            ),
        )),
        Some(_) => Ok(()),
    }
}

/// ROS 1 bags (`sensor_msgs/Imu`), read from a file (the reader maps it).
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
        if source.size.is_none() {
            return Err(data_err(
                &source.name,
                "a ROS 1 bag is read from a file (the reader maps it), not from a pipe".into(),
            ));
        }
        let name = source.name.clone();
        drop(source);
        read_bag(&name, &opts.imu())
    }

    fn is_message_log(&self) -> bool {
        true
    }
}
