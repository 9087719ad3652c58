//! Smoothing evolution (METHOD.md §3): the density-scaled scalar `h = eta (m/rho)^(1/D)`
//! or the paper's tensor, eq. 18 (`dG/dt = -G L`), optionally with the anisotropy limiter.
//! Constant scalar smoothing has no package: its kernels are built once and only permuted.

use rayon::prelude::*;

use super::{Ctx, Package, Rate};
use crate::diagnostics::Diagnostics;

use crate::smoothing::SmoothingModel;
use crate::solver::State;

/// Evolves every particle's smoothing tensor `g` in the drift.
pub struct SmoothingEvolution {
    model: SmoothingModel,
    /// Particle-steps in which the limiter acted.
    limited_total: u64,
}

impl SmoothingEvolution {
    /// The package for `model`, or `None` for constant smoothing.
    pub fn new(model: SmoothingModel) -> Option<Self> {
        (!matches!(model, SmoothingModel::ConstantScalar)).then_some(Self {
            model,
            limited_total: 0,
        })
    }
}

impl<const D: usize> Package<D> for SmoothingEvolution {
    fn name(&self) -> &'static str {
        "smoothing"
    }

    fn summary(&self) -> String {
        match self.model {
            SmoothingModel::ConstantScalar => "constant scalar".into(),
            SmoothingModel::DensityScaled { eta } => format!("density-scaled scalar, h/dx = {eta}"),
            SmoothingModel::Tensor => "tensor, eq. 18 (dG/dt = -G L)".into(),
            SmoothingModel::TensorLimited(l) => format!("tensor, eq. 18, with limiter {l:?}"),
        }
    }

    /// In RZ the tensor follows the in-plane `L` only, and the density-scaled length the
    /// meridional area `m / (rho r)` (the per-radian volume over `r`).
    fn advance(&mut self, state: &mut State<D>, ctx: &Ctx<'_, D>, rate: &Rate<'_, D>, dt: f64) {
        let model = self.model;
        let l = rate.l;
        let axi = ctx.axisymmetric();
        let p = &mut state.particles;
        let (m, rho, x) = (&p.m, &p.rho, &p.x);
        let limited: u64 =
            p.g.par_iter_mut()
                .enumerate()
                .map(|(i, g)| {
                    let mass = if axi { m[i] / x[i][0] } else { m[i] };
                    (model.update(g, &l[i], dt, mass, rho[i]) && ctx.owns(i)) as u64
                })
                .sum();
        self.limited_total += limited;
    }

    fn diagnostics(&self, _state: &State<D>, d: &mut Diagnostics) {
        d.limited_total = self.limited_total;
    }

    /// The limiter counter.
    fn save_state(&self) -> Result<Vec<u8>, String> {
        postcard::to_stdvec(&self.limited_total).map_err(|e| e.to_string())
    }

    fn load_state(
        &mut self,
        _state: &State<D>,
        _materials: &[crate::material::Material],
        bytes: &[u8],
    ) -> Result<(), String> {
        self.limited_total = postcard::from_bytes(bytes).map_err(|e| e.to_string())?;
        Ok(())
    }
}
