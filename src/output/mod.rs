//! stage: output
pub mod csv;
