//! What a column holds, from its name: a gyro's rate (and about which axis), an
//! accelerometer, a magnetometer, a temperature, a time, or something else. Loggers name
//! their columns in many ways (`gx`, `GyrX`, `Gyroscope X (deg/s)`, `imu3_gz_dps`,
//! `w_RS_S_x [rad s^-1]`, `gyro_rad[2]`, `field.angular_velocity.z`, `TOPIC:z`); the unit in
//! the name, when there is one, weighs most.

use std::fmt;

/// What a column holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
#[non_exhaustive]
pub enum Role {
    /// An angular rate: a gyro axis.
    Gyro,
    /// A specific force (g, m/s^2).
    Accelerometer,
    /// A magnetic field (uT, gauss).
    Magnetometer,
    /// A temperature.
    Temperature,
    /// A time stamp or a time span.
    Time,
    /// The true rate of a simulation (`truth`).
    Truth,
    /// Something that is not a rate: an angle, a quaternion, a counter, a pressure, a flag.
    Other,
    /// Nothing in the name says (`a`, `ch1`, `x`): read as a rate when no column says gyro.
    Unknown,
}

impl Role {
    /// The role's name, as `info` shows it.
    pub fn as_str(self) -> &'static str {
        match self {
            Role::Gyro => "gyro",
            Role::Accelerometer => "accelerometer",
            Role::Magnetometer => "magnetometer",
            Role::Temperature => "temperature",
            Role::Time => "time",
            Role::Truth => "truth",
            Role::Other => "other",
            Role::Unknown => "unknown",
        }
    }

    /// Whether a column of this role may be a rate (a gyro, or a column nothing names).
    pub fn may_be_rate(self) -> bool {
        matches!(self, Role::Gyro | Role::Unknown)
    }
}

impl fmt::Display for Role {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

/// A sensor axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Axis {
    /// x (roll).
    X,
    /// y (pitch).
    Y,
    /// z (yaw).
    Z,
}

impl Axis {
    /// `x`, `y` or `z`.
    pub fn as_str(self) -> &'static str {
        match self {
            Axis::X => "x",
            Axis::Y => "y",
            Axis::Z => "z",
        }
    }

    fn from_char(c: char) -> Option<Axis> {
        match c {
            'x' => Some(Axis::X),
            'y' => Some(Axis::Y),
            'z' => Some(Axis::Z),
            _ => None,
        }
    }
}

impl fmt::Display for Axis {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl std::str::FromStr for Axis {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let mut chars = s.trim().chars().map(|c| c.to_ascii_lowercase());
        match (chars.next().and_then(Axis::from_char), chars.next()) {
            (Some(a), None) => Ok(a),
            _ => Err(format!("`{s}` is not an axis: expected x, y or z")),
        }
    }
}

/// Where a rotated sensor's column points on the board: `imu2_gy=-x` says that column reads
/// the board's x rate with its sign turned (an IMU mounted turned 90 degrees about z). The
/// column is read as a gyro about that axis, its values multiplied by the sign.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AxisMap {
    /// The column's name, as the file has it.
    pub column: String,
    /// The board axis it reads.
    pub axis: Axis,
    /// Whether it reads that axis negated.
    pub negated: bool,
}

impl AxisMap {
    /// +1 or -1.
    pub fn sign(&self) -> f64 {
        if self.negated { -1.0 } else { 1.0 }
    }

    /// A map's entries as `COLUMN=AXIS` text, sorted: two maps are the same map when these are
    /// equal, whatever order they were given in.
    pub fn sorted_entries(map: &[AxisMap]) -> Vec<String> {
        let mut v: Vec<String> = map.iter().map(ToString::to_string).collect();
        v.sort();
        v
    }

    /// A list `NAME=[+|-]AXIS,...` (`imu2_gy=-x,imu2_gx=y`); a column mapped twice is an error.
    pub fn parse_list(s: &str) -> Result<Vec<AxisMap>, String> {
        let mut out: Vec<AxisMap> = Vec::new();
        for part in s.split(',').map(str::trim).filter(|p| !p.is_empty()) {
            let m: AxisMap = part.parse()?;
            if out.iter().any(|o| o.column == m.column) {
                return Err(format!("`{}` is mapped twice", m.column));
            }
            out.push(m);
        }
        Ok(out)
    }
}

