//! The improved Sage-Husa filter against the oracle Kalman filter (the true matrices) on a
//! simulated 4-gyro array at 100 Hz whose errors are exactly the filter's model: correlated
//! white noise (ARW) and correlated rate random walk. Two motions: "static", where the true
//! rate is the model's own slow random walk (q_omega = 1e-3 (deg/s)^2/s; a rate held exactly
//! constant is the degenerate q_omega = 0, where any filter converges to the mean and the
//! comparison says nothing), and the paper's sine 20 sin(0.628 t) deg/s, with q_omega set to
//! the mean square of the sine's per-step increments. RMSE against truth after a 20 s burn-in,
//! averaged over seeds.

use gyroarray::filter::{ArrayKalman, Denoiser, KalmanModel, NoiseTuning, RUpdate, SageHusa};
use gyroarray::sim::{ArraySim, Correlation, ProfileSpec, SimConfig, SimData};

const RATE: f64 = 100.0;
const GYROS: usize = 4;
const ARW: f64 = 0.7; // deg/sqrt(h)
const RRW: f64 = 200.0; // deg/h/sqrt(h)
const RHO: f64 = 0.1;
const BURN_IN: usize = 2000; // 20 s
const DURATION_S: f64 = 120.0;

/// q_omega of the static case's random-walk rate, (deg/s)^2/s.
const Q_STATIC: f64 = 1e-3;

fn data(sine: bool, seed: u64) -> SimData {
    let profile = sine.then_some(ProfileSpec::Sine {
        amplitude_dps: 20.0,
        frequency_hz: 0.628 / (2.0 * std::f64::consts::PI),
        phase_deg: 0.0,
        offset_dps: 0.0,
    });
    let mut cfg = SimConfig::default();
    cfg.rate_hz = Some(RATE);
    cfg.duration_s = Some(DURATION_S);
    cfg.gyros = Some(GYROS as u64);
    cfg.noise.arw_deg_sqrt_h = Some(ARW);
    cfg.noise.rrw_deg_h_sqrt_h = Some(RRW);
    cfg.correlation.arw = Some(Correlation::Uniform(RHO));
    cfg.correlation.rrw = Some(Correlation::Uniform(RHO));
    cfg.profile = profile;
    let mut d = ArraySim::new(&cfg).expect("valid config").generate(seed);
    if !sine {
        // The true rate: a random walk with increments of variance Q_STATIC dt.
        let mut s = gyroarray::rng::Stream::new(seed, 99, 0);
        let step = (Q_STATIC / RATE).sqrt();
        let mut w = 0.0;
        for k in 0..d.len() {
            d.truth[k] = w;
            for i in 0..GYROS {
                d.rates[k * GYROS + i] += w;
            }
            w += step * s.normal();
        }
    }
    d
}

/// The true matrices. The true rate's random walk: none when static; for the sine, the
/// mean square of its per-step increments, (A w dt)^2 / 2.
fn true_model(sine: bool) -> KalmanModel {
    let dt = 1.0 / RATE;
    let q_step = if sine { (20.0f64 * 0.628 * dt).powi(2) / 2.0 } else { Q_STATIC * dt };
    let mut t = NoiseTuning::uniform(GYROS, RATE, ARW, RRW, RHO);
    t.q_omega = Some(q_step / dt);
    KalmanModel::from_noise(&t).expect("valid")
}

fn rmse(f: &mut dyn Denoiser, d: &SimData) -> f64 {
    let y = f.process_frames(&d.rates).expect("runs");
    let e: f64 = y[BURN_IN..].iter().zip(&d.truth[BURN_IN..]).map(|(a, b)| (a - b) * (a - b)).sum();
    (e / (y.len() - BURN_IN) as f64).sqrt()
}

struct Row {
    oracle: f64,
    kf: [f64; 2],
    sh: [f64; 3],
}

