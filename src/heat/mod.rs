//! stage: heat
