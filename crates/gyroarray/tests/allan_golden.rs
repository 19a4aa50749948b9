//! Allan-family deviations against allantools (golden file from tools/oracles/allan_golden.py)
//! and against naive transcriptions of the NIST SP 1065 formulas on fresh random data.

use gyroarray::allan::{AllanPlan, Deviation, TauMax, Taus};
use gyroarray::rng::Stream;
use serde_json::Value;

fn golden() -> Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/golden/allan_allantools.json");
    serde_json::from_str(&std::fs::read_to_string(path).expect("golden file")).expect("valid JSON")
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(|x| x.as_f64().expect("number")).collect()
}

fn ints(v: &Value) -> Vec<usize> {
    v.as_array().expect("array").iter().map(|x| x.as_u64().expect("integer") as usize).collect()
}

#[test]
fn agrees_with_allantools() {
    let g = golden();
    let mut checked = 0;
    let mut cis = 0;
    let mut worst = 0.0f64;
    for set in g["datasets"].as_array().expect("datasets") {
        let name = set["name"].as_str().expect("name");
        let rate = set["rate_hz"].as_f64().expect("rate");
        let data = floats(&set["data"]);
        for (dev_name, res) in set["results"].as_object().expect("results") {
            let dev = Deviation::from_name(dev_name).expect("known deviation");
            let ms = ints(&res["m"]);
            let plan = AllanPlan::new(data.len(), rate, &Taus::Factors(ms.clone()), dev, TauMax::Full)
                .unwrap_or_else(|e| panic!("{name} {dev_name}: {e}"));
            let curve = plan.compute(&data).expect("finite data");
            let want = floats(&res["dev"]);
            let want_n = ints(&res["n"]);
            let opt = |key: &str| -> Vec<Option<f64>> {
                res[key].as_array().expect("array").iter().map(Value::as_f64).collect()
            };
            let (alpha, edf, lo, hi) = (opt("alpha"), opt("edf"), opt("ci_low"), opt("ci_high"));
            for (k, p) in curve.points.iter().enumerate() {
                let Some(a) = alpha[k] else { continue };
                assert_eq!(p.alpha, a as i32, "{name} {dev_name} m={}: noise type", p.m);
                assert!(p.alpha_identified);
                let Some(e) = edf[k] else { continue };
                assert!((p.edf / e - 1.0).abs() < 1e-9, "{name} {dev_name} m={}: edf {} vs {e}", p.m, p.edf);
                let (l, h) = (lo[k].expect("ci"), hi[k].expect("ci"));
                assert!((p.ci_low / l - 1.0).abs() < 1e-6, "{name} {dev_name} m={}: ci_low {} vs {l}", p.m, p.ci_low);
                assert!(
                    (p.ci_high / h - 1.0).abs() < 1e-6,
                    "{name} {dev_name} m={}: ci_high {} vs {h}",
                    p.m,
                    p.ci_high
                );
                cis += 1;
            }
            assert_eq!(curve.points.len(), want.len(), "{name} {dev_name}");
            for ((p, w), wn) in curve.points.iter().zip(&want).zip(&want_n) {
                let rel = (p.dev - w).abs() / w.abs();
                worst = worst.max(rel);
                assert!(rel < 1e-10, "{name} {dev_name} m={}: {} vs allantools {w} (rel {rel:e})", p.m, p.dev);
                assert_eq!(p.n, *wn, "{name} {dev_name} m={}: terms", p.m);
                assert_eq!(p.tau_s, p.m as f64 / rate);
                checked += 1;
            }
            // allantools stops where fewer than two terms remain; so does the full range.
            let full = AllanPlan::new(data.len(), rate, &Taus::All, dev, TauMax::Full).expect("plan");
            assert_eq!(*full.factors().last().expect("some"), dev.max_m(data.len()));
            assert!(dev.terms(data.len(), dev.max_m(data.len())) >= 2);
            assert!(dev.terms(data.len(), dev.max_m(data.len()) + 1) < 2);
        }
    }
    eprintln!(
        "{checked} points agree with allantools (worst relative difference {worst:e}); {cis} noise types, edfs and intervals"
    );
    assert!(checked > 500);
    assert!(cis > 300);
}

