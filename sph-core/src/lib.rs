//! `sph-core`: smoothed particle hydrodynamics for elastic-plastic solids under high-speed
//! impact, with a tensor smoothing length, consistency-restored gradients and variational
//! (energy-conserving) forces (Cherepanov & Gerasimov; see `ARCHITECTURE.md` for the map from
//! modules to the paper's equations).
//!
//! All code is generic over the spatial dimension `D` (1, 2 or 3) through nalgebra's fixed-size
//! types; the inner loops are monomorphised over `D` and the kernel shape.
//!
//! `METHOD.md` at the repository root states the method as this crate implements it; module
//! documentation cites its sections as `METHOD.md §N`.

// The AVX2 kernels of `neighbours` and `operator`, the disjoint-write buffer of `neighbours`
// and the per-material scatter of `solver::packages::strength` are the only unsafe code; each
// block must say why it is sound.
#![warn(clippy::undocumented_unsafe_blocks)]
#![warn(missing_docs)]

pub mod contact;
pub mod decomp;
pub mod diagnostics;
pub mod domain;
pub mod geometry;
pub mod hourglass;
pub mod kernel;
pub mod linalg;
pub mod linear_stability;
pub mod material;
pub mod measure;
pub mod neighbours;
pub mod operator;
pub mod output;
pub mod particles;
pub mod run;
pub mod scene;
pub mod sfc;
pub mod smoothing;
pub mod solver;
pub mod testsets;

pub use domain::Domain;
pub use kernel::{CubicSpline, KernelShape};
pub use linalg::{Mat, Vect};
pub use neighbours::NeighbourList;
pub use operator::{CorrectedOperator, Correction, OperatorConfig};
pub use particles::Particles;
pub use smoothing::SmoothingModel;
