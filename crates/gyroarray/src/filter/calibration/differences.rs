//! Calibrating an array from a recording in motion: a drone's or a vehicle's log often has no
//! still part, but the gyros of one array read one rotation, and it cancels in their
//! differences.
//!
//! With readings y_i = s_i w + b_i + n_i (a common rate w, each gyro's scale s_i, bias b_i and
//! noise n_i):
//!
//! 1. **Scales.** Each gyro's scale relative to the array: its least-squares slope on a
//!    reference r, <y_i - mean y_i, r - mean r> / <r - mean r, r - mean r>, over the slopes'
//!    mean (so that the scales' mean is 1: the array's own scale is what no difference shows).
//!    The reference is the gyros' median at each sample (their mean for N = 2), which a gyro
//!    mounted the other way round or about another axis does not turn: such a gyro's slope is
//!    near -1 or 0, and it is refused, named. Its one-sigma error is sqrt(<e_i, e_i> / <m - mean m, m - mean
//!    m>) for the residual e_i below: 1e-5 for a minute of 100 deg/s motion at 0.1 deg/s
//!    noise. A scale error left in would leave (s_i - 1) w of the motion in the differences: 1%
//!    of 100 deg/s is 1 deg/s, twenty times a MEMS gyro's noise per sample.
//! 2. **Differences.** e_i = y_i / s_i - mean_j (y_j / s_j) = n_i - mean_j n_j (the biases
//!    stay, as constants and drifts, which the Allan variance sees as what they are). The motion
//!    is gone: their Allan curves are tested as a gyro's at rest, and a rise says the gyros do
//!    not read one rotation (axes not aligned, samples not simultaneous).
//! 3. **Each gyro's noise from the differences' (unmixing).** Any second-order statistic
//!    (an Allan variance at one tau, a spectral density at one frequency) of independent noises
//!    a_i gives, for the differences, d_i = a_i (1 - 2/N) + S/N^2 with S = sum a_i. Summed,
//!    sum d_i = S (1 - 1/N), so S = sum d_i / (1 - 1/N) and a_i = (d_i - S/N^2) / (1 - 2/N).
//!    With N = 2 the two differences are one, e_1 = -e_2 = (n_1 - n_2)/2, and only the sum
//!    a_1 + a_2 = 4 d is seen: each gyro is given half of it, a_i = 2 d. Each gyro's Allan
//!    curve is unmixed so, point by point, its interval's relative width that of the
//!    differences' times d_i / ((1 - 2/N) a_i) (the error of d_i through the unmixing; the
//!    error of S, an average over N, is left out), and so are the noise spectrum's bands and levels. Then the
//!    calibration goes on as at rest: each gyro's IEEE 952 fit, R, the bias random walk, the
//!    sensor's corner (the differences have the gyros' low-pass: the noise goes through it).
//! 4. **What cannot be seen.** Noise common to every gyro (the board's vibration read by all,
//!    a shared supply or clock) cancels in the differences and is not in the model: the fusion
//!    cannot average it down either. Correlations between the gyros' noises are not
//!    identifiable from the differences with the gyros' own levels, and are taken as none.
//! 5. **What the differences hold beyond noise.** Misalignment, unequal delays or low-passes,
//!    and vibration where each gyro sits leave parts of the motion in the differences, and
//!    they grow with it. The test: the mean squared difference, sum_i (e_i(k) - mean e_i)^2, over
//!    the quarter of the samples where the motion is largest, against the
//!    quarter where it is smallest, with the motion measured by the array's rate |m - mean m|
//!    and by its change |m(k) - m(k-1)|; the larger ratio is the report's `leak`. Noise gives
//!    1 (its quarter means have a relative error of about 4 / sqrt(samples) for white noise, 0.05
//!    on 6,000 samples; a bias drift adds to both quarters alike and only lowers the ratio);
//!    above [`LEAK_RATIO`] the model's noise holds motion and is an upper bound on the gyros'.

use super::{Calibration, Method, Moves, check_at_rest};
use crate::ConfigError;
use crate::allan::{AllanCovariance, AllanPlan, Curve, Deviation, TauMax, Taus};
use crate::spectrum::{LowPassFit, estimate_lowpass};

