//! Recordings of IMU messages (ROS 2 MCAP, ROS 1 bags, PX4 ULog): one stream of stamped rate
//! triads per topic or instance, assembled into one array recording aligned by time stamp.

use crate::csv::pick_columns;
use crate::steps::{StepStats, step_to_nearest};
use crate::{Columns, Hint, IoError, Missing, Recording, TimeSteps};
use std::io::Read;
use std::path::Path;

/// The rate triads of one IMU (a topic, or an instance of a ULog topic), rad/s.
#[derive(Debug, Clone, Default, PartialEq)]
#[non_exhaustive]
pub struct ImuStream {
    /// Topic (or `topic.instance`).
    pub name: String,
    /// Time stamps, ns.
    pub t_ns: Vec<i64>,
    /// Angular rate x, y, z, rad/s.
    pub w: Vec<[f64; 3]>,
}

/// What to take from an IMU log.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct ImuOptions {
    /// Topics (or `topic.instance`) to read; empty: every IMU topic.
    pub topics: Vec<String>,
    /// Channels to keep, of `{topic}:x`, `{topic}:y`, `{topic}:z`.
    pub columns: Columns,
    /// Multiply every rate by this after rad/s to deg/s.
    pub scale: f64,
    /// A stream with no sample near a time stamp of the first: an error, or a missing sample.
    pub missing: Missing,
}

impl Default for ImuOptions {
    fn default() -> Self {
        Self { topics: Vec::new(), columns: Columns::All, scale: 1.0, missing: Missing::Error }
    }
}

/// Keeps the streams `opts.topics` names (all when empty), in that order (else by name).
pub(crate) fn select(path: &Path, mut streams: Vec<ImuStream>, opts: &ImuOptions) -> Result<Vec<ImuStream>, IoError> {
    let mut found: Vec<String> = streams.iter().map(|s| s.name.clone()).collect();
    found.sort();
    if opts.topics.is_empty() {
        streams.retain(|s| !s.t_ns.is_empty());
        streams.sort_by(|a, b| a.name.cmp(&b.name));
        if streams.is_empty() {
            return Err(data_err(path, format!("no IMU messages (topics: {found:?})")));
        }
        return Ok(streams);
    }
    let mut out = Vec::new();
    for t in &opts.topics {
        match streams.iter().position(|s| &s.name == t) {
            Some(i) if !streams[i].t_ns.is_empty() => out.push(std::mem::take(&mut streams[i])),
            Some(_) => return Err(data_err(path, format!("topic `{t}` has no messages"))),
            None => return Err(data_err(path, format!("no IMU topic `{t}`; the file has {found:?}"))),
        }
    }
    Ok(out)
}

pub(crate) fn data_err(path: &Path, why: String) -> IoError {
    IoError::data(path, why)
}

