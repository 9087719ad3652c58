//! Checkpoint and restart: everything the next step depends on, so that a run restored from
//! a checkpoint continues bit-identically to the uninterrupted one (test
//! `restart_is_bit_identical_to_the_uninterrupted_run`).
//!
//! What carries over between steps (see `Solver::step_dt` and `Solver::compute_forces`): the
//! [`State`] (particles, `u`, every registered field, `t`, `step`, `boundary_work`), `dt0`,
//! `dt_last`, the counters, `had_neighbours`, `L(v^n)` and the velocity gradient the
//! viscosity saw in the last force evaluation (`l_half` of the previous step, `L(v^0)` at
//! step 0), the energy-growth guard's scale `energy_scale0` (from the initial state, so a
//! restarted run judges growth as the uninterrupted one does), and the packages' own data ([`Package::save_state`](super::packages::Package::save_state)). The
//! rest is rebuilt on restore: the kernels from the smoothing tensors, the neighbour lists by
//! a fresh search (the Verlet filter keeps the per-pair order of a fresh search, so the sums
//! over pairs add in the same order: `neighbour_skin_does_not_change_results` in
//! `solver/tests.rs`), the operator, and the forces, by `compute_forces` with the saved
//! `l_half`.
//!
//! **File format** (version [`FORMAT_VERSION`]): the magic [`MAGIC`], the format version (u32
//! little endian), the payload length (u64 LE), the FNV-1a 64 hash of the payload (u64 LE),
//! and the payload: a postcard-encoded header (dimension, particle count, scene hash, step,
//! time), then the postcard-encoded [`Checkpoint`]. A checkpoint of another format version,
//! dimension, scene or particle count is refused with an error saying which; a truncated or
//! corrupted file fails the length or the hash check.

use std::path::Path;

use serde::{Deserialize, Serialize};

use super::fields::FieldRecord;
use super::{Solver, State};
use crate::linalg::{Mat, Vect};

/// The first bytes of a checkpoint file.
pub const MAGIC: &[u8; 8] = b"SPHCKPT\0";
/// The format version this build writes and reads.
/// Version 3: the hourglass package also saves its per-particle moduli and reset count.
pub const FORMAT_VERSION: u32 = 3;
/// Bytes before the payload: magic, version, payload length, payload hash.
const PREAMBLE: usize = 8 + 4 + 8 + 8;

/// Why a checkpoint could not be written, read or restored.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CheckpointError {
    /// Reading or writing the file failed.
    #[error("{0}")]
    Io(String),
    /// Not a checkpoint, truncated, or corrupted.
    #[error("not a valid checkpoint: {0}")]
    Corrupt(String),
    /// Written by another format version.
    #[error("checkpoint format version {found}, this build reads version {expected}")]
    Version {
        /// Version in the file.
        found: u32,
        /// Version this build reads.
        expected: u32,
    },
    /// From another run: `what` (scene, dimension, particles, fields, packages) differs.
    #[error("checkpoint from another run: its {what} is {found}, this run's is {expected}")]
    Mismatch {
        /// What differs.
        what: &'static str,
        /// In the checkpoint.
        found: String,
        /// In this run.
        expected: String,
    },
    /// The forces could not be evaluated at the restored state.
    #[error("restored state: {0}")]
    Simulation(String),
}

/// FNV-1a 64 of `bytes`: a hash fixed by its definition (stable across builds and
/// platforms, unlike `std`'s hasher), for the payload check and the scene hash.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= b as u64;
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// The hash of a scene a checkpoint carries: FNV-1a 64 of the scene file's text, so any edit
/// of the file (physics, output times, even a comment) makes its checkpoints refused.
pub fn scene_hash(scene_text: &str) -> u64 {
    fnv1a64(scene_text.as_bytes())
}

#[derive(Serialize, Deserialize)]
struct Header {
    dimension: u32,
    particles: u64,
    scene_hash: u64,
    step: u64,
    t: f64,
}

