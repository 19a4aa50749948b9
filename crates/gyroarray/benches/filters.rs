//! Filter throughput: array samples per second, 4-gyro array, one core (no I/O).
//!
//! `cargo bench -p gyroarray --bench filters`

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use gyroarray::filter::{ArrayKalman, Denoiser, KalmanModel, NoiseTuning, RtsSmoother, SageHusa, Smoother};
use gyroarray::rng::Stream;
use std::hint::black_box;

const GYROS: usize = 4;
const SAMPLES: usize = 100_000;

fn model() -> KalmanModel {
    KalmanModel::from_noise(&NoiseTuning::uniform(GYROS, 100.0, 0.7, 200.0, 0.1)).expect("valid")
}

fn bench(c: &mut Criterion) {
    let mut s = Stream::new(1, 0, 0);
    let zs: Vec<f64> = (0..SAMPLES * GYROS).map(|_| 0.1 * s.normal()).collect();
    let mut out = vec![0.0; SAMPLES];
    let m = model();
    let mut g = c.benchmark_group("filters, 4 gyros");
    g.throughput(Throughput::Elements(SAMPLES as u64));
    let mut kf = ArrayKalman::new(&m);
    g.bench_function("kalman", |b| b.iter(|| kf.process_frames_into(black_box(&zs), &mut out).expect("runs")));
    let mut sh = SageHusa::builder(m.clone()).check().expect("valid");
    g.bench_function("sage-husa (adapt R)", |b| {
        b.iter(|| sh.process_frames_into(black_box(&zs), &mut out).expect("runs"))
    });
    let cols: Vec<Vec<f64>> = (0..GYROS).map(|i| zs.iter().skip(i).step_by(GYROS).copied().collect()).collect();
    let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
    let mut rts = RtsSmoother::new(&m);
    g.bench_function("kalman RTS smoother (forward and back)", |b| {
        b.iter(|| rts.process_into(black_box(&refs), &mut out).expect("runs"))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
