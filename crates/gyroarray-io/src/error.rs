use std::path::PathBuf;

/// What went wrong reading or writing a file.
#[derive(Debug, thiserror::Error)]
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
    },
    /// Binary content that is not what was expected (the byte offset is in the message).
    #[error("{}: {why}", path.display())]
    Data {
        /// The file.
        path: PathBuf,
        /// What was found, where, and what was expected.
        why: String,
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
