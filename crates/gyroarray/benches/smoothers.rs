//! Moving average and wavelet denoising throughput on one signal, one core (no I/O).
//!
//! `cargo bench -p gyroarray --bench smoothers`

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use gyroarray::filter::RunningMean;
use gyroarray::rng::Stream;
use gyroarray::wavelet::{DenoiseConfig, Transform, Wavelet, WaveletDenoiser};
use std::hint::black_box;

const SAMPLES: usize = 10_000_000;

fn bench(c: &mut Criterion) {
    let mut s = Stream::new(1, 0, 0);
    let x: Vec<f64> = (0..SAMPLES).map(|_| 0.1 * s.normal()).collect();
    let mut out = vec![0.0; SAMPLES];
    let mut g = c.benchmark_group("smoothers, 1e7 samples");
    g.sample_size(10);
    g.throughput(Throughput::Elements(SAMPLES as u64));
    for m in [10usize, 100, 10_000] {
        let mut f = RunningMean::new(m).expect("m > 0");
        g.bench_function(format!("moving average M={m}"), |b| {
            b.iter(|| f.process_into(black_box(&x), &mut out).expect("sizes"))
        });
    }
    let mut db4 = DenoiseConfig::new(Wavelet::new("db4").expect("db4"));
    db4.level = Some(6);
    let mut d = WaveletDenoiser::new(&db4, SAMPLES).expect("config");
    g.bench_function("wavelet db4 level 6 (wavedec, universal soft, waverec)", |b| {
        b.iter(|| d.denoise_into(black_box(&x), &mut out).expect("finite"))
    });
    let mut swt = db4.clone();
    swt.transform = Transform::Swt;
    let mut d = WaveletDenoiser::new(&swt, SAMPLES).expect("config");
    g.bench_function("wavelet db4 level 6, swt", |b| {
        b.iter(|| d.denoise_into(black_box(&x), &mut out).expect("finite"))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
