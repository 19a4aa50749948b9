//! The sensor's low-pass as cheap loggers record it, and filters that cannot blow up on a
//! wrong one.
//!
//! - Simulated MPU-6050 still records as a logger writes them (+-2000 deg/s, 16.4 LSB per
//!   deg/s so 0.061 deg/s steps, printed with 2 decimals, a vibration line, a bias drift),
//!   behind the DLPF settings 5 to 188 Hz and none, at 100 Hz and 1 kHz: the calibration's
//!   bandwidth is within 30% of the truth or "none seen", never below 1 Hz.
//! - A model whose bandwidth the samples do not have (0.16 Hz on a 42 Hz sensor at 200 Hz:
//!   drift read as a low-pass) filtering a fast motion: the default filters' output is no worse than the raw
//!   gyro, and they say where they fell back.
//! - A property: for any claimed and true bandwidth and any motion, the default filters' noise
//!   (the fourth difference of their error, where noise lives and smooth motion does not)
//!   stays within the bound the model gives: sqrt(GUARD_VARIANCE_RATIO) times the raw gyro's,
//!   times the claimed low-pass's inverse gain at Nyquist, (2 - a) / a. (The error itself may
//!   exceed raw's where a claimed low-pass the sensor lacks over-corrects a fast motion's lag:
//!   that is the claim's physics, not noise.)

use gyroarray::filter::{AdaptiveKalman, Calibration, DEFAULT_REST_BANDWIDTH_HZ, Denoiser, GUARD_VARIANCE_RATIO};
use gyroarray::sim::{ArraySim, SimConfig, presets};
use proptest::prelude::*;

/// An MPU-6050 axis at +-2000 deg/s as a 2-decimal logger writes it.
fn mpu(
    rate: f64,
    seconds: f64,
    bandwidth: f64,
    motion: gyroarray::sim::ProfileSpec,
    seed: u64,
) -> (Vec<f64>, Vec<f64>) {
    let mut c: SimConfig = presets::mpu6050();
    c.rate_hz = Some(rate);
    c.duration_s = Some(seconds);
    c.noise.rrw_deg_h_sqrt_h = Some(300.0);
    c.sensor.sensitivity_lsb_per_dps = Some(16.4);
    c.sensor.range_dps = Some(2000.0);
    c.sensor.bandwidth_hz = Some(bandwidth);
    c.sensor.turn_on_bias_std_dps = Some(1.0);
    c.sensor.scale_factor_std_ppm = Some(0.0);
    c.profile = Some(motion);
    let d = ArraySim::new(&c).expect("valid").generate(seed);
    let y: Vec<f64> = d.column(0).iter().map(|v| (v * 100.0).round() / 100.0).collect();
    (y, d.truth)
}

fn vibration() -> gyroarray::sim::ProfileSpec {
    gyroarray::sim::ProfileSpec::Sine { amplitude_dps: 0.03, frequency_hz: 7.3, phase_deg: 0.0, offset_dps: 0.0 }
}

#[test]
fn the_bandwidth_of_quantized_two_decimal_records() {
    let mut lines = Vec::new();
    for (rate, seconds) in [(100.0, 600.0), (1000.0, 300.0)] {
        for (k, bw) in [5.0, 10.0, 20.0, 42.0, 98.0, 188.0, 0.0].into_iter().enumerate() {
            let (y, _) = mpu(rate, seconds, bw, vibration(), 10 + k as u64);
            let cal = Calibration::from_data(&[&y], rate, None)
                .unwrap_or_else(|e| panic!("{rate} Hz, DLPF {bw} Hz: calibrate failed: {e}"));
            let got = cal.sensor_bandwidth_hz;
            lines.push(format!("{rate} Hz, DLPF {bw} Hz: {got:?} ({:?})", cal.sensor_not_seen));
            if let Some(f) = got {
                assert!(f >= 1.0, "{rate} Hz, DLPF {bw} Hz: {f} Hz");
                assert!(bw > 0.0 && (f / bw - 1.0).abs() <= 0.3, "{rate} Hz, DLPF {bw} Hz: {f} Hz");
            }
            assert!(cal.r[0] > 0.0 && cal.fused.white_var > 0.0, "{rate} Hz, DLPF {bw} Hz: R {:?}", cal.r);
        }
    }
    eprintln!("{}", lines.join("\n"));
}

/// RMSE of `y` against `t`.
fn rmse(y: &[f64], t: &[f64]) -> f64 {
    (y.iter().zip(t).map(|(a, b)| (a - b) * (a - b)).sum::<f64>() / y.len() as f64).sqrt()
}

/// The angle error over windows of `w` samples, rms.
fn angle_rmse(y: &[f64], t: &[f64], w: usize) -> f64 {
    let e: Vec<f64> = y.iter().zip(t).map(|(a, b)| a - b).collect();
    let mut c = vec![0.0];
    for v in &e {
        c.push(c[c.len() - 1] + v);
    }
    let d: Vec<f64> = (w..c.len()).map(|k| c[k] - c[k - w]).collect();
    (d.iter().map(|v| v * v).sum::<f64>() / d.len() as f64).sqrt()
}

