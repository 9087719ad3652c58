//! The linearised elastic system of one lattice: the pre-stress, the operator variant, the
//! volume model, and the stiffness `K = -dF/du` by central differences.

use rayon::prelude::*;

use super::{
    lame_lambda, Dense, Lattice, DX, FD_STEP, HOURGLASS_ALPHA, HOURGLASS_FD_STEP, PRESTRESS, RHO, SHEAR,
};
use crate::hourglass::HourglassControl;
use crate::operator::{build_from_tensors, CorrectedOperator, Correction, OperatorConfig};
use crate::{Mat, Vect};

/// The uniform isotropic pre-stress.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Prestress {
    /// `sigma0 = +1e-3 G I`.
    Tension,
    /// `sigma0 = 0`.
    Zero,
    /// `sigma0 = -1e-3 G I`.
    Compression,
}

impl Prestress {
    /// All three.
    pub const ALL: [Prestress; 3] = [Prestress::Tension, Prestress::Zero, Prestress::Compression];

    /// Name in metrics and tables.
    pub fn name(self) -> &'static str {
        match self {
            Prestress::Tension => "tension",
            Prestress::Zero => "zero",
            Prestress::Compression => "compression",
        }
    }

    /// `s` in `sigma0 = s I`.
    pub fn sigma(self) -> f64 {
        match self {
            Prestress::Tension => PRESTRESS * SHEAR,
            Prestress::Zero => 0.0,
            Prestress::Compression => -PRESTRESS * SHEAR,
        }
    }
}

/// The operator variants compared.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Variant {
    /// The paper's consistency-restoring correction.
    Fpm,
    /// Randles-Libersky / Bonet-Lok gradient correction.
    GradientOnly,
    /// Plain SPH.
    None,
    /// `fpm` with the hourglass control of [`crate::hourglass`] (`alpha =`
    /// [`HOURGLASS_ALPHA`] unless given otherwise).
    FpmStabilised,
}

impl Variant {
    /// All variants.
    pub const ALL: [Variant; 4] = [
        Variant::Fpm,
        Variant::GradientOnly,
        Variant::None,
        Variant::FpmStabilised,
    ];

    /// The operator correction.
    pub fn correction(self) -> Correction {
        match self {
            Variant::Fpm | Variant::FpmStabilised => Correction::Fpm,
            Variant::GradientOnly => Correction::GradientOnly,
            Variant::None => Correction::None,
        }
    }

    /// Whether the hourglass control is added.
    pub fn stabilised(self) -> bool {
        self == Variant::FpmStabilised
    }

    /// Name in tables.
    pub fn name(self) -> &'static str {
        match self {
            Variant::Fpm => "fpm",
            Variant::GradientOnly => "gradient-only",
            Variant::None => "none",
            Variant::FpmStabilised => "fpm-stabilised",
        }
    }

    /// Name in metric keys.
    pub fn key(self) -> &'static str {
        match self {
            Variant::Fpm => "fpm",
            Variant::GradientOnly => "gradient_only",
            Variant::None => "none",
            Variant::FpmStabilised => "fpm_stabilised",
        }
    }
}

/// How particle volumes follow the displacement.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum VolumeModel {
    /// `V = V0 (1 + tr L0(u))`: the solver's continuity equation, linearised.
    Continuity,
    /// `V = V0`.
    Fixed,
}

impl VolumeModel {
    /// Name in tables.
    pub fn name(self) -> &'static str {
        match self {
            VolumeModel::Continuity => "continuity",
            VolumeModel::Fixed => "fixed",
        }
    }
}

/// The linearised elastic system of one lattice, variant, pre-stress and volume model.
#[derive(Clone, Debug)]
pub struct Model<const D: usize> {
    /// The particles.
    pub lattice: Lattice<D>,
    /// The operator variant.
    pub variant: Variant,
    /// `s` of the pre-stress `sigma0 = s I`.
    pub sigma0: f64,
    /// How volumes follow the displacement.
    pub volume: VolumeModel,
    /// Masses `rho V0`.
    pub mass: Vec<f64>,
    config: OperatorConfig,
    op0: CorrectedOperator<D>,
    hourglass: Option<HourglassControl<D>>,
}

impl<const D: usize> Model<D> {
    /// The system; the stabilised variant uses `alpha =` [`HOURGLASS_ALPHA`].
    pub fn new(lattice: Lattice<D>, variant: Variant, sigma0: f64, volume: VolumeModel) -> Self {
        Self::with_alpha(lattice, variant, sigma0, volume, HOURGLASS_ALPHA)
    }

