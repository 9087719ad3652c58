//! Shear strength: the deviatoric stress (Jaumann rate) and, where a material is plastic, the
//! radial return with its internal variables (METHOD.md §8.3-8.5).
//!
//! Particles are grouped by material once per re-sort; the strength model is matched once
//! per group, so an elastic material runs only the Jaumann update (no plastic state, no
//! return-mapping code), a fluid (`Strength::None`) in a scene with strength keeps `s = 0`,
//! and the plastic state exists only if some material is plastic.

use nalgebra::Matrix3;
use rayon::prelude::*;

use super::{Ctx, Package, Rate};
use crate::material::{elastic_deviatoric_update, Material, PlasticState, Strength};
use crate::solver::fields::FieldId;
use crate::solver::State;

/// Name of the deviatoric-stress field.
pub const DEVIATORIC_STRESS: &str = "deviatoric_stress";
/// Name of the plastic-state field.
pub const PLASTIC_STATE: &str = "plastic_state";

/// The strength package (see the module docs).
#[derive(Default)]
pub struct StrengthModel {
    s: Option<FieldId<Matrix3<f64>>>,
    plastic: Option<FieldId<PlasticState>>,
    /// Particle indices of each material (index = material id), rebuilt on re-sort.
    groups: Vec<Vec<u32>>,
    summary: String,
}

impl StrengthModel {
    fn regroup<const D: usize>(&mut self, state: &State<D>, n_materials: usize) {
        self.groups.iter_mut().for_each(Vec::clear);
        self.groups.resize(n_materials, Vec::new());
        for (i, &m) in state.particles.material.iter().enumerate() {
            self.groups[m as usize].push(i as u32);
        }
    }
}

/// Writes to distinct indices of one slice from parallel tasks.
#[derive(Clone, Copy)]
struct Scatter<T>(*mut T);
// SAFETY: used only to write distinct indices (one task per particle of a group, each
// particle in exactly one group), so no two threads touch the same element.
unsafe impl<T: Send> Send for Scatter<T> {}
// SAFETY: as above.
unsafe impl<T: Send> Sync for Scatter<T> {}

impl<T> Scatter<T> {
    /// # Safety
    /// `i` in bounds of the slice the pointer came from, and no other live reference to
    /// element `i`.
    #[allow(clippy::mut_from_ref)]
    unsafe fn at(&self, i: usize) -> &mut T {
        // SAFETY: the caller guarantees bounds and exclusivity.
        unsafe { &mut *self.0.add(i) }
    }
}

impl<const D: usize> Package<D> for StrengthModel {
    fn name(&self) -> &'static str {
        "strength"
    }

    fn summary(&self) -> String {
        self.summary.clone()
    }

    fn register(&mut self, state: &mut State<D>, materials: &[Material], _domain: &crate::domain::Domain<D>) {
        let n = state.particles.len();
        self.s = Some(
            state
                .fields
                .register(DEVIATORIC_STRESS, "strength", || vec![Matrix3::zeros(); n]),
        );
        if materials.iter().any(|m| m.strength.has_plasticity()) {
            let init: Vec<PlasticState> = state
                .particles
                .material
                .iter()
                .map(|&m| materials[m as usize].initial_plastic_state())
                .collect();
            self.plastic = Some(state.fields.register(PLASTIC_STATE, "strength", || init));
        }
        self.regroup(state, materials.len());
        let kinds: Vec<String> = materials
            .iter()
            .enumerate()
            .filter(|(k, _)| !self.groups[*k].is_empty())
            .map(|(k, m)| {
                let kind = match m.strength {
                    Strength::None => "none",
                    Strength::Elastic { .. } => "elastic",
                    Strength::PerfectPlastic { .. } => "perfect-plastic",
                    Strength::LinearHardening { .. } => "linear-hardening",
                    Strength::JohnsonCook { .. } => "johnson-cook",
                };
                format!("material {k} {kind} ({} particles)", self.groups[k].len())
            })
            .collect();
        self.summary = format!(
            "deviatoric stress (Jaumann){}; {}",
            if self.plastic.is_some() {
                " + radial return"
            } else {
                ""
            },
            kinds.join(", ")
        );
    }

    fn deviatoric<'s>(&self, state: &'s State<D>) -> Option<&'s [Matrix3<f64>]> {
        self.s.map(|id| &state.fields.get(id)[..])
    }

    /// `s <- s + dt [2G dev(D) + W s - s W]` and, for plastic materials, the return mapping
    /// (`Strength::update_deviatoric`), with the 3x3 rate of `v^{n+1/2}` (hoop rate included
    /// in RZ) and `rho^{n+1}`.
    fn advance(&mut self, state: &mut State<D>, ctx: &Ctx<'_, D>, rate: &Rate<'_, D>, dt: f64) {
        let Some(sid) = self.s else { return };
        let rho = &state.particles.rho;
        let (s, plastic): (&mut Vec<Matrix3<f64>>, Option<&mut Vec<PlasticState>>) = match self.plastic {
            Some(pid) => {
                let (s, p) = state.fields.get2_mut(sid, pid);
                (s, Some(p))
            }
            None => (state.fields.get_mut(sid), None),
        };
        let sp = Scatter(s.as_mut_ptr());
        let pp = plastic.map(|p| Scatter(p.as_mut_ptr()));
        for (k, group) in self.groups.iter().enumerate() {
            if group.is_empty() {
                continue;
            }
            let strength = ctx.materials[k].strength;
            match strength {
                Strength::None => group.par_iter().for_each(|&i| {
                    // SAFETY: `i < n` and each particle is in one group, visited once.
                    unsafe { *sp.at(i as usize) = Matrix3::zeros() };
                }),
                Strength::Elastic { shear_modulus } => group.par_iter().for_each(|&i| {
                    let i = i as usize;
                    let l3 = rate.full(i);
                    // SAFETY: as above.
                    elastic_deviatoric_update(unsafe { sp.at(i) }, &l3, dt, shear_modulus);
                }),
                _ => {
                    let pp = pp.expect("a plastic material registers the plastic state");
                    group.par_iter().for_each(|&i| {
                        let i = i as usize;
                        let l3 = rate.full(i);
                        // SAFETY: as above, for both fields.
                        let (si, pi) = unsafe { (sp.at(i), pp.at(i)) };
                        strength.update_deviatoric(si, pi, &l3, dt, rho[i]);
                    });
                }
            }
        }
    }

    fn permute(&mut self, _perm: &[usize], inv: &[usize]) {
        // Particle i moved to inv[i]; keep each group in ascending order.
        for g in &mut self.groups {
            for i in g.iter_mut() {
                *i = inv[*i as usize] as u32;
            }
            g.sort_unstable();
        }
    }

    /// Nothing to save: the stress and plastic state are registered fields; the material
    /// groups are rebuilt from the restored order (the same ascending lists `permute` keeps).
    fn load_state(&mut self, state: &State<D>, materials: &[Material], _bytes: &[u8]) -> Result<(), String> {
        self.regroup(state, materials.len());
        Ok(())
    }

    fn diagnostics(&self, state: &State<D>, d: &mut crate::diagnostics::Diagnostics) {
        if let Some(pid) = self.plastic {
            for ps in state.fields.get(pid) {
                d.eps_p_max = d.eps_p_max.max(ps.eps_p);
            }
        }
    }
}