/// Above this ratio of the differences' change in the busiest quarter of the motion to the
/// quietest (see the module docs), the differences hold more than the gyros' noise.
pub const LEAK_RATIO: f64 = 1.5;

/// What a calibration from the differences found besides the noise model.
#[derive(Debug, Clone, PartialEq)]
#[non_exhaustive]
pub struct Report {
    /// Each gyro's scale factor's one-sigma error (the scales are the calibration's `scale`).
    pub scale_sigma: Vec<f64>,
    /// The differences' mean squared change where the motion is largest over where it is
    /// smallest (1 for noise; see [`LEAK_RATIO`]).
    pub leak: f64,
    /// The array mean's standard deviation over the record, deg/s: how much it moved.
    pub motion_std_dps: f64,
    /// What showed that the recording moves (empty where the differences were asked for).
    pub moves: String,
}

/// Unmixes one statistic of the differences, `d` (one per gyro), into each gyro's (see the
/// module docs); values are not clipped.
fn unmix(d: &[f64]) -> Vec<f64> {
    let n = d.len();
    if n == 2 {
        let v = d[0] + d[1];
        return vec![v, v];
    }
    let nf = n as f64;
    let s = d.iter().sum::<f64>() / (1.0 - 1.0 / nf);
    d.iter().map(|di| (di - s / (nf * nf)) / (1.0 - 2.0 / nf)).collect()
}

/// Each gyro's noise curves and spectrum from the differences' (the curves point by point,
/// where the unmixed variance is positive).
fn unmix_covariance(cov: &AllanCovariance) -> AllanCovariance {
    let n = cov.channels;
    let taus = cov.taus.len();
    let per_tau: Vec<Vec<f64>> =
        (0..taus).map(|t| unmix(&(0..n).map(|i| cov.matrices[t][i * n + i]).collect::<Vec<_>>())).collect();
    let matrices = per_tau
        .iter()
        .map(|a| (0..n * n).map(|k| if k / n == k % n { a[k / n].max(0.0) } else { 0.0 }).collect())
        .collect();
    let curves = (0..n)
        .map(|i| {
            let c = &cov.curves[i];
            let points = c
                .points
                .iter()
                .filter_map(|p| {
                    let t = cov.taus.iter().position(|&x| (x - p.tau_s).abs() <= 1e-9 * x)?;
                    let a = per_tau[t][i];
                    (a > 0.0 && p.dev > 0.0).then(|| {
                        // The interval's relative width grows by d_i / ((1 - 2/N) a_i): the
                        // error of d_i, divided by (1 - 2/N) (S's error averages over N).
                        let d = p.dev * p.dev;
                        let widen = if n == 2 { 1.0 } else { (d / ((1.0 - 2.0 / n as f64) * a)).max(1.0) };
                        let dev = a.sqrt();
                        let (lo, hi) = (p.ci_low / p.dev, p.ci_high / p.dev);
                        crate::allan::Point {
                            dev,
                            ci_low: dev * (1.0 - widen * (1.0 - lo)).max(0.0),
                            ci_high: dev * (1.0 + widen * (hi - 1.0)),
                            ..*p
                        }
                    })
                })
                .collect();
            Curve { points, ..c.clone() }
        })
        .collect();
    AllanCovariance { channels: n, taus: cov.taus.clone(), matrices, curves }
}

/// The differences' spectrum unmixed into each gyro's: the fitted levels (linear in the
/// spectrum, so unmixed exactly), and each band of a gyro's measured spectrum scaled by its
/// unmixed model over its differences' model at the band's frequency (the bands of different
/// gyros need not meet: lines are taken out of each on its own). N = 2: one spectrum of the
/// one difference, given to both.
fn unmix_spectrum(mut fit: LowPassFit, n: usize) -> LowPassFit {
    if fit.spectra.len() == 1 && n == 2 {
        fit.spectra.push(fit.spectra[0].clone());
        if let Some(l) = fit.levels.first().copied() {
            fit.levels.push(l);
        }
    }
    if fit.levels.len() != n || fit.spectra.len() != n {
        return fit;
    }
    let before: Vec<Vec<f64>> =
        fit.spectra.iter().enumerate().map(|(i, s)| s.freqs_hz.iter().map(|&f| fit.model(i, f)).collect()).collect();
    for k in 0..fit.levels[0].len() {
        let a = unmix(&fit.levels.iter().map(|l| l[k]).collect::<Vec<_>>());
        for (l, v) in fit.levels.iter_mut().zip(a) {
            l[k] = v.max(0.0);
        }
    }
    for (i, before) in before.iter().enumerate() {
        let after: Vec<f64> = fit.spectra[i].freqs_hz.iter().map(|&f| fit.model(i, f)).collect();
        for ((p, d), a) in fit.spectra[i].psd.iter_mut().zip(before).zip(after) {
            *p = if *d > 0.0 { *p * a / d } else { 0.0 };
        }
    }
    fit
}

