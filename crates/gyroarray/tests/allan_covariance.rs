//! The Allan covariance recovers the correlations the simulator injects.

use gyroarray::allan::{AllanPlan, Deviation, TauMax, Taus};
use gyroarray::sim::{ArraySim, Correlation, SimConfig};

#[test]
fn correlations_come_back() {
    let (rho_arw, rho_rrw) = (0.3, -0.2);
    let mut cfg = SimConfig::default();
    cfg.gyros = Some(4);
    cfg.rate_hz = Some(100.0);
    cfg.duration_s = Some(6.0 * 3600.0);
    cfg.noise.arw_deg_sqrt_h = Some(0.3);
    cfg.noise.rrw_deg_h_sqrt_h = Some(200.0);
    cfg.correlation.arw = Some(Correlation::Uniform(rho_arw));
    cfg.correlation.rrw = Some(Correlation::Uniform(rho_rrw));
    let sim = ArraySim::new(&cfg).expect("valid");
    let plan =
        AllanPlan::new(sim.samples() as usize, 100.0, &Taus::Octave, Deviation::Oadev, TauMax::Usable).expect("plan");
    let seeds = 6;
    let (mut arw_err, mut rrw_mean) = (0.0f64, 0.0);
    for seed in 0..seeds {
        let d = sim.generate(40 + seed);
        let cols: Vec<Vec<f64>> = (0..4).map(|i| d.column(i)).collect();
        let refs: Vec<&[f64]> = cols.iter().map(Vec::as_slice).collect();
        let cov = plan.covariance(&refs).expect("finite");
        // The diagonal is the ordinary OADEV squared.
        for (t, m) in cov.matrices.iter().enumerate() {
            for i in 0..4 {
                let dev = cov.curves[i].points[t].dev;
                assert!((m[i * 4 + i] / (dev * dev) - 1.0).abs() < 1e-12);
            }
        }
        let fit = cov.fit().expect("fit");
        let mut rrw_avg = 0.0;
        for i in 0..4 {
            for j in i + 1..4 {
                // White noise: ~1e5 effective samples, rho known to about 0.005.
                arw_err = arw_err.max((fit.arw_correlation[i * 4 + j] - rho_arw).abs());
                rrw_avg += fit.rrw_correlation[i * 4 + j] / 6.0;
            }
        }
        rrw_mean += rrw_avg / seeds as f64;
        // The fitted white-noise covariance is the discrete R scaled: N_ii = (0.3/60)^2.
        let nii = fit.arw[0];
        assert!((nii.sqrt() * 60.0 / 0.3 - 1.0).abs() < 0.03, "N_11 {nii}");
    }
    eprintln!(
        "ARW correlation: worst error {arw_err:.4}; RRW correlation: mean over pairs and seeds {rrw_mean:.3} (injected {rho_rrw})"
    );
    assert!(arw_err < 0.03, "ARW correlation off by {arw_err}");
    // The random walk is seen at a few long taus only: its correlation, averaged over 6 pairs
    // and 6 seeds, within 0.1.
    assert!((rrw_mean - rho_rrw).abs() < 0.1, "RRW correlation {rrw_mean}");
}
