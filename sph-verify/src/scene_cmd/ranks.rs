//! `sph-verify scene` on several ranks (under `mpirun`, with the `mpi` feature; METHOD.md §17):
//! every rank builds the scene's solver and steps its part of it; rank 0 also keeps a mirror
//! of the whole run, rebuilt at every output from every rank's particles, and writes every
//! file as the single-process command does. The other ranks write nothing.
//!
//! Every collective call of rank 0 is matched by the same call on the others: both split the
//! run first, then agree that rank 0 is ready (it may fail making its folders, which the others
//! learn through [`Ready`]), then follow one schedule.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use sph_core::decomp::{all_any, Comm, Decomposed};
use sph_core::run::{build_solver, solver_config, Stopped};
use sph_core::scene::Scene;

/// What a decomposed run cannot do yet; every rank refuses alike, before any communication.
pub(super) fn refuse(scene: &Scene, restart: bool) -> Result<(), String> {
    if restart {
        return Err(format!(
            "{}: --restart is not supported on several ranks yet (METHOD.md §17.3)",
            scene.source
        ));
    }
    if scene.output.checkpoint_every.is_some() {
        return Err(format!(
            "{}: field `output.checkpoint_every`: checkpoints are not written on several ranks yet \
             (METHOD.md §17.3)",
            scene.source
        ));
    }
    Ok(())
}

/// This rank's part of the scene's run.
pub(super) fn split<'c, const D: usize>(
    comm: &'c dyn Comm,
    scene: &Scene,
) -> Result<Decomposed<'c, D>, String> {
    let (full, _) = build_solver::<D>(scene, solver_config(scene)).map_err(|e| e.to_string())?;
    Decomposed::new(comm, full).map_err(|e| format!("{}: {e}", scene.source))
}

/// Rank 0's word that its folders are made and the run starts: [`Ready::go`] before the
/// schedule; dropped without it (an early error), it tells the other ranks to stop.
pub(super) struct Ready<'c> {
    comm: &'c dyn Comm,
    said: bool,
}

impl<'c> Ready<'c> {
    pub(super) fn new(comm: &'c dyn Comm) -> Self {
        Ready {
            comm,
            said: comm.size() == 1,
        }
    }

    /// The run starts on every rank.
    pub(super) fn go(&mut self) {
        if !self.said {
            self.said = true;
            all_any(self.comm, false);
        }
    }
}

impl Drop for Ready<'_> {
    fn drop(&mut self) {
        if !self.said {
            all_any(self.comm, true);
        }
    }
}

/// A rank other than 0: the same split, the same schedule, no files.
pub(super) fn worker<const D: usize>(
    comm: &dyn Comm,
    scene: &Scene,
    interrupt: &AtomicBool,
    max_wall: Option<f64>,
) -> Result<(), String> {
    let start = Instant::now();
    let mut d = split::<D>(comm, scene)?;
    if all_any(comm, false) {
        return Err(format!("rank {}: rank 0 stopped before the run", comm.rank()));
    }
    let mut schedule = scene.output_schedule();
    let end = scene.time.end;
    if schedule.last().is_none_or(|&t| t < end * (1.0 - 1e-12)) {
        schedule.push(end);
    }
    let over_wall = || max_wall.is_some_and(|w| start.elapsed().as_secs_f64() >= w);
    let stop = || interrupt.load(Ordering::Relaxed) || over_wall();
    let (_, stopped) = sph_core::decomp::run_schedule(&mut d, None, &schedule, |_, _, _| {}, |_| {}, stop)
        .map_err(|e| e.to_string())?;
    match stopped {
        None => Ok(()),
        Some(Stopped::Interrupted) => {
            d.mirror_into(None).map_err(|e| e.to_string())?;
            Err(format!("rank {}: stopped with rank 0", comm.rank()))
        }
        Some(Stopped::Failed(e)) => Err(format!("rank {}: {e}", comm.rank())),
    }
}
