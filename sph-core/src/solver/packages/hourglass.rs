//! Hourglass control as a package (the numerics are in [`crate::hourglass`], METHOD.md §10):
//! its reference pair data follow the particles on every re-sort (no private particle
//! order), its forces are added after `-L^T(V sigma)`, and its power is booked into the
//! internal energy per half kick, so the stored hourglass energy is part of `u`. With a reset
//! strain, the reference configuration is renewed at the current state whenever a particle's
//! Green strain since the reference exceeds it (METHOD.md §10.4).

use rayon::prelude::*;

use super::{Ctx, Package};
use crate::diagnostics::Diagnostics;
use crate::domain::Domain;
use crate::hourglass::HourglassControl;
use crate::linalg::Vect;
use crate::material::Material;
use crate::solver::State;

/// The hourglass-control package.
pub struct Hourglass<const D: usize> {
    alpha: f64,
    /// RZ: the stiffness's neighbour weights are meridional areas (`HourglassControl::new_weighted`).
    axisymmetric: bool,
    reset_strain: Option<f64>,
    /// Per particle (current order): the modulus `M_i` of the stiffness.
    modulus: Vec<f64>,
    /// References renewed so far.
    resets: u64,
    control: Option<HourglassControl<D>>,
    /// Power before (`pa`) and after (`pb`) the current half kick.
    pa: Vec<f64>,
    pb: Vec<f64>,
    energy: f64,
    /// Work arrays that save passes over the reference pairs (same bits as without them).
    cache: PowerCache<D>,
}

/// What the hourglass passes reuse within and across steps: the deformation gradients of the
/// reset test (for the forces at the same positions), and the reference rate and power of the
/// last half kick. A step books the power at `v^{n+1/2}` twice (after the first kick and,
/// with the new mismatches, before the second) and at `v^{n+1}` twice (after the second kick,
/// before the next step's first), so the rate is reused when `v` is bit-identical and the
/// reference unchanged, and the power when the mismatches are unchanged too.
#[derive(Default)]
struct PowerCache<const D: usize> {
    grads: Vec<crate::linalg::Mat<D>>,
    /// `Lref(v)` and the velocities it is of (`valid`: since the reference was built).
    lref: Vec<crate::linalg::Mat<D>>,
    lref_v: Vec<Vect<D>>,
    lref_valid: bool,
    /// `pb` is the power at `lref_v` with the current mismatches.
    pb_current: bool,
}

impl<const D: usize> PowerCache<D> {
    fn invalidate(&mut self) {
        self.lref_valid = false;
        self.pb_current = false;
    }

    fn same_v(&self, v: &[Vect<D>]) -> bool {
        self.lref_v.len() == v.len()
            && self
                .lref_v
                .par_iter()
                .zip(v)
                .all(|(a, b)| a.iter().zip(b.iter()).all(|(x, y)| x.to_bits() == y.to_bits()))
    }
}

impl<const D: usize> Hourglass<D> {
    /// With coefficient `alpha` and an optional reset strain; the reference data are built at
    /// registration.
    pub fn new(alpha: f64, reset_strain: Option<f64>, axisymmetric: bool) -> Self {
        Self {
            alpha,
            axisymmetric,
            reset_strain,
            modulus: Vec::new(),
            resets: 0,
            control: None,
            pa: Vec::new(),
            pb: Vec::new(),
            energy: 0.0,
            cache: PowerCache::default(),
        }
    }
}

impl<const D: usize> Hourglass<D> {
    /// The control over the current state as its reference.
    fn reference(&self, p: &crate::particles::Particles<D>, domain: &Domain<D>) -> HourglassControl<D> {
        let vol = p.volumes();
        let area: Vec<f64> = if self.axisymmetric {
            vol.iter().zip(&p.x).map(|(v, x)| v / x[0]).collect()
        } else {
            vol.clone()
        };
        HourglassControl::new_weighted(&p.x, &vol, &area, &p.g, &self.modulus, domain, self.alpha)
    }
}

