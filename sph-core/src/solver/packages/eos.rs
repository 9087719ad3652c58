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
                    // A halo particle's state near the halo's edge is not the run's (METHOD.md
                    // §17.2): its owner reports a real failure.
                    Err(_) if !ctx.owns(i) => {
                        *pr = 0.0;
                        *pt = 0.0;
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

    /// `cfl min_i l_i / (c_i + |v_i|)`, `l_i = min(h_min,i, operator_length(i))`.
    fn time_step(&self, state: &State<D>, ctx: &Ctx<'_, D>) -> f64 {
        let p = &state.particles;
        let beta = operator_norm_limit(D);
        let m = (0..p.len())
            .into_par_iter()
            .map(|i| {
                if !ctx.owns(i) {
                    return f64::INFINITY;
                }
                let c = ctx.materials[p.material[i] as usize].longitudinal_sound_speed(p.rho[i], state.u[i]);
                let l = ctx.hmin[i].min(operator_length(ctx.op, i, beta));
                l / (c + p.v[i].norm())
            })
            .reduce(|| f64::INFINITY, f64::min);
        ctx.config.cfl * m
    }

    fn scalar_output(&self, name: &str) -> Option<&[f64]> {
        (name == "pressure").then_some(&self.pressure[..])
    }
}

/// The limit `beta_D` of the dimensionless operator norm `h G_i` above which the operator's own
/// length `beta_D / G_i` replaces `h_min` in the time step: 1.2 times the largest `h G` of a
/// lattice jittered by ±0.25 dx with free faces (METHOD.md §7.5).
pub fn operator_norm_limit(dim: usize) -> f64 {
    match dim {
        1 => 3.1,
        2 => 4.2,
        _ => 5.2,
    }
}

/// The length `beta / G_i` of particle `i`'s corrected gradient, with
/// `G_i = sum_j |V_j g_ij|` the norm of its weights (`CorrectedOperator::gnorm`, formed by the
/// build; METHOD.md §7.5); infinite for a particle without neighbours.
pub fn operator_length<const D: usize>(
    op: &crate::operator::CorrectedOperator<D>,
    i: usize,
    beta: f64,
) -> f64 {
    let g = op.gnorm[i];
    if g > 0.0 {
        beta / g
    } else {
        f64::INFINITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::domain::Domain;
    use crate::operator::{build_from_tensors, OperatorConfig};
    use crate::testsets::{box_set, Distribution};

    fn largest_h_g<const D: usize>(n: usize, eta: f64, dist: Distribution, seed: u64) -> f64 {
        let set = box_set::<D>(n, eta, dist, seed);
        let op = build_from_tensors(
            &set.x,
            &set.vol,
            &set.g,
            &Domain::open(),
            OperatorConfig::default(),
        );
        let h = eta / n as f64;
        (0..op.nl.len())
            .map(|i| h * operator_norm_limit(D) / operator_length(&op, i, operator_norm_limit(D)))
            .fold(0.0, f64::max)
    }

    /// The operator length replaces `h_min` only where a neighbourhood is stiffer than any
    /// lattice-like one: on jittered lattices with free faces and corners, in 1D, 2D and 3D
    /// and for `h/dx` from 1.0 to 2.0, `h G` stays below `beta_D`, so the vote is `h_min`'s
    /// and ordinary runs keep their time steps (METHOD.md §7.5).
    #[test]
    fn operator_length_does_not_bind_on_jittered_lattices() {
        for eta in [1.0, 1.3, 2.0] {
            for seed in 1..4 {
                let dist = Distribution::Jittered(0.25);
                let g1 = largest_h_g::<1>(40, eta, dist, seed);
                let g2 = largest_h_g::<2>(16, eta, dist, seed);
                let g3 = largest_h_g::<3>(9, eta, dist, seed);
                assert!(g1 > 1.0 && g1 < operator_norm_limit(1), "1D h/dx {eta}: h G {g1}");
                assert!(g2 > 2.0 && g2 < operator_norm_limit(2), "2D h/dx {eta}: h G {g2}");
                assert!(g3 > 3.0 && g3 < operator_norm_limit(3), "3D h/dx {eta}: h G {g3}");
            }
        }
    }
}