#[test]
fn edf_agrees_with_allantools_on_a_grid() {
    let g = golden();
    let grid = g["edf_grid"].as_array().expect("grid");
    for c in grid {
        let (alpha, d, m, n) = (
            c["alpha"].as_i64().expect("alpha") as i32,
            c["d"].as_u64().expect("d") as u32,
            c["m"].as_f64().expect("m"),
            c["n"].as_u64().expect("n") as usize,
        );
        let (ov, md) = (c["overlapping"].as_bool().expect("bool"), c["modified"].as_bool().expect("bool"));
        let want = c["edf"].as_f64().expect("edf");
        let got = gyroarray::allan::edf_greenhall(alpha, d, m, n, ov, md);
        assert!((got / want - 1.0).abs() < 1e-9, "alpha {alpha} d {d} m {m} n {n} ov {ov} mod {md}: {got} vs {want}");
    }
    assert!(grid.len() > 800);
}

/// sigma^2 straight from the definitions, on the phase x_k = tau0 sum_(i<k) (y_i - mean).
fn naive(y: &[f64], rate: f64, m: usize, dev: Deviation) -> Option<f64> {
    let tau0 = 1.0 / rate;
    let mean = y.iter().sum::<f64>() / y.len() as f64;
    let mut x = vec![0.0];
    for v in y {
        x.push(x.last().unwrap() + (v - mean) * tau0);
    }
    let np = x.len();
    let tau = m as f64 * tau0;
    let d2 = |k: usize| x[k + 2 * m] - 2.0 * x[k + m] + x[k];
    let (sum, n, norm): (f64, usize, f64) = match dev {
        Deviation::Oadev => {
            let n = np.checked_sub(2 * m)?;
            ((0..n).map(|k| d2(k).powi(2)).sum(), n, 2.0 * tau * tau)
        }
        Deviation::Adev => {
            let ks: Vec<usize> = (0..).map(|j| j * m).take_while(|k| k + 2 * m < np).collect();
            (ks.iter().map(|&k| d2(k).powi(2)).sum(), ks.len(), 2.0 * tau * tau)
        }
        Deviation::Mdev => {
            let n = (np + 1).checked_sub(3 * m)?;
            let s = (0..n).map(|j| (j..j + m).map(d2).sum::<f64>().powi(2)).sum();
            (s, n, 2.0 * tau * tau * (m * m) as f64)
        }
        Deviation::Ohdev => {
            let n = np.checked_sub(3 * m)?;
            let d3 = |k: usize| x[k + 3 * m] - 3.0 * x[k + 2 * m] + 3.0 * x[k + m] - x[k];
            ((0..n).map(|k| d3(k).powi(2)).sum(), n, 6.0 * tau * tau)
        }
    };
    (n >= 2).then(|| (sum / (norm * n as f64)).sqrt())
}

#[test]
fn agrees_with_the_definitions_on_fresh_data() {
    for seed in 0..6u64 {
        let mut s = Stream::new(seed, 9, 0);
        let len = 200 + (s.uniform() * 800.0) as usize;
        let rate = [1.0, 100.0, 150.0, 1000.0][seed as usize % 4];
        // A mix of white noise, a random walk and an offset, like a gyro.
        let mut walk = 0.0;
        let y: Vec<f64> = (0..len)
            .map(|_| {
                walk += 0.05 * s.normal();
                3.0 + s.normal() + walk
            })
            .collect();
        for dev in [Deviation::Oadev, Deviation::Adev, Deviation::Mdev, Deviation::Ohdev] {
            let plan = AllanPlan::new(len, rate, &Taus::All, dev, TauMax::Full).expect("plan");
            let curve = plan.compute(&y).expect("finite");
            for p in &curve.points {
                let want = naive(&y, rate, p.m, dev).expect("defined where planned");
                let rel = (p.dev - want).abs() / want;
                assert!(rel < 1e-9, "seed {seed} {} m={}: {} vs {want}", dev.name(), p.m, p.dev);
            }
            assert!(naive(&y, rate, dev.max_m(len) + 1, dev).is_none(), "{} max_m", dev.name());
        }
    }
}

