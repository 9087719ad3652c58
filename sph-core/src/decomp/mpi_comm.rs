//! [`Comm`] over the system's MPI library (the `mpi` feature; `scripts/install-mpi.sh`
//! installs it): one rank per process, started by `mpirun` (`scripts/mpirun.sh`).
//!
//! Each collective sends its byte counts first, so that every rank can size its receive
//! buffer, then the bytes in one variable-count call. MPI counts are `i32`: a collective
//! whose buffers, laid end to end, exceed `i32::MAX` bytes fails with
//! [`MpiCommError::TooLarge`] (or [`MpiCommError::PeerTooLarge`] on the ranks whose own
//! buffers fit) on every rank alike, before any data moves, so no rank is left waiting.

use std::marker::PhantomData;

use mpi::datatype::{Partition, PartitionMut};
use mpi::environment::Universe;
use mpi::topology::SimpleCommunicator;
use mpi::traits::*;
use mpi::{Count, Threading};

use super::comm::Comm;

/// Why [`MpiComm::init`] or a collective of [`MpiComm`] failed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum MpiCommError {
    /// MPI can be initialised once per process, and it already was.
    #[error("MPI is already initialised in this process")]
    AlreadyInitialized,
    /// The MPI library cannot let other threads run beside the one that calls it (rayon's
    /// workers do).
    #[error("the MPI library provides thread level {0:?}; MpiComm needs Funneled")]
    Threading(Threading),
    /// This rank's buffers exceed what one MPI call can address; every rank returns an error
    /// and no data was exchanged.
    #[error(
        "{op}: {what} total {bytes} bytes, over the {max} bytes one MPI call can address \
         (MPI counts are i32); no data was exchanged",
        max = i32::MAX
    )]
    TooLarge {
        /// The collective.
        op: &'static str,
        /// Which buffers.
        what: &'static str,
        /// Their total length.
        bytes: u64,
    },
    /// Other ranks' buffers exceed what one MPI call can address (each of those ranks has
    /// [`MpiCommError::TooLarge`]); no data was exchanged.
    #[error(
        "{op}: the buffers of rank(s) {ranks:?} exceed the {max} bytes one MPI call can \
         address (MPI counts are i32); no data was exchanged",
        max = i32::MAX
    )]
    PeerTooLarge {
        /// The collective.
        op: &'static str,
        /// The ranks whose buffers are too large.
        ranks: Vec<usize>,
    },
}

/// This process's rank of MPI's world communicator, as a [`Comm`].
///
/// It owns the MPI [`Universe`]: MPI is finalised when the `MpiComm` is dropped, so no
/// collective can run after that. It stays on the thread that created it (it is neither
/// `Send` nor `Sync`), which is what MPI's `Funneled` thread level, requested by
/// [`MpiComm::init`], allows: other threads may run, only this one calls MPI.
pub struct MpiComm {
    // Declared before `universe`, so dropped before MPI is finalised.
    world: SimpleCommunicator,
    universe: Universe,
    rank: usize,
    size: usize,
    _one_thread: PhantomData<*const ()>,
}

impl MpiComm {
    /// Initialise MPI (at thread level `Funneled`) and take its world communicator. Call once
    /// per process, from the thread that will run the collectives; keep the result alive for
    /// as long as ranks communicate.
    pub fn init() -> Result<MpiComm, MpiCommError> {
        let (universe, provided) =
            mpi::initialize_with_threading(Threading::Funneled).ok_or(MpiCommError::AlreadyInitialized)?;
        if !matches!(
            provided,
            Threading::Funneled | Threading::Serialized | Threading::Multiple
        ) {
            return Err(MpiCommError::Threading(provided));
        }
        let world = universe.world();
        let rank = usize::try_from(world.rank()).expect("MPI ranks are non-negative");
        let size = usize::try_from(world.size()).expect("MPI sizes are positive");
        Ok(MpiComm {
            world,
            universe,
            rank,
            size,
            _one_thread: PhantomData,
        })
    }

    /// The MPI universe, for MPI calls beyond the [`Comm`] collectives.
    pub fn universe(&self) -> &Universe {
        &self.universe
    }

    /// The world communicator, for MPI calls beyond the [`Comm`] collectives.
    pub fn world(&self) -> &SimpleCommunicator {
        &self.world
    }

    /// [`Comm::all_gather`], with an error instead of a panic when the gathered buffers
    /// exceed `i32::MAX` bytes in total (the same error on every rank).
    pub fn try_all_gather(&self, mine: &[u8]) -> Result<Vec<Vec<u8>>, MpiCommError> {
        let mut lens = vec![0u64; self.size];
        self.world.all_gather_into(&(mine.len() as u64), &mut lens[..]);
        // Every rank holds the same `lens`, so every rank takes the same branch here.
        let (counts, displs) = layout("all_gather", "the gathered buffers", &lens)?;
        let mut got = zeroed(total(&lens));
        let mine = if mine.is_empty() { &ANCHOR[..0] } else { mine };
        {
            let mut recv = PartitionMut::new(&mut got[..], &counts[..], &displs[..]);
            self.world.all_gather_varcount_into(mine, &mut recv);
        }
        Ok(split(&got, &lens))
    }

