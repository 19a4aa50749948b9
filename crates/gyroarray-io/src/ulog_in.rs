//! PX4 ULog: `sensor_gyro` (one instance per IMU) or `sensor_combined`.

use crate::imu::{Counted, ImuOptions, Streams, assemble, data_err};
use crate::{IoError, Recording};
use px4_ulog::stream_parser::LogParser;
use px4_ulog::stream_parser::model::DataMessage;
use std::cell::Cell;
use std::collections::HashMap;
use std::io::Read;
use std::path::Path;
use std::rc::Rc;

/// Where a topic's rates and time are in its messages.
#[derive(Clone, Copy)]
struct Layout {
    time: usize,
    axes: [usize; 3],
}

fn layout(m: &DataMessage<'_>) -> Option<Layout> {
    let f = m.flattened_format;
    let off32 = |name: &str| f.get_field_parser::<f32>(name).ok().map(|p| p.offset() as usize);
    let off64 = |name: &str| f.get_field_parser::<u64>(name).ok().map(|p| p.offset() as usize);
    let (axes, time) = match f.message_name() {
        "sensor_gyro" => ([off32("x")?, off32("y")?, off32("z")?], off64("timestamp_sample").or(off64("timestamp"))?),
        "sensor_combined" => {
            ([off32("gyro_rad[0]")?, off32("gyro_rad[1]")?, off32("gyro_rad[2]")?], off64("timestamp")?)
        }
        _ => return None,
    };
    Some(Layout { time, axes })
}

fn field<const N: usize>(data: &[u8], at: usize) -> Option<[u8; N]> {
    data.get(at..at.checked_add(N)?)?.try_into().ok()
}

/// Reads the gyro topics of a ULog stream: every instance of `sensor_gyro` (sample time
/// `timestamp_sample`), or `sensor_combined` when there is none (or `opts.topics`, named
/// `sensor_gyro.N` and `sensor_combined`). float32 rad/s, microsecond stamps.
pub fn read_ulog<R: Read>(input: R, path: &Path, opts: &ImuOptions) -> Result<Recording, IoError> {
    let count = Rc::new(Cell::new(0u64));
    let mut input = Counted { inner: input, count: count.clone() };
    let mut streams = Streams::default();
    let mut layouts: HashMap<u16, Option<Layout>> = HashMap::new();
    let mut bad: Option<String> = None;
    let mut seen = 0u64;
    let mut on_data = |m: &DataMessage<'_>| {
        seen += 1;
        let Some(l) = *layouts.entry(m.msg_id).or_insert_with(|| layout(m)) else { return };
        let name = match (m.flattened_format.message_name(), m.multi_id.value()) {
            ("sensor_combined", 0) => "sensor_combined".to_string(),
            (topic, k) => format!("{topic}.{k}"),
        };
        let decoded = (|| {
            let t = u64::from_le_bytes(field::<8>(m.data, l.time)?);
            let mut w = [0.0; 3];
            for (v, &at) in w.iter_mut().zip(&l.axes) {
                *v = f64::from(f32::from_le_bytes(field::<4>(m.data, at)?));
            }
            Some((i64::try_from(t).ok()?.checked_mul(1000)?, w))
        })();
        match decoded {
            Some((t, w)) => streams.push(&name, t, w),
            None if bad.is_none() => bad = Some(format!("data message {seen} of `{name}` is shorter than its format")),
            None => {}
        }
    };
    let mut parser = LogParser::default();
    parser.set_data_message_callback(&mut on_data);
    let mut buf = vec![0u8; 1 << 20];
    loop {
        let n = match input.read(&mut buf) {
            Ok(0) => break,
            Ok(n) => n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => continue,
            Err(e) => return Err(IoError::io(path, e)),
        };
        let start = count.get() - n as u64;
        parser.consume_bytes(&buf[..n]).map_err(|e| {
            data_err(path, format!("not a readable ULog file in bytes {start}..{}: {}", count.get(), e.description))
        })?;
    }
    if !parser.header_complete() {
        return Err(data_err(path, "not a ULog file (no ULog header and flag bits)".into()));
    }
    if parser.has_leftover() {
        return Err(data_err(
            path,
            format!("truncated: the last message, before byte offset {}, is incomplete", count.get()),
        ));
    }
    drop(parser);
    if let Some(why) = bad {
        return Err(data_err(path, why));
    }
    let mut list = streams.list;
    if opts.topics.is_empty() && list.iter().any(|s| s.name.starts_with("sensor_gyro.")) {
        list.retain(|s| s.name.starts_with("sensor_gyro."));
    }
    assemble(path, list, opts)
}
