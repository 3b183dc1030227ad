//! hopper-core: the science of Iida & Tedrake's compliant one-legged hopper.
//!
//! Pure and deterministic: no files, threads, clocks or printing. The modules follow the paper:
//! robot parameters ([`params`]), ground ([`terrain`]), the planar dynamics of eq. 1–5
//! ([`dynamics`]) with the hip target of eq. 5 ([`hip`]), our own Dormand–Prince integrator ([`ode`]), the hybrid simulator ([`sim`]),
//! the cycle-by-cycle [`sim::Episode`] and what a feedback policy observes ([`observe`]),
//! return-map analysis ([`analysis`]), the Q-matrix learners of §IV.A, open-loop and over observed
//! states ([`learn`]), campaign types ([`campaign`]) and the size limits of
//! a request ([`limits`]), and the leg swinging in the air that servo identification fits
//! ([`swing`]). The real robot's hip servo has its own crate, `hopper-servo`.

// Index loops mirror the formulas (Butcher tableaux, Cholesky) more plainly than iterators.
#![allow(clippy::needless_range_loop)]

pub mod analysis;
pub mod campaign;
pub mod distribution;
pub mod dynamics;
pub mod error;
pub mod generalization;
pub mod hip;
pub mod learn;
pub mod least_squares;
pub mod limits;
pub mod linear;
pub mod observe;
pub mod ode;
pub mod params;
pub mod policy;
pub mod report;
pub mod robustness;
pub mod score;
pub mod scorecard;
pub mod sim;
pub mod step_heights;
pub mod swing;
pub mod terrain;

pub use error::CoreError;
pub use params::RobotParams;
pub use sim::{simulate, Robot, SimOptions, SimResult, Start};
pub use terrain::Terrain;
