//! Rows of a solver: everything the next step of a set of particles depends on (the
//! per-particle part of a checkpoint), taken from one solver and put into another. A
//! decomposed run sends a rank's particles to the ranks that hold them as halo, and particles
//! that change owner to their new owner, as rows (METHOD.md §17).
//!
//! A solver rebuilt from rows ([`Solver::import_rows`]) is in the state a restart from a
//! checkpoint of those particles would leave it in (`solver/checkpoint.rs`): kernels,
//! neighbour lists, operator and forces rebuilt from them, the run's scalars (time, step,
//! counters, the first time step) kept from this solver.

use serde::{Deserialize, Serialize};

use super::checkpoint::{Checkpoint, CheckpointError};
use super::fields::{FieldRecord, FieldRegistry};
use super::Solver;
use crate::linalg::{Mat, Vect};

/// Declares [`Rows`] and its encoded form [`RowsWire`] with the same per-particle arrays.
macro_rules! rows_struct {
    ($($name:ident: $ty:ty),* $(,)?) => {
        /// The rows of some particles of a solver, in the order they were taken.
        #[derive(Clone, Default)]
        pub struct Rows<const D: usize> {
            $($name: Vec<$ty>,)*
            /// The registered fields of these rows ([`FieldRegistry::select`]).
            fields: FieldRegistry,
        }

        /// [`Rows`] as sent: the fields as records.
        #[derive(Serialize, Deserialize)]
        struct RowsWire<const D: usize> {
            $($name: Vec<$ty>,)*
            fields: Vec<FieldRecord>,
        }

        impl<const D: usize> Rows<D> {
            /// Encoded for sending (postcard).
            pub fn to_bytes(&self) -> Result<Vec<u8>, String> {
                let w = RowsWire::<D> {
                    $($name: self.$name.clone(),)*
                    fields: self.fields.to_records()?,
                };
                postcard::to_stdvec(&w).map_err(|e| format!("cannot encode rows: {e}"))
            }

            /// Decoded from [`Rows::to_bytes`]; `template` is a registry of the run's fields
            /// (any length).
            pub fn from_bytes(bytes: &[u8], template: &FieldRegistry) -> Result<Self, String> {
                let w: RowsWire<D> =
                    postcard::from_bytes(bytes).map_err(|e| format!("cannot decode rows: {e}"))?;
                let mut fields = template.select(&[]);
                fields.load_records(&w.fields)?;
                Ok(Rows { $($name: w.$name,)* fields })
            }

            /// Rows `rows` of these (in the order given).
            pub fn select(&self, rows: &[usize]) -> Self {
                Rows { $($name: pick(&self.$name, rows),)* fields: self.fields.select(rows) }
            }

            /// `blocks` end to end.
            pub fn concat(blocks: &[Self]) -> Result<Self, String> {
                let Some(first) = blocks.first() else {
                    return Ok(Self::default());
                };
                let mut fields = first.fields.select(&[]);
                for b in blocks {
                    fields.append(&b.fields)?;
                }
                Ok(Rows { $($name: blocks.iter().flat_map(|b| b.$name.iter().cloned()).collect(),)* fields })
            }
        }
    };
}

rows_struct! {
    x: Vect<D>,
    v: Vect<D>,
    m: f64,
    rho: f64,
    g: Mat<D>,
    body: u32,
    material: u32,
    id: u32,
    u: f64,
    had_neighbours: bool,
    l_cur: Mat<D>,
    l_half: Mat<D>,
    h_cur: f64,
    h_half: f64,
    u_forces: f64,
}

impl<const D: usize> Rows<D> {
    /// Number of rows.
    pub fn len(&self) -> usize {
        self.x.len()
    }

    /// True if there are no rows.
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }

    /// Positions of the rows.
    pub fn positions(&self) -> &[Vect<D>] {
        &self.x
    }

    /// Particle ids of the rows.
    pub fn ids(&self) -> &[u32] {
        &self.id
    }

    /// Every bit of the rows' state (positions, velocities, smoothing tensors, densities,
    /// internal energies, ids, registered fields): what the rank-count comparison is judged
    /// on.
    pub fn state_bits(&self) -> Result<Vec<u64>, String> {
        let mut b = Vec::new();
        for i in 0..self.len() {
            b.extend(
                self.x[i]
                    .iter()
                    .chain(self.v[i].iter())
                    .chain(self.g[i].iter())
                    .map(|v| v.to_bits()),
            );
            b.extend([self.rho[i].to_bits(), self.u[i].to_bits(), self.id[i] as u64]);
        }
        for r in self.fields.to_records()? {
            b.extend(r.bytes.iter().map(|&x| x as u64));
        }
        Ok(b)
    }
}

/// Rows `rows` of `v` (empty stays empty: the arrays only RZ or later steps fill).
fn pick<T: Clone>(v: &[T], rows: &[usize]) -> Vec<T> {
    if v.is_empty() {
        Vec::new()
    } else {
        rows.iter().map(|&i| v[i].clone()).collect()
    }
}

