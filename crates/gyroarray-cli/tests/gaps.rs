//! Gaps in time and missing values: refused by default with where they are, pooled by Allan
//! analysis with --gaps split / --missing skip (checked against a direct sum), filled with
//! --gaps interpolate, and the filters start again after a gap.

mod common;
use common::{gyroarray, stderr};

/// 100 Hz, `n` rows, `missing` samples dropped before row `at`, and an empty cell in column
/// b at row `hole`.
fn gappy(n: usize, at: usize, missing: usize, hole: usize) -> (String, Vec<f64>) {
    let mut rng = gyroarray::rng::Stream::new(3, 0, 0);
    let mut text = String::from("time_s,a,b\n");
    let mut a = Vec::new();
    for k in 0..n {
        let t = (k + if k >= at { missing } else { 0 }) as f64 * 0.01;
        let (x, y) = (rng.normal(), rng.normal());
        a.push(x);
        let b = if k == hole { String::new() } else { y.to_string() };
        text += &format!("{t:.2},{x},{b}\n");
    }
    (text, a)
}

fn csv_rows(o: &std::process::Output) -> Vec<Vec<String>> {
    String::from_utf8_lossy(&o.stdout).lines().skip(1).map(|l| l.split(',').map(String::from).collect()).collect()
}

#[test]
fn gaps_are_named_split_pooled_or_filled() {
    let (text, a) = gappy(3000, 1800, 7, 400);
    let run = |args: &[&str]| gyroarray(args, Some(text.as_bytes()));
    // Default: the empty cell is an error, then the gap.
    let o = run(&["allan", "-"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("<stdin>:402:"), "{}", stderr(&o));
    let o = run(&["allan", "-", "--missing", "skip"]);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(e.contains("1 gap(s)") && e.contains("about 7 samples missing") && e.contains("before line 1802"), "{e}");
    // Split: Allan variance pooled over the two stretches, term by term.
    let o = run(&["allan", "-", "--missing", "skip", "--gaps", "split", "--format", "csv"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = csv_rows(&o);
    for m in [1usize, 4, 64] {
        let row = rows.iter().find(|r| r[0] == "a" && r[2] == m.to_string()).expect("point");
        let (mut sq, mut n) = (0.0, 0usize);
        for piece in [&a[..1800], &a[1800..]] {
            for k in 0..=piece.len() - 2 * m {
                let d: f64 = piece[k + m..k + 2 * m].iter().sum::<f64>() - piece[k..k + m].iter().sum::<f64>();
                sq += d * d;
                n += 1;
            }
        }
        let want = (sq / (2.0 * (m * m) as f64 * n as f64)).sqrt();
        let got: f64 = row[3].parse().expect("number");
        assert!((got - want).abs() <= 1e-10 * want, "m {m}: {got} vs {want}");
    }
    // Column b has its missing sample left out: it still gives every tau.
    assert_eq!(rows.iter().filter(|r| r[0] == "b").count(), rows.iter().filter(|r| r[0] == "a").count());
    // Interpolate: 7 samples filled in, times continue on the grid.
    let o = run(&["denoise", "-", "--missing", "skip", "--gaps", "interpolate", "--method", "average", "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = csv_rows(&o);
    assert_eq!(rows.len(), 3007);
    assert!((rows[1800][0].parse::<f64>().unwrap() - 18.0).abs() < 1e-9);
    // Split, through a filter: it starts again after the gap, and the times skip it.
    let o = run(&[
        "denoise",
        "-",
        "--missing",
        "skip",
        "--gaps",
        "split",
        "--method",
        "moving-average",
        "--window",
        "4",
        "--weights",
        "equal",
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rows = csv_rows(&o);
    assert_eq!(rows.len(), 3000);
    let t = |k: usize| rows[k][0].parse::<f64>().unwrap();
    assert!((t(1800) - 18.07).abs() < 1e-9 && (t(1799) - 17.99).abs() < 1e-9);
    // The first output after the gap is the first sample after it, averaged with nothing before.
    let v: f64 = rows[1800][1].parse().unwrap();
    let b_after: f64 = text.lines().nth(1801).unwrap().split(',').nth(2).unwrap().parse().unwrap();
    assert!((v - (a[1800] + b_after) / 2.0).abs() < 1e-12, "{v}");
}

/// A logger's own stamps (millis(), jittered, starting at 43.281 s, a row dropped now and
/// then): `--gaps interpolate` keeps every stamp read, as read, and puts the filled samples
/// between them; nothing is re-gridded or rebased.
#[test]
fn interpolation_keeps_every_stamp_as_read() {
    let mut rng = gyroarray::rng::Stream::new(8, 0, 0);
    let mut text = String::from("time_s,gyro_z_dps\n");
    let mut stamps = Vec::new();
    let mut ms: u64 = 43_281;
    for k in 0..20_000 {
        // 10 ms steps jittered by +-1 ms; every 997th row dropped (a 20 ms step), every
        // 4999th two rows (30 ms).
        ms += 10 + (rng.uniform() * 3.0).floor() as u64 - 1;
        if k % 997 == 0 {
            ms += 10;
        }
        if k % 4999 == 0 {
            ms += 20;
        }
        let t = format!("{}.{:03}", ms / 1000, ms % 1000);
        stamps.push(t.parse::<f64>().expect("number"));
        text += &format!("{t},{:.2}\n", 0.05 * rng.normal());
    }
    let o = gyroarray(&["denoise", "-", "--gaps", "interpolate", "--method", "average", "-q"], Some(text.as_bytes()));
    assert!(o.status.success(), "{}", stderr(&o));
    let out: Vec<f64> = csv_rows(&o).iter().map(|r| r[0].parse().expect("number")).collect();
    assert_eq!(out[0], stamps[0], "the first stamp as read, not rebased to 0");
    let mut j = 0;
    for s in &stamps {
        while j < out.len() && out[j] < *s {
            j += 1;
        }
        assert!(j < out.len() && out[j] == *s, "stamp {s} is not in the output (near {:?})", out.get(j));
    }
    assert!(out.len() > stamps.len(), "samples filled in the gaps");
    assert!(out.windows(2).all(|w| w[1] > w[0]), "increasing");
}
