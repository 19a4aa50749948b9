use std::path::PathBuf;

/// What a caller could do about an input error, for a tool to word as its own options (the
/// messages of this crate name no command-line flags).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[non_exhaustive]
pub enum Hint {
    /// A missing value (empty, NaN, NA, null): [`crate::Missing::Skip`] would read it as a
    /// missing sample.
    MissingValue,
    /// Another file or topic has no sample at this time: [`crate::Missing::Skip`] would make
    /// it a missing sample.
    MissingSample,
    /// The file has no header line: give the sample rate (and pick columns by 1-based index).
    NoHeader,
    /// The time column named is not in the header: name another, or give the sample rate.
    NoTimeColumn,
    /// There is no time column: give the sample rate.
    NoRate,
    /// The time stamps have gaps: analyse the stretches apart, or fill the gaps.
    Gaps,
    /// Binary content where text was expected: a raw file needs its sample format, channel
    /// count and rate.
    Binary,
    /// A value beyond the plausible rate limit: a corrupt value, or a limit to raise.
    Implausible,
    /// A raw file needs its channel count.
    Channels,
}

/// What went wrong reading or writing a file.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum IoError {
    /// The operating system refused (missing file, permissions, disk full, ...).
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        #[source]
        source: std::io::Error,
    },
    /// The content is not what was expected at a position.
    #[error("{}:{line}:{column}: {why}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// 1-based column (1 when the whole line is meant).
        column: u64,
        /// What was found and what was expected.
        why: String,
        /// What the caller could do about it.
        hint: Option<Hint>,
    },
    /// Binary content that is not what was expected (the byte offset is in the message).
    #[error("{}: {why}", path.display())]
    Data {
        /// The file.
        path: PathBuf,
        /// What was found, where, and what was expected.
        why: String,
        /// What the caller could do about it.
        hint: Option<Hint>,
    },
    /// A value in the file is invalid (the key is named in the message).
    #[error("{}: {source}", path.display())]
    Config {
        /// The file.
        path: PathBuf,
        /// The key and what was wrong.
        #[source]
        source: gyroarray::ConfigError,
    },
}

impl IoError {
    pub(crate) fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io { path: path.into(), source }
    }

    /// Content that is wrong at a line and column of `path`.
    pub(crate) fn parse(path: &std::path::Path, line: u64, column: u64, why: impl Into<String>) -> Self {
        Self::Parse { path: path.to_path_buf(), line, column, why: why.into(), hint: None }
    }

    /// Content of `path` that is wrong, the position in `why`.
    pub(crate) fn data(path: &std::path::Path, why: impl Into<String>) -> Self {
        Self::Data { path: path.to_path_buf(), why: why.into(), hint: None }
    }

    /// The value `v` of `path`, found `at` (its place as the reader words it), beyond the
    /// plausible rate `max` (deg/s).
    pub(crate) fn implausible(path: &std::path::Path, v: f64, at: &str, max: f64) -> Self {
        Self::data(path, format!("value {v:e} {at} is beyond the plausible rate of {max} deg/s (a corrupt value?)"))
            .with_hint(Some(Hint::Implausible))
    }

    /// The same error with a hint (on the kinds that carry one).
    pub(crate) fn with_hint(mut self, h: Option<Hint>) -> Self {
        if let Self::Parse { hint, .. } | Self::Data { hint, .. } = &mut self {
            *hint = h;
        }
        self
    }

    /// What the caller could do about it, when there is something.
    pub fn hint(&self) -> Option<Hint> {
        match self {
            Self::Parse { hint, .. } | Self::Data { hint, .. } => *hint,
            Self::Io { .. } | Self::Config { .. } => None,
        }
    }

    /// True when the error is the input's fault (bad content, missing input file) rather than
    /// a failure to write.
    pub fn is_input_error(&self) -> bool {
        match self {
            Self::Io { source, .. } => matches!(
                source.kind(),
                std::io::ErrorKind::NotFound | std::io::ErrorKind::InvalidData | std::io::ErrorKind::IsADirectory
            ),
            Self::Parse { .. } | Self::Data { .. } | Self::Config { .. } => true,
        }
    }
}
