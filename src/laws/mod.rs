//! stage: laws
