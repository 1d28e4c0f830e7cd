//! The one test binary: each module is a behaviour area.
mod case_errors;
mod chung_ooi;
mod common;
mod determinism;
mod domain_exit;
mod hard_cases;
mod heating;
mod map_png;
mod mesh_contacts;
mod mesh_doctor;
mod output_h5;
mod paraview;
mod restart;
mod run_cli;
mod run_output;
mod study;
mod wall_regression;