#[test]
fn grids_and_errors() {
    let f = |t: Taus, len: usize, max: TauMax| t.factors(len, 100.0, Deviation::Oadev, max).expect("grid");
    assert_eq!(f(Taus::Octave, 1000, TauMax::Full), vec![1, 2, 4, 8, 16, 32, 64, 128, 256]);
    assert_eq!(f(Taus::Octave, 1000, TauMax::Usable), vec![1, 2, 4, 8, 16, 32, 64, 128]);
    assert_eq!(f(Taus::Decade, 1000, TauMax::Full), vec![1, 2, 4, 10, 20, 40, 100, 200, 400]);
    let pd = f(Taus::PerDecade(10), 100_000, TauMax::Usable);
    assert_eq!(&pd[..12], &[1, 2, 3, 4, 5, 6, 8, 10, 13, 16, 20, 25]);
    assert!(pd.windows(2).all(|w| w[0] < w[1]));
    assert_eq!(f(Taus::Seconds(vec![0.5, 0.01, 0.5]), 1000, TauMax::Full), vec![1, 50]);
    assert_eq!(f(Taus::Octave, 1000, TauMax::Seconds(0.5)), vec![1, 2, 4, 8, 16, 32]);
    let e = Taus::Seconds(vec![0.001]).factors(1000, 100.0, Deviation::Oadev, TauMax::Full).unwrap_err();
    assert!(e.to_string().contains("below one sample"), "{e}");
    let e = Taus::Seconds(vec![9.0]).factors(1000, 100.0, Deviation::Oadev, TauMax::Full).unwrap_err();
    assert!(e.to_string().contains("needs more data"), "{e}");
    let e = AllanPlan::new(2, 1.0, &Taus::Octave, Deviation::Oadev, TauMax::Full).unwrap_err();
    assert!(e.to_string().contains("no oadev point"), "{e}");
    let e = AllanPlan::new(100, 0.0, &Taus::Octave, Deviation::Oadev, TauMax::Full).unwrap_err();
    assert_eq!(e.field(), "rate_hz");
    let plan = AllanPlan::new(4, 1.0, &Taus::Octave, Deviation::Oadev, TauMax::Full).expect("plan");
    assert!(plan.compute(&[1.0, f64::NAN, 0.0, 1.0]).unwrap_err().to_string().contains("sample 1"));
    assert!(plan.compute(&[1.0]).is_err());
}

#[test]
fn many_channels_match_one_by_one() {
    let mut s = Stream::new(3, 0, 0);
    let chans: Vec<Vec<f64>> = (0..3).map(|_| (0..5000).map(|_| s.normal()).collect()).collect();
    let plan = AllanPlan::new(5000, 50.0, &Taus::PerDecade(5), Deviation::Oadev, TauMax::Usable).expect("plan");
    let refs: Vec<&[f64]> = chans.iter().map(Vec::as_slice).collect();
    let many = plan.compute_many(&refs).expect("finite");
    for (c, y) in chans.iter().enumerate() {
        assert_eq!(many[c], plan.compute(y).expect("finite"));
    }
}

/// NIST SP 1065 section 12: the 1000-point test set (frequency data n_i / (2^31 - 1) from
/// n_(i+1) = 16807 n_i mod (2^31 - 1), n_0 = 1 234 567 890) and the 9-point NBS set, with the
/// published Stable32 values (seven significant figures).
#[test]
fn nist_sp1065_test_sets() {
    let mut n: u64 = 1_234_567_890;
    let y: Vec<f64> = (0..1000)
        .map(|_| {
            let v = n as f64 / 2_147_483_647.0;
            n = (16807 * n) % 2_147_483_647;
            v
        })
        .collect();
    let table: [(Deviation, [f64; 3]); 4] = [
        (Deviation::Adev, [2.922319e-01, 9.965736e-02, 3.897804e-02]),
        (Deviation::Oadev, [2.922319e-01, 9.159953e-02, 3.241343e-02]),
        (Deviation::Mdev, [2.922319e-01, 6.172376e-02, 2.170921e-02]),
        (Deviation::Ohdev, [2.943883e-01, 9.581083e-02, 3.237638e-02]),
    ];
    for (dev, want) in table {
        let plan = AllanPlan::new(1000, 1.0, &Taus::Factors(vec![1, 10, 100]), dev, TauMax::Full).expect("plan");
        let c = plan.compute(&y).expect("finite");
        for (p, w) in c.points.iter().zip(want) {
            let rel = (p.dev - w).abs() / w;
            assert!(rel < 6e-7, "{} tau {}: {} vs NIST {w}", dev.name(), p.tau_s, p.dev);
        }
    }
    let nbs9 = [892.0, 809.0, 823.0, 798.0, 671.0, 644.0, 883.0, 903.0, 677.0];
    let table9: [(Deviation, &[f64]); 4] = [
        (Deviation::Adev, &[91.22945, 115.8082]),
        (Deviation::Oadev, &[91.22945, 85.95287]),
        (Deviation::Mdev, &[91.22945, 74.78849]),
        (Deviation::Ohdev, &[70.80607]),
    ];
    for (dev, want) in table9 {
        let ms: Vec<usize> = (1..=want.len()).collect();
        let plan = AllanPlan::new(9, 1.0, &Taus::Factors(ms), dev, TauMax::Full).expect("plan");
        let c = plan.compute(&nbs9).expect("finite");
        for (p, w) in c.points.iter().zip(want) {
            assert!((p.dev - w).abs() / w < 6e-7, "NBS9 {} tau {}: {} vs {w}", dev.name(), p.tau_s, p.dev);
        }
    }
}

