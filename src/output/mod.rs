//! stage: output
