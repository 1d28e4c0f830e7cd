//! stage: post — rendering results.

pub mod map;
pub mod plot;