/// `v` reordered by `order` (`order[k]` is the row placed at `k`), if given.
fn ordered<T: Clone>(order: Option<&[usize]>, v: Vec<T>) -> Vec<T> {
    match order {
        Some(o) => pick(&v, o),
        None => v,
    }
}

/// `blocks`' arrays `f` end to end.
fn cat<const D: usize, T: Clone>(blocks: &[Rows<D>], f: impl Fn(&Rows<D>) -> &Vec<T>) -> Vec<T> {
    blocks.iter().flat_map(|b| f(b).iter().cloned()).collect()
}

impl<const D: usize> Solver<D> {
    /// The rows of particles `rows` (indices into this solver, in the order given).
    pub fn export_rows(&self, rows: &[usize]) -> Rows<D> {
        let st = &self.state;
        let p = &st.particles;
        Rows {
            x: pick(&p.x, rows),
            v: pick(&p.v, rows),
            m: pick(&p.m, rows),
            rho: pick(&p.rho, rows),
            g: pick(&p.g, rows),
            body: pick(&p.body, rows),
            material: pick(&p.material, rows),
            id: pick(&p.id, rows),
            u: pick(&st.u, rows),
            fields: st.fields.select(rows),
            had_neighbours: pick(&self.had_neighbours, rows),
            l_cur: pick(&self.l_cur, rows),
            l_half: pick(&self.l_half, rows),
            h_cur: pick(&self.h_cur, rows),
            h_half: pick(&self.h_half, rows),
            u_forces: pick(&self.u_forces, rows),
        }
    }

    /// Replace this solver's particles by `blocks` end to end (reordered by `order`, where
    /// `order[k]` is the row placed at `k`), of which this
    /// rank owns those marked in `owned` (empty: all), and rebuild kernels, neighbour lists,
    /// operator and forces as a restart does. Time, step, boundary work and counters stay.
    /// The packages keep their own data: a package with per-particle data of its own
    /// (hourglass control, penalties) refuses, naming itself.
    pub fn import_rows(
        &mut self,
        blocks: &[Rows<D>],
        order: Option<&[usize]>,
        owned: Vec<bool>,
    ) -> Result<(), CheckpointError> {
        let n: usize = blocks.iter().map(Rows::len).sum();
        if order.is_some_and(|o| o.len() != n) {
            return Err(CheckpointError::Corrupt(format!(
                "an order of other than {n} rows"
            )));
        }

        if !owned.is_empty() && owned.len() != n {
            return Err(CheckpointError::Corrupt(format!(
                "{} ownership flags for {n} rows",
                owned.len()
            )));
        }
        let mut fields = self.state.fields.select(&[]);
        for b in blocks {
            fields.append(&b.fields).map_err(CheckpointError::Corrupt)?;
        }
        if let Some(o) = order {
            fields.permute(o);
        }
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
        let c = Checkpoint {
            scene_hash: 0,
            driver: Vec::new(),
            x: ordered(order, cat(blocks, |b| &b.x)),
            v: ordered(order, cat(blocks, |b| &b.v)),
            m: ordered(order, cat(blocks, |b| &b.m)),
            rho: ordered(order, cat(blocks, |b| &b.rho)),
            g: ordered(order, cat(blocks, |b| &b.g)),
            body: ordered(order, cat(blocks, |b| &b.body)),
            material: ordered(order, cat(blocks, |b| &b.material)),
            id: ordered(order, cat(blocks, |b| &b.id)),
            u: ordered(order, cat(blocks, |b| &b.u)),
            fields: fields.to_records().map_err(CheckpointError::Io)?,
            t: self.state.t,
            step: self.state.step,
            boundary_work: self.state.boundary_work,
            dt0: self.dt0,
            dt_last: self.dt_last,
            fallbacks_total: self.fallbacks_total,
            isolated_events: self.isolated_events,
            had_neighbours: ordered(order, cat(blocks, |b| &b.had_neighbours)),
            energy_scale0: self.energy_scale0,
            l_cur: ordered(order, cat(blocks, |b| &b.l_cur)),
            l_half: ordered(order, cat(blocks, |b| &b.l_half)),
            h_cur: ordered(order, cat(blocks, |b| &b.h_cur)),
            h_half: ordered(order, cat(blocks, |b| &b.h_half)),
            u_forces: ordered(order, cat(blocks, |b| &b.u_forces)),
            packages,
        };
        let keep = std::mem::replace(&mut self.owned, owned);
        let r = self.restore_rows(&c);
        if r.is_err() {
            self.owned = keep;
        }
        r
    }

    /// Which particles this rank owns (empty: all; see [`Solver::import_rows`]).
    pub fn owned(&self) -> &[bool] {
        &self.owned
    }
}