    /// The system with hourglass coefficient `alpha` (used by the stabilised variant only).
    pub fn with_alpha(
        lattice: Lattice<D>,
        variant: Variant,
        sigma0: f64,
        volume: VolumeModel,
        alpha: f64,
    ) -> Self {
        let config = OperatorConfig {
            correction: variant.correction(),
            ..Default::default()
        };
        let op0 = build_from_tensors(&lattice.x0, &lattice.vol, &lattice.g, &lattice.domain, config);
        let hourglass = variant.stabilised().then(|| {
            let modulus = vec![SHEAR; lattice.x0.len()];
            HourglassControl::new(
                &lattice.x0,
                &lattice.vol,
                &lattice.g,
                &modulus,
                &lattice.domain,
                alpha,
            )
        });
        let mass = lattice.vol.iter().map(|v| RHO * v).collect();
        Model {
            lattice,
            variant,
            sigma0,
            volume,
            mass,
            config,
            op0,
            hourglass,
        }
    }

    /// Number of particles.
    pub fn len(&self) -> usize {
        self.lattice.x0.len()
    }

    /// True if there are no particles.
    pub fn is_empty(&self) -> bool {
        self.lattice.x0.is_empty()
    }

    /// Degrees of freedom `D n_particles`.
    pub fn dof(&self) -> usize {
        D * self.len()
    }

    /// The operator at `x0`.
    pub fn reference_operator(&self) -> &CorrectedOperator<D> {
        &self.op0
    }

    /// Mean neighbour count at `x0` (self included).
    pub fn mean_neighbours(&self) -> f64 {
        self.op0.nl.pairs() as f64 / self.len().max(1) as f64
    }

    /// Particles whose correction fell back at `x0`.
    pub fn fallbacks(&self) -> usize {
        self.op0.fallbacks.total()
    }

    /// `F(u)`, with the hourglass control `hg` (a work copy of the model's) added if given.
    pub fn force_with(&self, u: &[Vect<D>], hg: Option<&mut HourglassControl<D>>) -> Vec<Vect<D>> {
        let n = self.len();
        let lat = &self.lattice;
        let x: Vec<Vect<D>> = lat.x0.iter().zip(u).map(|(a, b)| a + b).collect();
        let vol: Vec<f64> = match self.volume {
            VolumeModel::Fixed => lat.vol.clone(),
            VolumeModel::Continuity => {
                let mut l0 = vec![Mat::<D>::zeros(); n];
                self.op0.velocity_gradient(u, &mut l0);
                lat.vol
                    .iter()
                    .zip(&l0)
                    .map(|(v, l)| v * (1.0 + l.trace()))
                    .collect()
            }
        };
        let op = build_from_tensors(&x, &vol, &lat.g, &lat.domain, self.config);
        let mut l = vec![Mat::<D>::zeros(); n];
        op.velocity_gradient(u, &mut l);
        let lam = lame_lambda();
        let sigma: Vec<Mat<D>> = l
            .iter()
            .map(|li| {
                let eps = (li + li.transpose()) * 0.5;
                Mat::<D>::identity() * (self.sigma0 + lam * eps.trace()) + eps * (2.0 * SHEAR)
            })
            .collect();
        let mut f = assemble_forces(&op, &vol, &sigma);
        if let Some(hg) = hg {
            hg.add_forces(&x, &lat.domain, &mut f);
        }
        f
    }

    /// `F(u)` (with the model's hourglass control for the stabilised variant).
    pub fn force(&self, u: &[Vect<D>]) -> Vec<Vect<D>> {
        let mut hg = self.hourglass.clone();
        self.force_with(u, hg.as_mut())
    }