/// Everything a [`Solver`] of the same scene needs to continue a run bit-identically (see
/// the module docs); made by [`Solver::checkpoint`], applied by [`Solver::restore`].
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Checkpoint<const D: usize> {
    /// Hash of the scene ([`scene_hash`]), checked by [`Checkpoint::from_bytes`]; 0 until set.
    pub scene_hash: u64,
    /// Opaque data of the program driving the run (the CLI keeps its output counter and
    /// initial diagnostics here); empty unless set.
    pub driver: Vec<u8>,
    pub(super) x: Vec<Vect<D>>,
    pub(super) v: Vec<Vect<D>>,
    pub(super) m: Vec<f64>,
    pub(super) rho: Vec<f64>,
    pub(super) g: Vec<Mat<D>>,
    pub(super) body: Vec<u32>,
    pub(super) material: Vec<u32>,
    pub(super) id: Vec<u32>,
    pub(super) u: Vec<f64>,
    pub(super) fields: Vec<FieldRecord>,
    pub(super) t: f64,
    pub(super) step: u64,
    pub(super) boundary_work: f64,
    pub(super) dt0: Option<f64>,
    pub(super) dt_last: f64,
    pub(super) fallbacks_total: u64,
    pub(super) isolated_events: u64,
    pub(super) had_neighbours: Vec<bool>,
    pub(super) energy_scale0: f64,
    pub(super) l_cur: Vec<Mat<D>>,
    pub(super) l_half: Vec<Mat<D>>,
    /// Hoop rates beside `l_cur` and `l_half` (RZ; empty otherwise): `h_half` was taken at
    /// the previous positions and cannot be recomputed from the state.
    pub(super) h_cur: Vec<f64>,
    pub(super) h_half: Vec<f64>,
    /// The internal energy the end-of-step forces were evaluated with (between the two
    /// halves of the energy update; empty at step 0, where it is `u`).
    pub(super) u_forces: Vec<f64>,
    /// (package name, its `save_state` bytes), in plan order.
    pub(super) packages: Vec<(String, Vec<u8>)>,
}

impl<const D: usize> Checkpoint<D> {
    /// Time of the checkpointed state.
    pub fn time(&self) -> f64 {
        self.t
    }

