//! A run decomposed over the ranks of a [`Comm`] (METHOD.md §17): each rank steps the
//! particles of one contiguous range of the Morton order and a halo of the others' particles
//! around them, and every owned particle's state is bit-identical to the undecomposed run's.
//!
//! **Why it is bit-identical.** Every per-particle quantity is a sum over the particle's
//! neighbour list in increasing index order (`neighbours`), so a rank whose particles keep the
//! global order, and that holds every particle the quantity depends on, computes it with the
//! same operations in the same order. The ranks vote the time step (`min` is exact), re-sort
//! along the Morton curve quantised on one global box (`Solver::step_dt_with`), and count only
//! their own particles.
//!
//! **This first version** refreshes the halo after every step and rebuilds the rank's solver
//! from rows ([`Solver::import_rows`], as a restart does). The halo must then hold every
//! particle within the reach of one whole step's chain of dependencies: six support radii
//! ([`HALO_DEPTH`]). The global order is kept as a table from particle id to position, on
//! every rank (8 bytes per particle), renewed at each re-sort from every rank's keys.
//! Packages with per-particle data of their own (penalties, hourglass control) are refused.

use std::ops::Range;

use super::comm::{all_any, all_bounds, all_min, Comm};
use crate::diagnostics::{Diagnostics, FailureCause, SimulationError};
use crate::linalg::Vect;
use crate::run::Stopped;
use crate::solver::rows::Rows;
use crate::solver::Solver;

/// Halo depth in largest search radii: the chain of one step from the state at its start to
/// the state at its end (forces at `x^n` two hops, `v^{n+1/2}` and its rate three, the
/// operator at `x^{n+1}` four, the forces there five, `L(v^{n+1})` and `u^{n+1}` six).
pub const HALO_DEPTH: f64 = 6.0;

/// The packages a decomposed run supports today: their data are registered fields, or
/// counters of owned particles. Prescribed particles, walls and penalties book boundary work
/// and energies as running sums, which the ranks do not yet add in one order.
pub const SUPPORTED_PACKAGES: &[&str] = &["eos", "viscosity", "strength", "smoothing"];

/// Why a decomposed run stopped.
#[derive(Debug, thiserror::Error)]
pub enum DecompError {
    /// The scene uses physics the decomposition does not carry yet.
    #[error("`{0}` is not supported by a decomposed run yet (packages supported: {list})", list = SUPPORTED_PACKAGES.join(", "))]
    Unsupported(String),
    /// A particle id appears twice: the global order is kept by id.
    #[error("particle id {0} appears twice; a decomposed run needs distinct ids")]
    DuplicateId(u32),
    /// The run failed on a rank (the first failing rank's error, on every rank).
    #[error("{0}")]
    Simulation(SimulationError),
    /// Rows could not be encoded, decoded or imported.
    #[error("rank {rank}: {message}")]
    Exchange {
        /// The rank.
        rank: usize,
        /// What failed.
        message: String,
    },
}

/// One rank of a decomposed run.
pub struct Decomposed<'c, const D: usize> {
    comm: &'c dyn Comm,
    /// Owned and halo particles, in the global order.
    solver: Solver<D>,
    /// Position in the global order of the particle of each id (every rank alike).
    key_of_id: Vec<u64>,
    /// Rank `r` owns the global positions `bounds[r]..bounds[r + 1]`.
    bounds: Vec<u64>,
    /// Per rank, particles owned and held (owned plus halo), as of the last
    /// [`Decomposed::mirror_into`].
    layout: std::cell::RefCell<Vec<(u64, u64)>>,
}

