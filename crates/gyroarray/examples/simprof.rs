use gyroarray::sim::{ArraySim, Correlation, SimConfig, presets};
fn time(name: &str, c: &SimConfig) {
    let sim = ArraySim::new(c).unwrap();
    let mut run = sim.run();
    let n = sim.gyro_count();
    let mut r = vec![0.0; 4096 * n];
    let mut t = vec![0.0; 4096];
    let t0 = std::time::Instant::now();
    let mut s = 0.0;
    loop {
        let k = run.fill(&mut r, &mut t);
        if k == 0 {
            break;
        }
        s += r[0];
    }
    let e = t0.elapsed().as_secs_f64();
    println!(
        "{name:30} {:6.1} M gyro samples/s  ({:.1} ns) {s}",
        (sim.samples() as f64 * n as f64) / e / 1e6,
        e * 1e9 / (sim.samples() as f64 * n as f64)
    );
}
fn main() {
    let mut c = presets::paper();
    c.rate_hz = Some(1000.0);
    c.samples = Some(5_000_000);
    c.noise.quantization_deg = Some(1e-4);
    c.noise.rate_ramp_deg_h2 = Some(10.0);
    c.sensor.turn_on_bias_std_dps = Some(1.0);
    c.correlation.bias_instability = Some(Correlation::Uniform(-0.2));
    c.bias_instability_model.tau_min_s = Some(0.01);
    c.bias_instability_model.tau_max_s = Some(3600.0);
    time("all", &c);
    let mut d = SimConfig::default();
    d.rate_hz = Some(1000.0);
    d.samples = Some(5_000_000);
    d.gyros = Some(4);
    time("nothing", &d);
    d.noise.arw_deg_sqrt_h = Some(0.3);
    time("arw", &d);
    d.correlation.arw = Some(Correlation::Uniform(0.1));
    time("arw corr", &d);
    d.noise.rrw_deg_h_sqrt_h = Some(10.0);
    time("+rrw", &d);
    d.noise.bias_instability_deg_h = Some(10.0);
    d.bias_instability_model = c.bias_instability_model;
    time("+bi", &d);
    d.noise.quantization_deg = Some(1e-4);
    time("+q", &d);
    d.sensor = c.sensor;
    time("+sensor", &d);
    d.correlation.rrw = Some(Correlation::Uniform(0.1));
    time("+rrw corr", &d);
    d.correlation.bias_instability = Some(Correlation::Uniform(-0.2));
    time("+bi corr", &d);
    d.noise.rate_ramp_deg_h2 = Some(10.0);
    time("+ramp", &d);
}
