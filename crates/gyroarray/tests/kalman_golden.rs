//! The array Kalman filter against filterpy 1.4.5's KalmanFilter (F = I, H = [I | 1],
//! predict then update, Joseph form): golden file from tools/oracles/kalman_golden.py.

use gyroarray::filter::{ArrayKalman, Denoiser, KalmanModel, RtsSmoother, Smoother};
mod common;

use common::{flat, golden};

#[test]
fn kalman_equals_filterpy_for_1_4_and_8_gyros() {
    let g = golden("kalman_filterpy.json");
    let cases = g["cases"].as_array().expect("cases");
    assert_eq!(cases.len(), 6);
    for c in cases {
        let n = c["n"].as_u64().expect("n") as usize;
        let m = &c["model"];
        let model = KalmanModel::new(
            m["dt"].as_f64().expect("dt"),
            flat(&m["q"]),
            flat(&m["r"]),
            flat(&m["x0"]),
            flat(&m["p0"]),
        )
        .expect("valid model");
        let z = flat(&c["z"]);
        let want = flat(&c["w"]);
        let mut f = ArrayKalman::new(&model);
        let got = f.process_frames(&z).expect("runs");
        assert_eq!(got.len(), want.len());
        let worst = got.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0.0f64, f64::max);
        assert!(worst < 1e-9, "N = {n}: worst |w - filterpy| = {worst:e}");
        let (x, p) = f.state();
        for (a, b) in x.iter().zip(flat(&c["x_final"])) {
            assert!((a - b).abs() < 1e-9, "N = {n}: x {a} vs {b}");
        }
        for (a, b) in p.iter().zip(flat(&c["p_final"])) {
            assert!((a - b).abs() < 1e-12, "N = {n}: P {a} vs {b}");
        }
        eprintln!("N = {n}, seed {}: worst |w - filterpy| = {worst:.2e} deg/s", c["seed"]);
    }
}

/// The RTS smoother against filterpy's `KalmanFilter.rts_smoother` over the same posteriors.
#[test]
fn rts_smoother_equals_filterpy() {
    let g = golden("kalman_filterpy.json");
    for c in g["cases"].as_array().expect("cases") {
        let n = c["n"].as_u64().expect("n") as usize;
        let m = &c["model"];
        let model =
            KalmanModel::new(m["dt"].as_f64().unwrap(), flat(&m["q"]), flat(&m["r"]), flat(&m["x0"]), flat(&m["p0"]))
                .expect("valid model");
        let z = flat(&c["z"]);
        let cols: Vec<Vec<f64>> = (0..n).map(|i| z.iter().skip(i).step_by(n).copied().collect()).collect();
        let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
        let got = RtsSmoother::new(&model).process_columns(&refs).expect("runs");
        let want = flat(&c["w_smooth"]);
        assert_eq!(got.len(), want.len());
        let worst = got.iter().zip(&want).map(|(a, b)| (a - b).abs()).fold(0.0f64, f64::max);
        assert!(worst < 1e-9, "N = {n}: worst |smoothed w - filterpy| = {worst:e}");
        // The smoother moved the estimate (the comparison is not the filter's own output).
        let filtered = flat(&c["w"]);
        let moved = got.iter().zip(&filtered).map(|(a, b)| (a - b).abs()).fold(0.0f64, f64::max);
        assert!(moved > 1e-3, "N = {n}: the smoother changed nothing ({moved:e})");
        eprintln!("N = {n}, seed {}: RTS worst |w - filterpy| = {worst:.2e} deg/s", c["seed"]);
    }
}
