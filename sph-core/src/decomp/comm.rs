//! The communicator a decomposed run talks through (METHOD.md §17): two byte-level
//! collectives, from which the decomposition builds everything it needs (halo and migration
//! exchanges, the global time step, reductions in an order that does not depend on the
//! partition).
//!
//! Three implementations: [`SelfComm`] (one rank, no communication), [`ThreadComm`] (ranks
//! as threads of one process, for tests that compare rank counts without an MPI library) and,
//! with the `mpi` feature, `MpiComm` over the system's MPI library.

use std::sync::{Arc, Barrier, Mutex};

use crate::linalg::Vect;

/// A group of ranks that exchange byte buffers. Every method is collective: each rank of the
/// group calls it, in the same order.
pub trait Comm {
    /// This rank, `0..size()`.
    fn rank(&self) -> usize;
    /// Number of ranks.
    fn size(&self) -> usize;
    /// Every rank's `mine`, in rank order.
    fn all_gather(&self, mine: &[u8]) -> Vec<Vec<u8>>;
    /// Sends `out[r]` to rank `r` (`out.len() == size()`); returns what each rank sent to
    /// this one, in rank order.
    fn all_to_all(&self, out: &[Vec<u8>]) -> Vec<Vec<u8>>;
}

/// The smallest of every rank's `x` (exact: `min` does not depend on the order).
pub fn all_min(comm: &dyn Comm, x: f64) -> f64 {
    comm.all_gather(&x.to_le_bytes())
        .iter()
        .map(|b| f64::from_le_bytes(b[..8].try_into().expect("8 bytes per rank")))
        .fold(f64::INFINITY, f64::min)
}

/// The bounding box of every rank's box `lo..hi` (exact: `min` and `max` do not depend on the
/// order). A rank with nothing to bound passes `lo = +inf`, `hi = -inf`.
pub fn all_bounds<const D: usize>(comm: &dyn Comm, lo: Vect<D>, hi: Vect<D>) -> (Vect<D>, Vect<D>) {
    let mine: Vec<u8> = lo.iter().chain(hi.iter()).flat_map(|v| v.to_le_bytes()).collect();
    let mut out = (
        Vect::<D>::repeat(f64::INFINITY),
        Vect::<D>::repeat(f64::NEG_INFINITY),
    );
    for b in comm.all_gather(&mine) {
        let v = |k: usize| f64::from_le_bytes(b[8 * k..8 * k + 8].try_into().expect("2 D values"));
        for k in 0..D {
            out.0[k] = out.0[k].min(v(k));
            out.1[k] = out.1[k].max(v(D + k));
        }
    }
    out
}

/// True on every rank if `x` is true on any.
pub fn all_any(comm: &dyn Comm, x: bool) -> bool {
    comm.all_gather(&[x as u8]).iter().any(|b| b[0] != 0)
}

/// One rank: every collective returns this rank's own data.
#[derive(Debug, Default, Clone, Copy)]
pub struct SelfComm;

impl Comm for SelfComm {
    fn rank(&self) -> usize {
        0
    }
    fn size(&self) -> usize {
        1
    }
    fn all_gather(&self, mine: &[u8]) -> Vec<Vec<u8>> {
        vec![mine.to_vec()]
    }
    fn all_to_all(&self, out: &[Vec<u8>]) -> Vec<Vec<u8>> {
        assert_eq!(out.len(), 1, "all_to_all: one buffer per rank");
        out.to_vec()
    }
}

/// Mailboxes shared by the ranks of a [`ThreadComm`] group.
struct Shared {
    barrier: Barrier,
    /// `slots[src][dst]`: what rank `src` sends to `dst` in the current collective.
    slots: Mutex<Vec<Vec<Vec<u8>>>>,
}

/// One rank of a group of ranks that are threads of this process ([`ThreadComm::group`]).
#[derive(Clone)]
pub struct ThreadComm {
    rank: usize,
    size: usize,
    shared: Arc<Shared>,
}

impl ThreadComm {
    /// The `size` ranks of a new group; give each to its own thread.
    pub fn group(size: usize) -> Vec<ThreadComm> {
        assert!(size > 0, "a group has at least one rank");
        let shared = Arc::new(Shared {
            barrier: Barrier::new(size),
            slots: Mutex::new(vec![vec![Vec::new(); size]; size]),
        });
        (0..size)
            .map(|rank| ThreadComm {
                rank,
                size,
                shared: shared.clone(),
            })
            .collect()
    }

    /// Post `out` (one buffer per destination), wait for every rank, take what was sent here,
    /// and wait again so that no rank posts the next collective before all have read.
    fn exchange(&self, out: Vec<Vec<u8>>) -> Vec<Vec<u8>> {
        self.shared.slots.lock().expect("no rank panicked")[self.rank] = out;
        self.shared.barrier.wait();
        let got = {
            let slots = self.shared.slots.lock().expect("no rank panicked");
            (0..self.size).map(|src| slots[src][self.rank].clone()).collect()
        };
        self.shared.barrier.wait();
        got
    }
}

impl Comm for ThreadComm {
    fn rank(&self) -> usize {
        self.rank
    }
    fn size(&self) -> usize {
        self.size
    }
    fn all_gather(&self, mine: &[u8]) -> Vec<Vec<u8>> {
        self.exchange(vec![mine.to_vec(); self.size])
    }
    fn all_to_all(&self, out: &[Vec<u8>]) -> Vec<Vec<u8>> {
        assert_eq!(out.len(), self.size, "all_to_all: one buffer per rank");
        self.exchange(out.to_vec())
    }
}

/// Run `f(comm)` on each rank of a [`ThreadComm`] group of `size` threads; the results in rank
/// order.
pub fn run_threads<T: Send>(size: usize, f: impl Fn(&ThreadComm) -> T + Sync) -> Vec<T> {
    let group = ThreadComm::group(size);
    std::thread::scope(|s| {
        let handles: Vec<_> = group.iter().map(|c| s.spawn(|| f(c))).collect();
        handles
            .into_iter()
            .map(|h| h.join().expect("a rank thread panicked"))
            .collect()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thread_comm_gathers_in_rank_order_and_routes_all_to_all() {
        let got = run_threads(3, |c| {
            let g = c.all_gather(&[c.rank() as u8; 2]);
            let out: Vec<Vec<u8>> = (0..c.size()).map(|d| vec![(10 * c.rank() + d) as u8]).collect();
            let a = c.all_to_all(&out);
            let m = all_min(c, 5.0 - c.rank() as f64);
            (g, a, m)
        });
        for (r, (g, a, m)) in got.into_iter().enumerate() {
            assert_eq!(g, vec![vec![0, 0], vec![1, 1], vec![2, 2]]);
            assert_eq!(a, (0..3).map(|s| vec![(10 * s + r) as u8]).collect::<Vec<_>>());
            assert_eq!(m, 3.0);
        }
    }

    #[test]
    fn self_comm_is_the_identity() {
        let c = SelfComm;
        assert_eq!(c.all_gather(b"ab"), vec![b"ab".to_vec()]);
        assert_eq!(all_min(&c, 2.5), 2.5);
        assert!(!all_any(&c, false));
    }
}