fn run(sine: bool, seeds: u64, update: RUpdate, b: f64) -> Row {
    let m = true_model(sine);
    let mut row = Row { oracle: 0.0, kf: [0.0; 2], sh: [0.0; 3] };
    for seed in 0..seeds {
        let d = data(sine, 100 + seed);
        row.oracle += rmse(&mut ArrayKalman::new(&m), &d);
        for (i, f) in [100.0, 0.01].into_iter().enumerate() {
            row.kf[i] += rmse(&mut ArrayKalman::new(&m.clone().with_r_scaled(f).expect("f > 0")), &d);
        }
        for (i, f) in [1.0, 100.0, 0.01].into_iter().enumerate() {
            let mut sh = SageHusa::builder(m.clone().with_r_scaled(f).expect("f > 0"))
                .forgetting(b)
                .r_update(update)
                .check()
                .expect("valid");
            row.sh[i] += rmse(&mut sh, &d);
        }
    }
    let s = seeds as f64;
    Row { oracle: row.oracle / s, kf: row.kf.map(|v| v / s), sh: row.sh.map(|v| v / s) }
}

#[test]
fn sage_husa_recovers_from_a_wrong_r() {
    for sine in [false, true] {
        let r = run(sine, 4, RUpdate::DifferentialScale, 0.99);
        let name = if sine { "sine 20 sin(0.628 t)" } else { "static" };
        eprintln!(
            "{name}: RMSE oracle {:.5} deg/s; Sage-Husa / oracle: true R {:.4}, R x100 {:.4}, R /100 {:.4}; \
             Kalman with the wrong R / oracle: x100 {:.3}, /100 {:.3}",
            r.oracle,
            r.sh[0] / r.oracle,
            r.sh[1] / r.oracle,
            r.sh[2] / r.oracle,
            r.kf[0] / r.oracle,
            r.kf[1] / r.oracle
        );
    }
    for sine in [false, true] {
        let r = run(sine, 4, RUpdate::DifferentialScale, 0.99);
        let name = if sine { "sine 20 sin(0.628 t)" } else { "static" };
        assert!(r.sh[0] <= 1.03 * r.oracle, "{name}: Sage-Husa with the true R {} vs oracle {}", r.sh[0], r.oracle);
        for i in 1..3 {
            assert!(r.sh[i] <= 1.15 * r.oracle, "{name}: Sage-Husa from a wrong R {} vs oracle {}", r.sh[i], r.oracle);
            assert!(r.kf[i - 1] > r.sh[i], "{name}: the Kalman filter with the wrong R should lose");
        }
        // The conventional filter with the wrong R is at least 1.5x worse, except with R 100x
        // too small on the sine: there it just passes the measurements through, and the fused
        // raw signal is only ~9% noisier than the oracle's output (q_omega for a 2 Hz-fast
        // sine leaves the oracle little to filter), so no filter can be 1.5x worse that way.
        assert!(r.kf[0] >= 1.5 * r.oracle, "{name}: KF with R x100 {} vs oracle {}", r.kf[0], r.oracle);
        if !sine {
            assert!(r.kf[1] >= 1.5 * r.oracle, "{name}: KF with R /100 {} vs oracle {}", r.kf[1], r.oracle);
        }
    }
}

#[test]
#[ignore = "a measurement: cargo test --release -p gyroarray --test sage_husa -- --ignored --nocapture"]
fn forgetting_factor_and_r_update_forms() {
    for update in [RUpdate::DifferentialScale, RUpdate::Residual, RUpdate::Paper, RUpdate::Biased] {
        for b in [0.95, 0.97, 0.98, 0.99, 0.995] {
            for sine in [false, true] {
                let r = run(sine, 4, update, b);
                eprintln!(
                    "{update:?} b {b} {}: SH/oracle true {:.4} x100 {:.4} /100 {:.4}",
                    if sine { "sine" } else { "static" },
                    r.sh[0] / r.oracle,
                    r.sh[1] / r.oracle,
                    r.sh[2] / r.oracle
                );
            }
        }
    }
}
