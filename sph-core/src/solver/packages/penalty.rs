//! Contact between separable bodies and rigid walls as one package (the penalties are in
//! [`crate::contact`], METHOD.md §11). Both add to one external force `f_ext`, whose work the
//! integrator books as boundary work; they share the per-particle spacing and stiffness,
//! which is computed only for the particles a pair or a wall touches.

use rayon::prelude::*;

use super::{Ctx, Package};
use crate::contact::{self, Wall};
use crate::diagnostics::Diagnostics;
use crate::linalg::Vect;
use crate::neighbours::NeighbourList;
use crate::solver::State;

/// The penalty package: separable contact (if bodies are separable) and rigid walls.
pub struct Penalties<const D: usize> {
    contact: bool,
    walls: Vec<Wall<D>>,
    kappa: f64,
    pairs: Vec<(u32, u32)>,
    spacing: Vec<f64>,
    stiffness: Vec<f64>,
    f_ext: Vec<Vect<D>>,
    energy: f64,
}

impl<const D: usize> Penalties<D> {
    /// Contact on or off, the walls (normals are normalised) and the penalty scale `kappa`.
    pub fn new(contact: bool, walls: Vec<Wall<D>>, kappa: f64) -> Self {
        let walls = walls
            .into_iter()
            .map(|w| Wall {
                point: w.point,
                normal: w.normal.normalize(),
                ..w
            })
            .collect();
        Self {
            contact,
            walls,
            kappa,
            pairs: Vec::new(),
            spacing: Vec::new(),
            stiffness: Vec::new(),
            f_ext: Vec::new(),
            energy: 0.0,
        }
    }
}

/// Particle spacing `l = V^(1/D)`, `V = m / rho`; in RZ `l = (V / r)^(1/2)`, from the
/// meridional area of the per-radian volume.
pub(crate) fn spacing_of<const D: usize>(state: &State<D>, i: usize, axisymmetric: bool) -> f64 {
    let p = &state.particles;
    let v = p.m[i] / p.rho[i];
    if axisymmetric {
        (v / p.x[i][0]).sqrt()
    } else {
        v.powf(1.0 / D as f64)
    }
}

impl<const D: usize> Package<D> for Penalties<D> {
    fn name(&self) -> &'static str {
        "penalties"
    }

    fn summary(&self) -> String {
        let mut parts = Vec::new();
        if self.contact {
            parts.push("separable contact between bodies".to_string());
        }
        if !self.walls.is_empty() {
            parts.push(format!("{} rigid frictionless wall(s)", self.walls.len()));
        }
        format!("{}, penalty scale {}", parts.join(" and "), self.kappa)
    }

    fn neighbours_updated(&mut self, state: &State<D>, ctx: &Ctx<'_, D>, full: Option<&NeighbourList>) {
        if let (true, Some(full)) = (self.contact, full) {
            let p = &state.particles;
            let axi = ctx.axisymmetric();
            let spacing: Vec<f64> = (0..p.len()).map(|i| spacing_of(state, i, axi)).collect();
            contact::contact_pairs(full, &p.x, &p.body, &spacing, ctx.domain, &mut self.pairs);
        }
    }

    /// Penalty forces into `f_ext` (kept for the work booking) and added to `force`.
    fn add_forces(&mut self, state: &State<D>, ctx: &Ctx<'_, D>, force: &mut [Vect<D>]) {
        let p = &state.particles;
        let n = p.len();
        self.spacing.resize(n, 0.0);
        self.stiffness.resize(n, 0.0);
        let axi = ctx.axisymmetric();
        // Spacing of every particle (walls test it); stiffness, which needs the sound
        // speed, only where a pair or a wall acts.
        self.spacing
            .par_iter_mut()
            .enumerate()
            .for_each(|(i, l)| *l = spacing_of(state, i, axi));
        let kappa = self.kappa;
        // In RZ the force is per radian: the plane stiffness times r.
        let stiffness_of = |i: usize, l: f64| {
            let c = ctx.materials[p.material[i] as usize].longitudinal_sound_speed(p.rho[i], state.u[i]);
            let k = contact::stiffness::<D>(kappa, p.rho[i], c, l);
            if axi {
                k * p.x[i][0]
            } else {
                k
            }
        };
        for &(i, j) in &self.pairs {
            for k in [i as usize, j as usize] {
                self.stiffness[k] = stiffness_of(k, self.spacing[k]);
            }
        }
        for w in &self.walls {
            for i in 0..n {
                if (p.x[i] - w.point).dot(&w.normal) < 0.5 * self.spacing[i] {
                    self.stiffness[i] = stiffness_of(i, self.spacing[i]);
                }
            }
        }
        self.f_ext.clear();
        self.f_ext.resize(n, Vect::<D>::zeros());
        let mut e = 0.0;
        if self.contact {
            e += contact::add_pair_penalty(
                &self.pairs,
                &p.x,
                &self.spacing,
                &self.stiffness,
                ctx.domain,
                &mut self.f_ext,
            );
        }
        if !self.walls.is_empty() {
            let face = state
                .fields
                .values::<super::sliding::Face<D>>(super::sliding::SLIDING_FACE)
                .map_or(&[][..], |h| &h[..]);
            e += contact::add_wall_penalty(
                &self.walls,
                &p.x,
                &self.spacing,
                &self.stiffness,
                |i, k| face.get(i).is_some_and(|f| super::sliding::held_on(f, k)),
                &mut self.f_ext,
            );
        }
        self.energy = e;
        for (f, fe) in force.iter_mut().zip(&self.f_ext) {
            *f += fe;
        }
    }

    fn walls(&self) -> &[Wall<D>] {
        &self.walls
    }

    fn external_force(&self) -> Option<&[Vect<D>]> {
        Some(&self.f_ext)
    }

    fn permute(&mut self, perm: &[usize], _inv: &[usize]) {
        if !self.f_ext.is_empty() {
            crate::sfc::apply_permutation(&mut self.f_ext, perm);
        }
    }

    fn diagnostics(&self, _state: &State<D>, d: &mut Diagnostics) {
        d.penalty_energy = self.energy;
    }

    /// Spacing, stiffness (only refreshed where a pair or wall acts, so earlier values
    /// persist), the external force and the energy; the contact pairs are recomputed at the
    /// neighbour update of the restore.
    fn save_state(&self) -> Result<Vec<u8>, String> {
        postcard::to_stdvec(&(&self.spacing, &self.stiffness, &self.f_ext, self.energy))
            .map_err(|e| e.to_string())
    }

    fn load_state(
        &mut self,
        state: &State<D>,
        _materials: &[crate::material::Material],
        bytes: &[u8],
    ) -> Result<(), String> {
        type Saved<const D: usize> = (Vec<f64>, Vec<f64>, Vec<Vect<D>>, f64);
        let (spacing, stiffness, f_ext, energy): Saved<D> =
            postcard::from_bytes(bytes).map_err(|e| e.to_string())?;
        let n = state.particles.len();
        if [spacing.len(), stiffness.len(), f_ext.len()]
            .iter()
            .any(|&l| l != 0 && l != n)
        {
            return Err(format!(
                "penalty arrays for another particle count (expected {n})"
            ));
        }
        (self.spacing, self.stiffness, self.f_ext, self.energy) = (spacing, stiffness, f_ext, energy);
        Ok(())
    }
}
