//! A moving run noisier than the calibration (issue 25, item 5): on an array the default
//! filters re-estimate the noise scale from the gyros' differences, so both stay well under
//! the raw mean's error. Paper preset, calibrated on a static run; docs/filters.md, "Noise
//! that differs from the calibration", states the figures the bounds are within 20% of.

mod boards;

use boards::error;
use gyroarray::filter::{Calibration, FilterSpec, Tuning};
use gyroarray::sim::{ArraySim, ProfileSpec, SimConfig, presets};

fn run(cfg: &SimConfig, samples: u64, seed: u64) -> (Vec<Vec<f64>>, Vec<f64>) {
    let mut c = cfg.clone();
    c.samples = Some(samples);
    let d = ArraySim::new(&c).expect("valid").generate(seed);
    (d.columns(), d.truth)
}

#[test]
fn twice_the_calibrated_noise() {
    let still = presets::paper();
    let (cols, _) = run(&still, 36_000, 5);
    let view: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
    let tuning =
        Tuning::from_calibration(Calibration::from_data(&view, 150.0, None).expect("calibrates")).expect("tunes");
    let mut moving = presets::paper();
    moving.profile =
        Some(ProfileSpec::Sine { amplitude_dps: 20.0, frequency_hz: 0.1, phase_deg: 0.0, offset_dps: 0.0 });
    // (as calibrated, bound) and (twice the white noise, bound): measured 0.51x and 0.39x.
    for (arw, bound) in [(0.7, 0.61), (1.4, 0.47)] {
        moving.noise.arw_deg_sqrt_h = Some(arw);
        let (cols, truth) = run(&moving, 18_000, 6);
        let view: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
        let mean: Vec<f64> = (0..truth.len()).map(|k| view.iter().map(|c| c[k]).sum::<f64>() / 4.0).collect();
        let skip = 1800;
        let raw = error(&mean, &truth, skip);
        for method in ["kalman", "sage-husa"] {
            let spec: FilterSpec = method.parse().expect("a method");
            let mut f = spec.build(&tuning).expect("builds");
            let y = f.process_columns(&view).expect("runs");
            let ratio = error(&y, &truth, skip) / raw;
            eprintln!("ARW {arw}: {method} {ratio:.3}x raw");
            assert!(ratio <= bound, "ARW {arw}: {method} {ratio:.3}x raw, bound {bound}");
        }
    }
}
