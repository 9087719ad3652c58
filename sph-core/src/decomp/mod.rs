//! Domain decomposition (METHOD.md §17): the particles split into contiguous ranges of the
//! Morton order, one per rank, each rank stepping its own particles with a halo of the
//! others' around them, talking through a [`Comm`].

pub mod comm;
pub mod run;

pub use comm::{all_any, all_bounds, all_min, run_threads, Comm, SelfComm, ThreadComm};
pub use run::{partition, DecompError, Decomposed, HALO_DEPTH};

#[cfg(test)]
mod tests;