    /// Steps taken up to the checkpointed state.
    pub fn step(&self) -> u64 {
        self.step
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True if there are no particles.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// The file's bytes (see the module docs).
    pub fn to_bytes(&self) -> Result<Vec<u8>, CheckpointError> {
        let enc = |e: postcard::Error| CheckpointError::Io(format!("cannot encode the checkpoint: {e}"));
        let header = Header {
            dimension: D as u32,
            particles: self.len() as u64,
            scene_hash: self.scene_hash,
            step: self.step,
            t: self.t,
        };
        let mut payload = postcard::to_stdvec(&header).map_err(enc)?;
        payload.extend(postcard::to_stdvec(self).map_err(enc)?);
        let mut out = Vec::with_capacity(PREAMBLE + payload.len());
        out.extend_from_slice(MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        out.extend_from_slice(&fnv1a64(&payload).to_le_bytes());
        out.extend(payload);
        Ok(out)
    }

    /// Decode a checkpoint, refusing one of another format version or dimension, of another
    /// scene (if `scene_hash` is given), or a truncated or corrupted one.
    pub fn from_bytes(bytes: &[u8], scene_hash: Option<u64>) -> Result<Self, CheckpointError> {
        let corrupt = |s: String| CheckpointError::Corrupt(s);
        if bytes.len() < MAGIC.len() || &bytes[..MAGIC.len()] != MAGIC {
            return Err(corrupt("it does not start with the checkpoint magic".into()));
        }
        if bytes.len() < PREAMBLE {
            return Err(corrupt(format!("truncated: {} bytes", bytes.len())));
        }
        let word = |a: usize, b: usize| {
            bytes[a..b]
                .iter()
                .rev()
                .fold(0u64, |acc, &x| (acc << 8) | x as u64)
        };
        let version = word(8, 12) as u32;
        if version != FORMAT_VERSION {
            return Err(CheckpointError::Version {
                found: version,
                expected: FORMAT_VERSION,
            });
        }
        let len = word(12, 20);
        let payload = &bytes[PREAMBLE..];
        if payload.len() as u64 != len {
            return Err(corrupt(format!(
                "truncated or extended: payload of {} bytes, the header says {len}",
                payload.len()
            )));
        }
        if fnv1a64(payload) != word(20, 28) {
            return Err(corrupt("the payload does not match its hash (corrupted)".into()));
        }
        let (header, rest): (Header, &[u8]) =
            postcard::take_from_bytes(payload).map_err(|e| corrupt(format!("header: {e}")))?;
        if header.dimension != D as u32 {
            return Err(CheckpointError::Mismatch {
                what: "dimension",
                found: header.dimension.to_string(),
                expected: D.to_string(),
            });
        }
        if let Some(h) = scene_hash {
            if header.scene_hash != h {
                return Err(CheckpointError::Mismatch {
                    what: "scene hash",
                    found: format!("{:016x}", header.scene_hash),
                    expected: format!("{h:016x}"),
                });
            }
        }
        let c: Self = postcard::from_bytes(rest).map_err(|e| corrupt(format!("body: {e}")))?;
        let n = c.len();
        let lens = [
            c.v.len(),
            c.m.len(),
            c.rho.len(),
            c.g.len(),
            c.body.len(),
            c.material.len(),
            c.id.len(),
            c.u.len(),
            c.had_neighbours.len(),
            c.l_cur.len(),
            c.l_half.len(),
        ];
        let hoop_ok = [c.h_cur.len(), c.h_half.len(), c.u_forces.len()]
            .iter()
            .all(|&l| l == 0 || l == n);
        if header.particles != n as u64 || lens.iter().any(|&l| l != n) || !hoop_ok {
            return Err(corrupt("per-particle arrays of different lengths".into()));
        }
        Ok(c)
    }

    /// Write atomically to `path`: into a temporary file beside it, then renamed over it, so
    /// an interrupted write never leaves a partial checkpoint under the name.
    pub fn write(&self, path: &Path) -> Result<(), CheckpointError> {
        let bytes = self.to_bytes()?;
        let name = path
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        let tmp = path.with_file_name(format!(".{name}.tmp"));
        let io =
            |e: std::io::Error, p: &Path| CheckpointError::Io(format!("cannot write {}: {e}", p.display()));
        {
            use std::io::Write;
            let mut f = std::fs::File::create(&tmp).map_err(|e| io(e, &tmp))?;
            f.write_all(&bytes).map_err(|e| io(e, &tmp))?;
            f.sync_all().map_err(|e| io(e, &tmp))?;
        }
        std::fs::rename(&tmp, path).map_err(|e| io(e, path))
    }

    /// Read and decode the checkpoint file `path` (see [`Checkpoint::from_bytes`]).
    pub fn read(path: &Path, scene_hash: Option<u64>) -> Result<Self, CheckpointError> {
        let bytes = std::fs::read(path)
            .map_err(|e| CheckpointError::Io(format!("cannot read {}: {e}", path.display())))?;
        Self::from_bytes(&bytes, scene_hash)
    }
}

impl<const D: usize> Solver<D> {
    /// A checkpoint of everything the next step depends on (see the module docs); its
    /// `scene_hash` is 0 until the caller sets it.
    pub fn checkpoint(&self) -> Result<Checkpoint<D>, CheckpointError> {
        let st = &self.state;
        let p = &st.particles;
        let packages = self
            .plan
            .packages
            .iter()
            .map(|pkg| {
                pkg.save_state()
                    .map(|b| (pkg.name().to_owned(), b))
                    .map_err(|e| CheckpointError::Io(format!("package {}: {e}", pkg.name())))
            })
            .collect::<Result<_, _>>()?;
        Ok(Checkpoint {
            scene_hash: 0,
            driver: Vec::new(),
            x: p.x.clone(),
            v: p.v.clone(),
            m: p.m.clone(),
            rho: p.rho.clone(),
            g: p.g.clone(),
            body: p.body.clone(),
            material: p.material.clone(),
            id: p.id.clone(),
            u: st.u.clone(),
            fields: st.fields.to_records().map_err(CheckpointError::Io)?,
            t: st.t,
            step: st.step,
            boundary_work: st.boundary_work,
            dt0: self.dt0,
            dt_last: self.dt_last,
            fallbacks_total: self.fallbacks_total,
            isolated_events: self.isolated_events,
            had_neighbours: self.had_neighbours.clone(),
            energy_scale0: self.energy_scale0,
            l_cur: self.l_cur.clone(),
            l_half: self.l_half.clone(),
            h_cur: self.h_cur.clone(),
            h_half: self.h_half.clone(),
            u_forces: self.u_forces.clone(),
            packages,
        })
    }

    /// Continue from checkpoint `c` in this solver, which must be built for the same scene
    /// (same particle count, fields and plan of packages; the caller checks the scene hash,
    /// [`Checkpoint::from_bytes`]). On a mismatch the solver is unchanged; the next step is
    /// the one the checkpointed run would have taken.
    pub fn restore(&mut self, c: &Checkpoint<D>) -> Result<(), CheckpointError> {
        if c.len() != self.len() {
            return Err(CheckpointError::Mismatch {
                what: "particle count",
                found: c.len().to_string(),
                expected: self.len().to_string(),
            });
        }
        self.restore_rows(c)
    }

    /// [`Solver::restore`] of a checkpoint of any particle count (a rank's particles and
    /// halo, `solver/rows.rs`): the integrator's per-particle arrays follow its count.
    pub(super) fn restore_rows(&mut self, c: &Checkpoint<D>) -> Result<(), CheckpointError> {
        let n = c.len();
        let names: Vec<&str> = self.plan.packages.iter().map(|p| p.name()).collect();
        let saved: Vec<&str> = c.packages.iter().map(|(name, _)| name.as_str()).collect();
        if names != saved {
            return Err(CheckpointError::Mismatch {
                what: "plan of packages",
                found: saved.join(", "),
                expected: names.join(", "),
            });
        }
        let mut fields = self.state.fields.clone();
        fields
            .load_records(&c.fields)
            .map_err(|e| CheckpointError::Mismatch {
                what: "field registry",
                found: e,
                expected: "the fields of this scene".into(),
            })?;
        if let Some((name, len)) = fields.lengths().find(|&(_, l)| l != n) {
            return Err(CheckpointError::Corrupt(format!(
                "field `{name}` has {len} values for {n} particles"
            )));
        }
        let particles = crate::particles::Particles {
            x: c.x.clone(),
            v: c.v.clone(),
            m: c.m.clone(),
            rho: c.rho.clone(),
            g: c.g.clone(),
            body: c.body.clone(),
            material: c.material.clone(),
            id: c.id.clone(),
        };
        self.state = State {
            particles,
            u: c.u.clone(),
            fields,
            t: c.t,
            step: c.step,
            boundary_work: c.boundary_work,
        };
        for (pkg, (_, bytes)) in self.plan.packages.iter_mut().zip(&c.packages) {
            pkg.load_state(&self.state, &self.materials, bytes)
                .map_err(|e| CheckpointError::Corrupt(format!("package {}: {e}", pkg.name())))?;
        }
        self.p_total.resize(n, 0.0);
        self.sv.resize(n, Mat::<D>::zeros());
        self.force.resize(n, Vect::<D>::zeros());
        self.l_tmp.resize(n, Mat::<D>::zeros());
        // Fresh kernels, candidate search, operator (as after a re-sort).
        self.verlet.invalidate();
        self.kc.built = false;
        self.rebuild_operator();
        self.fallbacks_total = c.fallbacks_total;
        self.dt0 = c.dt0;
        self.dt_last = c.dt_last;
        self.isolated_events = c.isolated_events;
        self.had_neighbours.clone_from(&c.had_neighbours);
        self.energy_scale0 = c.energy_scale0;
        self.l_cur.clone_from(&c.l_cur);
        self.l_half.clone_from(&c.l_half);
        self.h_cur.clone_from(&c.h_cur);
        self.h_half.clone_from(&c.h_half);
        // The forces of the end of the checkpointed step: the viscosity saw `l_half`, or
        // `L(v^0)` before the first step (`Solver::new`; `l_half` is still zero then).
        let r = if self.state.step == 0 {
            let (l0, h0) = (self.l_cur.clone(), self.h_cur.clone());
            self.compute_forces(&l0, &h0)
        } else {
            // With the internal energy those forces saw (a u-dependent EOS, the sound speed
            // of the viscosity and penalties), then back to the state's.
            let l = std::mem::take(&mut self.l_half);
            let h = std::mem::take(&mut self.h_half);
            self.u_forces.clone_from(&c.u_forces);
            let u = if c.u_forces.len() == n {
                Some(std::mem::replace(&mut self.state.u, c.u_forces.clone()))
            } else {
                None
            };
            let r = self.compute_forces(&l, &h);
            if let Some(u) = u {
                self.state.u = u;
            }
            self.l_half = l;
            self.h_half = h;
            r
        };
        r.map_err(|e| CheckpointError::Simulation(e.to_string()))?;
        // The checkpointed state passed every guard.
        if self.keep_last_good {
            self.last_good = Some(self.state.clone());
        }
        Ok(())
    }
}

impl<const D: usize> Solver<D> {
    /// Every bit of the state and of the diagnostics the next steps could differ in
    /// (positions, velocities, smoothing tensors, densities, internal energies, ids, every
    /// registered field, time, boundary work, energies and counters): what a restart's
    /// bit-identity is judged on.
    pub fn state_bits(&self) -> Result<Vec<u64>, String> {
        let st = &self.state;
        // The per-particle part is the rows' (one definition of what a particle's state is).
        let all: Vec<usize> = (0..st.particles.len()).collect();
        let mut b = self.export_rows(&all).state_bits()?;
        let d = self.diagnostics();
        b.extend(
            [
                st.t,
                st.boundary_work,
                d.total,
                d.hourglass_energy,
                d.penalty_energy,
                d.eps_p_max,
            ]
            .map(f64::to_bits),
        );
        b.extend([st.step, d.fallbacks_total, d.limited_total, d.isolated_events]);
        Ok(b)
    }
}

#[cfg(test)]
mod tests;
