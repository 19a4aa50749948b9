//! `Calibration::from_data` on a recording of an array in motion (issue 25, item 6): the
//! noise model from the differences between the gyros, each gyro's scale factor relative to
//! the array, and the filters tuned from it as good as from a calibration at rest.

use gyroarray::filter::{Calibration, FilterSpec, LEAK_RATIO, Method, Tuning};
mod boards;
use boards::{error, mean_of, motion, run};
use gyroarray::sim::{SimConfig, presets};

/// The paper preset's noise on another board, with a 1% random scale factor per gyro.
fn board(gyros: u64, rate_hz: f64, sensor_hz: Option<f64>) -> SimConfig {
    let mut c = presets::paper();
    c.gyros = Some(gyros);
    c.rate_hz = Some(rate_hz);
    c.sensor.bandwidth_hz = sensor_hz;
    c.sensor.scale_factor_std_ppm = Some(10_000.0);
    c.correlation = Default::default();
    c
}

fn calibrate(cols: &[Vec<f64>], rate: f64) -> Result<Calibration, gyroarray::ConfigError> {
    let v: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
    Calibration::from_data(&v, rate, None)
}

/// The default `kalman`'s RMS error on `cols` over the raw mean's.
fn kalman_ratio(cal: &Calibration, cols: &[Vec<f64>], truth: &[f64], rate: f64) -> f64 {
    let tuning = Tuning::from_calibration(cal.clone()).expect("tunes");
    let spec: FilterSpec = "kalman".parse().expect("a method");
    let gyroarray::filter::Filter::Causal(mut f) = spec.build(&tuning).expect("builds") else { panic!("causal") };
    let view: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
    let y = f.process_columns(&view).expect("runs");
    let skip = (2.0 * rate) as usize;
    error(&y, truth, skip) / error(&mean_of(cols), truth, skip)
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Boards of 2 to 32 gyros at 62.5 Hz to 1 kHz, each gyro with a 1% scale error: the moving
/// recording (120 s of the broadband hand-held motion) is calibrated from the differences;
/// each scale comes back to its one-sigma error (at most 6.6e-5 off measured, bounded at
/// 5 sigma or 1e-4); each gyro's unmixed spectrum lies on its unmixed model (the median
/// band within 0.8-1.25x); the differences show no motion (leak 0.96-1.03 measured); the gyros'
/// median R is the rest calibration's (0.95-1.02x measured, bounded at 0.8-1.2x); and the
/// default `kalman` tuned from it filters another motion and another rest run about as well
/// as when tuned at rest: 0.73-1.25x of that in motion (0.16-1.00x raw against 0.16-1.00x;
/// the spread is the sensor corner's, estimated within 10% from either 120 s record, to which
/// the sensor's inverse is sensitive), bounded at 1.5x; 1.00-1.01x at rest, bounded at 1.2x.
#[test]
fn an_array_in_motion_calibrates_from_its_differences() {
    let mut seed = 500;
    let mut failed = Vec::new();
    for (rate, n, sensor) in [
        (150.0, 4usize, Some(40.0)),
        (100.0, 2, None),
        (1000.0, 16, Some(100.0)),
        (62.5, 8, Some(20.0)),
        (200.0, 32, None),
    ] {
        seed += 1;
        let cfg = board(n as u64, rate, sensor);
        let samples = (120.0 * rate) as u64;
        let label = format!("{rate} Hz, {n} gyros, sensor {sensor:?}");
        let (still, _) = run(&cfg, None, samples, seed);
        let (moving, truth_m) = run(&cfg, Some(motion(rate, samples as usize, seed)), samples, seed);
        let rest = calibrate(&still, rate).expect("calibrates at rest");
        assert_eq!(rest.method, Method::Rest, "{label}");
        let mov = calibrate(&moving, rate).unwrap_or_else(|e| panic!("{label}: {e}"));
        assert_eq!(mov.method, Method::Differences, "{label}");
        let rep = mov.differences.as_deref().expect("a report");
        // Each gyro's gain from the truth (the noise is 1e-3 of the motion), relative to the mean.
        let tt: f64 = truth_m.iter().map(|t| t * t).sum();
        let gains: Vec<f64> =
            moving.iter().map(|c| c.iter().zip(&truth_m).map(|(y, t)| y * t).sum::<f64>() / tt).collect();
        let gm = gains.iter().sum::<f64>() / n as f64;
        let spread = gains.iter().map(|g| (g / gm - 1.0).abs()).fold(0.0, f64::max);
        assert!(spread > 2e-3, "{label}: the board has scale errors to find ({spread})");
        for (i, ((s, g), sigma)) in mov.scale.iter().zip(&gains).zip(&rep.scale_sigma).enumerate() {
            if (s - g / gm).abs() > (5.0 * sigma).max(1e-4) {
                failed.push(format!("{label}, gyro {i}: scale {s} for {} (sigma {sigma})", g / gm));
            }
        }
        // The unmixed spectrum (what `calibrate --plot` draws) lies on its unmixed model.
        let fit = mov.spectrum.as_deref().expect("a spectrum");
        for (i, sp) in fit.spectra.iter().enumerate() {
            let ratio = median(sp.freqs_hz.iter().zip(&sp.psd).map(|(&f, p)| p / fit.model(i, f)).collect());
            if !(0.8..1.25).contains(&ratio) {
                failed.push(format!("{label}, gyro {i}: spectrum {ratio:.3}x its model"));
            }
        }
        if rep.leak >= LEAK_RATIO {
            failed.push(format!("{label}: leak {}", rep.leak));
        }
        let r = |c: &Calibration| median((0..n).map(|i| c.r[i * n + i]).collect());
        let r_ratio = r(&mov) / r(&rest);
        let (test, truth) = run(&cfg, Some(motion(rate, samples as usize, seed + 7)), samples, seed + 2);
        let (rest2, truth_r) = run(&cfg, None, samples, seed + 3);
        let (km, kr) = (kalman_ratio(&mov, &test, &truth, rate), kalman_ratio(&rest, &test, &truth, rate));
        eprintln!("{label}: kalman in motion {km:.3}x raw (moving model), {kr:.3}x (rest model)");
        let in_motion = km / kr;
        let at_rest = kalman_ratio(&mov, &rest2, &truth_r, rate) / kalman_ratio(&rest, &rest2, &truth_r, rate);
        eprintln!(
            "{label}: R {r_ratio:.3}x the rest calibration's; leak {:.3}; kalman {in_motion:.3}x in motion, {at_rest:.3}x \
             at rest, of the rest calibration's",
            rep.leak
        );
        if !(0.8..1.2).contains(&r_ratio) || in_motion > 1.5 || at_rest > 1.2 {
            failed.push(format!("{label}: R {r_ratio:.3}x, kalman {in_motion:.3}x in motion, {at_rest:.3}x at rest"));
        }
    }
    assert!(failed.is_empty(), "{}", failed.join("\n"));
}

/// What the differences cannot calibrate is refused, naming the column and why: one gyro in
/// motion; a gyro mounted the other way round, or about another axis; a gyro whose samples
/// come one sample late (its differences move with the motion's change).
#[test]
fn what_the_differences_cannot_calibrate_is_refused() {
    let cfg = board(4, 150.0, Some(40.0));
    let (moving, _) = run(&cfg, Some(motion(150.0, 9000, 3)), 9000, 3);
    let e = calibrate(&moving[..1], 150.0).expect_err("one gyro in motion");
    assert!(e.why().contains("the recording moves") && e.why().contains("one gyro"), "{e}");
    let mut turned = moving.clone();
    turned[2].iter_mut().for_each(|v| *v = -*v);
    let e = calibrate(&turned, 150.0).expect_err("a gyro turned round");
    assert_eq!(e.field(), "column 3");
    assert!(e.why().contains("sign turned") && e.why().contains("--map"), "{e}");
    let mut other = moving.clone();
    let (other_axis, _) = run(&cfg, Some(motion(150.0, 9000, 99)), 9000, 4);
    other[1] = other_axis[1].clone();
    let e = calibrate(&other, 150.0).expect_err("a gyro of another axis");
    assert_eq!(e.field(), "column 2");
    let mut late = moving.clone();
    late[3].rotate_right(1);
    let e = calibrate(&late, 150.0).expect_err("a gyro a sample late");
    assert!(e.why().contains("not simultaneous"), "{e}");
}

/// A gyro a small fraction of a sample late (0.1: its differences hold 10% of the motion's
/// change per sample) calibrates, and the report says the differences grow with the motion.
#[test]
fn differences_that_grow_with_the_motion_are_reported() {
    let cfg = board(4, 150.0, Some(40.0));
    let (moving, _) = run(&cfg, Some(motion(150.0, 18_000, 5)), 18_000, 5);
    let mut late = moving.clone();
    let c = moving[0].clone();
    for k in 1..c.len() {
        late[0][k] = 0.9 * c[k] + 0.1 * c[k - 1];
    }
    let cal = calibrate(&late, 150.0).expect("calibrates");
    let leak = cal.differences.as_deref().expect("a report").leak;
    assert!(leak > LEAK_RATIO, "{leak}");
    let clean = calibrate(&moving, 150.0).expect("calibrates");
    assert!(clean.differences.as_deref().expect("a report").leak < LEAK_RATIO);
}