impl std::str::FromStr for AxisMap {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        let Some((column, to)) = s.rsplit_once('=') else {
            return Err(format!("`{s}` is not a map entry: expected COLUMN=AXIS, with AXIS x, y or z, -x for negated"));
        };
        let (column, to) = (column.trim(), to.trim());
        if column.is_empty() {
            return Err(format!("`{s}` names no column: expected COLUMN=AXIS"));
        }
        let (negated, axis) = match to.strip_prefix('-') {
            Some(rest) => (true, rest),
            None => (false, to.strip_prefix('+').unwrap_or(to)),
        };
        let axis = axis.parse::<Axis>().map_err(|e| format!("in `{s}`: {e} (or -x, -y, -z for negated)"))?;
        Ok(AxisMap { column: column.to_string(), axis, negated })
    }
}

impl fmt::Display for AxisMap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}={}{}", self.column, if self.negated { "-" } else { "" }, self.axis)
    }
}

/// `kinds` (one per name) with each mapped column of `names` a gyro about its mapped axis;
/// entries naming a column `names` does not hold are passed over ([`apply_map`] refuses them).
pub fn map_kinds(names: &[String], kinds: &mut [ColumnKind], map: &[AxisMap]) {
    for m in map {
        if let Some(i) = names.iter().position(|n| *n == m.column) {
            kinds[i] = ColumnKind::new(Role::Gyro, Some(m.axis));
        }
    }
}

/// `kinds` with each mapped column a gyro about its mapped axis; the index of a mapped column
/// `names` does not hold, as an error naming it and what is there.
pub fn apply_map(names: &[String], kinds: &mut [ColumnKind], map: &[AxisMap]) -> Result<(), String> {
    for (k, m) in map.iter().enumerate() {
        if map[..k].iter().any(|o| o.column == m.column) {
            return Err(format!("--map maps `{}` twice", m.column));
        }
        let Some(i) = names.iter().position(|n| *n == m.column) else {
            return Err(format!("--map names `{}`, which is not a column: the columns are {names:?}", m.column));
        };
        kinds[i] = ColumnKind::new(Role::Gyro, Some(m.axis));
    }
    Ok(())
}

/// A column's role and, for a sensor's column, its axis.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub struct ColumnKind {
    /// What the column holds.
    pub role: Role,
    /// The axis, when the name gives one.
    pub axis: Option<Axis>,
}

impl ColumnKind {
    /// A column of `role` about `axis`.
    pub fn new(role: Role, axis: Option<Axis>) -> Self {
        Self { role, axis }
    }
}

/// Words that name a gyro, and the prefixes that take an axis letter (`gx`, `gyrz`, `asy`).
const GYRO_WORDS: &[&str] = &["gyro", "gyroscope", "gyros", "gyr", "gyrometer", "omega", "angular", "angvel"];
const GYRO_PREFIXES: &[&str] = &["g", "gy", "gyr", "gyro", "gyroscope", "w", "as", "omega", "angvel"];
const ACC_WORDS: &[&str] = &["acc", "accel", "accelerometer", "acceleration", "accelerations", "alpha", "linear"];
const ACC_PREFIXES: &[&str] = &["a", "ac", "acc", "accel", "acceleration", "accelerometer"];
const MAG_WORDS: &[&str] = &["mag", "magn", "magnetometer", "magnetic", "compass"];
const MAG_PREFIXES: &[&str] = &["m", "mag", "magn", "magnetometer"];
const TEMP_WORDS: &[&str] = &["temp", "temperature", "tmp", "degc", "celsius", "thermo", "imutemp"];
const TIME_WORDS: &[&str] =
    &["t", "dt", "stamp", "seconds", "secs", "sec", "nsec", "nsecs", "elapsed", "utc", "clock", "tick", "ticks"];