/// The ratio of the mean of `power` over the quarter of the samples where `activity` is
/// largest to its mean over the quarter where it is smallest (1 where either is empty or 0).
fn quarter_ratio(activity: &[f64], power: &[f64]) -> f64 {
    let len = activity.len();
    if len < 8 {
        return 1.0;
    }
    let mut sorted = activity.to_vec();
    let q = len / 4;
    let (_, lo, _) = sorted.select_nth_unstable_by(q, f64::total_cmp);
    let lo = *lo;
    let (_, hi, _) = sorted.select_nth_unstable_by(len - 1 - q, f64::total_cmp);
    let hi = *hi;
    let (mut sl, mut nl, mut sh, mut nh) = (0.0, 0usize, 0.0, 0usize);
    for (a, p) in activity.iter().zip(power) {
        if *a <= lo {
            sl += p;
            nl += 1;
        }
        if *a >= hi {
            sh += p;
            nh += 1;
        }
    }
    if nl == 0 || nh == 0 || sl <= 0.0 { 1.0 } else { (sh / nh as f64) / (sl / nl as f64) }
}

/// Whether an array's recording moves, seen from the differences between its gyros (2 or
/// more): the array mean's Allan variance at some tau up to
/// [`crate::metrics::AT_REST_TAU_MAX_S`], at its one-sigma low end, above
/// [`crate::metrics::RISE_FACTOR`]^2 times the largest that the gyros' noise can give it. That
/// largest is max_i a_i (the gyros' noises all one: a mean of fully correlated noises is as
/// noisy as its noisiest), with a_i each gyro's Allan variance unmixed from the differences
/// y_i - mean, whose Allan variances follow from the gyros' Allan covariance `cov` (no scale
/// matched: at rest there is no motion to match it on, and in motion a
/// scale error only adds to the differences). Independent noise gives the mean 1/N of that, a
/// common correlation rho (1 + (N - 1) rho) / (N (1 - rho)) (the differences see a (1 - rho)):
/// 0.625 for 4 gyros at rho = 0.5, 1.5 for 2. Motion is common to the gyros and cancels in the
/// differences: a 40 deg/s motion over 0.05 deg/s of noise gives the ratio 1e5 or more. What
/// the test cannot tell from motion is noise common to every gyro: a board's vibration, which
/// is motion too.
pub(super) fn array_moves(
    channels: &[&[f64]],
    plan: &AllanPlan,
    cov: &AllanCovariance,
) -> Result<Option<Moves>, ConfigError> {
    let n = channels.len();
    let len = channels[0].len();
    let nf = n as f64;
    let mean: Vec<f64> = (0..len).map(|k| channels.iter().map(|c| c[k]).sum::<f64>() / nf).collect();
    let of_mean = plan.compute(&mean).map_err(|e| ConfigError::invalid("columns", e.to_string()))?;
    for p in of_mean.points.iter().filter(|p| p.tau_s <= crate::metrics::AT_REST_TAU_MAX_S) {
        // The differences' Allan variances from the gyros' covariance at this tau (linear in
        // it): d_i = M_ii - 2 (M 1)_i / N + 1' M 1 / N^2.
        let Some(t) = plan.factors().iter().position(|&m| m == p.m) else { continue };
        let mat = &cov.matrices[t];
        let row: Vec<f64> = (0..n).map(|i| mat[i * n..(i + 1) * n].iter().sum::<f64>()).collect();
        let total = row.iter().sum::<f64>() / (nf * nf);
        let d: Vec<f64> = (0..n).map(|i| mat[i * n + i] - 2.0 * row[i] / nf + total).collect();
        let most = unmix(&d).into_iter().fold(0.0, f64::max);
        let rise = crate::metrics::RISE_FACTOR * crate::metrics::RISE_FACTOR;
        if p.ci_low * p.ci_low > rise * most {
            return Ok(Some(Moves {
                column: 0,
                why: format!(
                    "the recording moves: the array mean's Allan deviation at tau = {:.4} s is {:.4} deg/s, where the \
                     differences between the gyros say their noise gives it {:.4} deg/s at most",
                    p.tau_s,
                    p.dev,
                    most.sqrt()
                ),
            }));
        }
    }
    Ok(None)
}