/// The streaming accumulator gives the batch path's numbers, on data far from zero mean.
#[test]
fn streaming_equals_batch() {
    use gyroarray::allan::StreamingOadev;
    for seed in 0..3u64 {
        let mut s = Stream::new(seed, 11, 0);
        let len = 150_000 + seed as usize * 12_345;
        let mut walk = 0.0;
        let y: Vec<f64> = (0..len)
            .map(|_| {
                walk += 1e-4 * s.normal();
                250.0 + 0.05 * s.normal() + walk
            })
            .collect();
        let mut st = StreamingOadev::new(1 << 12).expect("valid");
        for &v in &y {
            st.push(v);
        }
        let sc = st.curve(100.0).expect("points");
        let ms: Vec<usize> = sc.points.iter().map(|p| p.m).collect();
        let plan = AllanPlan::new(len, 100.0, &Taus::Factors(ms), Deviation::Oadev, TauMax::Full).expect("plan");
        let bc = plan.compute(&y).expect("finite");
        assert_eq!(sc.points.len(), 13);
        for (a, b) in sc.points.iter().zip(&bc.points) {
            assert_eq!((a.m, a.n, a.alpha, a.alpha_identified), (b.m, b.n, b.alpha, b.alpha_identified));
            let rel = |x: f64, y: f64| (x - y).abs() / y.abs();
            assert!(rel(a.dev, b.dev) < 1e-9, "m {}: {} vs {}", a.m, a.dev, b.dev);
            assert!(rel(a.edf, b.edf) < 1e-12 && rel(a.ci_low, b.ci_low) < 1e-9 && rel(a.ci_high, b.ci_high) < 1e-9);
        }
    }
}

/// The allantools-shaped deviations (`allan::allantools`, what the Python package's
/// `gyroarray.oadev` and siblings return) equal allantools on its own golden outputs: the same
/// taus, the same n, the deviations to 1e-10.
#[test]
fn allantools_conventions_agree_with_allantools() {
    use gyroarray::allan::allantools::{DataType, TauSpec, deviation};
    let g = golden();
    let mut checked = 0;
    for set in g["datasets"].as_array().expect("datasets") {
        let rate = set["rate_hz"].as_f64().expect("rate");
        let data = floats(&set["data"]);
        for (dev_name, res) in set["results"].as_object().expect("results") {
            let dev = Deviation::from_name(dev_name).expect("known deviation");
            let ms = ints(&res["m"]);
            let taus = TauSpec::Seconds(ms.iter().map(|&m| m as f64 / rate).collect());
            let p = deviation(dev, &data, rate, DataType::Freq, &taus).expect("points");
            let (want, want_n) = (floats(&res["dev"]), ints(&res["n"]));
            // allantools drops the points of one term or none; the golden file keeps what it returned.
            assert_eq!(p.devs.len(), want.len(), "{dev_name}");
            for k in 0..want.len() {
                assert_eq!(p.taus[k], ms[k] as f64 / rate);
                assert_eq!(p.ns[k], want_n[k] as f64, "{dev_name} m={}", ms[k]);
                assert!((p.devs[k] - want[k]).abs() <= 1e-10 * want[k].abs(), "{dev_name} m={}", ms[k]);
                assert_eq!(p.errs[k], p.devs[k] / p.ns[k].sqrt());
                checked += 1;
            }
        }
    }
    assert!(checked > 500, "{checked}");
}