    /// [`Comm::all_to_all`], with an error instead of a panic when the buffers this rank sends,
    /// or those it receives, exceed `i32::MAX` bytes in total (an error on every rank).
    ///
    /// # Panics
    /// If `out.len() != size()`, as the other [`Comm`]s do.
    pub fn try_all_to_all(&self, out: &[Vec<u8>]) -> Result<Vec<Vec<u8>>, MpiCommError> {
        assert_eq!(out.len(), self.size, "all_to_all: one buffer per rank");
        const OP: &str = "all_to_all";
        let send_lens: Vec<u64> = out.iter().map(|b| b.len() as u64).collect();
        let mut recv_lens = vec![0u64; self.size];
        self.world.all_to_all_into(&send_lens[..], &mut recv_lens[..]);
        let mine = layout(OP, "the buffers this rank sends", &send_lens).and_then(|send| {
            layout(OP, "the buffers this rank receives", &recv_lens).map(|recv| (send, recv))
        });
        // Unlike in all_gather, each rank checked only its own buffers: agree before the
        // exchange, or the ranks that passed would wait in it for the ones that did not.
        let mut failed = vec![0u8; self.size];
        self.world
            .all_gather_into(&u8::from(mine.is_err()), &mut failed[..]);
        let ((send_counts, send_displs), (recv_counts, recv_displs)) = match mine {
            Err(e) => return Err(e),
            Ok(_) if failed.iter().any(|&f| f != 0) => {
                return Err(MpiCommError::PeerTooLarge {
                    op: OP,
                    ranks: (0..self.size).filter(|&r| failed[r] != 0).collect(),
                })
            }
            Ok(layouts) => layouts,
        };
        let mut sent = Vec::with_capacity(total(&send_lens).max(1));
        for b in out {
            sent.extend_from_slice(b);
        }
        let mut got = zeroed(total(&recv_lens));
        {
            let send = Partition::new(&sent[..], &send_counts[..], &send_displs[..]);
            let mut recv = PartitionMut::new(&mut got[..], &recv_counts[..], &recv_displs[..]);
            self.world.all_to_all_varcount_into(&send, &mut recv);
        }
        Ok(split(&got, &recv_lens))
    }
}

impl Comm for MpiComm {
    fn rank(&self) -> usize {
        self.rank
    }
    fn size(&self) -> usize {
        self.size
    }
    /// Panics where [`MpiComm::try_all_gather`] fails: the trait has no error path, and every
    /// rank fails alike, so every rank stops rather than some waiting forever.
    fn all_gather(&self, mine: &[u8]) -> Vec<Vec<u8>> {
        self.try_all_gather(mine).unwrap_or_else(|e| panic!("{e}"))
    }
    /// Panics where [`MpiComm::try_all_to_all`] fails, on every rank (see `all_gather`).
    fn all_to_all(&self, out: &[Vec<u8>]) -> Vec<Vec<u8>> {
        self.try_all_to_all(out).unwrap_or_else(|e| panic!("{e}"))
    }
}

/// MPI counts and displacements of buffers of lengths `lens` laid end to end. rsmpi counts
/// the whole concatenation as one `i32`, so its total is what must fit.
fn layout(
    op: &'static str,
    what: &'static str,
    lens: &[u64],
) -> Result<(Vec<Count>, Vec<Count>), MpiCommError> {
    let bytes = lens.iter().sum::<u64>();
    if bytes > i32::MAX as u64 {
        return Err(MpiCommError::TooLarge { op, what, bytes });
    }
    let counts: Vec<Count> = lens.iter().map(|&n| n as Count).collect();
    let displs: Vec<Count> = counts
        .iter()
        .scan(0, |at, &n| {
            let d = *at;
            *at += n;
            Some(d)
        })
        .collect();
    Ok((counts, displs))
}

// An empty `Vec` or slice of bytes points at address 1, which is OpenMPI's `MPI_IN_PLACE`:
// passed as a buffer, it would make MPI read the data from the receive buffer (or refuse the
// call). Every buffer handed to MPI therefore points into real memory, even when empty.

/// A real address for an empty send buffer.
static ANCHOR: [u8; 1] = [0];

/// `n` zero bytes in an allocation (of at least one byte, so never at address 1).
fn zeroed(n: usize) -> Vec<u8> {
    let mut v = Vec::with_capacity(n.max(1));
    v.resize(n, 0);
    v
}

/// Total of `lens`, which [`layout`] accepted (so it fits in `usize`).
fn total(lens: &[u64]) -> usize {
    lens.iter().sum::<u64>() as usize
}

/// The buffers of lengths `lens` that lie end to end in `all`.
fn split(all: &[u8], lens: &[u64]) -> Vec<Vec<u8>> {
    let mut at = 0;
    lens.iter()
        .map(|&n| {
            let b = all[at..at + n as usize].to_vec();
            at += n as usize;
            b
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layout_lays_buffers_end_to_end() {
        let (counts, displs) = layout("t", "w", &[3, 0, 5, 1]).unwrap();
        assert_eq!(counts, vec![3, 0, 5, 1]);
        assert_eq!(displs, vec![0, 3, 3, 8]);
        assert_eq!(layout("t", "w", &[]).unwrap(), (vec![], vec![]));
    }

    #[test]
    fn layout_refuses_totals_over_i32() {
        let max = i32::MAX as u64;
        assert!(layout("t", "w", &[max]).is_ok());
        let err = layout("all_gather", "the gathered buffers", &[max, 1]).unwrap_err();
        assert_eq!(
            err,
            MpiCommError::TooLarge {
                op: "all_gather",
                what: "the gathered buffers",
                bytes: max + 1
            }
        );
        assert!(err.to_string().contains("2147483648 bytes"), "{err}");
        // One buffer over u32 is refused too, not truncated.
        assert!(layout("t", "w", &[1 << 33]).is_err());
    }

    #[test]
    fn split_inverts_concat() {
        let parts = vec![b"ab".to_vec(), vec![], b"cde".to_vec()];
        assert_eq!(split(&parts.concat(), &[2, 0, 3]), parts);
    }
}
