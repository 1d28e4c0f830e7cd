//! Errors about the case file: each names the file, the key and the rule.

use std::path::PathBuf;

/// Errors about the case file; every message names the file and, for a broken rule, the key and the rule.
#[derive(Debug, thiserror::Error)]
pub enum CaseError {
    /// The file cannot be read.
    /// (`cause` is in the message, not the error chain: printed once)
    #[error("{file}: cannot read the case file: {cause}")]
    Io {
        /// The case file.
        file: PathBuf,
        /// The operating system's error.
        cause: std::io::Error,
    },
    /// TOML syntax or shape (unknown key, wrong type, missing key), with the location.
    #[error("{file}: {message}")]
    Syntax {
        /// The case file.
        file: PathBuf,
        /// The parser's message, with the line and column.
        message: String,
    },
    /// A value breaks a rule. `key` is the full dotted path, e.g. `material[1].poissonsRatio`.
    #[error("{file}: `{key}`: {rule}")]
    Invalid {
        /// The case file.
        file: PathBuf,
        /// The key's full dotted path, e.g. `material[1].poissonsRatio`.
        key: String,
        /// The rule it breaks, in words (with the value found where it helps).
        rule: String,
    },
    /// The STL file a key names cannot be read or used (`cause` is in the message, not the
    /// error chain: printed once).
    #[error("{file}: `{key}`: {cause}")]
    Mesh {
        /// The case file.
        file: PathBuf,
        /// The key that names the STL file, e.g. `mesh[0].file`.
        key: String,
        /// What is wrong with the STL file (naming it; boxed: the case errors stay small).
        cause: Box<crate::mesh::import::MeshError>,
    },
}

impl CaseError {
    /// A broken rule of `key` in `file`.
    pub fn invalid(
        file: impl Into<PathBuf>,
        key: impl Into<String>,
        rule: impl Into<String>,
    ) -> Self {
        CaseError::Invalid {
            file: file.into(),
            key: key.into(),
            rule: rule.into(),
        }
    }
}
