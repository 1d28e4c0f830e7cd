//! STL import, mesh doctor, topology, motion, wall thermal field.
pub mod generate;
pub mod import;
