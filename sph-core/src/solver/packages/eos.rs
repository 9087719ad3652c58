//! The equation of state: the pressure of every particle (METHOD.md §8.2) and the CFL
//! time-step vote, `dt = cfl min_i h_min,i / (c_i + |v_i|)` with `c` the longitudinal sound
//! speed (METHOD.md §7.5).

use rayon::prelude::*;

use super::{Ctx, Package, PackageFailure, Rate};
use crate::diagnostics::FailureCause;

use crate::solver::State;

/// Pressure from each particle's material EOS; always in the plan.
#[derive(Default)]
pub struct Eos {
    pressure: Vec<f64>,
}

impl<const D: usize> Package<D> for Eos {
    fn name(&self) -> &'static str {
        "eos"
    }

    fn summary(&self) -> String {
        "pressure p(rho, u) of each particle's material; CFL time-step vote".into()
    }

    /// `p_total_i = p_i(rho_i, u_i)`.
    fn pressure(
        &mut self,
        state: &State<D>,
        ctx: &Ctx<'_, D>,
        _rate: &Rate<'_, D>,
        p_total: &mut [f64],
    ) -> Result<(), PackageFailure> {
        let p = &state.particles;
        let u = &state.u;
        let mats = ctx.materials;
        self.pressure.resize(p.len(), 0.0);
        let err = self
            .pressure
            .par_iter_mut()
            .zip(p_total.par_iter_mut())
            .enumerate()
            .map(
                |(i, (pr, pt))| match mats[p.material[i] as usize].try_pressure(p.rho[i], u[i]) {
                    Ok(v) => {
                        *pr = v;
                        *pt = v;
                        None
                    }
                    Err(e) => Some((i, e.to_string())),
                },
            )
            .find_first(|e| e.is_some())
            .flatten();
        match err {
            Some((i, msg)) => Err((i, FailureCause::Eos(msg))),
            None => Ok(()),
        }
    }

    /// `cfl min_i h_min,i / (c_i + |v_i|)`.
    fn time_step(&self, state: &State<D>, ctx: &Ctx<'_, D>) -> f64 {
        let p = &state.particles;
        let m = (0..p.len())
            .into_par_iter()
            .map(|i| {
                let c = ctx.materials[p.material[i] as usize].longitudinal_sound_speed(p.rho[i], state.u[i]);
                ctx.hmin[i] / (c + p.v[i].norm())
            })
            .reduce(|| f64::INFINITY, f64::min);
        ctx.config.cfl * m
    }

    fn scalar_output(&self, name: &str) -> Option<&[f64]> {
        (name == "pressure").then_some(&self.pressure[..])
    }
}