/// Words that make a column something other than a rate whatever its unit: an angle, an
/// attitude, a norm, a statistic, a flag.
/// Words of [`OTHER_WORDS`] that say where or how a value was recorded, not what it is: beside
/// a gyro's word or a rate unit they leave the column a gyro's.
const CONTEXT_WORDS: &[&str] =
    &["frame", "index", "idx", "id", "counter", "count", "packet", "status", "seq", "sequence"];
const OTHER_WORDS: &[&str] = &[
    "angle",
    "angles",
    "euler",
    "roll",
    "pitch",
    "yaw",
    "heading",
    "quat",
    "quaternion",
    "orientation",
    "attitude",
    "absolute",
    "norm",
    "magnitude",
    "total",
    "integral",
    "covariance",
    "cov",
    "variance",
    "std",
    "bias",
    "offset",
    "pressure",
    "baro",
    "altitude",
    "alt",
    "counter",
    "count",
    "packet",
    "status",
    "seq",
    "sequence",
    "frame",
    "index",
    "idx",
    "id",
    "lat",
    "lon",
    "lng",
    "gps",
    "speed",
    "velocity",
    "vel",
    "position",
    "pos",
    "battery",
    "voltage",
    "volt",
    "current",
    "flag",
    "flags",
    "valid",
    "health",
    "error",
    "clipping",
    "instance",
    "i",
    "eg",
    "ea",
    "gh",
    "ah",
    "ghz",
    "ahz",
    "q0",
    "q1",
    "q2",
    "q3",
    "qw",
    "qx",
    "qy",
    "qz",
    "packetcounter",
];

/// The role a unit (the text in brackets, or a unit word ending the name) gives.
fn unit_role(u: &str) -> Option<Role> {
    let u: String = u.trim().chars().filter(|c| !c.is_whitespace()).collect();
    let rate = ["deg/s", "rad/s", "deg/sec", "rad/sec", "dps", "rads^-1", "rads-1", "degs^-1", "degs-1", "rpm", "°/s"];
    if rate.iter().any(|r| u.contains(r)) || u == "rads" || u == "degs" {
        return Some(Role::Gyro);
    }
    let acc = ["m/s^2", "m/s2", "ms^-2", "ms-2", "m/s/s", "m/s²", "mps2", "ms2"];
    if acc.iter().any(|a| u.contains(a)) || matches!(u.as_str(), "g" | "mg" | "gee") {
        return Some(Role::Accelerometer);
    }
    if matches!(u.as_str(), "ut" | "nt" | "mt" | "gauss" | "ga" | "mgauss" | "tesla") {
        return Some(Role::Magnetometer);
    }
    if matches!(u.as_str(), "c" | "degc" | "°c" | "celsius" | "k" | "kelvin" | "degf" | "°f") {
        return Some(Role::Temperature);
    }
    if matches!(u.as_str(), "s" | "ms" | "us" | "ns" | "sec" | "min" | "h") {
        return Some(Role::Time);
    }
    if matches!(u.as_str(), "deg" | "rad" | "°" | "degrees" | "radians")
        || ["m/s", "km/h", "pa", "hpa", "kpa", "mbar", "hz", "v", "mv", "a", "ma", "m", "%"].contains(&u.as_str())
    {
        return Some(Role::Other);
    }
    None
}

/// The name in lower case, `µ` as `u`, `°` kept; the texts in brackets taken out (they are
/// units, or an index); the words of the rest.
struct Parsed {
    units: Vec<String>,
    index_axis: Option<Axis>,
    tokens: Vec<String>,
}