impl<'c, const D: usize> Decomposed<'c, D> {
    /// Split `full`, the whole run's solver as every rank builds it from the scene, into this
    /// rank's part: the Morton order cut into `comm.size()` ranges of equal work (neighbour
    /// count), this rank's range and its halo.
    pub fn new(comm: &'c dyn Comm, full: Solver<D>) -> Result<Self, DecompError> {
        for name in full.plan().names() {
            if !SUPPORTED_PACKAGES.contains(&name) {
                return Err(DecompError::Unsupported(format!("package {name}")));
            }
        }
        // The hoop factors' near-axis reach and the fixed step's stability check are taken
        // over all particles: not yet reduced over ranks.
        if full.config.geometry == crate::solver::Geometry::Axisymmetric {
            return Err(DecompError::Unsupported("axisymmetric geometry".into()));
        }
        if full.config.fixed_dt.is_some() {
            return Err(DecompError::Unsupported("fixed time step".into()));
        }
        let ids = &full.state.particles.id;
        let n_ids = ids.iter().map(|&i| i as usize + 1).max().unwrap_or(0);
        let mut key_of_id = vec![u64::MAX; n_ids];
        for (k, &id) in ids.iter().enumerate() {
            if key_of_id[id as usize] != u64::MAX {
                return Err(DecompError::DuplicateId(id));
            }
            key_of_id[id as usize] = k as u64;
        }
        let weights: Vec<u64> = (0..full.len())
            .map(|i| full.neighbours().count(i) as u64)
            .collect();
        let bounds = partition(&weights, comm.size());
        let mine = bounds[comm.rank()] as usize..bounds[comm.rank() + 1] as usize;
        let rows: Vec<usize> = mine.collect();
        let owned = full.export_rows(&rows);
        let mut d = Decomposed {
            comm,
            solver: full,
            key_of_id,
            bounds,
            layout: Default::default(),
        };
        let reach = d.reach();
        d.rebuild(owned, reach)?;
        Ok(d)
    }

    /// This rank's solver (owned and halo particles).
    pub fn solver(&self) -> &Solver<D> {
        &self.solver
    }

    /// Per rank, the particles it owns and holds (owned plus halo) as of the last output
    /// ([`Decomposed::mirror_into`]): the halo measures the communication per rank.
    pub fn layout(&self) -> Vec<(u64, u64)> {
        self.layout.borrow().clone()
    }

    /// The global positions this rank owns.
    pub fn owned_range(&self) -> Range<u64> {
        self.bounds[self.comm.rank()]..self.bounds[self.comm.rank() + 1]
    }

    /// One step towards `t_end` (as [`Solver::step_towards`]), then the halo and ownership
    /// renewed. Returns the step taken; a failure on any rank fails every rank alike.
    pub fn step_towards(&mut self, t_end: f64) -> Result<f64, DecompError> {
        let comm = self.comm;
        let vote = all_min(comm, self.solver.time_step());
        let stepped = self
            .solver
            .step_to(t_end, vote)
            .and_then(|dt| self.solver.step_dt_with(dt, comm));
        agree_step(comm, stepped.as_ref().err())?;
        let dt = stepped.expect("agreed: no rank failed");
        self.check_energy()?;
        let resorted = self.solver.config.resort_every > 0
            && self
                .solver
                .state
                .step
                .is_multiple_of(self.solver.config.resort_every);
        if resorted {
            self.renumber();
        }
        let owned_now = self.owned_rows();
        let rows = self.solver.export_rows(&owned_now);
        let reach = self.reach();
        self.migrate_and_rebuild(rows, reach)?;
        Ok(dt)
    }

