use gyroarray::sim::SimRun;
use std::io::Write;

/// Appends `v` in the shortest form that reads back to the same f64 (`NaN`, `inf`, `-inf`
/// for the non-finite).
#[inline]
pub fn write_f64(buf: &mut Vec<u8>, v: f64) {
    let mut b = ryu::Buffer::new();
    buf.extend_from_slice(b.format(v).as_bytes());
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
