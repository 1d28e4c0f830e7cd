//! stage: neighbor
