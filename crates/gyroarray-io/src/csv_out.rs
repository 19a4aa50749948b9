use crate::{Break, TimeOrigin};
use gyroarray::sim::SimRun;
use std::io::Write;

/// Appends `v` in the shortest form that reads back to the same f64 (`NaN`, `inf`, `-inf`
/// for the non-finite).
#[inline]
pub fn write_f64(buf: &mut Vec<u8>, v: f64) {
    let mut b = ryu::Buffer::new();
    buf.extend_from_slice(b.format(v).as_bytes());
}

/// Series of rates over one recording's samples, as CSV: `time_s` and a column per series,
/// every value in shortest round-trip form.
#[derive(Debug, Clone, Copy)]
pub struct RateTable<'a> {
    /// The series' names (the header after `time_s`).
    pub names: &'a [String],
    /// The series, deg/s, all of one length.
    pub series: &'a [Vec<f64>],
    /// Each row's stamp, s since the first, written as `origin` says (as the input had
    /// them); None: at k / `rate_hz`.
    pub times: Option<&'a [f64]>,
    /// How the stamps are written.
    pub origin: TimeOrigin,
    /// Samples per second, for rows without stamps.
    pub rate_hz: f64,
    /// Without stamps: the samples missing in each gap before a row (counted into its time).
    pub gaps: &'a [Break],
    /// Without stamps: the samples before the first row (left out by `--start`).
    pub first: usize,
}

/// Rows a task of [`RateTable::write_csv`] formats (about 1 MB of text at 4 series).
const TABLE_ROWS: usize = 1 << 14;

impl RateTable<'_> {
    /// Writes the header and every row to `out`, calling `progress(rows written)` as it
    /// goes. The rows are formatted on every core, a batch of tasks at a time (memory stays
    /// a few MB for any length), and written in order: the same bytes as one row after the
    /// other.
    pub fn write_csv<W: Write>(&self, out: &mut W, mut progress: impl FnMut(u64)) -> std::io::Result<()> {
        use rayon::prelude::*;
        let mut head = b"time_s".to_vec();
        for n in self.names {
            head.push(b',');
            head.extend_from_slice(n.as_bytes());
        }
        head.push(b'\n');
        out.write_all(&head)?;
        let len = self.series.first().map_or(0, Vec::len);
        // Each task's first row, and the samples missing before it with the next gap to count
        // (the same walk as one row after the other).
        let mut starts = Vec::with_capacity(len.div_ceil(TABLE_ROWS));
        let (mut skipped, mut next_gap) = (self.first, 0usize);
        for k in 0..len {
            self.count_gaps(k, &mut skipped, &mut next_gap);
            if k.is_multiple_of(TABLE_ROWS) {
                starts.push((k, skipped, next_gap));
            }
        }
        let batch = 2 * rayon::current_num_threads().max(1);
        let mut bufs: Vec<Vec<u8>> = Vec::new();
        for wave in starts.chunks(batch) {
            bufs.resize_with(wave.len(), Vec::new);
            bufs.par_iter_mut().zip(wave).for_each(|(buf, &start)| self.rows(start, len, buf));
            for (buf, &(k, ..)) in bufs.iter().zip(wave) {
                out.write_all(buf)?;
                progress((k + TABLE_ROWS).min(len) as u64);
            }
        }
        Ok(())
    }

    /// At row k: the samples missing in the gaps that end there added to `skipped`, gap
    /// `next_gap` moved past them (the gaps in order; one the walk has passed is never met).
    #[inline]
    fn count_gaps(&self, k: usize, skipped: &mut usize, next_gap: &mut usize) {
        while *next_gap < self.gaps.len() && self.gaps[*next_gap].sample == k {
            *skipped += self.gaps[*next_gap].missing;
            *next_gap += 1;
        }
    }

    /// The rows of the task starting at row k (`skipped` samples missing before it, gap
    /// `next_gap` the next to count), into `buf`.
    fn rows(&self, (k0, mut skipped, mut next_gap): (usize, usize, usize), len: usize, buf: &mut Vec<u8>) {
        buf.clear();
        let dt = 1.0 / self.rate_hz;
        for k in k0..(k0 + TABLE_ROWS).min(len) {
            self.count_gaps(k, &mut skipped, &mut next_gap);
            match self.times {
                Some(t) => self.origin.write(t[k], buf),
                None => write_f64(buf, (k + skipped) as f64 * dt),
            }
            for o in self.series {
                buf.push(b',');
                write_f64(buf, o[k]);
            }
            buf.push(b'\n');
        }
    }
}