/// One recording from the streams: channels `{name}:x|y|z` in deg/s, on the time stamps of
/// the first stream; every other stream gives, at each of those stamps, its sample nearest in
/// time, within half a sample period (else the sample is missing).
pub fn assemble(path: &Path, streams: Vec<ImuStream>, opts: &ImuOptions) -> Result<Recording, IoError> {
    let streams = select(path, streams, opts)?;
    for s in &streams {
        if let Some(k) = s.t_ns.windows(2).position(|w| w[1] <= w[0]) {
            let what = if s.t_ns[k + 1] == s.t_ns[k] { "repeats" } else { "goes back" };
            return Err(data_err(
                path,
                format!("topic `{}`: the time stamp of message {} ({} ns) {what}", s.name, k + 2, s.t_ns[k + 1]),
            ));
        }
    }
    let reference = &streams[0];
    let n = reference.t_ns.len();
    if n < 2 {
        return Err(data_err(path, format!("topic `{}`: one message; a rate needs two", reference.name)));
    }
    let (t0, t1) = (reference.t_ns[0], reference.t_ns[n - 1]);
    let rate_hz = (n - 1) as f64 / ((t1 - t0) as f64 * 1e-9);
    let half = (0.5e9 / rate_hz) as i64;
    let names: Vec<String> = streams.iter().flat_map(|s| ["x", "y", "z"].map(|a| format!("{}:{a}", s.name))).collect();
    // Every channel of an IMU message is a gyro axis.
    let kinds: Vec<crate::ColumnKind> =
        names.iter().map(|n| crate::ColumnKind::new(crate::Role::Gyro, crate::classify(n).axis)).collect();
    let picked = pick_columns(&names, &kinds, &opts.columns, |_| true).map_err(|why| data_err(path, why))?;
    if picked.is_empty() {
        return Err(data_err(path, "no channels picked".into()));
    }
    let factor = gyroarray::units::DEG_PER_RAD * opts.scale;
    let mut channels: Vec<Vec<f64>> = picked.iter().map(|_| crate::long_vec(n)).collect();
    let mut cursor = vec![0usize; streams.len()];
    let mut steps = StepStats::default();
    for (k, &t) in reference.t_ns.iter().enumerate() {
        if k > 0 {
            steps.push((t - reference.t_ns[k - 1]) as f64 * 1e-9, k as u64 + 1, k);
        }
        for (c, &col) in picked.iter().enumerate() {
            let (si, axis) = (col / 3, col % 3);
            let s = &streams[si];
            let j = &mut cursor[si];
            step_to_nearest(j, s.t_ns.len(), |i| (s.t_ns[i] - t).unsigned_abs());
            let v = if (s.t_ns[*j] - t).abs() <= half {
                s.w[*j][axis] * factor
            } else if opts.missing == Missing::Skip {
                f64::NAN
            } else {
                return Err(data_err(
                    path,
                    format!(
                        "topic `{}` has no sample within half a period ({} ns) of {} ns, sample {} of `{}`",
                        s.name,
                        half,
                        t,
                        k + 1,
                        reference.name
                    ),
                )
                .with_hint(Some(Hint::MissingSample)));
            };
            if !(v.is_finite() || v.is_nan() && opts.missing == Missing::Skip) {
                return Err(data_err(
                    path,
                    format!("topic `{}`, message {}: the rate {} is {v}", s.name, *j + 1, names[col]),
                )
                .with_hint(v.is_nan().then_some(Hint::MissingSample)));
            }
            channels[c].push(v);
        }
    }
    let steps = steps.finish().map(|s| TimeSteps { position: "sample", ..s });
    Ok(Recording {
        source: path.to_path_buf(),
        names: picked.iter().map(|&i| names[i].clone()).collect(),
        channels,
        // With gaps, the rate of the steps that are not gaps, as for every reader.
        rate_hz: steps.as_ref().filter(|s| s.gaps > 0).map_or(rate_hz, |s| 1.0 / s.sample_period_s()),
        times: Some(reference.t_ns.iter().map(|&t| (t - t0) as f64 * 1e-9).collect()),
        origin: Some(crate::TimeOrigin::Ticks { ticks: t0, unit_s: 1e-9 }),
        steps,
        gaps: Vec::new(),
        notes: Vec::new(),
    })
}

/// A little-endian or big-endian reader over a message's bytes, with the offset in errors.
#[cfg_attr(not(feature = "mcap"), allow(dead_code))]
pub(crate) struct Bytes<'a> {
    pub data: &'a [u8],
    pub pos: usize,
    pub little: bool,
    /// Where alignment counts from (CDR: after the encapsulation header).
    pub origin: usize,
}

#[cfg_attr(not(feature = "mcap"), allow(dead_code))]
impl<'a> Bytes<'a> {
    /// Little-endian, unaligned, from the start of `data`.
    pub fn le(data: &'a [u8]) -> Self {
        Self { data, pos: 0, little: true, origin: 0 }
    }

