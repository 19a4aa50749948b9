//! The simulator against theory: what is injected must come back out of an Allan analysis.
//!
//! Each bound is sized by the statistics of its estimator (stated at each check), not by luck.
//! The Allan computation here is the plain overlapping estimator of MODEL.md section 5,
//! written independently of the engine's.

use gyroarray::noise::FLICKER_FLOOR;
use gyroarray::sim::{ArraySim, Correlation, SimConfig, presets};

/// Overlapping Allan variance of rate samples `y` at averaging factor `m`.
fn oavar(y: &[f64], rate_hz: f64, m: usize) -> f64 {
    let dt = 1.0 / rate_hz;
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    let mut x = Vec::with_capacity(y.len() + 1);
    let mut acc = 0.0;
    x.push(0.0);
    for v in y {
        acc += (v - mean) * dt;
        x.push(acc);
    }
    let terms = x.len() - 2 * m;
    let s: f64 = (0..terms)
        .map(|k| {
            let d = x[k + 2 * m] - 2.0 * x[k + m] + x[k];
            d * d
        })
        .sum();
    let tau = m as f64 * dt;
    s / (2.0 * tau * tau * terms as f64)
}

fn six_hours(arw: f64, rrw: f64) -> ArraySim {
    let mut cfg = SimConfig::default();
    cfg.rate_hz = Some(100.0);
    cfg.duration_s = Some(6.0 * 3600.0);
    cfg.noise.arw_deg_sqrt_h = Some(arw);
    cfg.noise.rrw_deg_h_sqrt_h = Some(rrw);
    ArraySim::new(&cfg).expect("valid config")
}

/// 6 h at 100 Hz, ARW 0.3 deg/sqrt(h), RRW 200 deg/h/sqrt(h), 20 seeds.
#[test]
fn arw_and_rrw_come_back() {
    let sim = six_hours(0.3, 200.0);
    let n = 0.3 / 60.0; // deg/sqrt(s)
    let k = 200.0 / 3600.0 / 60.0; // deg/s/sqrt(s)
    let tau_long = 100.0;
    let theory_long = n * n / tau_long + k * k * tau_long / 3.0;
    let seeds = 20;
    let mut long = Vec::new();
    for seed in 0..seeds {
        let y = sim.generate(1000 + seed).column(0);
        // tau = 0.1 s (m = 10): white noise dominates (RRW adds 1e-4 of the variance); with
        // 2.16e6 samples the estimator has about 3e5 degrees of freedom, a relative std of
        // 0.13% in deviation, so 3% is over 20 sigma and must hold in every seed.
        let arw = (oavar(&y, 100.0, 10) * 0.1).sqrt();
        assert!((arw / n - 1.0).abs() < 0.03, "seed {seed}: ARW {} deg/sqrt(h)", arw * 60.0);
        long.push(oavar(&y, 100.0, 10_000));
    }
    let mean = long.iter().sum::<f64>() / seeds as f64;
    let sd = (long.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (seeds - 1) as f64).sqrt();
    let se = sd / (seeds as f64).sqrt();
    eprintln!(
        "AVAR(100 s): mean {mean:.4e}, theory {theory_long:.4e}, ratio {:.4}, per-seed rel. std {:.3}, \
         standard error of the mean {:.3}",
        mean / theory_long,
        sd / mean,
        se / mean
    );
    // Per seed the estimator's relative std is ~15% (random walk, ~100 degrees of freedom);
    // the mean of 20 has ~3.5%, so 10% is about 3 standard errors.
    assert!((mean / theory_long - 1.0).abs() < 0.10, "mean AVAR(100 s) {mean} vs {theory_long}");
    // The bound must be at least 2.5 observed standard errors wide, or the check is luck.
    assert!(0.10 * theory_long > 2.5 * se, "test too weak: se {se}");
}

fn sample_corr(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma).powi(2);
        sbb += (y - mb).powi(2);
    }
    sab / (saa * sbb).sqrt()
}

fn array(rho: f64, arw: f64, rrw: f64) -> ArraySim {
    array_bi(rho, arw, rrw, 0.0)
}

fn array_bi(rho: f64, arw: f64, rrw: f64, bi: f64) -> ArraySim {
    let mut cfg = SimConfig::default();
    cfg.gyros = Some(4);
    cfg.rate_hz = Some(100.0);
    cfg.samples = Some(200_000);
    cfg.noise.arw_deg_sqrt_h = Some(arw);
    cfg.noise.rrw_deg_h_sqrt_h = Some(rrw);
    cfg.noise.bias_instability_deg_h = Some(bi);
    cfg.correlation.arw = Some(Correlation::Uniform(rho));
    cfg.correlation.rrw = Some(Correlation::Uniform(rho));
    cfg.correlation.bias_instability = Some(Correlation::Uniform(rho));
    ArraySim::new(&cfg).expect("valid config")
}

