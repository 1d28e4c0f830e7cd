//! STL import, mesh doctor, topology, motion, wall thermal field.
pub mod import;
pub mod generate;
