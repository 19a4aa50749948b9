//! Error types of the engine.
//!
//! Construction errors (bad parameters) are [`ConfigError`]; they name the parameter, by its
//! configuration key where there is one, and say what was expected.

/// A parameter was missing, out of range or inconsistent with another.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// `field` holds a value that is not allowed.
    #[error("{field}: {why}")]
    Invalid {
        /// The configuration key (a dotted path such as `gyro[2].noise.arw_deg_sqrt_h`).
        field: String,
        /// What was wrong and what was expected.
        why: String,
    },
}

impl ConfigError {
    /// A new [`ConfigError::Invalid`].
    pub fn invalid(field: impl Into<String>, why: impl Into<String>) -> Self {
        Self::Invalid { field: field.into(), why: why.into() }
    }

    /// What was wrong, without the key.
    pub fn why(&self) -> &str {
        match self {
            Self::Invalid { why, .. } => why,
        }
    }

    /// The key the error is about.
    pub fn field(&self) -> &str {
        match self {
            Self::Invalid { field, .. } => field,
        }
    }
}
