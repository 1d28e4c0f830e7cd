//! The one test binary: each module is a behaviour area.
mod case_errors;
mod mesh_doctor;