/// N = 4, rho = 0.3 and -0.2: white noise, RRW drivers and flicker drivers correlated as asked.
#[test]
fn correlation_comes_back() {
    for rho in [0.3, -0.2] {
        for seed in [1, 2, 3] {
            // White noise only: the samples themselves.
            let d = array(rho, 0.5, 0.0).generate(seed);
            // RRW only: the first differences are the drivers.
            let r = array(rho, 0.0, 500.0).generate(seed);
            // Bias instability only: the bank is linear, so its differences carry rho too.
            let b = array_bi(rho, 0.0, 0.0, 100.0).generate(seed);
            let bdiffs: Vec<Vec<f64>> = (0..4).map(|i| b.column(i).windows(2).map(|w| w[1] - w[0]).collect()).collect();
            let cols: Vec<Vec<f64>> = (0..4).map(|i| d.column(i)).collect();
            let diffs: Vec<Vec<f64>> = (0..4).map(|i| r.column(i).windows(2).map(|w| w[1] - w[0]).collect()).collect();
            for i in 0..4 {
                for j in i + 1..4 {
                    // 2e5 samples: the sample correlation's std is (1 - rho^2) / sqrt(n) < 0.0023,
                    // so 0.02 is over 8 sigma.
                    let c = sample_corr(&cols[i], &cols[j]);
                    assert!((c - rho).abs() < 0.02, "ARW rho {rho} pair ({i},{j}): {c}");
                    let c = sample_corr(&diffs[i], &diffs[j]);
                    assert!((c - rho).abs() < 0.02, "RRW rho {rho} pair ({i},{j}): {c}");
                    let c = sample_corr(&bdiffs[i], &bdiffs[j]);
                    assert!((c - rho).abs() < 0.02, "BI rho {rho} pair ({i},{j}): {c}");
                }
            }
        }
    }
}

/// Bias instability 50 deg/h alone: the Allan deviation is flat at 0.664 B across the band.
#[test]
fn bias_instability_floor() {
    let mut cfg = SimConfig::default();
    cfg.rate_hz = Some(100.0);
    cfg.duration_s = Some(6.0 * 3600.0);
    cfg.noise.bias_instability_deg_h = Some(50.0);
    let sim = ArraySim::new(&cfg).expect("valid config");
    let floor = FLICKER_FLOOR * 50.0 / 3600.0;
    let seeds = 8;
    // m = 1 and 2 lie below the flat band (it starts at 10 samples): there the fast terms'
    // interval averages must still follow the exact model.
    for (m, tol) in [(1usize, 0.01), (2, 0.01), (10, 0.04), (100, 0.04), (1000, 0.05), (10_000, 0.08)] {
        let mut v = 0.0;
        for seed in 0..seeds {
            v += oavar(&sim.generate(77 + seed).column(0), 100.0, m);
        }
        let dev = (v / seeds as f64).sqrt();
        let theory = sim.theoretical_avar(&[1.0], m as f64 / 100.0).sqrt();
        eprintln!("BI: tau {:>6} s: dev/floor {:.4}, model/floor {:.4}", m as f64 / 100.0, dev / floor, theory / floor);
        // The model is flat within 2.5%; flicker estimates at large tau have few degrees of
        // freedom (about 8 per seed at tau = 100 s), hence the wider bound there.
        if m >= 10 {
            assert!((theory / floor - 1.0).abs() < 0.025);
        }
        assert!((dev / theory - 1.0).abs() < tol, "tau {} s: {dev} vs {theory}", m as f64 / 100.0);
    }
}

/// The paper preset: the single gyro and the 4-gyro average carry the paper's Allan terms.
#[test]
fn paper_preset_terms() {
    let sim = ArraySim::new(&presets::paper()).expect("preset is valid");
    let single = [1.0, 0.0, 0.0, 0.0];
    let avg = [0.25; 4];
    // The model's terms: ARW 0.70 -> 0.40 deg/sqrt(h) and bias instability 222.79 -> 71.11
    // deg/h, from the per-gyro terms and the correlations alone (the ADC's white rounding
    // noise adds 0.02% to N^2; the Gauss-Markov bank's floor ripples by up to 2.5%).
    for (w, n_paper, b_paper) in [(&single, 0.70, 222.79), (&avg, 0.40, 71.11)] {
        let t = sim.theoretical_avar_terms(w, 1.0);
        let n = t.arw.sqrt() * 60.0;
        assert!((n / n_paper - 1.0).abs() < 1e-3, "ARW {n} vs {n_paper}");
        for tau in [1.0, 10.0, 100.0] {
            let t = sim.theoretical_avar_terms(w, tau);
            let b = (t.bias_instability / gyroarray::noise::FLICKER_FLOOR_VAR).sqrt() * 3600.0;
            assert!((b / b_paper - 1.0).abs() < 0.025, "B at {tau} s: {b} vs {b_paper}");
        }
    }
    // Simulated curves follow the model at tau where the sensor's 40 Hz low-pass is gone:
    // 6 seeds of 72,000 samples; relative std of the mean deviation ~0.5% at 0.1 s, ~1.5% at
    // 1 s and ~5% at 10 s (flicker and random walk at few degrees of freedom).
    let seeds = 6;
    for (m, tol) in [(15usize, 0.03), (150, 0.06), (1500, 0.15)] {
        let tau = m as f64 / 150.0;
        let (mut vs, mut va) = (0.0, 0.0);
        for seed in 0..seeds {
            let d = sim.generate(seed);
            let mean: Vec<f64> = d.rates.chunks_exact(4).map(|r| r.iter().sum::<f64>() / 4.0).collect();
            vs += oavar(&d.column(0), 150.0, m);
            va += oavar(&mean, 150.0, m);
        }
        let (ds, da) = ((vs / seeds as f64).sqrt(), (va / seeds as f64).sqrt());
        let (ts, ta) = (sim.theoretical_avar(&single, tau).sqrt(), sim.theoretical_avar(&avg, tau).sqrt());
        eprintln!("paper: tau {tau:.1} s: single {ds:.5} (model {ts:.5}), average {da:.5} (model {ta:.5}) deg/s");
        assert!((ds / ts - 1.0).abs() < tol, "single at {tau} s: {ds} vs {ts}");
        assert!((da / ta - 1.0).abs() < tol, "average at {tau} s: {da} vs {ta}");
    }
}
