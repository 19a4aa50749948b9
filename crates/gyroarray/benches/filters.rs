//! Filter throughput: array samples per second, 4-gyro and 32-gyro arrays (and 4 gyros at
//! 1 kHz), one core (no I/O).
//!
//! `cargo bench -p gyroarray --bench filters`

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use gyroarray::filter::{
    AdaptiveKalman, ArrayKalman, Calibration, Denoiser, KalmanModel, KinematicKalman, Motion, NoiseTuning, RtsSmoother,
    SageHusa, Screen, Smoother, sensor_alpha,
};
use gyroarray::rng::Stream;
use gyroarray::sim::{ArraySim, presets};
use std::hint::black_box;

const GYROS: usize = 4;
const SAMPLES: usize = 100_000;

fn model() -> KalmanModel {
    KalmanModel::from_noise(&NoiseTuning::uniform(GYROS, 100.0, 0.7, 200.0, 0.1)).expect("valid")
}

/// The adaptive defaults of `cal` on the frames `zs`.
fn adaptive(
    g: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    cal: &Calibration,
    zs: &[f64],
    out: &mut [f64],
) {
    let mut ak = AdaptiveKalman::new(cal, 0.5, true).expect("valid");
    g.bench_function("kalman adaptive (default)", |b| {
        b.iter(|| ak.process_frames_into(black_box(zs), out).expect("runs"))
    });
    let mut ash = AdaptiveKalman::sage_husa(cal, 0.5, true, 0.99).expect("valid");
    g.bench_function("sage-husa adaptive (default)", |b| {
        b.iter(|| ash.process_frames_into(black_box(zs), out).expect("runs"))
    });
}

/// The calibration of a static run of `cfg` (seed 3).
fn calibrated(cfg: &gyroarray::sim::SimConfig) -> Calibration {
    let data = ArraySim::new(cfg).expect("valid").generate(3);
    let cols = data.columns();
    let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
    Calibration::from_data(&refs, data.rate_hz, None).expect("calibrates")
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
    // The adaptive defaults, calibrated on the paper preset (4 gyros, 150 Hz, 40 Hz sensor).
    let mut cfg = presets::paper();
    cfg.samples = Some(150 * 120);
    let cal = calibrated(&cfg);
    adaptive(&mut g, &cal, &zs, &mut out);
    let km = KalmanModel::from_calibration(&cal, None, &[]).expect("valid");
    let mut kcj = KinematicKalman::new(&km, Motion::Cj, 2.0, Some(sensor_alpha(40.0, 1.0 / 150.0))).expect("valid");
    g.bench_function("kalman cj + sensor (textbook)", |b| {
        b.iter(|| kcj.process_frames_into(black_box(&zs), &mut out).expect("runs"))
    });
    let mut rts = RtsSmoother::new(&m);
    g.bench_function("kalman RTS smoother (forward and back)", |b| {
        b.iter(|| rts.process_into(black_box(&refs), &mut out).expect("runs"))
    });
    g.finish();
}

/// 32 gyros (a 200 Hz MPU-6050 board, calibrated on its own static run): the adaptive
/// defaults (the first stage in its O(N^2) form) and the paper's filter (dense, O(N^3)).
fn bench32(c: &mut Criterion) {
    const N: usize = 32;
    let mut cfg = presets::mpu6050();
    cfg.gyros = Some(N as u64);
    cfg.samples = Some(200 * 120);
    cfg.duration_s = None;
    let cal = calibrated(&cfg);
    let mut s = Stream::new(2, 0, 0);
    let samples = SAMPLES / 2;
    let zs: Vec<f64> = (0..samples * N).map(|_| 0.3 * s.normal()).collect();
    let mut out = vec![0.0; samples];
    let mut g = c.benchmark_group("filters, 32 gyros");
    g.throughput(Throughput::Elements(samples as u64));
    adaptive(&mut g, &cal, &zs, &mut out);
    let km = KalmanModel::from_calibration(&cal, None, &[]).expect("valid");
    let mut kf = ArrayKalman::new(&km);
    let few = &zs[..samples / 10 * N];
    g.throughput(Throughput::Elements((samples / 10) as u64));
    g.bench_function("kalman-paper (dense)", |b| {
        b.iter(|| kf.process_frames_into(black_box(few), &mut out[..samples / 10]).expect("runs"))
    });
    g.finish();
}

/// 4 gyros at 1 kHz (an MPU-6050 board with its 42 Hz low-pass, calibrated on its own 60 s
/// static run): the ladder has 7 rungs here (rest, constant-jerk at 3 to 300 Hz, the sensor's
/// inverse), 5 at 150 Hz.
fn bench1k(c: &mut Criterion) {
    let mut cfg = presets::mpu6050();
    cfg.gyros = Some(GYROS as u64);
    cfg.rate_hz = Some(1000.0);
    cfg.samples = Some(1000 * 60);
    cfg.duration_s = None;
    let cal = calibrated(&cfg);
    let mut s = Stream::new(4, 0, 0);
    let zs: Vec<f64> = (0..SAMPLES * GYROS).map(|_| 0.3 * s.normal()).collect();
    let mut out = vec![0.0; SAMPLES];
    let mut g = c.benchmark_group("filters, 4 gyros at 1 kHz");
    g.throughput(Throughput::Elements(SAMPLES as u64));
    adaptive(&mut g, &cal, &zs, &mut out);
    g.finish();
}

/// The fault screen ahead of every default filter, 4 and 32 gyros at 100 Hz, sample by
/// sample (the array's white noise, no fault).
fn bench_screen(c: &mut Criterion) {
    let mut g = c.benchmark_group("fault screen");
    for n in [GYROS, 32] {
        let mut s = Stream::new(5, 0, 0);
        let samples = SAMPLES * GYROS / n;
        let zs: Vec<f64> = (0..samples * n).map(|_| 0.1 * s.normal()).collect();
        let mut out = vec![0.0; n];
        g.throughput(Throughput::Elements(samples as u64));
        g.bench_function(format!("{n} gyros"), |b| {
            b.iter(|| {
                let mut screen = Screen::new(n, Some(100.0)).expect("valid");
                for z in zs.chunks_exact(n) {
                    screen.screen(black_box(z), &mut out);
                }
                screen.events().len()
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench, bench32, bench1k, bench_screen);
criterion_main!(benches);
