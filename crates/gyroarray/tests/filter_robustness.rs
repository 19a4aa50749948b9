//! The Kalman and Sage-Husa filters on hostile input: steps, spikes of 1e4 deg/s, constant and
//! noise-free input, saturated runs, missing gyros (NaN), for 1e6 steps per case: the output
//! is never NaN or infinite and P stays symmetric positive definite. The paper's forms, the
//! adaptive defaults (kalman and sage-husa: P of their first stage) and the kinematic filters
//! (constant jerk with the sensor state, constant acceleration).

use gyroarray::filter::{
    Adapt, AdaptiveKalman, ArrayKalman, Calibration, Denoiser, KalmanModel, KinematicKalman, Motion, NoiseTuning,
    RUpdate, SageHusa,
};
use gyroarray::rng::Stream;
use proptest::prelude::*;

const GYROS: usize = 4;

#[derive(Debug, Clone)]
enum Segment {
    Noise { level: f64, std: f64 },
    Step { level: f64 },
    Spike { gyro: Option<usize>, value: f64 },
    Constant { value: f64 },
    Saturated { value: f64 },
    Missing { mask: u8, level: f64 },
}

fn segment() -> impl Strategy<Value = (Segment, usize)> {
    let seg = prop_oneof![
        (-100.0..100.0f64, 0.0..1.0f64).prop_map(|(level, std)| Segment::Noise { level, std }),
        (-250.0..250.0f64).prop_map(|level| Segment::Step { level }),
        (proptest::option::of(0..GYROS), prop_oneof![Just(1e4), Just(-1e4)])
            .prop_map(|(gyro, value)| Segment::Spike { gyro, value }),
        (-10.0..10.0f64).prop_map(|value| Segment::Constant { value }),
        prop_oneof![Just(250.0), Just(-250.0)].prop_map(|value| Segment::Saturated { value }),
        (1u8..16, -10.0..10.0f64).prop_map(|(mask, level)| Segment::Missing { mask, level }),
    ];
    (seg, 1usize..60_000)
}

fn model() -> KalmanModel {
    KalmanModel::from_noise(&NoiseTuning::uniform(GYROS, 100.0, 0.7, 200.0, 0.1)).expect("valid")
}

fn spd(p: &[f64]) -> bool {
    let s = (p.len() as f64).sqrt().round() as usize;
    let m = nalgebra::DMatrix::from_row_slice(s, s, p);
    let sym = (0..s).all(|i| (0..s).all(|j| m[(i, j)] == m[(j, i)]));
    sym && m.cholesky().is_some()
}

/// Runs `segments` (repeated until 1e6 steps) through `f`, checking as it goes.
fn drive<F: Denoiser>(
    name: &str,
    f: &mut F,
    covariance: impl Fn(&F) -> Vec<f64>,
    segments: &[(Segment, usize)],
    seed: u64,
) {
    let mut rng = Stream::new(seed, 0, 0);
    let mut z = [0.0; GYROS];
    let mut steps = 0usize;
    'outer: loop {
        for (seg, len) in segments {
            for k in 0..*len {
                for (i, v) in z.iter_mut().enumerate() {
                    *v = match *seg {
                        Segment::Noise { level, std } => level + std * rng.normal(),
                        Segment::Step { level } => level,
                        Segment::Spike { gyro, value } => {
                            if k == 0 && gyro.is_none_or(|g| g == i) {
                                value
                            } else {
                                0.01 * rng.normal()
                            }
                        }
                        Segment::Constant { value } => value,
                        Segment::Saturated { value } => value,
                        Segment::Missing { mask, level } => {
                            if mask & (1 << i) != 0 {
                                f64::NAN
                            } else {
                                level + 0.1 * rng.normal()
                            }
                        }
                    };
                }
                let y = f.step(&z).expect("valid widths and values");
                assert!(y.is_finite(), "{name}, step {steps}: output {y} on {seg:?}");
                steps += 1;
                if steps.is_multiple_of(5000) || k + 1 == *len {
                    let p = covariance(f);
                    if !spd(&p) {
                        let s = (p.len() as f64).sqrt().round() as usize;
                        let m = nalgebra::DMatrix::from_row_slice(s, s, &p);
                        panic!(
                            "{name}, step {steps}: P is not symmetric positive definite after {seg:?}: eigenvalues {:?}",
                            m.symmetric_eigenvalues().as_slice()
                        );
                    }
                }
                if steps >= 1_000_000 {
                    break 'outer;
                }
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig {
        cases: 3,
        // A fixed seed: CI sees the same cases every run (the regressions file adds the
        // ones that once failed).
        rng_seed: proptest::test_runner::RngSeed::Fixed(20_261_213),
        ..ProptestConfig::default()
    })]

    #[test]
    fn kalman_and_sage_husa_stay_finite_and_positive_definite(
        segments in proptest::collection::vec(segment(), 1..40),
        seed in 0u64..1000,
    ) {
        let m = model();
        let mut kf = ArrayKalman::new(&m);
        drive("kalman", &mut kf, |f| f.state().1, &segments, seed);
        for (update, adapt, gamma) in [
            (RUpdate::DifferentialScale, Adapt::R, None),
            (RUpdate::Paper, Adapt::RQ, Some(3.0)),
            (RUpdate::Residual, Adapt::R, Some(10.0)),
        ] {
            let mut sh = SageHusa::builder(m.clone()).r_update(update).adapt(adapt).innovation_test(gamma).check().expect("valid");
            drive(&format!("sage-husa {update:?} {adapt:?} {gamma:?}"), &mut sh, |f| f.state().1, &segments, seed);
        }
    }

    #[test]
    fn the_adaptive_and_kinematic_filters_stay_finite_and_positive_definite(
        segments in proptest::collection::vec(segment(), 1..40),
        seed in 0u64..1000,
    ) {
        let m = model();
        let cal = Calibration::from_matrices(100.0, m.r().to_vec(), (0..GYROS * GYROS)
            .map(|i| if i % (GYROS + 1) == 0 { 1e-8 } else { 0.0 }).collect(), Some(30.0)).expect("valid");
        let mut kf = AdaptiveKalman::new(&cal, 0.5, true).expect("valid");
        drive("adaptive kalman", &mut kf, |f| f.first_stage_state().1, &segments, seed);
        let mut sh = AdaptiveKalman::sage_husa(&cal, 0.5, true, 0.99).expect("valid");
        drive("adaptive sage-husa", &mut sh, |f| f.first_stage_state().1, &segments, seed);
        let alpha = gyroarray::filter::sensor_alpha(30.0, 0.01);
        for (motion, alpha) in [(Motion::Cj, Some(alpha)), (Motion::Ca, None)] {
            let mut k = KinematicKalman::new(&m, motion, 5.0, alpha).expect("valid");
            drive(&format!("kinematic {motion:?}"), &mut k, |f| f.state().1.to_vec(), &segments, seed);
        }
    }
}
