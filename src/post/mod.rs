//! stage: post
