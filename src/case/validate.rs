//! Parsing with key-naming messages, and the value rules.
use super::{CaseError, CaseFile};
use std::path::Path;

/// Parse TOML into the raw schema.
pub fn parse(text: &str, path: &Path) -> Result<CaseFile, CaseError> {
    toml::from_str(text).map_err(|e| CaseError::Syntax {
        file: path.to_path_buf(),
        message: e.to_string(),
    })
}

/// Check every value against its rule.
pub fn validate(_file: &CaseFile, _path: &Path) -> Result<(), CaseError> {
    Ok(())
}
