//! gyroarray's Welch spectrum against scipy.signal.welch (tools/oracles/welch_golden.py):
//! the same frequencies, and densities equal to 1e-12 relative (of the largest bin), on white
//! noise with a mean, a low-passed signal with a floor, a random walk and a sine in noise,
//! with whole and partial last segments.

use gyroarray::spectrum::welch;
use serde_json::Value;

#[test]
fn welch_equals_scipy() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/golden/welch_scipy.json");
    let g: Value = serde_json::from_str(&std::fs::read_to_string(path).expect("golden file")).expect("JSON");
    let floats =
        |v: &Value| -> Vec<f64> { v.as_array().expect("array").iter().map(|x| x.as_f64().expect("number")).collect() };
    let cases = g["cases"].as_array().expect("cases");
    assert_eq!(cases.len(), 6);
    for c in cases {
        let kind = c["kind"].as_str().expect("kind");
        let (rate, seg) = (c["rate_hz"].as_f64().expect("rate"), c["segment"].as_u64().expect("segment") as usize);
        let x = floats(&c["x"]);
        let sp = welch(&x, rate, seg).expect("a spectrum");
        let (f, p) = (floats(&c["freqs_hz"]), floats(&c["psd"]));
        assert_eq!(sp.freqs_hz.len(), f.len(), "{kind}");
        let top = p.iter().fold(0.0f64, |a, b| a.max(*b));
        for k in 0..f.len() {
            assert!((sp.freqs_hz[k] - f[k]).abs() <= 1e-12 * f[f.len() - 1], "{kind}: f[{k}]");
            assert!((sp.psd[k] - p[k]).abs() <= 1e-12 * top, "{kind}: psd[{k}] {} vs {}", sp.psd[k], p[k]);
        }
    }
}
