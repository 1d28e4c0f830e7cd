//! stage: setup