/// Writes a simulation run as CSV: `time_s,gyro_1,...,gyro_N,truth`, rates in deg/s, every
/// value in shortest round-trip form.
pub struct SimCsvWriter {
    block: usize,
    decimals: Option<usize>,
}

impl Default for SimCsvWriter {
    fn default() -> Self {
        Self { block: 8192, decimals: None }
    }
}

/// Appends `v` with `decimals` digits after the point, correctly rounded (as `printf("%.*f")`).
#[inline]
fn write_fixed(buf: &mut Vec<u8>, v: f64, decimals: usize) {
    // Writing to a Vec cannot fail.
    let _ = write!(buf, "{v:.decimals$}");
}

impl SimCsvWriter {
    /// Samples generated and formatted per chunk (and per progress report).
    pub fn block(mut self, samples: usize) -> Self {
        self.block = samples.max(1);
        self
    }

    /// Rates with this many digits after the point (time with enough for the sample
    /// period), instead of the shortest round-trip form: smaller files, as loggers write.
    pub fn decimals(mut self, decimals: Option<usize>) -> Self {
        self.decimals = decimals;
        self
    }

    /// Writes the rest of `run` to `out`; calls `progress(samples_done)` after every chunk.
    /// Returns the number of bytes written.
    pub fn write<W: Write>(
        &self,
        run: &mut SimRun<'_>,
        out: &mut W,
        mut progress: impl FnMut(u64),
    ) -> std::io::Result<u64> {
        let n = run.gyro_count();
        let rate = run.rate_hz();
        let mut line = Vec::with_capacity(self.block * (n + 2) * 24);
        line.extend_from_slice(b"time_s");
        for i in 1..=n {
            line.extend_from_slice(format!(",gyro_{i}").as_bytes());
        }
        line.extend_from_slice(b",truth\n");
        let mut rates = vec![0.0; self.block * n];
        let mut truth = vec![0.0; self.block];
        let mut bytes = 0u64;
        // Enough decimals that every time stamp differs, and one more (4 at 1 kHz).
        let time_decimals = self.decimals.map(|_| (rate.log10().ceil().max(0.0) as usize + 1).max(3));
        loop {
            let k0 = run.position();
            let count = run.fill(&mut rates, &mut truth);
            if count == 0 {
                break;
            }
            let put = |line: &mut Vec<u8>, v: f64, d: Option<usize>| match d {
                Some(d) => write_fixed(line, v, d),
                None => write_f64(line, v),
            };
            for (j, (row, w)) in rates.chunks_exact(n).zip(&truth).take(count).enumerate() {
                put(&mut line, (k0 + j as u64) as f64 / rate, time_decimals);
                for v in row {
                    line.push(b',');
                    put(&mut line, *v, self.decimals);
                }
                line.push(b',');
                put(&mut line, *w, self.decimals);
                line.push(b'\n');
            }
            out.write_all(&line)?;
            bytes += line.len() as u64;
            line.clear();
            progress(run.position());
        }
        if !line.is_empty() {
            out.write_all(&line)?;
            bytes += line.len() as u64;
        }
        Ok(bytes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use gyroarray::sim::{ArraySim, SimConfig};

    /// The table formatted on every core is, byte for byte, the table written one row after
    /// the other: fresh seeded series (with NaN) of several tasks' length and not a whole
    /// number of them, 1 to 3 series, stamps in seconds and in ticks, or none with gaps
    /// (two at one sample, one out of order, which the row walk never reaches) and rows
    /// left out before the first.
    #[test]
    fn the_table_formatted_on_every_core_is_the_row_by_row_table() {
        let seed = crate::clock_seed(9);
        let mut rng = gyroarray::rng::Stream::new(seed, 4, 0);
        for case in 0..6usize {
            let (n, len) = (1 + case % 3, 3 * TABLE_ROWS + 17 + (rng.next_u64() % 5_000) as usize);
            let series: Vec<Vec<f64>> = (0..n)
                .map(|_| (0..len).map(|k| if k % 997 == 3 { f64::NAN } else { rng.normal() * 30.0 }).collect())
                .collect();
            let names: Vec<String> = (0..n).map(|i| format!("rate_{i}")).collect();
            let times: Vec<f64> = (0..len).map(|k| k as f64 * 1e-3).collect();
            let gap = |sample, missing| Break { sample, missing };
            let gaps = [gap(10, 3), gap(TABLE_ROWS, 5), gap(TABLE_ROWS, 2), gap(2 * TABLE_ROWS + 1, 7), gap(40, 1)];
            let (times, origin) = match case {
                0 | 3 => (Some(times.as_slice()), TimeOrigin::Seconds(12.5)),
                1 => (Some(times.as_slice()), TimeOrigin::Ticks { ticks: 1_403_636_579_758_555_392, unit_s: 1e-9 }),
                _ => (None, TimeOrigin::Seconds(0.0)),
            };
            let table =
                RateTable { names: &names, series: &series, times, origin, rate_hz: 1000.0, gaps: &gaps, first: 4 };
            let mut got = Vec::new();
            let mut reports = Vec::new();
            table.write_csv(&mut got, |k| reports.push(k)).expect("a Vec takes it");
            // One row after the other.
            let mut want = format!("time_s,{}\n", names.join(",")).into_bytes();
            let (mut skipped, mut next_gap) = (table.first, 0);
            for k in 0..len {
                while next_gap < gaps.len() && gaps[next_gap].sample == k {
                    skipped += gaps[next_gap].missing;
                    next_gap += 1;
                }
                match times {
                    Some(t) => origin.write(t[k], &mut want),
                    None => write_f64(&mut want, (k + skipped) as f64 * (1.0 / 1000.0)),
                }
                for o in &series {
                    want.push(b',');
                    write_f64(&mut want, o[k]);
                }
                want.push(b'\n');
            }
            assert!(got == want, "seed {seed} case {case}: {n} series, {len} rows");
            assert_eq!(reports.last(), Some(&(len as u64)), "seed {seed} case {case}");
            assert!(reports.windows(2).all(|w| w[0] < w[1]), "seed {seed} case {case}");
        }
    }

    #[test]
    fn header_rows_and_round_trip() {
        let mut cfg = SimConfig::default();
        cfg.gyros = Some(3);
        cfg.samples = Some(1000);
        cfg.rate_hz = Some(150.0);
        cfg.noise.arw_deg_sqrt_h = Some(0.5);
        let sim = ArraySim::new(&cfg).unwrap();
        let data = sim.generate(4);
        let mut out = Vec::new();
        let mut calls = 0;
        let bytes =
            SimCsvWriter::default().block(300).write(&mut sim.run_with_seed(4), &mut out, |_| calls += 1).unwrap();
        assert_eq!(bytes as usize, out.len());
        assert_eq!(calls, 4);
        let text = String::from_utf8(out).unwrap();
        let mut lines = text.lines();
        assert_eq!(lines.next(), Some("time_s,gyro_1,gyro_2,gyro_3,truth"));
        for (k, l) in lines.enumerate() {
            let v: Vec<f64> = l.split(',').map(|f| f.parse().unwrap()).collect();
            assert_eq!(v.len(), 5);
            assert_eq!(v[0], k as f64 / 150.0);
            for i in 0..3 {
                assert_eq!(v[1 + i].to_bits(), data.rates[k * 3 + i].to_bits());
            }
            assert_eq!(v[4], 0.0);
        }
    }
}
