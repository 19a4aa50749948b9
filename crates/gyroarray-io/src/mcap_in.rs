//! ROS 2 MCAP recordings: `sensor_msgs/msg/Imu` messages in CDR, one topic per IMU.

use crate::imu::{Counted, ImuOptions, Streams, assemble, data_err, decode_imu_cdr};
use crate::{IoError, Recording};
use std::cell::Cell;
use std::io::Read;
use std::path::Path;
use std::rc::Rc;

/// The longest record (or chunk) read, bytes.
pub const MAX_RECORD: usize = 256 << 20;

/// Reads the IMU topics of an MCAP stream (every `sensor_msgs/msg/Imu` topic in CDR, or
/// `opts.topics`), streaming, chunks decompressed (zstd, lz4) one at a time. The header stamp
/// is the sample time (the log time when the stamp is zero).
pub fn read_mcap<R: Read>(input: R, path: &Path, opts: &ImuOptions) -> Result<Recording, IoError> {
    let count = Rc::new(Cell::new(0u64));
    // A bound on records (and chunks, compressed or not): a corrupt length is an error, not an
    // attempt to allocate it. Recorders write chunks of a few MiB.
    let options = mcap::sans_io::LinearReaderOptions::default().with_record_length_limit(MAX_RECORD);
    let reader = mcap::io::MessageReader::new_with_options(Counted { inner: input, count: count.clone() }, options);
    let mut streams = Streams::default();
    for (i, msg) in reader.enumerate() {
        let msg = msg.map_err(|e| {
            let at = count.get();
            data_err(path, format!("not a readable MCAP file at or before byte offset {at} (after {i} messages): {e}"))
        })?;
        let ch = &msg.channel;
        let schema = ch.schema.as_ref().map_or("", |s| s.name.as_str());
        if schema != "sensor_msgs/msg/Imu" || ch.message_encoding != "cdr" {
            if !streams.others.contains(&ch.topic) {
                streams.others.push(ch.topic.clone());
            }
            continue;
        }
        let (stamp, w) = decode_imu_cdr(&msg.data).map_err(|e| {
            data_err(path, format!("topic `{}`, message {} (before byte offset {}): {e}", ch.topic, i + 1, count.get()))
        })?;
        streams.push(&ch.topic, if stamp == 0 { msg.log_time as i64 } else { stamp }, w);
    }
    assemble(path, streams.list, opts)
}