    /// The bytes not read yet.
    pub fn rest(&self) -> &'a [u8] {
        &self.data[self.pos..]
    }

    /// The next `n` bytes.
    pub fn take(&mut self, n: usize) -> Result<&'a [u8], String> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.data.len());
        match end {
            Some(e) => {
                let b = &self.data[self.pos..e];
                self.pos = e;
                Ok(b)
            }
            None => Err(format!("message of {} bytes ends at byte {} (needed {n} more)", self.data.len(), self.pos)),
        }
    }

    fn align(&mut self, n: usize) {
        let rel = self.pos - self.origin;
        self.pos += (n - rel % n) % n;
    }

    pub fn u32(&mut self, align: bool) -> Result<u32, String> {
        if align {
            self.align(4);
        }
        let b: [u8; 4] = self.take(4)?.try_into().map_err(|_| "short".to_string())?;
        Ok(if self.little { u32::from_le_bytes(b) } else { u32::from_be_bytes(b) })
    }

    pub fn f64(&mut self, align: bool) -> Result<f64, String> {
        if align {
            self.align(8);
        }
        let b: [u8; 8] = self.take(8)?.try_into().map_err(|_| "short".to_string())?;
        Ok(if self.little { f64::from_le_bytes(b) } else { f64::from_be_bytes(b) })
    }

    pub fn skip(&mut self, n: usize) -> Result<(), String> {
        self.take(n).map(|_| ())
    }

    /// A u16, unaligned.
    pub fn u16(&mut self) -> Result<u16, String> {
        let b = self.take(2)?;
        Ok(if self.little { u16::from_le_bytes([b[0], b[1]]) } else { u16::from_be_bytes([b[0], b[1]]) })
    }

    /// A u64, unaligned.
    pub fn u64(&mut self) -> Result<u64, String> {
        let b: [u8; 8] = self.take(8)?.try_into().map_err(|_| "short".to_string())?;
        Ok(if self.little { u64::from_le_bytes(b) } else { u64::from_be_bytes(b) })
    }

    /// A u32-length-prefixed UTF-8 string (MCAP's).
    pub fn string(&mut self) -> Result<&'a str, String> {
        let n = self.u32(false)? as usize;
        std::str::from_utf8(self.take(n)?).map_err(|_| "a string that is not UTF-8".to_string())
    }
}

/// `sensor_msgs/msg/Imu` in CDR (ROS 2): the header stamp in ns, and the angular velocity.
pub fn decode_imu_cdr(data: &[u8]) -> Result<(i64, [f64; 3]), String> {
    let little = match data.get(..2) {
        Some([0, 1]) | Some([0, 3]) => true,
        Some([0, 0]) | Some([0, 2]) => false,
        Some(h) => return Err(format!("unknown CDR encapsulation {:02x}{:02x}", h[0], h[1])),
        None => return Err("message shorter than its CDR header".into()),
    };
    let mut b = Bytes { data, pos: 4, little, origin: 4 };
    let sec = b.u32(true)? as i32;
    let nanosec = b.u32(true)?;
    let len = b.u32(true)? as usize;
    b.skip(len)?;
    // orientation (4) and its covariance (9), then the angular velocity.
    b.align(8);
    b.skip(13 * 8)?;
    let w = [b.f64(true)?, b.f64(true)?, b.f64(true)?];
    Ok((i64::from(sec) * 1_000_000_000 + i64::from(nanosec), w))
}

/// `sensor_msgs/Imu` in ROS 1 serialization: the header stamp in ns, and the angular velocity.
pub fn decode_imu_ros1(data: &[u8]) -> Result<(i64, [f64; 3]), String> {
    let mut b = Bytes::le(data);
    let _seq = b.u32(false)?;
    let secs = b.u32(false)?;
    let nsecs = b.u32(false)?;
    let len = b.u32(false)? as usize;
    b.skip(len)?;
    b.skip(13 * 8)?;
    let w = [b.f64(false)?, b.f64(false)?, b.f64(false)?];
    Ok((i64::from(secs) * 1_000_000_000 + i64::from(nsecs), w))
}

/// Collects messages into streams by topic name (the topics of other types are passed over).
#[derive(Default)]
#[cfg_attr(not(any(feature = "mcap", feature = "rosbag", feature = "ulog")), allow(dead_code))]
pub(crate) struct Streams {
    pub list: Vec<ImuStream>,
}

#[cfg_attr(not(any(feature = "mcap", feature = "rosbag", feature = "ulog")), allow(dead_code))]
impl Streams {
    pub fn stream(&mut self, name: &str) -> &mut ImuStream {
        let i = match self.list.iter().position(|s| s.name == name) {
            Some(i) => i,
            None => {
                self.list.push(ImuStream { name: name.to_string(), ..Default::default() });
                self.list.len() - 1
            }
        };
        &mut self.list[i]
    }

    pub fn push(&mut self, name: &str, t_ns: i64, w: [f64; 3]) {
        let s = self.stream(name);
        s.t_ns.push(t_ns);
        s.w.push(w);
    }
}

