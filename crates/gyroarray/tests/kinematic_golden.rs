//! The kinematic array Kalman filter (random walk, constant acceleration, constant jerk, with
//! and without the sensor's low-pass as a state) against filterpy 1.4.5's KalmanFilter with
//! the same F, H, Q, R, and its F and Q against the exact discretisation by scipy's matrix
//! exponential (Van Loan): golden file from tools/oracles/kinematic_golden.py.

use gyroarray::filter::{Denoiser, KalmanModel, KinematicKalman, Motion};
mod common;

use common::{flat, golden};

fn worst(a: &[f64], b: &[f64]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f64::max)
}

#[test]
fn the_kinematic_filter_equals_filterpy() {
    let g = golden("kinematic_filterpy.json");
    let cases = g["cases"].as_array().expect("cases");
    assert_eq!(cases.len(), 12, "n = 1, 4 x three motion models x with and without the sensor");
    for c in cases {
        let n = c["n"].as_u64().expect("n") as usize;
        let what = format!("N = {n}, order {}, alpha {}", c["order"], c["alpha"]);
        let mut f = KinematicKalman::from_matrices(
            n,
            flat(&c["f"]),
            flat(&c["q"]),
            flat(&c["r"]),
            flat(&c["x0"]),
            flat(&c["p0"]),
            c["meas"].as_u64().expect("meas") as usize,
        )
        .expect("valid matrices");
        let z = flat(&c["z"]);
        let got: Vec<f64> = z.chunks(n).map(|s| f.step(s).expect("runs")).collect();
        let w = worst(&got, &flat(&c["w"]));
        assert!(w < 1e-9, "{what}: worst |w - filterpy| = {w:e} deg/s");
        let (x, p) = f.state();
        assert!(worst(x, &flat(&c["x_final"])) < 1e-9, "{what}: x");
        let pg = flat(&c["p_final"]);
        let scale = pg.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(worst(p, &pg) < 1e-12 * scale, "{what}: P off by {:e} of {scale:e}", worst(p, &pg));
    }
}

/// The closed-form F and Q of `with_process_noise` are the matrix exponential's.
#[test]
fn the_discrete_motion_models_are_van_loans() {
    let g = golden("kinematic_filterpy.json");
    for c in g["cases"].as_array().expect("cases") {
        let n = c["n"].as_u64().expect("n") as usize;
        let s = c["x0"].as_array().expect("x0").len();
        let (qg, fg) = (flat(&c["q"]), flat(&c["f"]));
        // A model with the golden bias random walk (its rate entry is not used).
        let mut q = vec![0.0; (n + 1) * (n + 1)];
        for i in 0..n {
            for j in 0..n {
                q[i * (n + 1) + j] = qg[i * s + j];
            }
        }
        q[n * (n + 1) + n] = 1.0;
        let mut p0 = vec![0.0; (n + 1) * (n + 1)];
        for i in 0..=n {
            p0[i * (n + 1) + i] = 1.0;
        }
        let dt = c["dt"].as_f64().expect("dt");
        let model = KalmanModel::new(dt, q, flat(&c["r"]), vec![0.0; n + 1], p0).expect("model");
        let motion = match c["order"].as_u64() {
            Some(1) => Motion::Rw,
            Some(2) => Motion::Ca,
            _ => Motion::Cj,
        };
        let alpha = c["alpha"].as_f64();
        let k = KinematicKalman::with_process_noise(&model, motion, c["q_motion"].as_f64().expect("q"), alpha)
            .expect("valid");
        let (f, qm) = k.matrices();
        let what = format!("N = {n}, {motion:?}, alpha {alpha:?}");
        assert!(worst(f, &fg) < 1e-12, "{what}: F");
        let scale = qg.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        assert!(worst(qm, &qg) < 1e-12 * scale, "{what}: Q off by {:e} of {scale:e}", worst(qm, &qg));
    }
}
