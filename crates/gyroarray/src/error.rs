//! Error types of the engine.
//!
//! Construction errors (bad parameters) are [`ConfigError`]; they name the parameter, by its
//! configuration key where there is one, and say what was expected. Errors while running a
//! filter over data are [`crate::filter::FilterError`] (one sample) and
//! [`crate::filter::SampleError`] (which sample of a series).

/// A parameter was missing, out of range or inconsistent with another, or the data are too
/// short for the parameters.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// `field` holds a value that is not allowed.
    #[error("{field}: {why}")]
    Invalid {
        /// The configuration key (a dotted path such as `gyro[2].noise.arw_deg_sqrt_h`).
        field: String,
        /// What was wrong and what was expected.
        why: String,
    },
    /// The data (or a window of it) are too short for what was asked (a transform's depth, a
    /// filter's length).
    #[error("{why}")]
    TooShort {
        /// The samples there are.
        samples: usize,
        /// What is needed, and why.
        why: String,
    },
}

impl ConfigError {
    /// A new [`ConfigError::Invalid`].
    pub fn invalid(field: impl Into<String>, why: impl Into<String>) -> Self {
        Self::Invalid { field: field.into(), why: why.into() }
    }

    /// A new [`ConfigError::TooShort`].
    pub fn too_short(samples: usize, why: impl Into<String>) -> Self {
        Self::TooShort { samples, why: why.into() }
    }

    /// What was wrong, without the key.
    pub fn why(&self) -> &str {
        match self {
            Self::Invalid { why, .. } | Self::TooShort { why, .. } => why,
        }
    }

    /// The key the error is about (`length` for [`ConfigError::TooShort`]: the data's).
    pub fn field(&self) -> &str {
        match self {
            Self::Invalid { field, .. } => field,
            Self::TooShort { .. } => "length",
        }
    }

    /// The same error about the key `field` instead (a parameter that is passed on under
    /// another name, such as a sliding window that is the length of the signal it denoises).
    pub fn renamed(self, field: impl Into<String>) -> Self {
        Self::Invalid { field: field.into(), why: self.why().to_string() }
    }
}
