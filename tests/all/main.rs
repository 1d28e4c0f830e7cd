//! The one test binary: each module is a behaviour area.
mod mesh_doctor;
mod case_errors;
mod output_h5;