    /// The energy-growth guard over every rank's particles (the solver's own, METHOD.md
    /// §12.1, sees only its part): the partial sums are added in rank order, the same on every
    /// rank, so all ranks decide alike (the sums may differ from the single process's in the
    /// last bits: a threshold, not a result).
    fn check_energy(&self) -> Result<(), DecompError> {
        let comm = self.comm;
        let (bound, limit, scale) = self.solver.energy_bound();
        if limit.is_nan() || limit == f64::INFINITY {
            return Ok(());
        }
        let ((k, e), kmax, emax) = self.solver.owned_energies();
        let mut mine = Vec::with_capacity(40);
        for v in [k, e, kmax.0, emax.0] {
            mine.extend(v.to_le_bytes());
        }
        mine.extend(kmax.1.to_le_bytes());
        mine.extend(emax.1.to_le_bytes());
        let (mut kt, mut et) = (0.0, 0.0);
        let (mut kb, mut eb) = ((f64::NEG_INFINITY, u32::MAX), (f64::NEG_INFINITY, u32::MAX));
        for b in comm.all_gather(&mine) {
            let f = |k: usize| f64::from_le_bytes(b[8 * k..8 * k + 8].try_into().expect("4 values"));
            let id = |k: usize| u32::from_le_bytes(b[32 + 4 * k..36 + 4 * k].try_into().expect("2 ids"));
            kt += f(0);
            et += f(1);
            if f(2) > kb.0 {
                kb = (f(2), id(0));
            }
            if f(3) > eb.0 {
                eb = (f(3), id(1));
            }
        }
        let (which, energy, particle) = if kt > bound {
            ("kinetic", kt, kb.1)
        } else if et.abs() > bound {
            ("internal", et.abs(), eb.1)
        } else {
            return Ok(());
        };
        Err(DecompError::Simulation(SimulationError {
            step: self.solver.state.step,
            time: self.solver.state.t,
            particle,
            cause: FailureCause::EnergyGrowth {
                which,
                energy,
                limit,
                scale,
            },
        }))
    }

    /// True once the run's time is at `t_end` (as [`Solver::reached`]).
    pub fn reached(&self, t_end: f64) -> bool {
        self.solver.reached(t_end)
    }

    /// Every rank's owned rows, in the global order (on every rank).
    pub fn gather_rows(&self) -> Result<Rows<D>, DecompError> {
        let comm = self.comm;
        let mine = self
            .solver
            .export_rows(&self.owned_rows())
            .to_bytes()
            .map_err(|m| exchange(comm, m))?;
        let blocks = self.decode(comm.all_gather(&mine))?;
        Rows::concat(&blocks).map_err(|m| exchange(comm, m))
    }

    /// Put the whole run's state into `mirror` (on the rank that passes one; every rank must
    /// call this together): a solver of the same scene rebuilt from every rank's owned rows,
    /// as a restart does, for output. Returns its diagnostics with the counters summed over
    /// the ranks.
    pub fn mirror_into(&self, mirror: Option<&mut Solver<D>>) -> Result<Diagnostics, DecompError> {
        let comm = self.comm;
        let rows = self.gather_rows()?;
        let local = self.solver.diagnostics();
        let held = self.solver.len() as u64;
        let owned = self.owned_rows().len() as u64;
        let mut mine = Vec::with_capacity(40);
        for c in [
            local.fallbacks_total,
            local.limited_total,
            local.isolated_events,
            owned,
            held,
        ] {
            mine.extend(c.to_le_bytes());
        }
        let mut sums = [0u64; 3];
        let mut layout = Vec::with_capacity(comm.size());
        for b in comm.all_gather(&mine) {
            let word = |k: usize| u64::from_le_bytes(b[8 * k..8 * k + 8].try_into().expect("5 counts"));
            for (k, s) in sums.iter_mut().enumerate() {
                *s += word(k);
            }
            layout.push((word(3), word(4)));
        }
        *self.layout.borrow_mut() = layout;
        let Some(m) = mirror else {
            agree(comm, None::<&String>)?;
            return Ok(local);
        };
        m.state.t = self.solver.state.t;
        m.state.step = self.solver.state.step;
        m.state.boundary_work = self.solver.state.boundary_work;
        m.dt_last = self.solver.dt_last;
        let r = m.import_rows(&[rows], None, Vec::new());
        // The other ranks wait for the mirror's rank: they stop with it if the import fails.
        agree(comm, r.as_ref().err())?;
        m.fallbacks_total = sums[0];
        m.isolated_events = sums[2];
        let mut d = m.diagnostics();
        d.limited_total = sums[1];
        Ok(d)
    }

    /// The halo's reach: [`HALO_DEPTH`] largest search radii, 10 % more for supports that
    /// grow within the step, plus the distance particles can close in the hops taken at the
    /// end of the step (twice the fastest particle's last step, per hop).
    fn reach(&self) -> f64 {
        let comm = self.comm;
        let r = all_max(comm, self.solver.search_radius_max());
        let p = &self.solver.state.particles;
        let o = self.solver.owned();
        let v = (0..p.len())
            .filter(|&i| o.is_empty() || o[i])
            .map(|i| p.v[i].norm())
            .fold(0.0, f64::max);
        let v = all_max(comm, v);
        HALO_DEPTH * (1.1 * r + 2.0 * v * self.solver.dt_last)
    }

