//! thermogran's engine: DEM of spheres against STL triangle-mesh walls with contact
//! thermomechanics. It holds everything a run needs and nothing of the command line, the
//! terminal or the plots, which are the `thermogran` application crate's.
//!
//! The folders are the stages of the data flow (docs/architecture.md#stages):
//! case file → [`case`] → [`setup`] (Scene) → every step: [`neighbor`] → [`contact`] →
//! [`laws`] → [`heat`] → [`integrate`] → [`output`]; [`pool`] keeps
//! the worker threads of a multi-threaded run awake between the passes of a step and holds
//! what the passes share to schedule and write in parallel.
//!
//! In time, one step ([`sim::Simulation::advance_on`], docs/architecture.md#one-step) is
//! three stages, in this order:
//! 1. start: what the last step left to the next sweep (the reverse pair shares, the
//!    second half-kick, the temperature update) fused with this step's first half-kick
//!    and drift ([`integrate`]); the mesh poses at the new time ([`mesh`]); the particles
//!    that left the domain made inert; a neighbour build ([`neighbor`]) only when a
//!    particle or a mesh moved more than the skin allows;
//! 2. contacts: the wall then the pair contact forces with the step's conduction
//!    ([`contact`], evaluating [`laws`]), the compaction under them, the impacts
//!    ([`breakage`]) and, on the last step of a call, the loads on the meshes;
//! 3. end: with surface heating (whose energies need the final velocities) or a
//!    sub-stepped thermal update, the second half-kick and the heat passes ([`heat`]) now;
//!    what remains is handed to the next step's start, or completed before `advance`
//!    returns, so that between calls every step is whole.
//!
//! Outputs are written between calls of `advance` ([`output`]; the application's driver
//! decides when).

#![warn(missing_docs)]

pub mod breakage;
pub mod case;
pub mod contact;
pub mod error;
pub mod fuzz_entry;
pub mod heat;
pub mod integrate;
pub mod laws;
pub mod mesh;
pub mod neighbor;
pub mod output;
pub mod parallel;
pub mod particles;
pub mod pool;
pub mod setup;
pub mod sim;