/// Reads until `buf` is full or the input ends; the bytes read.
#[cfg_attr(not(any(feature = "mcap", feature = "ulog")), allow(dead_code))]
pub(crate) fn read_full<R: Read>(input: &mut R, buf: &mut [u8]) -> std::io::Result<usize> {
    let mut got = 0;
    while got < buf.len() {
        match input.read(&mut buf[got..]) {
            Ok(0) => break,
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::Interrupted => {}
            Err(e) => return Err(e),
        }
    }
    Ok(got)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A CDR Imu as rclcpp writes it, with `frame` as frame_id (its length moves the
    /// alignment of every double after it).
    fn cdr(sec: i32, nanosec: u32, frame: &str, w: [f64; 3]) -> Vec<u8> {
        let mut b = vec![0u8, 1, 0, 0];
        b.extend_from_slice(&sec.to_le_bytes());
        b.extend_from_slice(&nanosec.to_le_bytes());
        b.extend_from_slice(&(frame.len() as u32 + 1).to_le_bytes());
        b.extend_from_slice(frame.as_bytes());
        b.push(0);
        while (b.len() - 4) % 8 != 0 {
            b.push(0);
        }
        for k in 0..13 {
            b.extend_from_slice(&(k as f64).to_le_bytes());
        }
        for v in w.iter().chain(&[0.0; 9]).chain(&[0.0; 12]) {
            b.extend_from_slice(&v.to_le_bytes());
        }
        b
    }

    #[test]
    fn cdr_and_ros1_imu_decode_at_every_alignment() {
        for len in 0..10 {
            let frame = "f".repeat(len);
            let m = cdr(12, 345, &frame, [0.5, -0.25, 1e-3]);
            assert_eq!(decode_imu_cdr(&m), Ok((12_000_000_345, [0.5, -0.25, 1e-3])), "frame of {len}");
            // Cut anywhere before the rates end: an error naming the sizes, never a panic.
            let end = m.len() - 8 * 21;
            for cut in 0..end {
                assert!(decode_imu_cdr(&m[..cut]).is_err(), "cut at {cut}");
            }
        }
        let mut r = Vec::new();
        r.extend_from_slice(&7u32.to_le_bytes());
        r.extend_from_slice(&3u32.to_le_bytes());
        r.extend_from_slice(&9u32.to_le_bytes());
        r.extend_from_slice(&4u32.to_le_bytes());
        r.extend_from_slice(b"imu0");
        for v in (0..13).map(f64::from).chain([1.5, 2.5, 3.5]) {
            r.extend_from_slice(&v.to_le_bytes());
        }
        assert_eq!(decode_imu_ros1(&r), Ok((3_000_000_009, [1.5, 2.5, 3.5])));
        assert!(decode_imu_ros1(&r[..r.len() - 1]).unwrap_err().contains("ends at byte"));
        assert!(decode_imu_cdr(&[1, 9, 0, 0]).unwrap_err().contains("encapsulation"));
    }

    #[test]
    fn streams_align_on_the_first_and_a_missing_sample_is_named() {
        let stream = |name: &str, offset: i64, skip: Option<usize>| {
            let mut s = ImuStream { name: name.into(), ..Default::default() };
            for k in 0..10i64 {
                if Some(k as usize) != skip {
                    s.t_ns.push(1_000_000 * k + offset);
                    s.w.push([k as f64, 0.0, 0.0]);
                }
            }
            s
        };
        let p = Path::new("x.mcap");
        let opts = ImuOptions { columns: Columns::Named(vec!["/a:x".into(), "/b:x".into()]), ..Default::default() };
        let r = assemble(p, vec![stream("/b", 300_000, None), stream("/a", 0, None)], &opts).unwrap();
        assert!((r.rate_hz - 1000.0).abs() < 1e-9);
        assert_eq!(r.channels[0], r.channels[1]);
        let e = assemble(p, vec![stream("/a", 0, None), stream("/b", 300_000, Some(4))], &opts).unwrap_err();
        assert!(
            e.to_string()
                .contains("topic `/b` has no sample within half a period (500000 ns) of 4000000 ns, sample 5 of `/a`"),
            "{e}"
        );
        let skip = ImuOptions { missing: Missing::Skip, ..opts };
        let r = assemble(p, vec![stream("/a", 0, None), stream("/b", 300_000, Some(4))], &skip).unwrap();
        assert!(r.channels[1][4].is_nan() && r.channels[1][5] == 5.0 * gyroarray::units::DEG_PER_RAD);
        let mut back = stream("/a", 0, None);
        back.t_ns[6] = back.t_ns[5];
        let e = assemble(p, vec![back], &ImuOptions::default()).unwrap_err();
        assert!(e.to_string().contains("topic `/a`: the time stamp of message 7 (5000000 ns) repeats"), "{e}");
    }
}
