//! Every filter parameter, declared once: its key, the methods that take it, its kind (what
//! values it takes), its default and its help. The CLI makes its `denoise` and `stream` flags
//! from this table and the Python `denoise` documents and checks its keywords against it; a
//! parameter of [`Scope::Spec`] is a key of [`FilterSpec`](super::FilterSpec) (a test keeps
//! the two equal), one of [`Scope::Tuning`] a setting of the job that tunes and runs the
//! filter.
//!
//! Adding a parameter to a filter: its field in `FilterSpec` (with its serde default) and its
//! row here; nothing in the front ends.
//!
//! ```
//! use gyroarray::filter::params::{PARAMETERS, parameters};
//! let keys: Vec<&str> = parameters("moving-average").map(|p| p.key).collect();
//! assert_eq!(keys, ["bandwidth", "weights", "each", "window", "centered"]);
//! assert!(PARAMETERS.iter().any(|p| p.key == "forgetting" && p.default == Some("0.99")));
//! ```

/// What values a parameter takes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Kind {
    /// true or false (a flag, off by default).
    Flag,
    /// One of these names.
    Choice(&'static [&'static str]),
    /// A name checked when the filter is built (a wavelet, an extension mode, a rule).
    Name,
    /// A number.
    Number,
    /// A count (0, 1, 2, ...).
    Count,
}

/// Where a parameter goes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Scope {
    /// A key of the filter's [`FilterSpec`](super::FilterSpec).
    Spec,
    /// A setting of the job around the filter: how it is tuned, whether each column is
    /// filtered alone.
    Tuning,
}

/// One parameter.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub struct Parameter {
    /// The key, `snake_case` (the CLI's flag is it with `-`, the Python keyword is it).
    pub key: &'static str,
    /// The methods (the CLI's `--method` names) that take it.
    pub methods: &'static [&'static str],
    /// Its values.
    pub kind: Kind,
    /// Where it goes.
    pub scope: Scope,
    /// The default a front end shows and applies, as text; None: the method's own (which
    /// may differ between the methods that take it).
    pub default: Option<&'static str>,
    /// The placeholder of its value in a usage line (None: the key in capitals).
    pub value_name: Option<&'static str>,
    /// What it does, in a sentence a user reads in `--help`.
    pub help: &'static str,
    /// A valid value other than the default (for the tests that check the front ends).
    pub example: &'static str,
}

const KALMANS: &[&str] = &["kalman", "sage-husa", "kalman-paper", "sage-husa-paper"];
const SAGE_HUSA: &[&str] = &["sage-husa", "sage-husa-paper"];
const KALMAN: &[&str] = &["kalman", "kalman-paper"];
const FUSED: &[&str] = &["average", "moving-average", "wavelet"];
const SMOOTHERS: &[&str] = &["moving-average", "wavelet"];
const MOVING_AVERAGE: &[&str] = &["moving-average"];
const WAVELET: &[&str] = &["wavelet"];
const TUNED: &[&str] = &["kalman", "sage-husa", "kalman-paper", "sage-husa-paper", "moving-average"];

/// One row of the table, its fields in order.
#[allow(clippy::too_many_arguments)]
const fn p(
    key: &'static str,
    methods: &'static [&'static str],
    kind: Kind,
    scope: Scope,
    default: Option<&'static str>,
    value_name: Option<&'static str>,
    help: &'static str,
    example: &'static str,
) -> Parameter {
    Parameter { key, methods, kind, scope, default, value_name, help, example }
}