fn parse(name: &str) -> Parsed {
    let lower = name.to_lowercase().replace(['µ', 'μ'], "u");
    let mut units = Vec::new();
    let mut index_axis = None;
    let mut rest = String::with_capacity(lower.len());
    let mut chars = lower.chars().peekable();
    while let Some(c) = chars.next() {
        let close = match c {
            '(' => ')',
            '[' => ']',
            '{' => '}',
            _ => {
                rest.push(c);
                continue;
            }
        };
        let inner: String = chars.by_ref().take_while(|&d| d != close).collect();
        match inner.trim() {
            "0" => index_axis = Some(Axis::X),
            "1" => index_axis = Some(Axis::Y),
            "2" => index_axis = Some(Axis::Z),
            u => units.push(u.to_string()),
        }
        rest.push(' ');
    }
    let tokens = rest.split(|c: char| !c.is_alphanumeric()).filter(|t| !t.is_empty()).map(str::to_string).collect();
    Parsed { units, index_axis, tokens }
}

/// `token` as one of `prefixes` followed by an axis letter.
fn prefixed_axis(token: &str, prefixes: &[&str]) -> Option<Axis> {
    // The last character, whatever its width (tokens may hold any alphanumeric, `gyroņ`).
    let (at, last) = token.char_indices().next_back()?;
    prefixes.contains(&&token[..at]).then(|| Axis::from_char(last)).flatten()
}

/// A token as one of `words` followed by digits (`g1`, `gyro2`).
fn numbered(token: &str, words: &[&str]) -> bool {
    let head = token.trim_end_matches(|c: char| c.is_ascii_digit());
    head.len() < token.len() && words.contains(&head)
}

/// Standard gravity, m/s^2 (CGPM 1901): what loggers mean by `g`.
pub const STANDARD_GRAVITY: f64 = 9.80665;

/// The factor that takes an accelerometer column named `name` to m/s^2: its unit in
/// brackets or as the last word of the name says g (`Accelerometer X (g)`, `acc_x_g`) or mg,
/// else it is m/s^2 already (`a_RS_S_x [m s^-2]`, `Acceleration x (m/s^2)`, `ax`).
pub fn accel_to_m_s2(name: &str) -> f64 {
    let p = parse(name);
    let unit = p.units.iter().map(|u| u.trim().to_ascii_lowercase()).find(|u| matches!(u.as_str(), "g" | "gee" | "mg"));
    let word = p.tokens.last().filter(|_| p.tokens.len() > 1).map(|t| t.to_ascii_lowercase());
    match unit.as_deref().or(word.as_deref()) {
        Some("g" | "gee") => STANDARD_GRAVITY,
        Some("mg") => 1e-3 * STANDARD_GRAVITY,
        _ => 1.0,
    }
}

/// The columns [`crate::Columns::Accel`] reads: every accelerometer column `keep` allows.
pub fn accel_columns(kinds: &[ColumnKind], keep: impl Fn(usize) -> bool) -> Vec<usize> {
    (0..kinds.len()).filter(|&i| keep(i) && kinds[i].role == Role::Accelerometer).collect()
}

