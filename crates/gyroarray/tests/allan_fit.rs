//! The noise-term fit recovers what the simulator injects.

use gyroarray::allan::{AllanPlan, Deviation, NoiseFit, TauMax, Taus, read_off};
use gyroarray::sim::{ArraySim, SimConfig};

/// ARW 0.3 deg/sqrt(h), bias instability 50 deg/h, RRW 200 deg/h/sqrt(h), 6 h at 100 Hz,
/// 50 seeds: ARW within 5% and RRW within 25% in 90% of seeds, B within 30% in 90% of seeds,
/// and the 68% intervals cover the truth in roughly 68% of seeds.
#[test]
fn fit_recovers_injected_terms() {
    let mut cfg = SimConfig::default();
    cfg.rate_hz = Some(100.0);
    cfg.duration_s = Some(6.0 * 3600.0);
    cfg.noise.arw_deg_sqrt_h = Some(0.3);
    cfg.noise.bias_instability_deg_h = Some(50.0);
    cfg.noise.rrw_deg_h_sqrt_h = Some(200.0);
    // The flicker floor flat from one sample (the default starts at ten): the simulated
    // process is then the IEEE 952 model at every tau the fit sees. With the default the
    // fitted ARW comes out 0.3% low, a bias larger than its interval at this length.
    cfg.bias_instability_model.tau_min_s = Some(0.01);
    let sim = ArraySim::new(&cfg).expect("valid");
    let truth = [0.3 / 60.0, 50.0 / 3600.0, 200.0 / 216_000.0];
    let seeds = 50u64;
    let plan =
        AllanPlan::new(sim.samples() as usize, 100.0, &Taus::Octave, Deviation::Oadev, TauMax::Usable).expect("plan");
    let mut within = [0usize; 3];
    let mut covered = [0usize; 3];
    let mut ratios: Vec<[f64; 3]> = Vec::new();
    let mut readoff_rrw_within = 0;
    let (mut false_q, mut false_r) = (0, 0);
    let mut auto_from_first = 0;
    let mut worst_q = 0.0f64;
    for seed in 0..seeds {
        let y = sim.generate(500 + seed).column(0);
        let curve = plan.compute(&y).expect("finite");
        let fit = NoiseFit::weighted(&curve).expect("fit");
        // The automatic start leaves a curve the model describes alone.
        let auto = NoiseFit::auto(&curve).expect("fit");
        if auto.from_m == 1 {
            auto_from_first += 1;
            assert_eq!(auto, fit);
        }
        let terms = [fit.arw, fit.bias_instability, fit.rrw];
        let tol = [0.05, 0.30, 0.25];
        let mut r = [0.0; 3];
        for k in 0..3 {
            let t = terms[k];
            assert!(!t.upper_bound_only, "seed {seed} term {k} not detected");
            assert!(t.value.is_finite() && t.ci_low <= t.value && t.value <= t.ci_high);
            r[k] = t.value / truth[k];
            if (r[k] - 1.0).abs() < tol[k] {
                within[k] += 1;
            }
            if t.ci_low <= truth[k] && truth[k] <= t.ci_high {
                covered[k] += 1;
            }
        }
        // Nothing else was injected. At a 68% level an absent term still comes out "detected" now
        // and then (a random walk can look like a ramp); count how often, and check Q stays
        // small: its 3 Q^2 / tau^2 (or its bound) below 10% of the ARW term at the shortest tau
        // the fit uses (m = 16, 0.16 s).
        for t in [fit.quantization, fit.rate_ramp] {
            assert!(t.value.is_finite() && t.ci_high.is_finite());
        }
        false_q += usize::from(!fit.quantization.upper_bound_only);
        false_r += usize::from(!fit.rate_ramp.upper_bound_only);
        let tau = 0.16;
        let q_share = 3.0 * fit.quantization.value.powi(2) / (tau * tau) / (truth[0].powi(2) / tau);
        worst_q = worst_q.max(q_share);
        assert!(q_share < 0.10, "seed {seed}: Q {} is {q_share:.3} of ARW at 0.16 s", fit.quantization.value);
        ratios.push(r);
        if read_off(&curve).rrw.is_some_and(|k| (k / truth[2] - 1.0).abs() < 0.25) {
            readoff_rrw_within += 1;
        }
    }
    let names = ["ARW", "B", "RRW"];
    for k in 0..3 {
        let mut v: Vec<f64> = ratios.iter().map(|r| r[k]).collect();
        v.sort_by(f64::total_cmp);
        eprintln!(
            "{}: within tolerance in {}/{seeds} seeds, 68% CI covers the truth in {}/{seeds}; ratio median {:.3}, 5%..95% {:.3}..{:.3}",
            names[k], within[k], covered[k], v[25], v[2], v[47]
        );
    }
    eprintln!("read-off RRW within 25% in {readoff_rrw_within}/{seeds} seeds");
    eprintln!(
        "absent terms reported as detected: Q in {false_q}/{seeds}, R in {false_r}/{seeds} seeds; Q's share of the ARW term at 0.16 s at most {worst_q:.3}"
    );
    assert!(false_q + false_r <= 25, "too many false detections");
    eprintln!("the automatic fit start kept the first tau in {auto_from_first}/{seeds} seeds");
    assert!(auto_from_first >= 45, "auto skipped taus of clean curves in {} seeds", seeds as usize - auto_from_first);
    for k in 0..3 {
        assert!(within[k] >= 45, "{}: only {} of 50 seeds within tolerance", names[k], within[k]);
        // 68% coverage over 50 seeds: 34 +- 3.3; accept 24..=44 (3 sigma).
        assert!(
            (24..=44).contains(&covered[k]),
            "{}: 68% CI covered the truth in {} of 50 seeds",
            names[k],
            covered[k]
        );
    }
}

/// A sensor low-pass (the paper preset: 40 Hz at 150 Hz) shapes the shortest taus; the
/// automatic fit start skips them and lands near the injected terms.
#[test]
fn auto_start_skips_a_low_pass() {
    let sim = ArraySim::new(&gyroarray::sim::presets::paper()).expect("preset");
    let d = sim.generate(1);
    let plan = AllanPlan::new(d.len(), 150.0, &Taus::Octave, Deviation::Oadev, TauMax::Usable).expect("plan");
    for g in 0..4 {
        let curve = plan.compute(&d.column(g)).expect("finite");
        let first = NoiseFit::weighted(&curve).expect("fit");
        let auto = NoiseFit::auto(&curve).expect("fit");
        let (nf, na) = (first.arw.value * 60.0, auto.arw.value * 60.0);
        let (bf, ba) = (first.bias_instability.value * 3600.0, auto.bias_instability.value * 3600.0);
        eprintln!(
            "gyro {g}: from the first tau N {nf:.3} B {bf:.1}; auto (from m = {}) N {na:.3} B {ba:.1}",
            auto.from_m
        );
        assert!(auto.from_m >= 4, "gyro {g}: auto kept m = {}", auto.from_m);
        assert!(first.reduced_chi2 > 10.0 && auto.reduced_chi2 < 3.0);
        assert!((na - 0.70).abs() < (nf - 0.70).abs() && (na / 0.70 - 1.0).abs() < 0.15, "gyro {g}: N {na}");
        assert!((ba / 222.79 - 1.0).abs() < 0.1 && (ba - 222.79).abs() < (bf - 222.79).abs(), "gyro {g}: B {ba}");
    }
}
