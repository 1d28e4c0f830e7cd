//! stage: post — rendering results.

pub mod map;
