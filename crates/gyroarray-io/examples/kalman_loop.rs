//! Times the array Kalman filter's loop alone on a CSV array and a model file (the data is
//! read before the clock starts), for bench/kalman_peers.sh.
//!
//! `cargo run --release -p gyroarray-io --example kalman_loop -- DATA.csv MODEL.json`

use gyroarray::filter::{ArrayKalman, Denoiser};
use gyroarray_io::{CsvOptions, load_kalman_model, read_csv};
use std::path::Path;
use std::time::Instant;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    let (data, model) = match args.as_slice() {
        [_, d, m] => (Path::new(d), Path::new(m)),
        _ => return Err("usage: kalman_loop DATA.csv MODEL.json".into()),
    };
    let rec = read_csv(std::io::BufReader::new(std::fs::File::open(data)?), data, &CsvOptions::default())?;
    let m = load_kalman_model(model)?;
    let cols = rec.columns();
    let mut out = vec![0.0; rec.len()];
    let mut f = ArrayKalman::new(&m);
    let t = Instant::now();
    f.process_into(&cols, &mut out)?;
    let el = t.elapsed().as_secs_f64();
    println!("{el:.4}");
    std::hint::black_box(&out);
    Ok(())
}
