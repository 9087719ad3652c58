//! Bulk artificial viscosity (METHOD.md §9): a viscous pressure
//! `q = rho (c_l c h |tr L| + c_q h^2 (tr L)^2)` in compression (`tr L < 0`), zero otherwise,
//! with `c` the longitudinal sound speed and `h` the smallest principal smoothing length. As
//! part of `sigma` it keeps the adjoint structure, and its heating is in the energy budget.

use rayon::prelude::*;

use super::{Ctx, Package, PackageFailure, Rate};

use crate::solver::{State, Viscosity};

/// The viscous pressure package.
pub struct BulkViscosity {
    coefficients: Viscosity,
    q: Vec<f64>,
}

impl BulkViscosity {
    /// With coefficients `c_l`, `c_q`.
    pub fn new(coefficients: Viscosity) -> Self {
        Self {
            coefficients,
            q: Vec::new(),
        }
    }
}

impl<const D: usize> Package<D> for BulkViscosity {
    fn name(&self) -> &'static str {
        "viscosity"
    }

    fn summary(&self) -> String {
        format!(
            "bulk viscous pressure in compression, linear {}, quadratic {}",
            self.coefficients.linear, self.coefficients.quadratic
        )
    }

    /// `p_total_i += q_i` (METHOD.md §9).
    fn pressure(
        &mut self,
        state: &State<D>,
        ctx: &Ctx<'_, D>,
        rate: &Rate<'_, D>,
        p_total: &mut [f64],
    ) -> Result<(), PackageFailure> {
        let p = &state.particles;
        let vc = self.coefficients;
        self.q.resize(p.len(), 0.0);
        self.q
            .par_iter_mut()
            .zip(p_total.par_iter_mut())
            .enumerate()
            .for_each(|(i, (q, pt))| {
                let div = rate.divergence(i);
                *q = if div < 0.0 {
                    let rho = p.rho[i];
                    let c = ctx.materials[p.material[i] as usize].longitudinal_sound_speed(rho, state.u[i]);
                    let h = ctx.hmin[i];
                    rho * (vc.linear * c * h * (-div) + vc.quadratic * h * h * div * div)
                } else {
                    0.0
                };
                *pt += *q;
            });
        Ok(())
    }

    fn scalar_output(&self, name: &str) -> Option<&[f64]> {
        (name == "viscous_pressure").then_some(&self.q[..])
    }
}
