//! Kalibr's four noise entries of one IMU log (gyroscope and accelerometer noise densities and
//! random walks) against allantools' Allan deviation of the same samples
//! (`tests/golden/kalibr_allantools.json`, made by `tools/oracles/kalibr_golden.py`): the
//! noise density is the deviation at tau = 1 s, the random walk the +1/2 line at tau = 3 s.
//! The samples are made here by the script's generator, bit for bit (checked on the first and
//! last of each channel); the analysis is the one `gyroarray allan --kalibr` runs (the
//! octave grid, the automatic IEEE 952 fit, the largest over the axes).

use gyroarray::allan::{AllanPlan, Deviation, TauMax, Taus};
use gyroarray_io::{ChannelAnalysis, KalibrImu, Quantity, kalibr_imu_yaml};
use serde_json::Value;

fn golden() -> Value {
    let path = format!("{}/../../tests/golden/kalibr_allantools.json", env!("CARGO_MANIFEST_DIR"));
    serde_json::from_str(&std::fs::read_to_string(path).expect("golden file")).expect("JSON")
}

/// The script's generator: splitmix64, twelve 53-bit uniforms summed in order less 6.
struct SplitMix(u64);

impl SplitMix {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }

    fn normals(&mut self, n: usize) -> Vec<f64> {
        (0..n)
            .map(|_| {
                let mut acc = 0.0;
                for _ in 0..12 {
                    acc += (self.next() >> 11) as f64 * 2f64.powi(-53);
                }
                acc - 6.0
            })
            .collect()
    }
}

fn channel(rng: &mut SplitMix, n: usize, rate: f64, white: f64, walk: f64, offset: f64) -> Vec<f64> {
    let w1 = rng.normals(n);
    let w2 = rng.normals(n);
    let (a, b) = (white * rate.sqrt(), walk / rate.sqrt());
    let mut bias = 0.0;
    w1.iter()
        .zip(&w2)
        .map(|(x, y)| {
            bias += b * y;
            a * x + bias + offset
        })
        .collect()
}

#[test]
fn kalibr_entries_match_allantools_within_five_percent() {
    let g = golden();
    let rate = g["rate_hz"].as_f64().unwrap();
    let n = g["samples"].as_u64().unwrap() as usize;
    let mut rng = SplitMix(g["seed"].as_u64().unwrap());
    let mut analyses = Vec::new();
    for c in g["channels"].as_array().unwrap() {
        let name = c["name"].as_str().unwrap();
        let f = |k: &str| c[k].as_f64().unwrap();
        let y = channel(&mut rng, n, rate, f("white"), f("walk"), f("offset"));
        assert_eq!((y[0], y[n - 1]), (f("first"), f("last")), "{name}: the generator differs from the script's");
        // The reader's units: a gyro's rad/s become deg/s, an accelerometer stays in m/s^2.
        let quantity = Quantity::of(name);
        let y: Vec<f64> = match quantity {
            Quantity::AngularRate => y.iter().map(|v| v.to_degrees()).collect(),
            Quantity::Acceleration => y,
        };
        let plan = AllanPlan::new(n, rate, &Taus::Octave, Deviation::Oadev, TauMax::Usable).expect("plan");
        let a = ChannelAnalysis::new(name, plan.compute(&y).expect("curve"), None, rate);
        assert_eq!(a.quantity, quantity);
        let fit = a.fit.as_ref().expect("fit");
        let (density, walk) = gyroarray_io::kalibr_entries(quantity, fit);
        let (d_ref, w_ref) = (f("noise_density"), f("random_walk"));
        assert!((density / d_ref - 1.0).abs() < 0.05, "{name}: noise density {density:e} against {d_ref:e}");
        assert!((walk / w_ref - 1.0).abs() < 0.05, "{name}: random walk {walk:e} against {w_ref:e}");
        analyses.push(a);
    }
    // The file: all four entries, each the largest over its axes.
    let fits = |q: Quantity| -> Vec<(&str, &gyroarray::allan::NoiseFit)> {
        analyses.iter().filter(|a| a.quantity == q).map(|a| (a.name.as_str(), a.fit.as_ref().unwrap())).collect()
    };
    let (gyros, acc) = (fits(Quantity::AngularRate), fits(Quantity::Acceleration));
    let yaml = kalibr_imu_yaml(&KalibrImu {
        made_by: "test",
        rate_hz: rate,
        gyros: &gyros,
        accelerometers: &acc,
        topic: Some("/imu0"),
    });
    let entry = |key: &str| -> f64 {
        let line = yaml.lines().find(|l| l.starts_with(&format!("{key}: "))).unwrap_or_else(|| panic!("{key}: {yaml}"));
        line[key.len() + 2..].parse().expect("number")
    };
    let largest = |names: &[&str], key: &str| {
        g["channels"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|c| names.contains(&c["name"].as_str().unwrap()))
            .map(|c| c[key].as_f64().unwrap())
            .fold(0.0, f64::max)
    };
    for (key, names, golden_key) in [
        ("gyroscope_noise_density", ["gx", "gy", "gz"], "noise_density"),
        ("gyroscope_random_walk", ["gx", "gy", "gz"], "random_walk"),
        ("accelerometer_noise_density", ["ax", "ay", "az"], "noise_density"),
        ("accelerometer_random_walk", ["ax", "ay", "az"], "random_walk"),
    ] {
        let (v, r) = (entry(key), largest(&names, golden_key));
        assert!((v / r - 1.0).abs() < 0.05, "{key}: {v:e} against {r:e}");
    }
    assert_eq!(entry("update_rate"), rate);
    assert!(yaml.contains("rostopic: /imu0\n"), "{yaml}");
}