    /// Local indices of the owned particles, in the global order.
    fn owned_rows(&self) -> Vec<usize> {
        let o = self.solver.owned();
        (0..self.solver.len()).filter(|&i| o.is_empty() || o[i]).collect()
    }

    /// The global order after a re-sort: each rank's owned particles with their Morton keys
    /// on the global box, sorted with ties by the previous order (as `sfc::morton_order`).
    fn renumber(&mut self) {
        let comm = self.comm;
        let p = &self.solver.state.particles;
        let mine = self.owned_rows();
        let mut lo = Vect::<D>::repeat(f64::INFINITY);
        let mut hi = Vect::<D>::repeat(f64::NEG_INFINITY);
        for &i in &mine {
            lo = lo.inf(&p.x[i]);
            hi = hi.sup(&p.x[i]);
        }
        let (lo, hi) = all_bounds(comm, lo, hi);
        let x: Vec<Vect<D>> = mine.iter().map(|&i| p.x[i]).collect();
        let codes = crate::sfc::morton_keys_in(&x, &lo, &hi);
        let mut bytes = Vec::with_capacity(mine.len() * 12);
        for (&i, c) in mine.iter().zip(&codes) {
            bytes.extend(c.to_le_bytes());
            bytes.extend(p.id[i].to_le_bytes());
        }
        let mut all: Vec<(u64, u64, u32)> = Vec::new();
        for b in comm.all_gather(&bytes) {
            for r in b.chunks_exact(12) {
                let code = u64::from_le_bytes(r[..8].try_into().expect("8 bytes"));
                let id = u32::from_le_bytes(r[8..].try_into().expect("4 bytes"));
                all.push((code, self.key_of_id[id as usize], id));
            }
        }
        all.sort_unstable();
        for (k, &(_, _, id)) in all.iter().enumerate() {
            self.key_of_id[id as usize] = k as u64;
        }
    }

    /// Send each owned row (`rows`, this rank's correct particles) to its new owner, then
    /// rebuild this rank's solver from what it owns now and its halo.
    fn migrate_and_rebuild(&mut self, rows: Rows<D>, reach: f64) -> Result<(), DecompError> {
        let comm = self.comm;
        let size = comm.size();
        let mut dest: Vec<Vec<usize>> = vec![Vec::new(); size];
        for (k, &id) in rows.ids().iter().enumerate() {
            dest[self.owner(self.key_of_id[id as usize])].push(k);
        }
        let out = dest
            .iter()
            .map(|d| rows.select(d).to_bytes())
            .collect::<Result<Vec<_>, _>>()
            .map_err(|m| exchange(comm, m))?;
        let blocks = self.decode(comm.all_to_all(&out))?;
        let mut got = Rows::concat(&blocks).map_err(|m| exchange(comm, m))?;
        let keys: Vec<u64> = got.ids().iter().map(|&id| self.key_of_id[id as usize]).collect();
        let mut order: Vec<usize> = (0..got.len()).collect();
        order.sort_unstable_by_key(|&k| keys[k]);
        got = got.select(&order);
        self.rebuild(got, reach)
    }