impl<const D: usize> Package<D> for Hourglass<D> {
    fn name(&self) -> &'static str {
        "hourglass"
    }

    fn summary(&self) -> String {
        match self.reset_strain {
            None => format!(
                "hourglass control over the initial configuration, alpha = {}",
                self.alpha
            ),
            Some(s) => format!(
                "hourglass control, alpha = {}, reference renewed at Green strain {s}",
                self.alpha
            ),
        }
    }

    /// The reference configuration is the state at registration; the modulus is the shear
    /// modulus, or the reference bulk modulus of a fluid.
    fn register(&mut self, state: &mut State<D>, materials: &[Material], domain: &Domain<D>) {
        let p = &state.particles;
        let modulus: Vec<f64> = p
            .material
            .iter()
            .map(|&m| {
                let mat = &materials[m as usize];
                let g = mat.strength.shear_modulus();
                if g > 0.0 {
                    g
                } else {
                    mat.eos.reference_bulk_modulus(mat.rho0)
                }
            })
            .collect();
        self.modulus = modulus;
        self.control = Some(self.reference(p, domain));
        self.pa = vec![0.0; p.len()];
        self.pb = vec![0.0; p.len()];
        self.cache.invalidate();
    }

    /// With a reset strain, the reference is renewed here, before the forces, when the strain
    /// since it exceeds the limit: the new reference has no mismatch, so its force is zero and
    /// the stored energy stays in `u` as heat. The budget stays exact: the compatible update
    /// books the power of whatever force the kick applies.
    fn add_forces(&mut self, state: &State<D>, ctx: &Ctx<'_, D>, force: &mut [Vect<D>]) {
        let x = &state.particles.x;
        // The reset test's deformation gradients serve the forces too, unless it renews.
        let mut grads = None;
        if let (Some(limit), Some(hg)) = (self.reset_strain, &self.control) {
            hg.deformation_gradients(x, ctx.domain, &mut self.cache.grads);
            if HourglassControl::strain_max_of(&self.cache.grads) > limit {
                self.control = Some(self.reference(&state.particles, ctx.domain));
                self.resets += 1;
                self.cache.lref_valid = false;
            } else {
                grads = Some(&self.cache.grads[..]);
            }
        }
        if let Some(hg) = &mut self.control {
            self.energy = hg.add_forces_given(x, ctx.domain, force, grads);
        }
        self.cache.pb_current = false;
    }

    fn kick_power(&mut self, v: &[Vect<D>], after: bool) {
        let Some(hg) = &self.control else { return };
        let c = &mut self.cache;
        let same = c.lref_valid && c.same_v(v);
        if same && c.pb_current {
            // The power of these velocities with these mismatches is in `pb` already.
            if !after {
                self.pa.copy_from_slice(&self.pb);
            }
            return;
        }
        if !same {
            hg.reference_rates(v, &mut c.lref);
            c.lref_v.clear();
            c.lref_v.extend_from_slice(v);
            c.lref_valid = true;
            c.pb_current = false;
        }
        if after {
            hg.power_given(v, &c.lref, &mut self.pb);
            c.pb_current = true;
        } else {
            hg.power_given(v, &c.lref, &mut self.pa);
        }
    }

    fn heat(&self, dt: f64, explicit: bool, m: &[f64], u: &mut [f64]) {
        let (pa, pb) = (&self.pa, &self.pb);
        if explicit {
            u.par_iter_mut()
                .enumerate()
                .for_each(|(i, u)| *u += dt * pb[i] / m[i]);
        } else {
            u.par_iter_mut()
                .enumerate()
                .for_each(|(i, u)| *u += 0.25 * dt * (pa[i] + pb[i]) / m[i]);
        }
    }

    fn permute(&mut self, perm: &[usize], inv: &[usize]) {
        if let Some(hg) = &mut self.control {
            hg.permute(perm, inv);
        }
        crate::sfc::apply_permutation(&mut self.modulus, perm);
        crate::sfc::apply_permutation(&mut self.pa, perm);
        crate::sfc::apply_permutation(&mut self.pb, perm);
        self.cache.invalidate();
    }

    fn diagnostics(&self, _state: &State<D>, d: &mut Diagnostics) {
        d.hourglass_energy = self.energy;
        d.hourglass_resets = self.resets;
    }

    /// The reference pair data (in the current particle order) and the stored energy; the
    /// powers `pa`, `pb` are recomputed in every half kick before they are read.
    fn save_state(&self) -> Result<Vec<u8>, String> {
        postcard::to_stdvec(&(&self.control, self.energy, &self.modulus, self.resets))
            .map_err(|e| e.to_string())
    }

    fn load_state(&mut self, state: &State<D>, _materials: &[Material], bytes: &[u8]) -> Result<(), String> {
        let (control, energy, modulus, resets): (Option<HourglassControl<D>>, f64, Vec<f64>, u64) =
            postcard::from_bytes(bytes).map_err(|e| e.to_string())?;
        let n = state.particles.len();
        if control.as_ref().is_some_and(|c| c.len() != n) {
            return Err(format!(
                "hourglass reference data for another particle count (expected {n})"
            ));
        }
        if modulus.len() != n {
            return Err(format!(
                "hourglass moduli for another particle count (expected {n})"
            ));
        }
        self.control = control;
        self.energy = energy;
        self.modulus = modulus;
        self.resets = resets;
        self.pa = vec![0.0; n];
        self.pb = vec![0.0; n];
        self.cache.invalidate();
        Ok(())
    }
}