/// What the name of a column says it holds, and about which axis.
pub fn classify(name: &str) -> ColumnKind {
    let p = parse(name);
    if p.tokens.len() == 1 && p.tokens[0] == "truth" {
        return ColumnKind::new(Role::Truth, None);
    }
    let has = |words: &[&str]| p.tokens.iter().any(|t| words.contains(&t.as_str()));
    let timeish = p.tokens.iter().any(|t| t.contains("time") || t.contains("date") || TIME_WORDS.contains(&t.as_str()));
    // Roll, pitch and yaw rates are gyro axes.
    let body_rate = p
        .tokens
        .iter()
        .find_map(|t| match t.as_str() {
            "roll" => Some(Axis::X),
            "pitch" => Some(Axis::Y),
            "yaw" => Some(Axis::Z),
            _ => None,
        })
        .filter(|_| has(&["rate", "rates"]));
    let unit = p.units.iter().find_map(|u| unit_role(u)).or_else(|| {
        // A unit word ending the name (`imu1_gz_dps`, `temp_c`, `mag_x_ut`).
        p.tokens.last().filter(|_| p.tokens.len() > 1).and_then(|t| match t.as_str() {
            "dps" | "rads" | "degs" | "rpm" => Some(Role::Gyro),
            "mps2" | "ms2" => Some(Role::Accelerometer),
            "ut" | "nt" | "gauss" => Some(Role::Magnetometer),
            "c" | "degc" => Some(Role::Temperature),
            "hz" | "khz" => Some(Role::Other),
            _ => None,
        })
    });
    let sensor = |words: &[&str], prefixes: &[&str], numbered_as: &[&str]| {
        p.tokens
            .iter()
            .any(|t| words.contains(&t.as_str()) || prefixed_axis(t, prefixes).is_some() || numbered(t, numbered_as))
    };
    // `w_x`: omega written w, then the axis (Xsens DOT exports; not a quaternion's `w`).
    let omega = p.tokens.windows(2).any(|w| w[0] == "w" && matches!(w[1].as_str(), "x" | "y" | "z"));
    let gyro = omega || sensor(GYRO_WORDS, GYRO_PREFIXES, &["g", "gyro", "gyr", "gyroscope"]);
    let acc = sensor(ACC_WORDS, ACC_PREFIXES, &["acc", "accel", "accelerometer"]);
    let mag = sensor(MAG_WORDS, MAG_PREFIXES, &["mag", "magnetometer"]);
    // A word that makes the column something else, the digits after it aside
    // (`covariance0`, `q2`); an angular velocity is a rate.
    let angular = has(&["angular", "angvel"]);
    let other = p.tokens.iter().any(|t| {
        let bare = t.trim_end_matches(|c: char| c.is_ascii_digit());
        let word = |w: &str| OTHER_WORDS.contains(&w) && !(angular && ["velocity", "vel", "speed"].contains(&w));
        word(t) || (!bare.is_empty() && word(bare))
    });
    // A gyro's word or a rate's unit makes a gyro column whatever context the name adds
    // (`frame_gyro_dps`, `shaft_rate_dps`, `imu2_gz`), unless a word makes it a quantity derived
    // from the rate (its bias, covariance, integral, an angle).
    let derived = p.tokens.iter().any(|t| {
        let bare = t.trim_end_matches(|c: char| c.is_ascii_digit());
        OTHER_WORDS.contains(&bare) && !CONTEXT_WORDS.contains(&bare)
    });
    let rate_named = has(GYRO_WORDS) || unit == Some(Role::Gyro);
    let role = if has(TEMP_WORDS) || unit == Some(Role::Temperature) {
        Role::Temperature
    } else if timeish {
        Role::Time
    } else if body_rate.is_some() || (rate_named && !derived && !acc && !mag) {
        Role::Gyro
    } else if other {
        Role::Other
    } else if let Some(u) = unit {
        u
    } else if gyro && !acc && !mag {
        Role::Gyro
    } else if acc && !gyro && !mag {
        Role::Accelerometer
    } else if mag && !gyro && !acc {
        Role::Magnetometer
    } else if gyro && has(GYRO_WORDS) {
        Role::Gyro
    } else {
        Role::Unknown
    };
    let prefixes: &[&str] = match role {
        Role::Gyro | Role::Unknown => GYRO_PREFIXES,
        Role::Accelerometer => ACC_PREFIXES,
        Role::Magnetometer if unit == Some(Role::Magnetometer) => &["m", "mag", "magn", "magnetometer", "h"],
        Role::Magnetometer => MAG_PREFIXES,
        _ => &[],
    };
    let axis = body_rate.or(p.index_axis).or_else(|| {
        p.tokens.iter().rev().find_map(|t| match t.as_str() {
            "x" => Some(Axis::X),
            "y" => Some(Axis::Y),
            "z" => Some(Axis::Z),
            t => prefixed_axis(t, prefixes),
        })
    });
    let sensor_role = matches!(role, Role::Gyro | Role::Accelerometer | Role::Magnetometer | Role::Unknown);
    ColumnKind::new(role, axis.filter(|_| sensor_role))
}

