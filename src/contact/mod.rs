//! stage: contact
