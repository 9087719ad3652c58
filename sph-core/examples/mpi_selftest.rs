//! Self-test of `decomp::MpiComm` under any number of MPI ranks:
//!
//! ```text
//! scripts/install-mpi.sh
//! cargo build --release -p sph-core --features mpi --example mpi_selftest
//! scripts/mpirun.sh -n 3 target/release/examples/mpi_selftest
//! ```
//!
//! Every rank checks `all_gather`, `all_to_all` (buffers of uneven lengths, some empty) and
//! `all_min` against values it can compute alone, prints one line, and exits non-zero on any
//! mismatch.

use std::process::ExitCode;

use sph_core::decomp::{all_any, all_min, Comm, MpiComm};

/// The bytes rank `src` sends to rank `dst` in the all-to-all test: `(src + 2 * dst) % 4`
/// bytes, so lengths differ between pairs and some are empty (at any rank count above 1, and
/// the self-send of rank 0 is empty at every count).
fn message(src: usize, dst: usize) -> Vec<u8> {
    let n = (src + 2 * dst) % 4;
    (0..n).map(|i| (src * 31 + dst * 7 + i) as u8).collect()
}

/// What rank `r` contributes to the all-gather test: `r % 3` bytes (rank 0's is empty).
fn gathered(r: usize) -> Vec<u8> {
    (0..r % 3).map(|i| (100 + r + i) as u8).collect()
}

fn main() -> ExitCode {
    let comm = match MpiComm::init() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("mpi_selftest: {e}");
            return ExitCode::FAILURE;
        }
    };
    let (rank, size) = (comm.rank(), comm.size());
    let mut failures: Vec<String> = Vec::new();
    let mut check = |what: &str, ok: bool| {
        if !ok {
            failures.push(what.to_string());
        }
    };

    let g = comm.all_gather(&gathered(rank));
    check("all_gather", g == (0..size).map(gathered).collect::<Vec<_>>());

    let empty = comm.all_gather(&[]);
    check("all_gather (all empty)", empty == vec![Vec::<u8>::new(); size]);

    let out: Vec<Vec<u8>> = (0..size).map(|dst| message(rank, dst)).collect();
    let a = comm.all_to_all(&out);
    check(
        "all_to_all",
        a == (0..size).map(|src| message(src, rank)).collect::<Vec<_>>(),
    );

    // Ranks that send nothing at all still receive: an empty send buffer must not be taken
    // for MPI_IN_PLACE (OpenMPI's is the address of every empty Rust slice).
    let from0: Vec<Vec<u8>> = (0..size)
        .map(|dst| {
            if rank == 0 {
                vec![dst as u8; dst + 1]
            } else {
                Vec::new()
            }
        })
        .collect();
    let b = comm.all_to_all(&from0);
    let mut want = vec![Vec::new(); size];
    want[0] = vec![rank as u8; rank + 1];
    check("all_to_all (only rank 0 sends)", b == want);

    // Messages past the shared-memory transport's eager limit (a few KiB), which take another
    // path through it (single-copy or pipelined), as halo exchanges will.
    let big = |src: usize, dst: usize| -> Vec<u8> {
        (0..(1 << 18) + 1000 * src + 10 * dst)
            .map(|i| (i * 7 + src * 13 + dst) as u8)
            .collect()
    };
    let c = comm.all_to_all(&(0..size).map(|dst| big(rank, dst)).collect::<Vec<_>>());
    check(
        "all_to_all (256 KiB per pair)",
        c == (0..size).map(|src| big(src, rank)).collect::<Vec<_>>(),
    );
    let d = comm.all_gather(&big(rank, 0));
    check(
        "all_gather (256 KiB per rank)",
        d == (0..size).map(|src| big(src, 0)).collect::<Vec<_>>(),
    );

    let none = comm.all_to_all(&vec![Vec::new(); size]);
    check("all_to_all (all empty)", none == vec![Vec::<u8>::new(); size]);

    // The smallest value sits on the last rank, so rank order cannot hide a wrong reduction.
    let m = all_min(&comm, 10.0 - rank as f64);
    check("all_min", m == 10.0 - (size - 1) as f64);

    check("all_any (last rank true)", all_any(&comm, rank + 1 == size));
    check("all_any (all false)", !all_any(&comm, false));

    // Every rank's verdict, so that each exits with the same status and rank 0 can say which
    // ranks failed.
    let verdicts = comm.all_gather(&[u8::from(!failures.is_empty())]);
    let failed: Vec<usize> = (0..size).filter(|&r| verdicts[r] != [0]).collect();

    let bytes: usize = a.iter().map(Vec::len).sum();
    if failures.is_empty() {
        println!(
            "mpi_selftest rank {rank}/{size}: ok (all_gather {:?}, all_to_all received {bytes} \
             bytes, all_min {m})",
            g.iter().map(Vec::len).collect::<Vec<_>>()
        );
    } else {
        println!("mpi_selftest rank {rank}/{size}: FAILED {}", failures.join(", "));
    }
    if failed.is_empty() {
        ExitCode::SUCCESS
    } else {
        if rank == 0 {
            eprintln!("mpi_selftest: {size} ranks, failed on rank(s) {failed:?}");
        }
        ExitCode::FAILURE
    }
}
