//! The wavelet transforms and the default denoiser against PyWavelets 1.7.0: golden file
//! from tools/oracles/wavelet_golden.py. Every array is compared by the SHA-256 of its
//! doubles, so a pass means the same bits; db4 at its deepest level is also compared value by
//! value.

use gyroarray::wavelet::{DenoiseConfig, Mode, Plan, Transform, Wavelet, WaveletDenoiser, dwt, idwt, iswt, swt};
use serde_json::Value;
use sha2::{Digest, Sha256};
use std::collections::HashMap;

fn golden() -> Value {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/golden/wavelet_pywt.json");
    serde_json::from_str(&std::fs::read_to_string(path).expect("golden file")).expect("valid JSON")
}

fn numbers(v: &Value) -> Vec<f64> {
    v.as_array().expect("array").iter().map(|x| x.as_f64().expect("number")).collect()
}

/// SHA-256 of the little-endian doubles of the arrays, zeros made +0.0.
fn digest<'a>(arrays: impl IntoIterator<Item = &'a [f64]>) -> String {
    let mut h = Sha256::new();
    for a in arrays {
        for v in a {
            h.update((v + 0.0).to_le_bytes());
        }
    }
    h.finalize().iter().map(|b| format!("{b:02x}")).collect()
}

fn signals(g: &Value) -> HashMap<String, Vec<f64>> {
    g["signals"].as_object().expect("signals").iter().map(|(k, v)| (k.clone(), numbers(v))).collect()
}

#[test]
fn wavedec_waverec_and_denoising_equal_pywavelets_bit_for_bit() {
    let g = golden();
    let signals = signals(&g);
    let cases = g["cases"].as_array().expect("cases");
    assert_eq!(cases.len(), 3087);
    let mut wrong = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for c in cases {
        let name = c["wavelet"].as_str().expect("wavelet");
        let mode: Mode = c["mode"].as_str().expect("mode").parse().expect("known mode");
        let level = c["level"].as_u64().expect("level") as usize;
        let x = &signals[c["signal"].as_str().expect("signal")];
        let w = Wavelet::new(name).expect("known wavelet");
        seen.insert((name, mode));
        let plan = Plan::new(w.clone(), mode, x.len(), Some(level)).expect("plan");
        let want_lens: Vec<usize> =
            c["lengths"].as_array().expect("lengths").iter().map(|v| v.as_u64().expect("len") as usize).collect();
        assert_eq!(plan.coeff_lens(), want_lens, "{name} {mode} n={} level {level}", x.len());
        let coeffs = plan.wavedec(x).expect("wavedec");
        let rec = plan.waverec(&coeffs).expect("waverec");
        let mut cfg = DenoiseConfig::new(w);
        (cfg.mode, cfg.level) = (mode, Some(level));
        let den = WaveletDenoiser::new(&cfg, x.len()).expect("config").denoise(x).expect("finite");
        let checks = [
            ("coeffs", digest(coeffs.iter())),
            ("waverec", digest([rec.as_slice()])),
            ("denoised", digest([den.as_slice()])),
        ];
        for (what, got) in checks {
            if got != c[what].as_str().expect("digest") {
                wrong.push(format!("{name} {mode} n={} level {level}: {what}", x.len()));
            }
        }
    }
    assert_eq!(seen.len(), 57 * 9, "every wavelet and mode");
    assert!(
        wrong.is_empty(),
        "{} of {} arrays differ from PyWavelets:\n{}",
        wrong.len(),
        3 * cases.len(),
        wrong.join("\n")
    );
}

