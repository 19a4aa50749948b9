//! Simulator throughput: gyro samples generated per second (no I/O).
//!
//! `cargo bench -p gyroarray --bench sim`

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use gyroarray::sim::{ArraySim, Correlation, SimConfig, presets};
use std::hint::black_box;

/// A 4-gyro array with every error source switched on.
fn all_sources() -> SimConfig {
    let mut c = presets::paper();
    c.rate_hz = Some(1000.0);
    c.samples = Some(1_000_000);
    c.duration_s = None;
    c.noise.quantization_deg = Some(1e-4);
    c.noise.rate_ramp_deg_h2 = Some(10.0);
    c.sensor.turn_on_bias_std_dps = Some(1.0);
    c.sensor.scale_factor_std_ppm = Some(1000.0);
    c.correlation.bias_instability = Some(Correlation::Uniform(-0.2));
    // Flat bias-instability floor over 0.01 s .. 1 h: 8 Gauss-Markov terms.
    c.bias_instability_model.tau_min_s = Some(0.01);
    c.bias_instability_model.tau_max_s = Some(3600.0);
    c
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("simulate");
    for (name, cfg) in [("4-gyro all sources", all_sources()), ("paper preset", presets::paper())] {
        let sim = ArraySim::new(&cfg).expect("valid config");
        let n = sim.gyro_count();
        let block = 4096;
        let mut rates = vec![0.0; block * n];
        let mut truth = vec![0.0; block];
        g.throughput(Throughput::Elements((block * n) as u64));
        let mut run = sim.run_with_seed(1);
        g.bench_function(name, |b| {
            b.iter(|| {
                if run.remaining() < block as u64 {
                    run = sim.run_with_seed(1);
                }
                black_box(run.fill(&mut rates, &mut truth));
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