/// The columns `Columns::All` reads of those `kinds` describes (`keep` says which may be
/// read at all): the gyro columns, or when no column says gyro, those nothing names.
pub fn rate_columns(kinds: &[ColumnKind], keep: impl Fn(usize) -> bool) -> Vec<usize> {
    let of = |role: Role| (0..kinds.len()).filter(|&i| keep(i) && kinds[i].role == role).collect::<Vec<_>>();
    let gyros = of(Role::Gyro);
    if gyros.is_empty() { of(Role::Unknown) } else { gyros }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_maps_read_and_print_back() {
        let m = AxisMap::parse_list("imu2_gy=-x, imu2_gx=+y,Gyroscope Z (rad/s)=z").expect("valid");
        let shown: Vec<String> = m.iter().map(ToString::to_string).collect();
        assert_eq!(shown, ["imu2_gy=-x", "imu2_gx=y", "Gyroscope Z (rad/s)=z"]);
        assert_eq!(m[0].sign(), -1.0);
        assert!(AxisMap::parse_list("a=x,a=y").unwrap_err().contains("twice"));
        for bad in ["imu2_gy", "=x", "imu2_gy=-w", "imu2_gy=xy"] {
            assert!(bad.parse::<AxisMap>().is_err(), "{bad}");
        }
    }

    fn kind(name: &str) -> (Role, Option<Axis>) {
        let k = classify(name);
        (k.role, k.axis)
    }

    use Axis::{X, Y, Z};
    use Role::*;

    /// Names in any script are classified, never split inside a character (a fuzzer found
    /// `/imu\u{5c6}...` panicking at a byte index within a two-byte letter).
    #[test]
    fn names_ending_in_wide_letters() {
        for name in ["/imu1:gņ", "gyroņ", "ņ", "gyro_ņ", "accel_\u{1F600}", "\u{5c6}x", "gx\u{301}"] {
            let _ = classify(name);
            let _ = accel_to_m_s2(name);
        }
        assert_eq!(kind("gyroņ").0, Unknown);
        assert_eq!(kind("gyro_x"), (Gyro, Some(X)));
    }

    /// Headers the loggers named in the issue write.
    #[test]
    fn typical_and_x_io_headers() {
        let typical = ["time", "gx", "gy", "gz", "ax", "ay", "az", "temp_c"];
        let want = [
            (Time, None),
            (Gyro, Some(X)),
            (Gyro, Some(Y)),
            (Gyro, Some(Z)),
            (Accelerometer, Some(X)),
            (Accelerometer, Some(Y)),
            (Accelerometer, Some(Z)),
            (Temperature, None),
        ];
        assert_eq!(typical.map(kind), want);
        let xio = [
            "Time (s)",
            "Gyroscope X (deg/s)",
            "Gyroscope Z (deg/s)",
            "Accelerometer Y (g)",
            "Magnetometer X (uT)",
            "Magnetometer Z (µT)",
        ];
        let want = [
            (Time, None),
            (Gyro, Some(X)),
            (Gyro, Some(Z)),
            (Accelerometer, Some(Y)),
            (Magnetometer, Some(X)),
            (Magnetometer, Some(Z)),
        ];
        assert_eq!(xio.map(kind), want);
        assert_eq!(
            ["imu3_gz_dps", "w_RS_S_x [rad s^-1]", "a_RS_S_y [m s^-2]", "/imu0:z", "#timestamp [ns]"].map(kind),
            [(Gyro, Some(Z)), (Gyro, Some(X)), (Accelerometer, Some(Y)), (Unknown, Some(Z)), (Time, None)]
        );
        // gyroarray's own files.
        assert_eq!(
            ["gyro_1", "gyro_12", "truth", "time_s", "g1"].map(kind),
            [(Gyro, None), (Gyro, None), (Truth, None), (Time, None), (Gyro, None)]
        );
        assert_eq!(
            ["a", "b", "ch3", "x", "1"].map(kind),
            [(Unknown, None), (Unknown, None), (Unknown, None), (Unknown, Some(X)), (Unknown, None)]
        );
    }

    /// A gyro's word or a rate unit makes a gyro column whatever context the name adds; a word
    /// for something derived from the rate does not.
    #[test]
    fn context_words_leave_a_gyro_a_gyro() {
        for name in [
            "frame_gyro_dps",
            "body_gyro_z",
            "shaft_rate_dps",
            "imu2_gyro",
            "shaft_gyro (deg/s)",
            "frame_rate [rad/s]",
            "board_omega_z",
            "motor_gyr_x",
            "frame_gz_dps",
            "rig_frame_gyro_x_dps",
            "packet_gyro_y",
        ] {
            assert_eq!(classify(name).role, Gyro, "{name}");
        }
        for name in ["gyro_bias_dps", "gyro_std", "gyro_angle", "gyro_covariance0", "frame_id", "gyro_integral_deg"] {
            assert_ne!(classify(name).role, Gyro, "{name}");
        }
        assert_eq!(kind("frame_gyro_z_dps"), (Gyro, Some(Z)));
    }

    /// Held out: headers of loggers the classifier was not written from, checked after it
    /// was (one IMU's gyro axes, and nothing else, are gyros, each with its axis).
    #[test]
    fn other_loggers_headers() {
        let gyro_axes = |header: &str| -> Vec<(String, Option<Axis>)> {
            header
                .split(',')
                .filter_map(|n| {
                    let k = classify(n);
                    (k.role == Gyro).then(|| (n.to_string(), k.axis))
                })
                .collect()
        };
        let xyz =
            |names: [&str; 3]| names.iter().zip([X, Y, Z]).map(|(n, a)| (n.to_string(), Some(a))).collect::<Vec<_>>();
        // ArduPilot's IMU message (mission planner CSV export).
        let ardupilot = "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ,EG,EA,T,GH,AH,GHz,AHz";
        assert_eq!(gyro_axes(ardupilot), xyz(["GyrX", "GyrY", "GyrZ"]));
        // Xsens MT Manager export.
        let xsens = "PacketCounter,SampleTimeFine,Acc_X,Acc_Y,Acc_Z,Gyr_X,Gyr_Y,Gyr_Z,Mag_X,Mag_Y,Mag_Z,Roll,Pitch,Yaw";
        assert_eq!(gyro_axes(xsens), xyz(["Gyr_X", "Gyr_Y", "Gyr_Z"]));
        assert_eq!(kind("Mag_Y"), (Magnetometer, Some(Y)));
        assert_eq!(kind("SampleTimeFine").0, Time);
        // WitMotion's software: angles in degrees are not rates; HX is a field in uT.
        let wit = "Time,AccX(g),AccY(g),AccZ(g),AsX(°/s),AsY(°/s),AsZ(°/s),AngleX(°),AngleY(°),AngleZ(°),HX(uT),\
                   HY(uT),HZ(uT),Temperature(°C)";
        assert_eq!(gyro_axes(wit), xyz(["AsX(°/s)", "AsY(°/s)", "AsZ(°/s)"]));
        assert_eq!(
            ["AngleX(°)", "HZ(uT)", "Temperature(°C)"].map(kind),
            [(Other, None), (Magnetometer, Some(Z)), (Temperature, None)]
        );
        // phyphox: the norm of the rate is not an axis.
        let phyphox = "Time (s),Gyroscope x (rad/s),Gyroscope y (rad/s),Gyroscope z (rad/s),Absolute (rad/s)";
        assert_eq!(gyro_axes(phyphox), xyz(["Gyroscope x (rad/s)", "Gyroscope y (rad/s)", "Gyroscope z (rad/s)"]));
        // The Arduino MPU-6050 sketch's serial print.
        assert_eq!(gyro_axes("AcX,AcY,AcZ,Tmp,GyX,GyY,GyZ"), xyz(["GyX", "GyY", "GyZ"]));
        assert_eq!(kind("Tmp").0, Temperature);
        // SparkFun OpenLog Artemis.
        let ola = "rtcDate,rtcTime,aX,aY,aZ,gX,gY,gZ,mX,mY,mZ,imu_degC,output_Hz";
        assert_eq!(gyro_axes(ola), xyz(["gX", "gY", "gZ"]));
        assert_eq!(
            ["mY", "imu_degC", "output_Hz", "rtcDate"].map(|n| kind(n).0),
            [Magnetometer, Temperature, Other, Time]
        );
        // `rostopic echo -p` of sensor_msgs/Imu: covariances and the orientation are not rates.
        let ros = "%time,field.header.seq,field.header.stamp,field.header.frame_id,field.orientation.x,\
                   field.orientation.w,field.orientation_covariance0,field.angular_velocity.x,\
                   field.angular_velocity.y,field.angular_velocity.z,field.angular_velocity_covariance0,\
                   field.linear_acceleration.x";
        let ros: String = ros.split_whitespace().collect();
        assert_eq!(
            gyro_axes(&ros),
            xyz(["field.angular_velocity.x", "field.angular_velocity.y", "field.angular_velocity.z"])
        );
        assert_eq!(kind("field.linear_acceleration.x"), (Accelerometer, Some(X)));
        // PX4's ulog2csv of sensor_combined: the index is the axis.
        let px4 = "timestamp,gyro_rad[0],gyro_rad[1],gyro_rad[2],gyro_integral_dt,\
                   accelerometer_timestamp_relative,accelerometer_m_s2[0],accelerometer_clipping";
        let px4: String = px4.split_whitespace().collect();
        assert_eq!(gyro_axes(&px4), xyz(["gyro_rad[0]", "gyro_rad[1]", "gyro_rad[2]"]));
        assert_eq!(kind("accelerometer_m_s2[0]"), (Accelerometer, Some(X)));
        // Kalibr's imu.csv (alpha is the specific force), Android's Sensor Logger, body rates.
        assert_eq!(gyro_axes("timestamp,omega_x,omega_y,omega_z,alpha_x"), xyz(["omega_x", "omega_y", "omega_z"]));
        assert_eq!(kind("alpha_y"), (Accelerometer, Some(Y)));
        assert_eq!(["time", "seconds_elapsed", "z"].map(kind), [(Time, None), (Time, None), (Unknown, Some(Z))]);
        assert_eq!(["roll_rate", "yaw_rate_dps", "pitch"].map(kind), [(Gyro, Some(X)), (Gyro, Some(Z)), (Other, None)]);
    }

    #[test]
    fn axes_parse_and_print() {
        assert_eq!("Z".parse::<Axis>(), Ok(Z));
        assert!("w".parse::<Axis>().unwrap_err().contains("expected x, y or z"));
        assert_eq!(Axis::Y.to_string(), "y");
        assert_eq!(Role::Magnetometer.to_string(), "magnetometer");
    }

    #[test]
    fn accelerometer_units_from_the_names() {
        for (name, f) in [
            ("Accelerometer X (g)", STANDARD_GRAVITY),
            ("acc_x_g", STANDARD_GRAVITY),
            ("accel_y [mg]", 1e-3 * STANDARD_GRAVITY),
            ("a_RS_S_x [m s^-2]", 1.0),
            ("Acceleration x (m/s^2)", 1.0),
            ("ax", 1.0),
            ("Acc_Z", 1.0),
        ] {
            assert_eq!(classify(name).role, Accelerometer, "{name}");
            assert_eq!(accel_to_m_s2(name), f, "{name}");
        }
        let kinds: Vec<ColumnKind> = ["time", "gx", "ax", "ay", "temp"].map(classify).to_vec();
        assert_eq!(accel_columns(&kinds, |i| i != 0), vec![2, 3]);
    }

    #[test]
    fn rate_columns_are_the_gyros_else_the_unnamed() {
        let kinds: Vec<ColumnKind> = ["time", "gx", "ax", "temp"].map(classify).to_vec();
        assert_eq!(rate_columns(&kinds, |i| i != 0), vec![1]);
        let kinds: Vec<ColumnKind> = ["time_s", "a", "b", "truth", "acc_x"].map(classify).to_vec();
        assert_eq!(rate_columns(&kinds, |i| i != 0), vec![1, 2]);
    }
}
