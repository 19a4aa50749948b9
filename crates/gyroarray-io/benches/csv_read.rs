//! CSV reading throughput from memory (the disk is not measured): a 4-gyro 1 kHz logger file
//! with 6 decimals (as `gyroarray simulate --decimals 6` writes it), and the same run in
//! shortest round-trip form.
//!
//! `cargo bench -p gyroarray-io --bench csv_read`

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use gyroarray::sim::{ArraySim, presets};
use gyroarray_io::{CsvOptions, SimCsvWriter, for_each_csv_row};
use std::hint::black_box;
use std::path::Path;

fn bench(c: &mut Criterion) {
    let mut cfg = presets::mpu6050();
    cfg.gyros = Some(4);
    cfg.rate_hz = Some(1000.0);
    cfg.samples = Some(500_000);
    cfg.duration_s = None;
    let sim = ArraySim::new(&cfg).expect("valid preset");
    let mut g = c.benchmark_group("csv_read");
    g.sample_size(10);
    for (label, decimals) in [("6 decimals", Some(6)), ("shortest round-trip", None)] {
        let mut text = Vec::new();
        let bytes =
            SimCsvWriter::default().decimals(decimals).write(&mut sim.run(), &mut text, |_| ()).expect("in memory");
        g.throughput(Throughput::Bytes(bytes));
        g.bench_function(format!("500k rows x 4 gyros, {label}"), |b| {
            b.iter(|| {
                let mut sum = 0.0;
                let info = for_each_csv_row(
                    &text[..],
                    Path::new("x.csv"),
                    &CsvOptions::default(),
                    |_, _| (),
                    |_, r| sum += r[0],
                );
                black_box((info.expect("valid").rows, sum))
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