/// The rms of the error's fourth difference: its noise, smooth motion's lag left out.
fn hf_noise(y: &[f64], t: &[f64]) -> f64 {
    let e: Vec<f64> = y.iter().zip(t).map(|(a, b)| a - b).collect();
    let d: Vec<f64> = e.windows(5).map(|w| w[4] - 4.0 * w[3] + 6.0 * w[2] - 4.0 * w[1] + w[0]).collect();
    (d.iter().map(|v| v * v).sum::<f64>() / d.len() as f64).sqrt()
}

fn run(f: &mut dyn Denoiser, y: &[f64]) -> Vec<f64> {
    f.process_columns(&[y]).expect("filters")
}

#[test]
fn a_bandwidth_the_samples_lack_costs_nothing() {
    // 200 Hz: at 100 Hz a 42 Hz corner is barely inside the band, and under the quantization
    // floor often not resolved (calibrate then says "none", rightly).
    let rate = 200.0;
    let (still, _) = mpu(rate, 600.0, 42.0, vibration(), 3);
    let shaft = gyroarray::sim::ProfileSpec::Sine {
        amplitude_dps: 200.0,
        frequency_hz: 0.7,
        phase_deg: 0.0,
        offset_dps: 250.0,
    };
    let (y, truth) = mpu(rate, 120.0, 42.0, shaft, 4);
    let good = Calibration::from_data(&[&still], rate, None).expect("calibrates");
    let seen = good.sensor_bandwidth_hz.unwrap_or_else(|| panic!("no low-pass seen: {:?}", good.sensor_not_seen));
    assert!((seen / 42.0 - 1.0).abs() < 0.3, "{seen}");
    let bad = Calibration::from_data(&[&still], rate, Some(0.16)).expect("calibrates");
    let raw = rmse(&y, &truth);
    for (name, cal) in [("good", &good), ("bad", &bad)] {
        for sage in [false, true] {
            let mut f = if sage {
                AdaptiveKalman::sage_husa(cal, DEFAULT_REST_BANDWIDTH_HZ, true, 0.97).expect("builds")
            } else {
                AdaptiveKalman::new(cal, DEFAULT_REST_BANDWIDTH_HZ, true).expect("builds")
            };
            let out = run(&mut f, &y);
            let ratio = rmse(&out, &truth) / raw;
            let (w1, w5) = ((0.1 * rate) as usize, (0.5 * rate) as usize);
            let a1 = angle_rmse(&out, &truth, w1) / angle_rmse(&y, &truth, w1);
            let a5 = angle_rmse(&out, &truth, w5) / angle_rmse(&y, &truth, w5);
            eprintln!("{name} model, sage-husa {sage}: RMSE {ratio:.3}x raw, angle 0.1 s {a1:.3}x, 0.5 s {a5:.3}x");
            assert!(ratio <= 1.0 && a1 <= 1.0 && a5 <= 1.0, "{name}, sage-husa {sage}: {ratio} {a1} {a5}");
            let notices = f.notices();
            if name == "bad" {
                assert_eq!(notices.len(), 1, "{notices:?}");
                assert!(notices[0].sample < 50, "{notices:?}");
                assert!(notices[0].text.contains("0.160 Hz"), "{}", notices[0].text);
            } else {
                assert!(notices.is_empty(), "{notices:?}");
                assert!(ratio < 0.9, "the right model gains: {ratio}");
            }
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 24, ..ProptestConfig::default() })]

    /// Any claimed bandwidth on any sensor, in motion: never far worse than raw.
    #[test]
    fn the_default_filters_stay_within_their_bound(
        claimed_frac in 0.001f64..0.45,
        true_frac in prop_oneof![Just(0.0), 0.05f64..0.45],
        amplitude in 1.0f64..300.0,
        freq in 0.05f64..5.0,
        seed in 1u64..1000,
    ) {
        let rate = 200.0;
        let (still, _) = mpu(rate, 60.0, true_frac * rate, gyroarray::sim::ProfileSpec::Static { rate_dps: 0.0 }, seed);
        let motion = gyroarray::sim::ProfileSpec::Sine { amplitude_dps: amplitude, frequency_hz: freq, phase_deg: 0.0, offset_dps: 0.0 };
        let (y, truth) = mpu(rate, 30.0, true_frac * rate, motion, seed + 1);
        let cal = Calibration::from_data(&[&still], rate, Some(claimed_frac * rate)).expect("calibrates");
        let mut f = AdaptiveKalman::new(&cal, DEFAULT_REST_BANDWIDTH_HZ, true).expect("builds");
        let out = run(&mut f, &y);
        prop_assert!(out.iter().all(|v| v.is_finite()));
        let a = gyroarray::filter::sensor_alpha(claimed_frac * rate, 1.0 / rate);
        let ratio = hf_noise(&out, &truth) / hf_noise(&y, &truth);
        let bound = GUARD_VARIANCE_RATIO.sqrt() * ((2.0 - a) / a).max(1.0);
        prop_assert!(ratio <= bound, "claimed {} Hz, true {} Hz: noise {ratio}x raw, bound {bound}", claimed_frac * rate, true_frac * rate);
    }
}
