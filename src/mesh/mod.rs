//! Mesh walls: STL import and doctor, topology (owned edges and vertices, flat patches),
//! rigid motion, and the per-triangle wall thermal field (DESIGN.md §1.7, §2).
pub mod generate;
pub mod import;
pub mod motion;
pub mod topology;
pub mod wall;