/// Every parameter, in the order `--help` lists them.
pub const PARAMETERS: &[Parameter] = &[
    p(
        "motion",
        KALMANS,
        Kind::Choice(&["adaptive", "rw", "ca", "cj"]),
        Scope::Spec,
        None,
        None,
        "Kalman and Sage-Husa: the true rate's motion model: adaptive (the default), rw (random walk, the paper's, and the default of the -paper forms), ca (constant acceleration), cj (constant jerk)",
        "rw",
    ),
    p(
        "sensor",
        KALMANS,
        Kind::Choice(&["auto", "on", "off"]),
        Scope::Spec,
        None,
        None,
        "Kalman and Sage-Husa: the sensor's low-pass as a state: auto (when its bandwidth is known: the default), on, off (the default of the -paper forms)",
        "off",
    ),
    p(
        "bandwidth",
        TUNED,
        Kind::Number,
        Scope::Tuning,
        None,
        Some("HZ"),
        "The bandwidth, Hz: of the Kalman filters with a fixed motion model (default 2), the adaptive ones at rest (default 0.5)",
        "1.5",
    ),
    p(
        "forgetting",
        SAGE_HUSA,
        Kind::Number,
        Scope::Spec,
        Some("0.99"),
        Some("B"),
        "Sage-Husa forgetting factor b, in (0, 1)",
        "0.97",
    ),
    p(
        "adapt",
        SAGE_HUSA,
        Kind::Choice(&["r", "rq"]),
        Scope::Spec,
        Some("r"),
        None,
        "Sage-Husa: adapt R only (r) or R and Q (rq)",
        "rq",
    ),
    p(
        "r_update",
        SAGE_HUSA,
        Kind::Choice(&["differential", "residual", "paper", "biased"]),
        Scope::Spec,
        None,
        None,
        "Sage-Husa: the form of the R estimate: differential (the default), residual, paper (the default of sage-husa-paper), biased",
        "biased",
    ),
    p(
        "q_omega",
        KALMANS,
        Kind::Number,
        Scope::Tuning,
        None,
        Some("Q"),
        "The paper's filter (--motion rw --sensor off): PSD of the true rate's random walk, (deg/s)^2/s. Default: the value that gives the rate estimate a 2 Hz bandwidth",
        "0.5",
    ),
    p(
        "weights",
        FUSED,
        Kind::Choice(&["optimal", "equal"]),
        Scope::Spec,
        Some("optimal"),
        None,
        "Weights of the array average: optimal (from R, correlations included) or equal",
        "equal",
    ),
    p(
        "smooth",
        KALMAN,
        Kind::Flag,
        Scope::Spec,
        None,
        None,
        "Kalman: the Rauch-Tung-Striebel smoother instead of the filter (offline and non-causal: each output uses the samples after it too; no lag, lower noise). Keeps (N+1)(N+4)/2 values per sample in memory (160 bytes for 4 gyros)",
        "true",
    ),
    p(
        "each",
        SMOOTHERS,
        Kind::Flag,
        Scope::Tuning,
        None,
        None,
        "Moving average and wavelet: filter each column on its own instead of the average",
        "true",
    ),
    p("window", MOVING_AVERAGE, Kind::Count, Scope::Spec, None, Some("M"), "Moving average: window, samples", "9"),
    p(
        "centered",
        MOVING_AVERAGE,
        Kind::Flag,
        Scope::Spec,
        None,
        None,
        "Moving average: centred (offline, no delay) instead of causal (delay (M-1)/2)",
        "true",
    ),
    p(
        "wavelet",
        WAVELET,
        Kind::Name,
        Scope::Spec,
        Some("db4"),
        Some("NAME"),
        "Wavelet: haar, db1..db20, sym2..sym20, coif1..coif17",
        "sym8",
    ),
    p(
        "level",
        WAVELET,
        Kind::Count,
        Scope::Spec,
        None,
        Some("L"),
        "Wavelet: decomposition level (default: the deepest, floor(log2(n / (taps - 1))))",
        "4",
    ),
    p(
        "mode",
        WAVELET,
        Kind::Name,
        Scope::Spec,
        Some("symmetric"),
        Some("MODE"),
        "Wavelet: extension mode (zero, constant, symmetric, reflect, periodic, smooth, antisymmetric, antireflect, periodization)",
        "periodization",
    ),
    p(
        "threshold",
        WAVELET,
        Kind::Name,
        Scope::Spec,
        Some("universal"),
        Some("RULE"),
        "Wavelet: threshold rule: universal, sure, heursure, minimax, bayes",
        "sure",
    ),
    p(
        "thresholding",
        WAVELET,
        Kind::Name,
        Scope::Spec,
        Some("soft"),
        Some("KIND"),
        "Wavelet: soft, hard or garrote",
        "hard",
    ),
    p(
        "transform",
        WAVELET,
        Kind::Choice(&["dwt", "swt"]),
        Scope::Spec,
        Some("dwt"),
        None,
        "Wavelet: dwt (decimated) or swt (stationary, translation invariant)",
        "swt",
    ),
    p(
        "noise",
        WAVELET,
        Kind::Choice(&["finest", "per-level"]),
        Scope::Spec,
        Some("finest"),
        None,
        "Wavelet: noise sigma from the finest details (finest) or per level (per-level)",
        "per-level",
    ),
    p(
        "shifts",
        WAVELET,
        Kind::Count,
        Scope::Spec,
        Some("1"),
        Some("S"),
        "Wavelet (dwt): cycle spinning, the average over this many circular shifts",
        "4",
    ),
    p(
        "causal_window",
        WAVELET,
        Kind::Count,
        Scope::Spec,
        None,
        Some("W"),
        "Wavelet: denoise in real time over a sliding window of W samples. The first W - 1 rows are not denoised: until the window is full each output is the (fused) input D samples back, the first sample for the first D rows",
        "128",
    ),
    p(
        "causal_delay",
        WAVELET,
        Kind::Count,
        Scope::Spec,
        Some("0"),
        Some("D"),
        "Wavelet with --causal-window: output delay D, samples (0 <= D < W)",
        "16",
    ),
];

