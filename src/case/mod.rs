//! Stage 1: the case file (TOML) as the user wrote it, parsed and checked value by value.
//!
//! [`load_case`] reads and parses a file, [`parse_case`] a text; both run [`validate`].
//! Rules that need the loaded meshes or the time-step analysis live in `setup`.

pub mod error;
pub mod schema;
mod syntax;
pub mod validate;

pub use error::CaseError;
pub use schema::CaseFile;

use std::path::{Path, PathBuf};

/// A parsed and validated case, with its text (kept for the output attributes) and location.
#[derive(Debug, Clone)]
pub struct Case {
    pub file: CaseFile,
    pub text: String,
    /// The case file's path as given.
    pub path: PathBuf,
    /// The directory relative to which mesh files are resolved.
    pub dir: PathBuf,
}

/// Read, parse and validate a case file.
pub fn load_case(path: &Path) -> Result<Case, CaseError> {
    let text = std::fs::read_to_string(path).map_err(|cause| CaseError::Io {
        file: path.to_path_buf(),
        cause,
    })?;
    parse_case(&text, path)
}

/// Parse and validate a case text; `path` names the file in messages and locates meshes.
pub fn parse_case(text: &str, path: &Path) -> Result<Case, CaseError> {
    let file = validate::parse(text, path)?;
    validate::validate(&file, path)?;
    let dir = path
        .parent()
        .map(Path::to_path_buf)
        .unwrap_or_else(|| PathBuf::from("."));
    Ok(Case {
        file,
        text: text.to_string(),
        path: path.to_path_buf(),
        dir,
    })
}
