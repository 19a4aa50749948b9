//! CSV writing throughput of a simulated run (generation + shortest round-trip formatting),
//! into memory so the disk is not measured.
//!
//! `cargo bench -p gyroarray-io --bench csv_write`

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use gyroarray::sim::{ArraySim, presets};
use gyroarray_io::SimCsvWriter;
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let sim = ArraySim::new(&presets::paper()).expect("valid preset");
    let mut out = Vec::with_capacity(8 << 20);
    let bytes = SimCsvWriter::default().write(&mut sim.run(), &mut out, |_| ()).expect("in memory");
    let mut g = c.benchmark_group("csv");
    g.throughput(Throughput::Bytes(bytes));
    g.sample_size(20);
    g.bench_function("paper preset, 72k x 4 gyros", |b| {
        b.iter(|| {
            out.clear();
            black_box(SimCsvWriter::default().write(&mut sim.run(), &mut out, |_| ()).expect("in memory"))
        })
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
