//! Reproducible generators for the project meshes.