    /// Rebuild this rank's solver from its owned rows (in the global order) and the halo the
    /// other ranks send: every owned row of theirs within `reach` of this rank's box.
    fn rebuild(&mut self, owned: Rows<D>, reach: f64) -> Result<(), DecompError> {
        let comm = self.comm;
        let size = comm.size();
        let mut lo = Vect::<D>::repeat(f64::INFINITY);
        let mut hi = Vect::<D>::repeat(f64::NEG_INFINITY);
        for x in owned.positions() {
            lo = lo.inf(x);
            hi = hi.sup(x);
        }
        let mut mine = Vec::with_capacity(16 * D);
        for v in lo.iter().chain(hi.iter()) {
            mine.extend(v.to_le_bytes());
        }
        let boxes: Vec<(Vect<D>, Vect<D>)> = comm
            .all_gather(&mine)
            .iter()
            .map(|b| {
                let v = |k: usize| f64::from_le_bytes(b[8 * k..8 * k + 8].try_into().expect("2 D values"));
                (
                    Vect::<D>::from_fn(|k, _| v(k)),
                    Vect::<D>::from_fn(|k, _| v(D + k)),
                )
            })
            .collect();
        let domain = self.solver.domain;
        let out = (0..size)
            .map(|s| {
                if s == comm.rank() {
                    return owned.select(&[]).to_bytes();
                }
                let (blo, bhi) = &boxes[s];
                let near: Vec<usize> = (0..owned.len())
                    .filter(|&k| box_distance(&domain.periodic, &owned.positions()[k], blo, bhi) <= reach)
                    .collect();
                owned.select(&near).to_bytes()
            })
            .collect::<Result<Vec<_>, _>>()
            .map_err(|m| exchange(comm, m))?;
        let halo = self.decode(comm.all_to_all(&out))?;
        let mut blocks = vec![owned];
        blocks.extend(halo);
        let all = Rows::concat(&blocks).map_err(|m| exchange(comm, m))?;
        let keys: Vec<u64> = all.ids().iter().map(|&id| self.key_of_id[id as usize]).collect();
        let mut order: Vec<usize> = (0..all.len()).collect();
        order.sort_unstable_by_key(|&k| keys[k]);
        let range = self.owned_range();
        let owned_flags: Vec<bool> = order.iter().map(|&k| range.contains(&keys[k])).collect();
        let r = self.solver.import_rows(&[all], Some(&order), owned_flags);
        agree(comm, r.as_ref().err())?;
        Ok(())
    }

    /// Rows received from the other ranks.
    fn decode(&self, bufs: Vec<Vec<u8>>) -> Result<Vec<Rows<D>>, DecompError> {
        let template = &self.solver.state.fields;
        bufs.iter()
            .map(|b| Rows::from_bytes(b, template))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|m| exchange(self.comm, m))
    }

    /// The rank owning global position `key`.
    fn owner(&self, key: u64) -> usize {
        self.bounds.partition_point(|&b| b <= key) - 1
    }
}

/// Cut `weights` (in order) into `parts` contiguous ranges of about equal sum; the bounds
/// (`parts + 1` of them, from 0 to `weights.len()`).
pub fn partition(weights: &[u64], parts: usize) -> Vec<u64> {
    let total: u64 = weights.iter().sum();
    let mut bounds = vec![0u64];
    let mut acc = 0u64;
    let mut next = 1usize;
    for (i, &w) in weights.iter().enumerate() {
        // Cut before `i` once the prefix has reached the next share.
        while next < parts && acc * parts as u64 >= total * next as u64 {
            bounds.push(i as u64);
            next += 1;
        }
        acc += w;
    }
    while bounds.len() < parts + 1 {
        bounds.push(weights.len() as u64);
    }
    bounds
}

/// Distance from `x` to the box `lo..hi`, by the nearest periodic image along periodic axes
/// (0 inside; +inf for an empty box).
fn box_distance<const D: usize>(
    periodic: &[Option<(f64, f64)>; D],
    x: &Vect<D>,
    lo: &Vect<D>,
    hi: &Vect<D>,
) -> f64 {
    let mut d2 = 0.0;
    for k in 0..D {
        if lo[k] > hi[k] {
            return f64::INFINITY;
        }
        let gap = |c: f64| (lo[k] - c).max(c - hi[k]).max(0.0);
        let g = match periodic[k] {
            Some((a, b)) => {
                let l = b - a;
                gap(x[k]).min(gap(x[k] - l)).min(gap(x[k] + l))
            }
            None => gap(x[k]),
        };
        d2 += g * g;
    }
    d2.sqrt()
}

/// The largest of every rank's `x`.
fn all_max(comm: &dyn Comm, x: f64) -> f64 {
    -all_min(comm, -x)
}

