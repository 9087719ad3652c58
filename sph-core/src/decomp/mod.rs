//! Domain decomposition (METHOD.md §17): the particles split into contiguous ranges of the
//! Morton order, one per rank, each rank stepping its own particles with a halo of the
//! others' around them, talking through a [`Comm`].

pub mod comm;
#[cfg(feature = "mpi")]
pub mod mpi_comm;
pub mod run;

pub use comm::{all_any, all_bounds, all_min, run_threads, Comm, SelfComm, ThreadComm};
#[cfg(feature = "mpi")]
pub use mpi_comm::{MpiComm, MpiCommError};
pub use run::{partition, run_schedule, DecompError, Decomposed, HALO_DEPTH};

#[cfg(test)]
mod tests;