/// The calibration of an array's recording from the differences between its gyros (see the
/// module docs); `moves` what showed that it moves.
pub(super) fn calibrate(
    channels: &[&[f64]],
    rate_hz: f64,
    sensor_bandwidth_hz: Option<f64>,
    moves: Moves,
) -> Result<Calibration, ConfigError> {
    let n = channels.len();
    let len = channels[0].len();
    let nf = n as f64;
    let mean: Vec<f64> = (0..len).map(|k| channels.iter().map(|c| c[k]).sum::<f64>() / nf).collect();
    let m_bar = mean.iter().sum::<f64>() / len as f64;
    let mc: Vec<f64> = mean.iter().map(|v| v - m_bar).collect();
    let var_m: f64 = mc.iter().map(|v| v * v).sum();
    // 1. Scales: each gyro's slope on a reference that one odd gyro cannot turn (the median
    // of the gyros, N >= 3; their mean for 2), then over the slopes' mean.
    let reference: Vec<f64> = if n >= 3 {
        let mut row = vec![0.0; n];
        (0..len)
            .map(|k| {
                row.iter_mut().zip(channels).for_each(|(r, c)| *r = c[k]);
                row.sort_by(f64::total_cmp);
                if n % 2 == 1 { row[n / 2] } else { 0.5 * (row[n / 2 - 1] + row[n / 2]) }
            })
            .collect()
    } else {
        mean.clone()
    };
    let r_bar = reference.iter().sum::<f64>() / len as f64;
    let rc: Vec<f64> = reference.iter().map(|v| v - r_bar).collect();
    let var_r: f64 = rc.iter().map(|v| v * v).sum();
    if !(var_r > 0.0 && var_m > 0.0) {
        return Err(ConfigError::invalid(
            "columns",
            "the array's mean reads one value throughout: nothing to calibrate",
        ));
    }
    let slopes: Vec<f64> = channels
        .iter()
        .map(|c| {
            let c_bar = c.iter().sum::<f64>() / len as f64;
            c.iter().zip(&rc).map(|(y, r)| (y - c_bar) * r).sum::<f64>() / var_r
        })
        .collect();
    let mut scale = Vec::with_capacity(n);
    for (i, &s) in slopes.iter().enumerate() {
        if !(0.5..=2.0).contains(&s) {
            let what = if s < -0.5 {
                "with its sign turned: it is mounted the other way round (map it: --map COLUMN=-AXIS)".to_string()
            } else {
                format!(
                    "at {s:.3} times the array's mean: it reads another axis or another unit (map it, --map \
                     COLUMN=AXIS, or pick the columns of one axis)"
                )
            };
            return Err(ConfigError::invalid(
                format!("column {}", i + 1),
                format!(
                    "the differences between the gyros need gyros that read one rotation; this one reads it {what}"
                ),
            ));
        }
        scale.push(s);
    }
    let mean_slope = scale.iter().sum::<f64>() / nf;
    scale.iter_mut().for_each(|s| *s /= mean_slope);
    // 2. Differences.
    let corrected: Vec<Vec<f64>> =
        channels.iter().zip(&scale).map(|(c, s)| c.iter().map(|v| v / s).collect()).collect();
    let cmean: Vec<f64> = (0..len).map(|k| corrected.iter().map(|c| c[k]).sum::<f64>() / nf).collect();
    let resid: Vec<Vec<f64>> = corrected.iter().map(|c| c.iter().zip(&cmean).map(|(v, m)| v - m).collect()).collect();
    let scale_sigma: Vec<f64> = resid
        .iter()
        .map(|e| {
            let e_bar = e.iter().sum::<f64>() / len as f64;
            (e.iter().map(|v| (v - e_bar) * (v - e_bar)).sum::<f64>() / len as f64 / var_m).sqrt()
        })
        .collect();
    // 5. What the differences hold beyond noise.
    let centred: Vec<f64> = resid.iter().map(|e| e.iter().sum::<f64>() / len as f64).collect();
    let power: Vec<f64> = (1..len).map(|k| resid.iter().zip(&centred).map(|(e, c)| (e[k] - c).powi(2)).sum()).collect();
    let by_rate: Vec<f64> = (1..len).map(|k| mc[k].abs()).collect();
    let by_change: Vec<f64> = (1..len).map(|k| (mean[k] - mean[k - 1]).abs()).collect();
    let leak = quarter_ratio(&by_rate, &power).max(quarter_ratio(&by_change, &power));
    // 3. Each gyro's noise.
    let refs: Vec<&[f64]> = resid.iter().map(Vec::as_slice).collect();
    let one = if n == 2 { &refs[..1] } else { &refs[..] };
    let spectral = sensor_bandwidth_hz.is_none().then(|| unmix_spectrum(estimate_lowpass(one, rate_hz), n));
    let roll_off = match (sensor_bandwidth_hz, &spectral) {
        (Some(f), _) => Some(f),
        (None, Some(s)) if s.lr >= crate::spectrum::lowpass::LR_MIN => s.best_hz,
        _ => None,
    };
    let plan = AllanPlan::new(len, rate_hz, &Taus::Octave, Deviation::Oadev, TauMax::Usable)?;
    let cov =
        plan.covariance(&refs).map_err(|(c, e)| ConfigError::invalid(format!("column {}", c + 1), e.to_string()))?;
    if let Err(still) = check_at_rest(&cov.curves, rate_hz, roll_off) {
        return Err(ConfigError::invalid(
            format!("column {}", still.column + 1),
            format!(
                "the recording moves, and the differences between the gyros (each scaled to the array) move too: \
                 {}. The gyros do not read one rotation: their axes are not aligned (a rotated IMU needs \
                 --map) or their samples are not simultaneous",
                still.why.trim_start_matches("the recording moves: ")
            ),
        ));
    }
    let un = unmix_covariance(&cov);
    let mut cal = Calibration::from_noise(channels, rate_hz, sensor_bandwidth_hz, spectral, &un)?;
    cal.method = Method::Differences;
    cal.scale = scale;
    cal.differences = Some(Box::new(Report {
        scale_sigma,
        leak,
        motion_std_dps: (var_m / len as f64).sqrt(),
        moves: moves.why.replacen(": its Allan", &format!(": gyro {}'s Allan", moves.column + 1), 1),
    }));
    Ok(cal)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The unmixing inverts the differences' statistics of independent noises exactly.
    #[test]
    fn unmixing_inverts_the_differences() {
        for a in [vec![1.0, 4.0, 9.0], vec![0.5, 0.5, 2.0, 3.0, 7.0], vec![1.0; 8]] {
            let n = a.len() as f64;
            let s: f64 = a.iter().sum();
            let d: Vec<f64> = a.iter().map(|ai| ai * (1.0 - 2.0 / n) + s / (n * n)).collect();
            let back = unmix(&d);
            for (x, y) in back.iter().zip(&a) {
                assert!((x - y).abs() < 1e-12, "{back:?} {a:?}");
            }
        }
        // Two gyros: the sum, halved to each.
        assert_eq!(unmix(&[0.25 * 3.0, 0.25 * 3.0]), vec![1.5, 1.5]);
    }

    /// Noise gives a quarter ratio near 1, a difference that grows with the activity more.
    #[test]
    fn the_quarter_ratio_sees_what_grows_with_the_motion() {
        let mut s = crate::rng::Stream::new(7, 0, 0);
        let act: Vec<f64> = (0..20_000).map(|_| s.normal().abs()).collect();
        let noise: Vec<f64> = (0..20_000).map(|_| s.normal().powi(2)).collect();
        let r = quarter_ratio(&act, &noise);
        assert!((r - 1.0).abs() < 0.1, "{r}");
        let grows: Vec<f64> = act.iter().zip(&noise).map(|(a, p)| p * (1.0 + a * a)).collect();
        assert!(quarter_ratio(&act, &grows) > LEAK_RATIO);
    }
}