    /// Column `(p, c)` of `K = -dF/du` by central differences: the SPH force with
    /// [`FD_STEP`], the hourglass force (exactly linear in `x`: its energy is quadratic in
    /// the mismatches `e_ij`, which are linear in `x`) with [`HOURGLASS_FD_STEP`].
    fn column(&self, p: usize, c: usize, hg: &mut Option<HourglassControl<D>>) -> Vec<f64> {
        let n = self.len();
        let x = self.lattice.x0[p][c];
        let up = (x + FD_STEP) - x;
        let um = x - (x - FD_STEP);
        let mut u = vec![Vect::<D>::zeros(); n];
        u[p][c] = up;
        let fp = self.force_with(&u, None);
        u[p][c] = -um;
        let fm = self.force_with(&u, None);
        let inv = 1.0 / (up + um);
        let mut col = vec![0.0; n * D];
        for m in 0..n {
            for a in 0..D {
                col[m * D + a] = -(fp[m][a] - fm[m][a]) * inv;
            }
        }
        if let Some(hg) = hg.as_mut() {
            let lat = &self.lattice;
            let up = (x + HOURGLASS_FD_STEP) - x;
            let um = x - (x - HOURGLASS_FD_STEP);
            let mut xs = lat.x0.clone();
            xs[p][c] = x + up;
            let mut fp = vec![Vect::<D>::zeros(); n];
            hg.add_forces(&xs, &lat.domain, &mut fp);
            xs[p][c] = x - um;
            let mut fm = vec![Vect::<D>::zeros(); n];
            hg.add_forces(&xs, &lat.domain, &mut fm);
            let inv = 1.0 / (up + um);
            for m in 0..n {
                for a in 0..D {
                    col[m * D + a] -= (fp[m][a] - fm[m][a]) * inv;
                }
            }
        }
        col
    }

    /// The stiffness `K = -dF/du` (central differences, columns in parallel).
    pub fn stiffness(&self) -> Dense {
        let nd = self.dof();
        let cols: Vec<Vec<f64>> = (0..nd)
            .into_par_iter()
            .map_init(
                || self.hourglass.clone(),
                |hg, dof| self.column(dof / D, dof % D, hg),
            )
            .collect();
        Dense::from_fn(nd, nd, |i, j| cols[j][i])
    }

    /// The block column `K_{n p}` (`D x D` per particle `n`) of particle `p`.
    pub fn block_column(&self, p: usize) -> Vec<Mat<D>> {
        let cols: Vec<Vec<f64>> = (0..D)
            .map(|c| self.column(p, c, &mut self.hourglass.clone()))
            .collect();
        (0..self.len())
            .map(|m| Mat::<D>::from_fn(|a, b| cols[b][m * D + a]))
            .collect()
    }

    /// The material stiffness assembled analytically at `x0`:
    /// `K[(n,a),(m,b)] = sum_i V_i [lambda g_n,a g_m,b + G (delta_ab g_n . g_m + g_n,b g_m,a)]`
    /// with `g_n = V_n g_in` (no pre-stress, no hourglass control). A cross-check of the
    /// central differences on unstressed systems.
    pub fn analytic_material_stiffness(&self) -> Dense {
        let nd = self.dof();
        let mut k = Dense::zeros(nd, nd);
        let op = &self.op0;
        let lam = lame_lambda();
        for i in 0..self.len() {
            let vi = self.lattice.vol[i];
            let range = op.nl.offsets[i]..op.nl.offsets[i + 1];
            for p in range.clone() {
                let n = op.nl.j[p] as usize;
                let gn = op.gv[p];
                for q in range.clone() {
                    let m = op.nl.j[q] as usize;
                    let gm = op.gv[q];
                    let dot = gn.dot(&gm);
                    for a in 0..D {
                        for b in 0..D {
                            let diag = if a == b { dot } else { 0.0 };
                            k[(n * D + a, m * D + b)] +=
                                vi * (lam * gn[a] * gm[b] + SHEAR * (diag + gn[b] * gm[a]));
                        }
                    }
                }
            }
        }
        k
    }

    /// `max_n |F_n(0)|`, relative to `|sigma0| dx^(D-1)` (or absolute if unstressed): the
    /// residual of the reference state (zero on a regular lattice by symmetry; a jittered
    /// lattice under pre-stress is not in equilibrium).
    pub fn equilibrium_residual(&self) -> f64 {
        let f = self.force(&vec![Vect::<D>::zeros(); self.len()]);
        let fmax = f.iter().map(|v| v.norm()).fold(0.0, f64::max);
        if self.sigma0 != 0.0 {
            fmax / (self.sigma0.abs() * DX.powi(D as i32 - 1))
        } else {
            fmax
        }
    }
}

/// `F = -L^T(V sigma)`: the SPH forces of the stresses `sigma` on particles of volumes `vol`,
/// with `op` the operator built at their positions, by the solver's own
/// [`crate::solver::variational_forces`] (eq. 16).
fn assemble_forces<const D: usize>(op: &CorrectedOperator<D>, vol: &[f64], sigma: &[Mat<D>]) -> Vec<Vect<D>> {
    let s: Vec<Mat<D>> = sigma.iter().zip(vol).map(|(sig, vi)| sig * *vi).collect();
    let mut f = Vec::new();
    crate::solver::variational_forces(op, &s, &mut f);
    f
}