#[test]
fn db4_coefficients_and_output_equal_pywavelets_value_by_value() {
    let g = golden();
    let signals = signals(&g);
    for c in g["full"].as_array().expect("full") {
        let mode: Mode = c["mode"].as_str().expect("mode").parse().expect("known mode");
        let level = c["level"].as_u64().expect("level") as usize;
        let x = &signals[c["signal"].as_str().expect("signal")];
        let w = Wavelet::new("db4").expect("db4");
        let plan = Plan::new(w.clone(), mode, x.len(), Some(level)).expect("plan");
        let coeffs = plan.wavedec(x).expect("wavedec");
        for (k, (got, want)) in coeffs.iter().zip(c["coeffs"].as_array().expect("coeffs")).enumerate() {
            assert_eq!(got, numbers(want).as_slice(), "{mode} n={} array {k}", x.len());
        }
        let mut cfg = DenoiseConfig::new(w);
        (cfg.mode, cfg.level) = (mode, Some(level));
        let den = WaveletDenoiser::new(&cfg, x.len()).expect("config").denoise(x).expect("finite");
        assert_eq!(den, numbers(&c["denoised"]), "{mode} n={}", x.len());
    }
}

#[test]
fn swt_iswt_and_swt_denoising_equal_pywavelets_bit_for_bit() {
    let g = golden();
    let x = &signals(&g)["even"];
    let mut wrong = Vec::new();
    for c in g["swt"].as_array().expect("swt") {
        let name = c["wavelet"].as_str().expect("wavelet");
        let level = c["level"].as_u64().expect("level") as usize;
        let w = Wavelet::new(name).expect("known");
        let coeffs = swt(x, &w, level).expect("swt");
        let flat = coeffs.iter().flat_map(|(a, d)| [a.as_slice(), d.as_slice()]);
        let inv = iswt(&coeffs, &w).expect("iswt");
        // The denoiser's SWT at a level it may use (it refuses levels past dwt_max_level).
        let mut cfg = DenoiseConfig::new(w);
        (cfg.level, cfg.transform) = (Some(level), Transform::Swt);
        let den = WaveletDenoiser::new(&cfg, x.len()).map(|mut d| d.denoise(x).expect("finite"));
        let mut checks = vec![("coeffs", digest(flat)), ("iswt", digest([inv.as_slice()]))];
        if let Ok(den) = &den {
            checks.push(("denoised", digest([den.as_slice()])));
        }
        for (what, got) in checks {
            if got != c[what].as_str().expect("digest") {
                wrong.push(format!("{name} level {level}: {what}"));
            }
        }
    }
    assert!(wrong.is_empty(), "{} differ from PyWavelets:\n{}", wrong.len(), wrong.join("\n"));
}

#[test]
fn short_signals_and_few_coefficients_equal_pywavelets_bit_for_bit() {
    let g = golden();
    let cases = g["short"].as_array().expect("short");
    assert_eq!(cases.len(), 6 * 6 * 9);
    let mut wrong = Vec::new();
    for c in cases {
        let name = c["wavelet"].as_str().expect("wavelet");
        let mode: Mode = c["mode"].as_str().expect("mode").parse().expect("known mode");
        let w = Wavelet::new(name).expect("known");
        let x = numbers(&c["x"]);
        let Some(want) = c["dwt"].as_str() else {
            assert!(dwt(&x, &w, mode).is_err(), "{name} {mode} n={}: PyWavelets refuses", x.len());
            continue;
        };
        let (a, d) = dwt(&x, &w, mode).expect("dwt");
        if digest([a.as_slice(), d.as_slice()]) != want {
            wrong.push(format!("{name} {mode} n={}: dwt", x.len()));
        }
        let rev: Vec<f64> = x.iter().rev().copied().collect();
        let inv = idwt(&x, &rev, &w, mode);
        match (c.get("idwt").and_then(Value::as_str), inv) {
            (Some(want), Ok(y)) if digest([y.as_slice()]) != want => {
                wrong.push(format!("{name} {mode} n={}: idwt", x.len()))
            }
            (Some(_), Ok(_)) | (None, Err(_)) => {}
            (want, got) => wrong.push(format!("{name} {mode} n={}: pywt {want:?}, ours {got:?}", x.len())),
        }
    }
    assert!(wrong.is_empty(), "{} differ from PyWavelets:\n{}", wrong.len(), wrong.join("\n"));
}
