//! Allan engine throughput: OADEV/MDEV/OHDEV of 1e7 rate samples (no I/O), octave taus and
//! 100 taus per decade, with noise typing and confidence intervals.
//!
//! `cargo bench -p gyroarray --bench allan`

use criterion::{Criterion, criterion_group, criterion_main};
use gyroarray::allan::{AllanPlan, Deviation, TauMax, Taus};
use gyroarray::rng::Stream;
use std::hint::black_box;

/// White noise plus a random walk, 1e7 samples (the shape of bench/allan_peers.sh).
fn data(n: usize) -> Vec<f64> {
    let mut s = Stream::new(1, 0, 0);
    let mut walk = 0.0;
    (0..n)
        .map(|_| {
            walk += 1e-5 * s.normal();
            0.01 * s.normal() + walk
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let y = data(10_000_000);
    let mut g = c.benchmark_group("allan 1e7");
    g.sample_size(10);
    for (grid, taus) in [("octave", Taus::Octave), ("per-decade 100", Taus::PerDecade(100))] {
        for dev in [Deviation::Oadev, Deviation::Mdev, Deviation::Ohdev] {
            if grid != "octave" && dev != Deviation::Oadev {
                continue;
            }
            let plan = AllanPlan::new(y.len(), 100.0, &taus, dev, TauMax::Usable).expect("valid plan");
            g.bench_function(format!("{} {grid}", dev.name()), |b| {
                b.iter(|| black_box(plan.compute(&y).expect("finite")))
            });
        }
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