fn exchange(comm: &dyn Comm, message: String) -> DecompError {
    DecompError::Exchange {
        rank: comm.rank(),
        message,
    }
}

/// Every rank learns whether any failed; all return the first failing rank's error: that
/// rank its own, the others the same step, time and particle with the cause as text
/// ([`FailureCause::OnRank`]).
fn agree_step(comm: &dyn Comm, err: Option<&SimulationError>) -> Result<(), DecompError> {
    if !all_any(comm, err.is_some()) {
        return Ok(());
    }
    let mine = match err {
        Some(e) => {
            let mut b = Vec::new();
            b.extend(e.step.to_le_bytes());
            b.extend(e.time.to_le_bytes());
            b.extend(e.particle.to_le_bytes());
            b.extend(e.cause.to_string().into_bytes());
            b
        }
        None => Vec::new(),
    };
    let all = comm.all_gather(&mine);
    let (rank, b) = all
        .iter()
        .enumerate()
        .find(|(_, b)| !b.is_empty())
        .expect("a rank failed");
    if rank == comm.rank() {
        return Err(DecompError::Simulation(err.expect("this rank failed").clone()));
    }
    let word = |a: usize| u64::from_le_bytes(b[a..a + 8].try_into().expect("8 bytes"));
    Err(DecompError::Simulation(SimulationError {
        step: word(0),
        time: f64::from_bits(word(8)),
        particle: u32::from_le_bytes(b[16..20].try_into().expect("4 bytes")),
        cause: FailureCause::OnRank {
            rank,
            message: String::from_utf8_lossy(&b[20..]).into_owned(),
        },
    }))
}

/// Every rank learns whether any failed; all return the first failing rank's message.
fn agree<E: std::fmt::Display>(comm: &dyn Comm, err: Option<&E>) -> Result<(), DecompError> {
    if !all_any(comm, err.is_some()) {
        return Ok(());
    }
    let msg = err.map(|e| e.to_string()).unwrap_or_default();
    let all = comm.all_gather(msg.as_bytes());
    let (rank, m) = all
        .iter()
        .enumerate()
        .find(|(_, m)| !m.is_empty())
        .expect("a rank failed");
    Err(DecompError::Exchange {
        rank,
        message: String::from_utf8_lossy(m).into_owned(),
    })
}

/// [`crate::run::run_schedule`] for a decomposed run: every rank calls it together; the rank
/// that passes `mirror` gets `on_output` with the whole run's state at `t = 0` and at each
/// output time ([`Decomposed::mirror_into`]). `on_step` sees this rank's solver (time and
/// step are every rank's). The run stops between steps when `stop` says so on any rank.
pub fn run_schedule<const D: usize>(
    d: &mut Decomposed<'_, D>,
    mut mirror: Option<&mut Solver<D>>,
    schedule: &[f64],
    mut on_output: impl FnMut(&Solver<D>, usize, &Diagnostics),
    mut on_step: impl FnMut(&Solver<D>),
    stop: impl Fn() -> bool,
) -> Result<(Vec<Diagnostics>, Option<Stopped>), DecompError> {
    let mut out = Vec::new();
    let mut output =
        |d: &Decomposed<'_, D>, k: usize, m: Option<&mut Solver<D>>| -> Result<(), DecompError> {
            let has = m.is_some();
            let mut m = m;
            let diag = d.mirror_into(m.as_deref_mut())?;
            if has {
                on_output(m.expect("given"), k, &diag);
            }
            out.push(diag);
            Ok(())
        };
    output(d, 0, mirror.as_deref_mut())?;
    for (k, &t) in schedule.iter().enumerate() {
        while !d.reached(t) {
            if all_any(d.comm, stop()) {
                return Ok((out, Some(Stopped::Interrupted)));
            }
            match d.step_towards(t) {
                Ok(_) => {}
                Err(DecompError::Simulation(e)) => return Ok((out, Some(Stopped::Failed(e)))),
                Err(e) => return Err(e),
            }
            on_step(&d.solver);
        }
        output(d, k + 1, mirror.as_deref_mut())?;
    }
    Ok((out, None))
}