/// The parameters `method` takes, in table order.
pub fn parameters(method: &str) -> impl Iterator<Item = &'static Parameter> + '_ {
    PARAMETERS.iter().filter(move |p| p.methods.contains(&method))
}

/// The parameter of this key (`-` and `_` alike).
pub fn parameter(key: &str) -> Option<&'static Parameter> {
    let key = key.replace('-', "_");
    PARAMETERS.iter().find(|p| p.key == key)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::FilterSpec;

    /// The table's spec parameters of each method are exactly the keys of its `FilterSpec`,
    /// and every default and example is a value the spec takes (the default its own).
    #[test]
    fn the_table_is_the_specs() {
        for method in crate::filter::METHODS {
            let spec = FilterSpec::named(method).expect("a method");
            let mut from_spec: Vec<String> = spec.parameter_keys();
            from_spec.sort();
            let mut from_table: Vec<String> =
                parameters(method).filter(|p| p.scope == Scope::Spec).map(|p| p.key.to_string()).collect();
            from_table.sort();
            assert_eq!(from_spec, from_table, "{method}");
            for p in parameters(method).filter(|p| p.scope == Scope::Spec) {
                spec.clone().set(p.key, p.example).unwrap_or_else(|e| panic!("{method}: {}={}: {e}", p.key, p.example));
                assert_ne!(Some(p.example), p.default, "the example of {} is its default", p.key);
                if let Some(d) = p.default {
                    let mut s = spec.clone();
                    s.set(p.key, d).unwrap_or_else(|e| panic!("{method}: {}={d}: {e}", p.key));
                    assert_eq!(s, spec, "{method}: {} defaults to {d} in the table, not in the spec", p.key);
                }
                if let Kind::Choice(names) = p.kind {
                    for n in names {
                        spec.clone().set(p.key, n).unwrap_or_else(|e| panic!("{method}: {}={n}: {e}", p.key));
                    }
                }
            }
        }
        assert_eq!(parameter("forgetting").and_then(|p| p.default), Some("0.99"));
        assert_eq!(crate::filter::DEFAULT_FORGETTING.to_string(), "0.99");
    }

    #[test]
    fn keys_are_unique_and_snake_case() {
        for (i, p) in PARAMETERS.iter().enumerate() {
            assert!(PARAMETERS[..i].iter().all(|q| q.key != p.key), "{} twice", p.key);
            assert!(p.key.chars().all(|c| c.is_ascii_lowercase() || c == '_'), "{}", p.key);
            assert!(!p.methods.is_empty() && !p.help.is_empty());
        }
        assert_eq!(parameter("causal-window").map(|p| p.key), Some("causal_window"));
    }
}
