//! The not-at-rest tests (`metrics::find_motion`, `metrics::curve_rises`) against noise that
//! is a gyro at rest however long the run and whatever the mix: white noise with a rate random
//! walk (the bias walks without bound: 28 h of it leave the window means 0.3 deg/s apart,
//! 60 times their noise) and white noise with flicker. Real motion on the same noise is still
//! found where it is.

use gyroarray::allan::{AllanPlan, Deviation, TauMax, Taus};
use gyroarray::metrics::{MIN_LEVEL_BLOCK, curve_rises, find_motion};
use gyroarray::sim::{ArraySim, SimConfig};

/// One gyro at `rate` Hz for `samples`: white noise of `white` deg/s per sample, a bias that
/// walks `walk` deg/s per step (a rate random walk), flicker of bias instability `bi` deg/h.
fn gyro(rate: f64, samples: u64, white: f64, walk: f64, bi: f64) -> ArraySim {
    let mut cfg = SimConfig::default();
    cfg.rate_hz = Some(rate);
    cfg.samples = Some(samples);
    // N = white / sqrt(rate) deg/s/sqrt(Hz), 60 times that in deg/sqrt(h); K = walk sqrt(rate)
    // deg/s/sqrt(s), 3600 * 60 times that in deg/h/sqrt(h).
    cfg.noise.arw_deg_sqrt_h = Some(white / rate.sqrt() * 60.0);
    cfg.noise.rrw_deg_h_sqrt_h = Some(walk * rate.sqrt() * 3600.0 * 60.0);
    cfg.noise.bias_instability_deg_h = Some(bi);
    ArraySim::new(&cfg).expect("valid config")
}

fn curve(y: &[f64], rate: f64, taus: &Taus) -> gyroarray::allan::Curve {
    let plan = AllanPlan::new(y.len(), rate, taus, Deviation::Oadev, TauMax::Usable).expect("plan");
    plan.compute(y).expect("curve")
}

/// Asserts neither test calls `y` motion.
fn at_rest(y: &[f64], rate: f64, what: &str) {
    let m = find_motion(y, rate).expect("long enough");
    assert!(m.moving.is_empty(), "{what}: moving {:?} (level in blocks of {})", m.moving, m.block);
    for taus in [Taus::Octave, Taus::PerDecade(10)] {
        let c = curve(y, rate, &taus);
        assert_eq!(curve_rises(&c), None, "{what}: {taus:?}");
    }
}

/// The run: 1e7 samples at 100 Hz (28 h), white noise 0.05 deg/s per sample, a bias
/// random walk of 1e-4 deg/s per step; and the walk from 0.2 to 20 times the white noise's
/// level at one second, over 1 h to 28 h, with fresh seeds.
#[test]
fn a_walking_bias_is_not_motion_at_any_length_or_ratio() {
    let y = gyro(100.0, 10_000_000, 0.05, 1e-4, 0.0).generate(11).column(0);
    at_rest(&y, 100.0, "28 h");
    let m = find_motion(&y, 100.0).unwrap();
    // The walk passes the windows' noise (0.005 deg/s) within 50 s: the level follows it in
    // the shortest blocks.
    assert!(m.block >= MIN_LEVEL_BLOCK && m.block < 2 * MIN_LEVEL_BLOCK, "{}", m.block);
    // White noise from 0.0002 to 0.2 deg/s per sample under walks of 3e-5 to 1e-4 deg/s per
    // step (the walk passes the white noise at one second after 0.04 s to 4000 s), 2 min to
    // 10 h, some with flicker on top, 50 to 400 Hz, four seeds each.
    let runs = [
        (100.0, 0.05, 1e-4, 0.0, 10.0),
        (200.0, 0.001, 1e-4, 0.0, 1.0),
        (50.0, 0.0002, 1e-4, 0.0, 0.2),
        (100.0, 0.01, 1e-4, 0.0, 0.1),
        (400.0, 0.2, 1e-4, 0.0, 1.0),
        (100.0, 0.01, 3e-5, 50.0, 5.0),
        (100.0, 0.001, 1e-4, 0.0, 2.0 / 60.0),
    ];
    for (k, (rate, white, walk, bi, hours)) in runs.into_iter().enumerate() {
        for seed in 0..4 {
            let y = gyro(rate, (hours * 3600.0 * rate) as u64, white, walk, bi).generate(100 + 10 * k as u64 + seed);
            let what = format!("{rate} Hz, {hours} h, white {white}, walk {walk}, bi {bi}, seed {seed}");
            at_rest(&y.column(0), rate, &what);
        }
    }
}

/// White noise with flicker, from flicker below the white noise at one second to far above
/// it, 1 h to 6 h, four seeds each.
#[test]
fn flicker_is_not_motion() {
    for (k, (white, bi, hours)) in [(0.05, 10.0, 1.0), (0.05, 300.0, 6.0), (0.002, 100.0, 2.0)].into_iter().enumerate()
    {
        for seed in 0..4 {
            let y = gyro(100.0, (hours * 360_000.0) as u64, white, 0.0, bi).generate(200 + 10 * k as u64 + seed);
            at_rest(&y.column(0), 100.0, &format!("white {white}, bi {bi} deg/h, {hours} h, seed {seed}"));
        }
    }
}

/// On a walking bias, a turn (a 90 deg half sine over 2 s) and a held spin are still motion,
/// found where they are, and the curve still rises.
#[test]
fn motion_on_a_walking_bias_is_still_found() {
    let rate = 100.0;
    let mut y = gyro(rate, 2 * 3_600 * 100, 0.01, 1e-4, 0.0).generate(300).column(0);
    for (i, v) in y.iter_mut().enumerate() {
        let t = i as f64 / rate;
        if (1000.0..1002.0).contains(&t) {
            *v += 70.0 * (std::f64::consts::PI * (t - 1000.0) / 2.0).sin();
        }
        if (5000.0..5010.0).contains(&t) {
            *v += 30.0;
        }
    }
    let m = find_motion(&y, rate).unwrap();
    assert_eq!(m.moving.len(), 2, "{:?}", m.moving);
    assert!(m.moving[0].start <= 100_000 && m.moving[0].end >= 100_200, "{:?}", m.moving);
    assert!(m.moving[1].start <= 500_000 && m.moving[1].end >= 501_000, "{:?}", m.moving);
    assert!(m.moving_samples() < 2_000, "{:?}", m.moving);
    assert!(curve_rises(&curve(&y, rate, &Taus::Octave)).is_some());
}
