//! The rank-count comparison under MPI: a small 2D tensor-smoothing impact (the 800 m/s case
//! of `cases/` at dx = 4 um on a narrowed plate) stepped 16 times with re-sorts at steps 7 and
//! 14, decomposed over however many ranks `mpirun` starts. Rank 0 also steps the same scene
//! undecomposed and compares every bit of the gathered state after every step; every rank
//! exits non-zero if any step differs.
//!
//! ```text
//! cargo build --release -p sph-core --features mpi --example mpi_decomposed
//! scripts/mpirun.sh -n 3 target/release/examples/mpi_decomposed
//! ```

use std::process::ExitCode;

use sph_core::decomp::{all_any, Comm, Decomposed, MpiComm};
use sph_core::run::{build_solver, solver_config};
use sph_core::scene::Scene;
use sph_core::solver::Solver;

const STEPS: usize = 16;
const RESORT_EVERY: u64 = 7;
const T_END: f64 = 0.05e-6;

/// The case file with a coarser lattice and a narrower plate (1693 particles).
fn scene_text() -> String {
    include_str!("../../cases/cylinder-impact-800-2d-tensor.toml")
        .replace("dx = 2e-6", "dx = 4e-6")
        .replace("-0.46e-3", "-0.1e-3")
        .replace("0.46e-3, 0.0]", "0.1e-3, 0.0]")
}

fn solver() -> Result<Solver<2>, String> {
    let scene = Scene::from_toml_str(&scene_text(), "mpi_decomposed").map_err(|e| e.to_string())?;
    let mut config = solver_config(&scene);
    config.resort_every = RESORT_EVERY;
    Ok(build_solver::<2>(&scene, config).map_err(|e| e.to_string())?.0)
}

/// FNV-1a of the words, to print one number per step.
fn hash(words: &[u64]) -> u64 {
    words.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, w| {
        (h ^ w).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The gathered state's bits after each step (every rank), and on rank 0 whether each equals
/// the undecomposed run's.
fn run(comm: &MpiComm) -> Result<Vec<(u64, bool)>, String> {
    let mut d = Decomposed::new(comm, solver()?).map_err(|e| e.to_string())?;
    let mut reference = if comm.rank() == 0 { Some(solver()?) } else { None };
    let mut out = Vec::new();
    for _ in 0..STEPS {
        d.step_towards(T_END).map_err(|e| e.to_string())?;
        let bits = d.gather_rows().map_err(|e| e.to_string())?.state_bits()?;
        let same = match &mut reference {
            Some(r) => {
                r.step_towards(T_END).map_err(|e| e.to_string())?;
                let all: Vec<usize> = (0..r.len()).collect();
                r.export_rows(&all).state_bits()? == bits
            }
            None => true,
        };
        out.push((hash(&bits), same));
    }
    Ok(out)
}

fn main() -> ExitCode {
    let comm = match MpiComm::init() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("mpi_decomposed: {e}");
            return ExitCode::FAILURE;
        }
    };
    let (rank, size) = (comm.rank(), comm.size());
    let result = run(&comm);
    let bad = match &result {
        Ok(steps) => steps.iter().any(|&(_, same)| !same),
        Err(_) => true,
    };
    let any_bad = all_any(&comm, bad);
    match &result {
        Ok(steps) if rank == 0 => {
            let differing = steps.iter().filter(|s| !s.1).count();
            println!(
                "mpi_decomposed: {size} ranks, {STEPS} steps, last state hash {:016x}, {differing} steps differ from the undecomposed run",
                steps.last().map_or(0, |s| s.0)
            );
        }
        Ok(_) => {}
        Err(e) => eprintln!("mpi_decomposed: rank {rank}: {e}"),
    }
    if any_bad {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}
