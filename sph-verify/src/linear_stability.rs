//! Linear stability of the discrete elastic SPH operator (METHOD.md §10.1, §15.4): eigenvalues
//! of the linearised system on small periodic, pre-stressed lattices, against the continuum
//! dispersion relation, with the tensile-instability (negative eigenvalue) and spurious
//! zero-energy (hourglass) mode counts.
//!
//! # The linearised system
//!
//! Particles on a periodic lattice `x0` (spacing `dx = 1`, `n` per side, optionally jittered
//! by `±0.2 dx`), volumes `V0 = dx^D`, masses `m = rho V0`, constant scalar smoothing
//! `G = I / h`. For a displacement `u` (positions `x = x0 + u`):
//!
//! * volumes by the solver's continuity equation, linearised: `V_i = V0_i (1 + tr L0_i(u))`
//!   with `L0` the operator at `x0` ([`VolumeModel::Continuity`]; [`VolumeModel::Fixed`]
//!   keeps `V = V0`, a sensitivity study);
//! * the operator (neighbour search and weights) rebuilt at `x` with volumes `V`;
//! * strain `eps_i = sym(sum_j u_j (V_j g_ij)^T)` from that operator (`velocity_gradient` of
//!   `u`), stress `sigma_i = sigma0 + lambda tr(eps) I + 2 G eps` (linear elastic, plane strain
//!   in 2D, uniaxial strain in 1D) with a uniform isotropic pre-stress `sigma0 = s I`;
//! * force `F(u) = -apply_transpose(V sigma)`, plus the hourglass control's forces
//!   ([`sph_core::hourglass`]) for the stabilised variant.
//!
//! The stiffness is `K = -dF/du` by central differences, column by column, with a step
//! `delta = 2^-23 dx ≈ 1.19e-7 dx` (see [`FD_STEP`]); the mass matrix is `diag(m)`. The
//! eigenvalues of `M^{-1/2} K M^{-1/2}` are `omega^2`. If `K` is symmetric to round-off
//! (`max |K - K^T| <= SYMMETRY_TOL max |K|`) it is symmetrised and solved with faer's
//! self-adjoint eigen-solver; otherwise faer's general (complex) eigenvalues are used.
//!
//! # Dispersion
//!
//! On a regular lattice `K` is block-circulant, so its eigenvectors are plane waves and
//! `omega^2(k)` are the eigenvalues of the Bloch (dynamical) matrix
//! `D(k) = sum_n K_{n0} exp(-i k . (x_n - x_0)) / m` built from one block column of `K`
//! ([`BlochSymbol`]). Evaluated on a lattice larger than the stencil of `K` (which reaches
//! `6 h` under pre-stress: the volume of a neighbour of a neighbour enters), it is the symbol
//! of the infinite lattice, at any `k`; evaluated at the `k` a small periodic lattice
//! supports, it reproduces that lattice's full spectrum (a cross-check). The continuum is
//! `omega = c_L k` (longitudinal) and `omega = c_S k` (shear). On jittered lattices each
//! eigenvector is projected on the lattice's plane waves ([`project_modes`]) to find its
//! dominant wave vector and polarisation.

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::time::Instant;

use faer::Side;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use sph_core::hourglass::HourglassControl;
use sph_core::linalg::sym_eigen;
use sph_core::operator::{build_from_tensors, CorrectedOperator, Correction, OperatorConfig};
use sph_core::{Domain, Mat, Vect};

use crate::check::{Cell, CheckReport, Plot, Table, Tier};
use crate::plot::{linear, PlotError, Series};
use crate::progress;
use crate::report::{fmt_num, md_table};

/// A dense matrix (faer).
pub type Dense = faer::Mat<f64>;

/// Density (nondimensional units: `rho = 1`, `G = 1`, `dx = 1`).
pub const RHO: f64 = 1.0;
/// Shear modulus.
pub const SHEAR: f64 = 1.0;
/// Poisson's ratio.
pub const POISSON: f64 = 0.3;
/// Lattice spacing.
pub const DX: f64 = 1.0;
/// Magnitude of the isotropic pre-stress, as a fraction of the shear modulus: tension
/// `sigma0 = +1e-3 G I`, compression `-1e-3 G I`.
pub const PRESTRESS: f64 = 1e-3;
/// Central-difference step, `2^-23 dx ≈ 1.19e-7 dx`.
///
/// Why this size: the material part of `F` is linear in `u` up to `O(u^2)` terms that the
/// central difference cancels, so its truncation error is `O((delta/h)^2) ≈ 1e-14`, at
/// round-off; the pre-stress part `G(x)^T V sigma0` is `O(1)` in `u`, so its round-off is
/// amplified by `dx / delta`: `eps dx / delta ≈ 2e-9` of the geometric stiffness, which is
/// itself `1e-3` of the material stiffness, i.e. `≈ 2e-12` of `K`. A power of two keeps
/// `x0 + delta` exact on the regular lattice (cell centres `(i + 1/2) dx`); on jittered sets
/// the step actually taken, `(x0 + delta) - x0` (exact by Sterbenz' lemma), is used.
pub const FD_STEP: f64 = 1.0 / 8_388_608.0;
/// Central-difference step of the hourglass forces, `2^-10 dx ≈ 1e-3 dx`: they are linear
/// in the positions, so there is no truncation error, and the round-off of their mismatches
/// `e_ij = (x_j - x_i) - F_i X_ij` (differences of `O(dx)` numbers, `≈ 1e-15 dx`) costs
/// `1e-15 / 1e-3 = 1e-12` instead of `1e-8` with [`FD_STEP`].
pub const HOURGLASS_FD_STEP: f64 = 1.0 / 1024.0;
/// A mode is "zero" if `|lambda| < ZERO_TOL lambda_max`.
pub const ZERO_TOL: f64 = 1e-8;
/// A mode is "negative" (unstable) if `Re lambda < -NEGATIVE_TOL lambda_max`, "complex" if
/// `|Im lambda| > NEGATIVE_TOL lambda_max`. The round-off bound it covers: central-difference
/// error `≈ 1e-14`-`2e-12` of `|K|` (see [`FD_STEP`]) and the eigen-solver's backward error
/// `≈ n eps |K| ≤ 1536 * 2.2e-16 ≈ 3.4e-13`; `1e-10` is 30 times the larger.
pub const NEGATIVE_TOL: f64 = 1e-10;
/// `K` is treated as symmetric if `max |Kt - Kt^T| <= SYMMETRY_TOL max |Kt|`.
pub const SYMMETRY_TOL: f64 = 1e-10;
/// Jitter amplitude of the perturbed lattices, in `dx`.
pub const JITTER: f64 = 0.2;
/// Seed of the jittered lattices.
pub const JITTER_SEED: u64 = 20_250_601;
/// Coefficient `alpha` of the hourglass control in the stabilised variant.
pub const HOURGLASS_ALPHA: f64 = 0.1;
/// The long-wave point of the dispersion: `k dx = 0.1`.
pub const LONG_WAVE_KDX: f64 = 0.1;

/// Lamé's first parameter `lambda = 2 G nu / (1 - 2 nu)` (= 1.5).
pub fn lame_lambda() -> f64 {
    2.0 * SHEAR * POISSON / (1.0 - 2.0 * POISSON)
}

/// Longitudinal wave speed `c_L = sqrt((lambda + 2 G) / rho)` (plane strain; uniaxial strain
/// in 1D).
pub fn c_l() -> f64 {
    ((lame_lambda() + 2.0 * SHEAR) / RHO).sqrt()
}

/// Shear wave speed `c_S = sqrt(G / rho)`.
pub fn c_s() -> f64 {
    (SHEAR / RHO).sqrt()
}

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
    /// `fpm` with the hourglass control of [`sph_core::hourglass`] (`alpha =`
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

/// A periodic lattice: `n^D` particles at the cell centres of `[0, n dx)^D`, smoothing
/// length `h = eta dx`, optionally jittered.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LatticeSpec {
    /// Particles per side.
    pub n: usize,
    /// `h / dx`.
    pub eta: f64,
    /// Jitter amplitude in `dx` (each coordinate uniformly in `±jitter dx`); 0 for a regular
    /// lattice.
    pub jitter: f64,
    /// Seed of the jitter.
    pub seed: u64,
}

impl LatticeSpec {
    /// A regular lattice.
    pub fn regular(n: usize, eta: f64) -> Self {
        LatticeSpec {
            n,
            eta,
            jitter: 0.0,
            seed: 0,
        }
    }

    /// A lattice jittered by `±JITTER dx`.
    pub fn jittered(n: usize, eta: f64) -> Self {
        LatticeSpec {
            n,
            eta,
            jitter: JITTER,
            seed: JITTER_SEED + n as u64,
        }
    }

    /// `lattice` or `jittered0.2`.
    pub fn set_name(&self) -> String {
        if self.jitter > 0.0 {
            format!("jittered{}", self.jitter)
        } else {
            "lattice".to_owned()
        }
    }
}

/// The particles of a [`LatticeSpec`].
#[derive(Clone, Debug)]
pub struct Lattice<const D: usize> {
    /// What it is.
    pub spec: LatticeSpec,
    /// Positions (jittered if asked).
    pub x0: Vec<Vect<D>>,
    /// The unjittered lattice sites.
    pub sites: Vec<Vect<D>>,
    /// Volumes `dx^D`.
    pub vol: Vec<f64>,
    /// Smoothing tensors `I / h`.
    pub g: Vec<Mat<D>>,
    /// Periodic on `[0, n dx)` along every axis.
    pub domain: Domain<D>,
}

/// Build the lattice of `spec`.
pub fn periodic_lattice<const D: usize>(spec: LatticeSpec) -> Lattice<D> {
    let n = spec.n;
    let total = n.pow(D as u32);
    let mut rng = ChaCha8Rng::seed_from_u64(spec.seed);
    let mut x0 = Vec::with_capacity(total);
    let mut sites = Vec::with_capacity(total);
    for flat in 0..total {
        let mut s = Vect::<D>::zeros();
        let mut rem = flat;
        for k in 0..D {
            s[k] = ((rem % n) as f64 + 0.5) * DX;
            rem /= n;
        }
        let mut p = s;
        if spec.jitter > 0.0 {
            for k in 0..D {
                p[k] += rng.random_range(-spec.jitter..spec.jitter) * DX;
            }
        }
        sites.push(s);
        x0.push(p);
    }
    let len = n as f64 * DX;
    Lattice {
        spec,
        x0,
        sites,
        vol: vec![DX.powi(D as i32); total],
        g: vec![Mat::<D>::identity() / (spec.eta * DX); total],
        domain: Domain {
            periodic: [Some((0.0, len)); D],
        },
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
        let s: Vec<Mat<D>> = l
            .iter()
            .zip(&vol)
            .map(|(li, vi)| {
                let eps = (li + li.transpose()) * 0.5;
                let sig = Mat::<D>::identity() * (self.sigma0 + lam * eps.trace()) + eps * (2.0 * SHEAR);
                sig * *vi
            })
            .collect();
        let mut f = vec![Vect::<D>::zeros(); n];
        op.apply_transpose(&s, &mut f);
        for fi in f.iter_mut() {
            *fi = -*fi;
        }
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

/// Eigenvalues of `M^{-1/2} K M^{-1/2}`.
#[derive(Clone, Debug)]
pub struct Spectrum {
    /// `max |Kt - Kt^T| / max |Kt|`, `Kt = M^{-1/2} K M^{-1/2}`.
    pub asymmetry: f64,
    /// Whether `Kt` was treated as symmetric (`asymmetry <= SYMMETRY_TOL`).
    pub symmetric: bool,
    /// Real parts, ascending.
    pub eigenvalues: Vec<f64>,
    /// Imaginary parts, in the same order (zero if symmetric).
    pub imag: Vec<f64>,
    /// `max |lambda|`.
    pub lambda_max: f64,
    /// Eigenvectors of the symmetrised `Kt` (columns; ascending), if asked and symmetric.
    pub vectors: Option<Dense>,
}

impl Spectrum {
    /// Eigenvalues with `Re lambda < -NEGATIVE_TOL lambda_max`.
    pub fn negative(&self) -> usize {
        self.eigenvalues
            .iter()
            .filter(|&&l| l < -NEGATIVE_TOL * self.lambda_max)
            .count()
    }

    /// Eigenvalues with `|Im lambda| > NEGATIVE_TOL lambda_max`.
    pub fn complex(&self) -> usize {
        self.imag
            .iter()
            .filter(|&&l| l.abs() > NEGATIVE_TOL * self.lambda_max)
            .count()
    }

    /// Eigenvalues with `|lambda| < ZERO_TOL lambda_max`.
    pub fn zero(&self) -> usize {
        self.eigenvalues
            .iter()
            .zip(&self.imag)
            .filter(|(&r, &i)| r.hypot(i) < ZERO_TOL * self.lambda_max)
            .count()
    }

    /// `lambda_k / lambda_max` (ascending order).
    pub fn ratio(&self, k: usize) -> f64 {
        self.eigenvalues.get(k).copied().unwrap_or(f64::NAN) / self.lambda_max
    }

    /// Smallest eigenvalue over the largest.
    pub fn min_ratio(&self) -> f64 {
        self.ratio(0)
    }

    /// Largest `|Im lambda| / lambda_max`.
    pub fn imag_max_ratio(&self) -> f64 {
        self.imag.iter().fold(0.0f64, |m, x| m.max(x.abs())) / self.lambda_max
    }
}

/// The spectrum of `M^{-1/2} K M^{-1/2}` with `mass` per particle and `dim` components per
/// particle; `vectors`: also the eigenvectors (symmetric case only).
pub fn spectrum(k: &Dense, mass: &[f64], dim: usize, vectors: bool) -> Result<Spectrum, String> {
    let n = k.nrows();
    if k.ncols() != n || mass.len() * dim != n {
        return Err(format!(
            "stiffness is {}x{}, masses give {} degrees of freedom",
            n,
            k.ncols(),
            mass.len() * dim
        ));
    }
    let s: Vec<f64> = (0..n).map(|i| 1.0 / mass[i / dim].sqrt()).collect();
    let kt = Dense::from_fn(n, n, |i, j| k[(i, j)] * s[i] * s[j]);
    let mut maxabs = 0.0f64;
    let mut asym = 0.0f64;
    for j in 0..n {
        for i in 0..n {
            maxabs = maxabs.max(kt[(i, j)].abs());
            asym = asym.max((kt[(i, j)] - kt[(j, i)]).abs());
        }
    }
    if maxabs.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater) || !maxabs.is_finite() {
        return Err(format!("stiffness is zero or not finite (max |K| = {maxabs})"));
    }
    let asymmetry = asym / maxabs;
    let symmetric = asymmetry <= SYMMETRY_TOL;
    let (eigenvalues, imag, vecs) = if symmetric {
        let sym = Dense::from_fn(n, n, |i, j| 0.5 * (kt[(i, j)] + kt[(j, i)]));
        if vectors {
            let evd = sym
                .self_adjoint_eigen(Side::Lower)
                .map_err(|e| format!("self-adjoint eigen-decomposition failed: {e:?}"))?;
            let vals: Vec<f64> = evd.S().column_vector().iter().copied().collect();
            let u = evd.U().to_owned();
            (vals, vec![0.0; n], Some(u))
        } else {
            let vals = sym
                .self_adjoint_eigenvalues(Side::Lower)
                .map_err(|e| format!("self-adjoint eigenvalues failed: {e:?}"))?;
            (vals, vec![0.0; n], None)
        }
    } else {
        let mut vals = kt
            .eigenvalues()
            .map_err(|e| format!("general eigenvalues failed: {e:?}"))?;
        vals.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        (
            vals.iter().map(|c| c.re).collect(),
            vals.iter().map(|c| c.im).collect(),
            None,
        )
    };
    if eigenvalues.iter().chain(&imag).any(|x| !x.is_finite()) {
        return Err("eigenvalues are not finite".into());
    }
    let lambda_max = eigenvalues
        .iter()
        .zip(&imag)
        .map(|(r, i)| r.hypot(*i))
        .fold(0.0, f64::max);
    Ok(Spectrum {
        asymmetry,
        symmetric,
        eigenvalues,
        imag,
        lambda_max,
        vectors: vecs,
    })
}

/// `max |A - B| / max |B|`.
pub fn relative_difference(a: &Dense, b: &Dense) -> f64 {
    let mut d = 0.0f64;
    let mut s = 0.0f64;
    for j in 0..b.ncols() {
        for i in 0..b.nrows() {
            d = d.max((a[(i, j)] - b[(i, j)]).abs());
            s = s.max(b[(i, j)].abs());
        }
    }
    d / s
}

/// Number of spurious zero modes of a regular periodic lattice with an even number of
/// particles per side: the `2^D` wave vectors with components in `{0, pi/dx}` times `D`
/// polarisations, minus the `D` translations.
pub fn nyquist_spurious(dim: usize) -> usize {
    ((1usize << dim) - 1) * dim
}

/// The Bloch symbol `D(k) = sum_n K_{n0} exp(-i k . d_n) / m` of a regular lattice.
#[derive(Clone, Debug)]
pub struct BlochSymbol<const D: usize> {
    /// `d_n = x_n - x_0` (nearest image) of the non-zero blocks.
    pub offsets: Vec<Vect<D>>,
    /// `K_{n0} / sqrt(m_n m_0)`.
    pub blocks: Vec<Mat<D>>,
    /// Largest `|d_n|` with a non-zero block (the stencil radius of `K`).
    pub extent: f64,
    /// Side of the periodic box the block column was computed on.
    pub box_len: f64,
}

/// Eigen-solution of the Bloch matrix at one wave vector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlochPoint {
    /// `omega^2` of the longitudinal branch (the eigenvector most parallel to `k`).
    pub omega2_l: f64,
    /// `omega^2` of the shear branches (smallest first; only `D - 1` are meaningful).
    pub omega2_s: [f64; 2],
    /// Smallest real part of the eigenvalues of `Re D(k)` (general eigenvalues if it is not
    /// symmetric).
    pub omega2_min: f64,
    /// `max |Im D(k)|` (zero on a centrosymmetric lattice).
    pub imag: f64,
}

impl<const D: usize> BlochSymbol<D> {
    /// From the block column of particle `p` of `model` (a regular lattice).
    pub fn from_model(model: &Model<D>, p: usize) -> Self {
        let col = model.block_column(p);
        Self::from_blocks(model, p, &col)
    }

    /// From a block column `col` (`K_{n p}` per `n`) of `model`.
    pub fn from_blocks(model: &Model<D>, p: usize, col: &[Mat<D>]) -> Self {
        let lat = &model.lattice;
        let scale = col.iter().map(|b| b.amax()).fold(0.0, f64::max);
        let mut offsets = Vec::new();
        let mut blocks = Vec::new();
        let mut extent = 0.0f64;
        for (n, b) in col.iter().enumerate() {
            if b.amax() > 1e-13 * scale {
                let d = lat.domain.delta(&lat.x0[p], &lat.x0[n]);
                extent = extent.max(d.norm());
                offsets.push(d);
                blocks.push(b / (model.mass[n] * model.mass[p]).sqrt());
            }
        }
        BlochSymbol {
            offsets,
            blocks,
            extent,
            box_len: lat.spec.n as f64 * DX,
        }
    }

    /// `(Re D(k), Im D(k))`.
    pub fn matrix(&self, k: &Vect<D>) -> (Mat<D>, Mat<D>) {
        let mut re = Mat::<D>::zeros();
        let mut im = Mat::<D>::zeros();
        for (d, b) in self.offsets.iter().zip(&self.blocks) {
            let ph = k.dot(d);
            re += b * ph.cos();
            im -= b * ph.sin();
        }
        (re, im)
    }

    /// Branches at `k` (`k != 0`).
    pub fn at(&self, k: &Vect<D>) -> BlochPoint {
        let (re, im) = self.matrix(k);
        let scale = re.amax().max(f64::MIN_POSITIVE);
        let sym = (re + re.transpose()) * 0.5;
        let asym = (re - re.transpose()).amax() / scale;
        let (vals, vecs) = sym_eigen(&sym);
        let omega2_min = if asym <= 1e-12 {
            vals[0]
        } else {
            small_eigen_min_real(&re)
        };
        let khat = k / k.norm();
        let mut il = 0;
        let mut best = -1.0;
        for c in 0..D {
            let p = vecs.column(c).dot(&khat).abs();
            if p > best {
                best = p;
                il = c;
            }
        }
        let mut shear = [f64::NAN; 2];
        let mut s = 0;
        for c in 0..D {
            if c != il && s < 2 {
                shear[s] = vals[c];
                s += 1;
            }
        }
        BlochPoint {
            omega2_l: vals[il],
            omega2_s: shear,
            omega2_min,
            imag: im.amax(),
        }
    }
}

/// Smallest real part of the eigenvalues of a small non-symmetric matrix.
fn small_eigen_min_real<const D: usize>(m: &Mat<D>) -> f64 {
    let a = Dense::from_fn(D, D, |i, j| m[(i, j)]);
    match a.eigenvalues() {
        Ok(v) => v.iter().map(|c| c.re).fold(f64::INFINITY, f64::min),
        Err(_) => f64::NAN,
    }
}

/// The wave vectors a periodic lattice of `n` per side supports, folded into `(-pi, pi]/dx`.
pub fn lattice_wave_vectors<const D: usize>(n: usize) -> Vec<Vect<D>> {
    let total = n.pow(D as u32);
    (0..total)
        .map(|flat| {
            let mut k = Vect::<D>::zeros();
            let mut rem = flat;
            for a in 0..D {
                let mut m = (rem % n) as i64;
                rem /= n;
                if 2 * m > n as i64 {
                    m -= n as i64;
                }
                k[a] = 2.0 * std::f64::consts::PI * m as f64 / (n as f64 * DX);
            }
            k
        })
        .collect()
}

/// The Bloch spectrum at the wave vectors of the periodic lattice the symbol was computed on
/// (all `D` eigenvalues of the symmetrised `Re D(k)` per `k`), ascending.
pub fn bloch_lattice_spectrum<const D: usize>(sym: &BlochSymbol<D>, n: usize) -> Vec<f64> {
    let mut out = Vec::with_capacity(D * n.pow(D as u32));
    for k in lattice_wave_vectors::<D>(n) {
        let (re, _) = sym.matrix(&k);
        let (vals, _) = sym_eigen(&((re + re.transpose()) * 0.5));
        out.extend(vals.iter().copied());
    }
    out.sort_by(f64::total_cmp);
    out
}

/// What an eigenvector looks like in the lattice's plane waves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModeInfo {
    /// Index in the ascending spectrum.
    pub index: usize,
    /// `lambda / lambda_max`.
    pub ratio: f64,
    /// `omega = sqrt(max(lambda, 0))`.
    pub omega: f64,
    /// `|k*| dx` of the dominant plane wave.
    pub k: f64,
    /// Whether `k*` has every component in `{0, pi/dx}` (and is not 0).
    pub nyquist: bool,
    /// Share of the mode's power in `±k*`.
    pub weight: f64,
    /// Share of the mode's power on the non-zero Nyquist wave vectors (components in
    /// `{0, pi/dx}`).
    pub nyquist_share: f64,
    /// Share of the mode's power on the zone-edge wave vectors (some component `= pi/dx`),
    /// Nyquist vectors included.
    pub edge_share: f64,
    /// `|k* . A|^2 / |A|^2` of the dominant amplitude `A` (1: longitudinal, 0: shear).
    pub longitudinal: f64,
}

/// Whether `k` is a non-zero wave vector with every component in `{0, ±pi/dx}`.
pub fn is_nyquist<const D: usize>(k: &Vect<D>) -> bool {
    let pi = std::f64::consts::PI / DX;
    k.norm() > 0.0 && (0..D).all(|a| k[a].abs() < 1e-9 || (k[a].abs() - pi).abs() < 1e-9)
}

/// Project the eigenvectors of `spec` (must hold vectors) on the plane waves of the lattice
/// (evaluated at the unjittered sites).
pub fn project_modes<const D: usize>(lattice: &Lattice<D>, spec: &Spectrum) -> Vec<ModeInfo> {
    let Some(u) = &spec.vectors else {
        return Vec::new();
    };
    let n = lattice.spec.n;
    let ks = lattice_wave_vectors::<D>(n);
    let np = lattice.sites.len();
    let pi = std::f64::consts::PI;
    // Phase table cos/sin(k . X_p).
    let phases: Vec<(Vec<f64>, Vec<f64>)> = ks
        .iter()
        .map(|k| {
            let (c, s): (Vec<f64>, Vec<f64>) = lattice
                .sites
                .iter()
                .map(|x| {
                    let ph = k.dot(x);
                    (ph.cos(), ph.sin())
                })
                .unzip();
            (c, s)
        })
        .collect();
    let neg_index = |k: &Vect<D>| -> usize {
        // index of -k folded
        let mut flat = 0usize;
        let mut mult = 1usize;
        for a in 0..D {
            let m = (k[a] * n as f64 * DX / (2.0 * pi)).round() as i64;
            let mm = (-m).rem_euclid(n as i64) as usize;
            flat += mm * mult;
            mult *= n;
        }
        flat
    };
    (0..u.ncols())
        .into_par_iter()
        .map(|col| {
            let mut power = vec![0.0; ks.len()];
            let mut amps = vec![[(0.0, 0.0); 3]; ks.len()];
            for (ik, (c, s)) in phases.iter().enumerate() {
                let mut pw = 0.0;
                for a in 0..D {
                    let (mut re, mut im) = (0.0, 0.0);
                    for p in 0..np {
                        let y = u[(p * D + a, col)];
                        re += y * c[p];
                        im -= y * s[p];
                    }
                    amps[ik][a] = (re, im);
                    pw += re * re + im * im;
                }
                power[ik] = pw;
            }
            let total: f64 = power.iter().sum();
            let (ibest, _) = power.iter().enumerate().fold(
                (0, -1.0),
                |(bi, bp), (i, &p)| if p > bp { (i, p) } else { (bi, bp) },
            );
            let kstar = ks[ibest];
            let ineg = neg_index(&kstar);
            let wpow = if ineg == ibest {
                power[ibest]
            } else {
                power[ibest] + power[ineg]
            };
            let knorm = kstar.norm();
            let longitudinal = if knorm > 0.0 {
                let (mut re, mut im) = (0.0, 0.0);
                for a in 0..D {
                    re += amps[ibest][a].0 * kstar[a] / knorm;
                    im += amps[ibest][a].1 * kstar[a] / knorm;
                }
                (re * re + im * im) / power[ibest].max(f64::MIN_POSITIVE)
            } else {
                0.0
            };
            let nyquist = is_nyquist(&kstar);
            let nyq_power: f64 = ks
                .iter()
                .zip(&power)
                .filter(|(k, _)| is_nyquist(k))
                .map(|(_, p)| p)
                .sum();
            let edge_power: f64 = ks
                .iter()
                .zip(&power)
                .filter(|(k, _)| (0..D).any(|a| (k[a].abs() - pi / DX).abs() < 1e-9))
                .map(|(_, p)| p)
                .sum();
            let lam = spec.eigenvalues[col];
            ModeInfo {
                index: col,
                ratio: lam / spec.lambda_max,
                omega: lam.max(0.0).sqrt(),
                k: knorm * DX,
                nyquist,
                weight: wpow / total.max(f64::MIN_POSITIVE),
                nyquist_share: nyq_power / total.max(f64::MIN_POSITIVE),
                edge_share: edge_power / total.max(f64::MIN_POSITIVE),
                longitudinal,
            }
        })
        .collect()
}

// ============================================================================ the study

/// The smoothing lengths studied, in `dx`.
pub const ETAS: [f64; 2] = [1.2, 1.5];

/// Coefficients of the hourglass-control sweep (standard and full tiers).
pub const ALPHA_SWEEP: [f64; 5] = [0.01, 0.03, 0.1, 0.3, 1.0];

/// One eigen-analysis of the study.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CaseSpec {
    /// Dimension.
    pub dim: usize,
    /// The lattice.
    pub lattice: LatticeSpec,
    /// Operator variant.
    pub variant: Variant,
    /// Pre-stress.
    pub prestress: Prestress,
    /// Volume model.
    pub volume: VolumeModel,
    /// Hourglass coefficient (stabilised variant only).
    pub alpha: f64,
    /// Compute eigenvectors and project them on plane waves (symmetric `K` only).
    pub modes: bool,
}

impl CaseSpec {
    /// A case with the default volume model and hourglass coefficient; eigenvectors for the
    /// unstressed cases.
    pub fn new(dim: usize, lattice: LatticeSpec, variant: Variant, prestress: Prestress) -> Self {
        CaseSpec {
            dim,
            lattice,
            variant,
            prestress,
            volume: VolumeModel::Continuity,
            alpha: HOURGLASS_ALPHA,
            modes: prestress == Prestress::Zero,
        }
    }

    /// `2D 8^2 h=1.2dx lattice fpm zero`.
    pub fn label(&self) -> String {
        format!(
            "{}D {}^{} h={}dx {} {} {}",
            self.dim,
            self.lattice.n,
            self.dim,
            self.lattice.eta,
            self.lattice.set_name(),
            self.variant.name(),
            self.prestress.name()
        )
    }
}

/// The result of one eigen-analysis.
#[derive(Clone, Debug)]
pub struct CaseResult {
    /// What was analysed.
    pub spec: CaseSpec,
    /// Particles.
    pub particles: usize,
    /// Degrees of freedom.
    pub dof: usize,
    /// Mean neighbour count (self included).
    pub mean_neighbours: f64,
    /// Particles whose correction fell back.
    pub fallbacks: usize,
    /// `max |Kt - Kt^T| / max |Kt|`.
    pub asymmetry: f64,
    /// Whether `K` was symmetric to round-off.
    pub symmetric: bool,
    /// Largest `|lambda|` (`omega^2`, nondimensional).
    pub lambda_max: f64,
    /// Smallest eigenvalue over the largest.
    pub min_ratio: f64,
    /// Largest `|Im lambda| / lambda_max`.
    pub imag_max_ratio: f64,
    /// Eigenvalues below `-NEGATIVE_TOL lambda_max`.
    pub negative: usize,
    /// Eigenvalues with `|Im| > NEGATIVE_TOL lambda_max`.
    pub complex: usize,
    /// Eigenvalues with `|lambda| < ZERO_TOL lambda_max`.
    pub zero: usize,
    /// Zero modes beyond the `D` translations.
    pub spurious: usize,
    /// All eigenvalues (real parts) over `lambda_max`, ascending.
    pub ratios: Vec<f64>,
    /// Smallest positive eigenvalue that is not zero, over `lambda_max`.
    pub softest_nonzero_ratio: f64,
    /// The `nyquist_spurious(D)` eigenvalues after the `D` lowest (translations), over
    /// `lambda_max`: (smallest, largest). On a regular lattice the spurious modes.
    pub cluster: (f64, f64),
    /// The eigenvalue after that cluster, over `lambda_max`.
    pub after_cluster: f64,
    /// Power of the `D + nyquist_spurious(D)` lowest modes on the Nyquist wave vectors,
    /// divided by `nyquist_spurious(D)` (if projected): 1 when the spurious modes are the
    /// Nyquist patterns. Summed with the translations because on a regular lattice the null
    /// space is degenerate and the eigen-solver returns any basis of it.
    pub cluster_nyquist_share: Option<f64>,
    /// The same on the zone-edge wave vectors (some component `pi/dx`).
    pub cluster_edge_share: Option<f64>,
    /// Softest positive non-zero mode whose dominant wave vector is not a Nyquist vector:
    /// (ratio, `|k*| dx`) (if projected).
    pub softest_non_nyquist: Option<(f64, f64)>,
    /// Lowest eigenvalue over `lambda_max` among the modes dominated by the longest waves
    /// (`|k*| = 2 pi / (n dx)`) (if projected).
    pub acoustic_ratio: Option<f64>,
    /// See [`Model::equilibrium_residual`].
    pub residual: f64,
    /// `max |K_fd - K_analytic| / max |K|` (unstressed, unstabilised).
    pub fd_vs_analytic: Option<f64>,
    /// `max |Bloch spectrum - full spectrum| / lambda_max` (regular lattice, symmetric `K`).
    pub bloch_vs_full: Option<f64>,
    /// `max over zero modes |L(phi)|_F / |L(phi_max)|_F` of the reference operator (if
    /// projected): the velocity gradient, hence strain rate and bulk viscosity, of the
    /// zero modes.
    pub zero_mode_gradient_ratio: Option<f64>,
    /// Plane-wave projection of every mode (if asked).
    pub modes: Vec<ModeInfo>,
    /// Wall seconds of the assembly of `K`.
    pub assembly_s: f64,
    /// Wall seconds of the eigen-solution.
    pub eigen_s: f64,
}

/// Run one eigen-analysis.
pub fn run_case(spec: &CaseSpec) -> Result<CaseResult, String> {
    match spec.dim {
        1 => run_case_d::<1>(spec),
        2 => run_case_d::<2>(spec),
        3 => run_case_d::<3>(spec),
        d => Err(format!("dimension {d} is not supported")),
    }
}

fn run_case_d<const D: usize>(spec: &CaseSpec) -> Result<CaseResult, String> {
    let lat = periodic_lattice::<D>(spec.lattice);
    let t0 = Instant::now();
    let model = Model::with_alpha(lat, spec.variant, spec.prestress.sigma(), spec.volume, spec.alpha);
    let k = model.stiffness();
    let assembly_s = t0.elapsed().as_secs_f64();
    let fd_vs_analytic = (spec.prestress == Prestress::Zero && !spec.variant.stabilised())
        .then(|| relative_difference(&k, &model.analytic_material_stiffness()));
    let t1 = Instant::now();
    let sp = spectrum(&k, &model.mass, D, spec.modes)?;
    let eigen_s = t1.elapsed().as_secs_f64();
    let modes = if spec.modes {
        project_modes(&model.lattice, &sp)
    } else {
        Vec::new()
    };
    let ratios: Vec<f64> = sp.eigenvalues.iter().map(|l| l / sp.lambda_max).collect();
    let nq = nyquist_spurious(D);
    let at = |i: usize| ratios.get(i).copied().unwrap_or(f64::NAN);
    let cluster = (at(D), at(D + nq - 1));
    let after_cluster = at(D + nq);
    let zero = sp.zero();
    let softest_nonzero_ratio = ratios
        .iter()
        .copied()
        .filter(|&r| r >= ZERO_TOL)
        .fold(f64::NAN, f64::min);
    let (cluster_nyquist_share, cluster_edge_share, softest_non_nyquist, acoustic_ratio) = if modes.is_empty()
    {
        (None, None, None, None)
    } else {
        let low = &modes[..(D + nq).min(modes.len())];
        let share = low.iter().map(|m| m.nyquist_share).sum::<f64>() / nq as f64;
        let edge = low.iter().map(|m| m.edge_share).sum::<f64>() / nq as f64;
        let soft = modes
            .iter()
            .filter(|m| !m.nyquist && m.k > 0.0 && m.ratio >= ZERO_TOL)
            .map(|m| (m.ratio, m.k))
            .fold(None, |acc: Option<(f64, f64)>, x| match acc {
                Some(a) if a.0 <= x.0 => Some(a),
                _ => Some(x),
            });
        let k1 = 2.0 * std::f64::consts::PI / spec.lattice.n as f64;
        let ac = modes
            .iter()
            .filter(|m| (m.k - k1).abs() < 1e-9)
            .map(|m| m.ratio)
            .fold(None, |acc: Option<f64>, x| Some(acc.map_or(x, |a| a.min(x))));
        (Some(share), Some(edge), soft, ac)
    };
    let bloch_vs_full = (spec.lattice.jitter == 0.0 && sp.symmetric).then(|| {
        let col: Vec<Mat<D>> = (0..model.len())
            .map(|m| Mat::<D>::from_fn(|a, b| k[(m * D + a, b)]))
            .collect();
        let sym = BlochSymbol::from_blocks(&model, 0, &col);
        let bs = bloch_lattice_spectrum(&sym, spec.lattice.n);
        bs.iter()
            .zip(&sp.eigenvalues)
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max)
            / sp.lambda_max
    });
    let zero_mode_gradient_ratio = match &sp.vectors {
        Some(u) if zero > 0 => {
            let grad_norm = |col: usize| -> f64 {
                let phi: Vec<Vect<D>> = (0..model.len())
                    .map(|p| Vect::<D>::from_fn(|a, _| u[(p * D + a, col)]))
                    .collect();
                let mut l = vec![Mat::<D>::zeros(); model.len()];
                model.reference_operator().velocity_gradient(&phi, &mut l);
                l.iter().map(|m| m.norm_squared()).sum::<f64>().sqrt()
            };
            let top = grad_norm(u.ncols() - 1);
            Some((0..zero).map(grad_norm).fold(0.0, f64::max) / top)
        }
        _ => None,
    };
    Ok(CaseResult {
        spec: *spec,
        particles: model.len(),
        dof: model.dof(),
        mean_neighbours: model.mean_neighbours(),
        fallbacks: model.fallbacks(),
        asymmetry: sp.asymmetry,
        symmetric: sp.symmetric,
        lambda_max: sp.lambda_max,
        min_ratio: sp.min_ratio(),
        imag_max_ratio: sp.imag_max_ratio(),
        negative: sp.negative(),
        complex: sp.complex(),
        zero,
        spurious: zero.saturating_sub(D),
        ratios,
        softest_nonzero_ratio,
        cluster,
        after_cluster,
        cluster_nyquist_share,
        cluster_edge_share,
        softest_non_nyquist,
        acoustic_ratio,
        residual: model.equilibrium_residual(),
        fd_vs_analytic,
        bloch_vs_full,
        zero_mode_gradient_ratio,
        modes,
        assembly_s,
        eigen_s,
    })
}

/// One Bloch analysis (regular lattice, infinite-lattice symbol).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BlochSpec {
    /// Dimension.
    pub dim: usize,
    /// `h / dx`.
    pub eta: f64,
    /// Operator variant.
    pub variant: Variant,
    /// Pre-stress.
    pub prestress: Prestress,
    /// Hourglass coefficient (stabilised variant only).
    pub alpha: f64,
    /// Volume model.
    pub volume: VolumeModel,
}

impl BlochSpec {
    /// A Bloch analysis with continuity volumes and the default hourglass coefficient.
    pub fn new(dim: usize, eta: f64, variant: Variant, prestress: Prestress) -> Self {
        BlochSpec {
            dim,
            eta,
            variant,
            prestress,
            alpha: HOURGLASS_ALPHA,
            volume: VolumeModel::Continuity,
        }
    }
}

/// A dispersion point `(|k| dx, omega_L / (c_L k), omega_S / (c_S k))` (shear `None` in 1D).
pub type CurvePoint = (f64, f64, Option<f64>);

/// The result of a Bloch analysis.
#[derive(Clone, Debug)]
pub struct BlochResult {
    /// What was analysed.
    pub spec: BlochSpec,
    /// Particles per side of the periodic box the block column was computed on.
    pub box_n: usize,
    /// Stencil radius of `K` (largest offset with a non-zero block), in `dx`.
    pub extent: f64,
    /// Per direction (name, points `(|k| dx, omega_L / (c_L k), omega_S / (c_S k))`; the
    /// shear ratio is `None` in 1D). A negative `omega^2` gives a negative ratio
    /// `-sqrt(-omega^2) / (c k)`.
    pub curves: Vec<(String, Vec<CurvePoint>)>,
    /// `omega_L / (c_L k) - 1` and `omega_S / (c_S k) - 1` at `k dx = LONG_WAVE_KDX` along
    /// `x` (shear `None` in 1D).
    pub long_wave: (f64, Option<f64>),
    /// Smallest `omega^2` over the Brillouin zone (grid over `[0, pi/dx]^D`, `k = 0` left out).
    pub bz_min: f64,
    /// Where (`k dx` components).
    pub bz_min_k: Vec<f64>,
    /// Largest `omega^2` over the zone.
    pub bz_max: f64,
    /// Share of the grid points with `omega^2 < -NEGATIVE_TOL bz_max`.
    pub bz_negative_fraction: f64,
    /// Smallest `omega^2 / (c_S k)^2` over the zone (negative: unstable; near zero: a
    /// near-zero-energy wave), and where (`k dx`).
    pub bz_softening: (f64, Vec<f64>),
    /// Largest `omega^2` on the zone-edge line `k = (pi/dx, t, 0..)`, `t` in `[0, pi/dx]`,
    /// over `bz_max` (D >= 2; the line is soft when the alternating moments of the gradient
    /// weights nearly vanish).
    pub edge_band: Option<f64>,
    /// Largest `|Im D(k)|` over the scan, over `bz_max` (zero on a centrosymmetric lattice).
    pub imag_rel: f64,
    /// 2D: `((kx dx, ky dx), omega^2_min / bz_max)` over the scanned quarter zone.
    pub map: Vec<((f64, f64), f64)>,
    /// Wall seconds.
    pub seconds: f64,
}

/// Side of the periodic box of the Bloch analyses: larger than twice the `6 h` stencil.
pub fn bloch_box(eta: f64) -> usize {
    2 * (6.0 * eta).ceil() as usize + 2
}

/// Run one Bloch analysis.
pub fn run_bloch(spec: &BlochSpec) -> Result<BlochResult, String> {
    match spec.dim {
        1 => run_bloch_d::<1>(spec),
        2 => run_bloch_d::<2>(spec),
        3 => run_bloch_d::<3>(spec),
        d => Err(format!("dimension {d} is not supported")),
    }
}

fn run_bloch_d<const D: usize>(spec: &BlochSpec) -> Result<BlochResult, String> {
    let t0 = Instant::now();
    let pi = std::f64::consts::PI;
    let nb = bloch_box(spec.eta);
    let lat = periodic_lattice::<D>(LatticeSpec::regular(nb, spec.eta));
    let model = Model::with_alpha(lat, spec.variant, spec.prestress.sigma(), spec.volume, spec.alpha);
    let sym = BlochSymbol::from_model(&model, 0);
    if sym.extent >= 0.5 * sym.box_len - 1e-9 {
        return Err(format!(
            "Bloch box of {nb} dx too small for a stencil of {} dx",
            sym.extent
        ));
    }
    let ratio = |w2: f64, c: f64, k: f64| -> f64 {
        if w2 >= 0.0 {
            w2.sqrt() / (c * k)
        } else {
            -(-w2).sqrt() / (c * k)
        }
    };
    let mut directions: Vec<(String, Vect<D>, f64)> = vec![("x".into(), unit::<D>(1), pi)];
    if D >= 2 {
        let name = if D == 2 { "diagonal [11]" } else { "diagonal [111]" };
        directions.push((name.into(), unit::<D>(D), pi * (D as f64).sqrt()));
    }
    let npts = 32;
    let curves = directions
        .iter()
        .map(|(name, dir, kmax)| {
            let pts = (1..=npts)
                .map(|j| {
                    let kk = kmax * j as f64 / npts as f64;
                    let b = sym.at(&(dir * kk));
                    let rl = ratio(b.omega2_l, c_l(), kk);
                    let rs = (D >= 2).then(|| ratio(b.omega2_s[0], c_s(), kk));
                    (kk * DX, rl, rs)
                })
                .collect();
            (name.clone(), pts)
        })
        .collect();
    let kl = LONG_WAVE_KDX / DX;
    let b = sym.at(&(unit::<D>(1) * kl));
    let long_wave = (
        ratio(b.omega2_l, c_l(), kl) - 1.0,
        (D >= 2).then(|| ratio(b.omega2_s[0], c_s(), kl) - 1.0),
    );
    // Brillouin-zone scan over [0, pi]^D (the lattice and the pre-stress are symmetric under
    // reflections, so this quarter/octant holds every value).
    let ng: usize = match D {
        1 => 256,
        2 => 64,
        _ => 16,
    };
    let total = (ng + 1).pow(D as u32);
    let pts: Vec<(Vect<D>, BlochPoint)> = (1..total)
        .into_par_iter()
        .map(|flat| {
            let mut k = Vect::<D>::zeros();
            let mut rem = flat;
            for a in 0..D {
                k[a] = pi / DX * (rem % (ng + 1)) as f64 / ng as f64;
                rem /= ng + 1;
            }
            (k, sym.at(&k))
        })
        .collect();
    let bz_max = pts
        .iter()
        .map(|(_, b)| b.omega2_l.max(b.omega2_s[0]).max(b.omega2_s[1].max(f64::MIN)))
        .fold(0.0, f64::max);
    let (mut bz_min, mut bz_min_k) = (f64::INFINITY, Vect::<D>::zeros());
    let mut neg = 0usize;
    let mut imag = 0.0f64;
    let (mut soft, mut soft_k) = (f64::INFINITY, Vect::<D>::zeros());
    for (k, b) in &pts {
        if b.omega2_min < bz_min {
            bz_min = b.omega2_min;
            bz_min_k = *k;
        }
        let r = b.omega2_min / (c_s() * c_s() * k.norm_squared());
        if r < soft {
            soft = r;
            soft_k = *k;
        }
        if b.omega2_min < -NEGATIVE_TOL * bz_max {
            neg += 1;
        }
        imag = imag.max(b.imag);
    }
    let edge_band = (D >= 2).then(|| {
        (0..=ng)
            .map(|j| {
                let mut k = Vect::<D>::zeros();
                k[0] = pi / DX;
                k[1] = pi / DX * j as f64 / ng as f64;
                let (re, _) = sym.matrix(&k);
                let (vals, _) = sym_eigen(&((re + re.transpose()) * 0.5));
                vals[D - 1]
            })
            .fold(0.0, f64::max)
            / bz_max
    });
    let map = if D == 2 {
        pts.iter()
            .map(|(k, b)| ((k[0] * DX, k[1] * DX), b.omega2_min / bz_max))
            .collect()
    } else {
        Vec::new()
    };
    Ok(BlochResult {
        spec: *spec,
        box_n: nb,
        extent: sym.extent / DX,
        curves,
        long_wave,
        bz_min,
        bz_min_k: (0..D).map(|a| bz_min_k[a] * DX).collect(),
        bz_max,
        bz_negative_fraction: neg as f64 / pts.len() as f64,
        bz_softening: (soft, (0..D).map(|a| soft_k[a] * DX).collect()),
        edge_band,
        imag_rel: imag / bz_max,
        map,
        seconds: t0.elapsed().as_secs_f64(),
    })
}

/// `(1, 1, .., 1, 0, ..) / sqrt(m)` with `m` ones.
fn unit<const D: usize>(m: usize) -> Vect<D> {
    let m = m.clamp(1, D);
    Vect::<D>::from_fn(|a, _| if a < m { 1.0 / (m as f64).sqrt() } else { 0.0 })
}

/// What [`run`] produces, to be dropped into a [`CheckReport`] (see
/// [`LinearStabilityResult::append_to`]).
#[derive(Clone, Debug, Default)]
pub struct LinearStabilityResult {
    /// Whether the acceptance criteria hold (see the report's "Acceptance" section).
    pub pass: bool,
    /// One line with the headline numbers.
    pub verdict: String,
    /// Headline metrics.
    pub metrics: BTreeMap<String, f64>,
    /// The Markdown section (starts with a `##` heading).
    pub markdown: String,
    /// CSV tables (names prefixed `linear_stability_`).
    pub tables: Vec<Table>,
    /// SVG plots (names prefixed `linear_stability_`).
    pub plots: Vec<Plot>,
    /// Things the reader should know (e.g. failed eigen-solutions).
    pub warnings: Vec<String>,
}

impl LinearStabilityResult {
    /// Add metrics, Markdown, tables, plots and warnings to `rep` (the verdict and pass flag
    /// are left to the caller).
    pub fn append_to(&self, rep: &mut CheckReport) {
        for (k, v) in &self.metrics {
            rep.metric(k.clone(), *v);
        }
        rep.md(&self.markdown);
        for t in &self.tables {
            rep.table(t.clone());
        }
        for p in &self.plots {
            rep.plots.push(p.clone());
        }
        for w in &self.warnings {
            rep.warn(w.clone());
        }
    }
}

/// What each tier runs.
struct Plan {
    d1: Vec<usize>,
    d2: Vec<usize>,
    /// 3D lattices (n, eta).
    d3: Vec<(usize, f64)>,
    bloch3: Vec<f64>,
    alphas: Vec<f64>,
}

fn plan(tier: Tier) -> Plan {
    match tier {
        Tier::Quick => Plan {
            d1: vec![16],
            d2: vec![8],
            d3: vec![],
            bloch3: vec![],
            alphas: vec![],
        },
        Tier::Standard => Plan {
            d1: vec![16],
            d2: vec![8, 12],
            d3: vec![(6, 1.2)],
            bloch3: vec![1.2],
            alphas: ALPHA_SWEEP.to_vec(),
        },
        Tier::Full => Plan {
            d1: vec![16, 32],
            d2: vec![8, 12, 16],
            d3: vec![(6, 1.2), (8, 1.5)],
            bloch3: vec![1.2, 1.5],
            alphas: ALPHA_SWEEP.to_vec(),
        },
    }
}

fn case_list(plan: &Plan) -> Vec<CaseSpec> {
    let mut cases = Vec::new();
    for (dim, ns) in [(1usize, &plan.d1), (2, &plan.d2)] {
        for &n in ns.iter() {
            for eta in ETAS {
                for lat in [LatticeSpec::regular(n, eta), LatticeSpec::jittered(n, eta)] {
                    for v in Variant::ALL {
                        for p in Prestress::ALL {
                            cases.push(CaseSpec::new(dim, lat, v, p));
                        }
                    }
                }
            }
        }
    }
    for &(n, eta) in &plan.d3 {
        for v in Variant::ALL {
            for p in Prestress::ALL {
                let mut c = CaseSpec::new(3, LatticeSpec::regular(n, eta), v, p);
                c.modes = p == Prestress::Zero && matches!(v, Variant::Fpm | Variant::FpmStabilised);
                cases.push(c);
            }
        }
        for v in [Variant::Fpm, Variant::FpmStabilised] {
            cases.push(CaseSpec::new(
                3,
                LatticeSpec::jittered(n, eta),
                v,
                Prestress::Zero,
            ));
        }
    }
    // Sensitivity: volumes held fixed.
    for eta in ETAS {
        for v in [Variant::Fpm, Variant::None] {
            for p in [Prestress::Tension, Prestress::Compression] {
                let mut c = CaseSpec::new(2, LatticeSpec::regular(8, eta), v, p);
                c.volume = VolumeModel::Fixed;
                cases.push(c);
            }
        }
    }
    // Hourglass coefficient sweep.
    for &alpha in plan.alphas.iter().filter(|&&a| a != HOURGLASS_ALPHA) {
        for eta in ETAS {
            for p in Prestress::ALL {
                let mut c = CaseSpec::new(2, LatticeSpec::regular(8, eta), Variant::FpmStabilised, p);
                c.alpha = alpha;
                c.modes = false;
                cases.push(c);
            }
            let mut c = CaseSpec::new(
                2,
                LatticeSpec::jittered(8, eta),
                Variant::FpmStabilised,
                Prestress::Zero,
            );
            c.alpha = alpha;
            c.modes = false;
            cases.push(c);
        }
    }
    cases
}

fn bloch_list(plan: &Plan) -> Vec<BlochSpec> {
    let mut out = Vec::new();
    let dims: Vec<(usize, f64)> = ETAS
        .iter()
        .flat_map(|&e| [(1usize, e), (2, e)])
        .chain(plan.bloch3.iter().map(|&e| (3, e)))
        .collect();
    for (dim, eta) in dims {
        for variant in Variant::ALL {
            for prestress in Prestress::ALL {
                out.push(BlochSpec::new(dim, eta, variant, prestress));
            }
        }
    }
    // Sensitivity: volumes held fixed (the long-wave effect of the pre-stress).
    for eta in ETAS {
        for variant in [Variant::Fpm, Variant::None] {
            for prestress in [Prestress::Tension, Prestress::Compression] {
                let mut b = BlochSpec::new(2, eta, variant, prestress);
                b.volume = VolumeModel::Fixed;
                out.push(b);
            }
        }
    }
    for &alpha in plan.alphas.iter().filter(|&&a| a != HOURGLASS_ALPHA) {
        for eta in ETAS {
            let mut b = BlochSpec::new(2, eta, Variant::FpmStabilised, Prestress::Zero);
            b.alpha = alpha;
            out.push(b);
        }
    }
    out
}

/// The study's results, with lookups.
struct Study {
    cases: Vec<CaseResult>,
    blochs: Vec<BlochResult>,
}

impl Study {
    /// The default case (continuity volumes, default alpha).
    fn case(
        &self,
        dim: usize,
        n: usize,
        eta: f64,
        jittered: bool,
        v: Variant,
        p: Prestress,
    ) -> Option<&CaseResult> {
        self.case_alpha(dim, n, eta, jittered, v, p, HOURGLASS_ALPHA)
    }

    fn case_alpha(
        &self,
        dim: usize,
        n: usize,
        eta: f64,
        jittered: bool,
        v: Variant,
        p: Prestress,
        alpha: f64,
    ) -> Option<&CaseResult> {
        self.cases.iter().find(|c| {
            let s = &c.spec;
            s.dim == dim
                && s.lattice.n == n
                && s.lattice.eta == eta
                && (s.lattice.jitter > 0.0) == jittered
                && s.variant == v
                && s.prestress == p
                && s.volume == VolumeModel::Continuity
                && (!v.stabilised() || s.alpha == alpha)
        })
    }

    fn fixed_volume(&self, eta: f64, v: Variant, p: Prestress) -> Option<&CaseResult> {
        self.cases.iter().find(|c| {
            let s = &c.spec;
            s.volume == VolumeModel::Fixed && s.lattice.eta == eta && s.variant == v && s.prestress == p
        })
    }

    fn bloch(&self, dim: usize, eta: f64, v: Variant, p: Prestress) -> Option<&BlochResult> {
        self.bloch_alpha(dim, eta, v, p, HOURGLASS_ALPHA)
    }

    fn bloch_alpha(
        &self,
        dim: usize,
        eta: f64,
        v: Variant,
        p: Prestress,
        alpha: f64,
    ) -> Option<&BlochResult> {
        self.blochs.iter().find(|b| {
            let s = &b.spec;
            s.dim == dim
                && s.eta == eta
                && s.variant == v
                && s.prestress == p
                && s.volume == VolumeModel::Continuity
                && (!v.stabilised() || s.alpha == alpha)
        })
    }

    fn bloch_fixed(&self, eta: f64, v: Variant, p: Prestress) -> Option<&BlochResult> {
        self.blochs.iter().find(|b| {
            let s = &b.spec;
            s.dim == 2 && s.eta == eta && s.variant == v && s.prestress == p && s.volume == VolumeModel::Fixed
        })
    }
}

/// Run the linear-stability study at `tier` (quick: 1D and 2D 8x8 lattices; standard: also
/// 12x12, a 3D 6^3 lattice and the hourglass-coefficient sweep; full: also 16x16 and 3D 8^3).
pub fn run(tier: Tier, progress: bool) -> Result<LinearStabilityResult, String> {
    let plan = plan(tier);
    let cases = case_list(&plan);
    let blochs = bloch_list(&plan);
    let bar = progress::bar((cases.len() + blochs.len()) as u64, "linear stability", progress);
    let mut warnings = Vec::new();
    let mut case_results = Vec::with_capacity(cases.len());
    for c in &cases {
        match run_case(c) {
            Ok(r) => case_results.push(r),
            Err(e) => warnings.push(format!("{}: {e}", c.label())),
        }
        bar.inc(1);
    }
    let mut bloch_results = Vec::with_capacity(blochs.len());
    for b in &blochs {
        match run_bloch(b) {
            Ok(r) => bloch_results.push(r),
            Err(e) => warnings.push(format!(
                "Bloch {}D h={}dx {} {}: {e}",
                b.dim,
                b.eta,
                b.variant.name(),
                b.prestress.name()
            )),
        }
        bar.inc(1);
    }
    bar.finish_and_clear();
    let study = Study {
        cases: case_results,
        blochs: bloch_results,
    };
    let mut out = LinearStabilityResult {
        warnings,
        ..Default::default()
    };
    metrics(&study, &mut out.metrics);
    let (pass, verdict, acceptance) = acceptance(&study, &out.metrics);
    out.pass = pass && out.warnings.is_empty();
    out.verdict = verdict;
    out.markdown = markdown(&study, &out.metrics, &acceptance, tier);
    out.tables = tables(&study);
    out.plots = plots(&study).map_err(|e| e.to_string())?;
    Ok(out)
}

fn metrics(st: &Study, m: &mut BTreeMap<String, f64>) {
    let mut put = |k: String, v: f64| {
        if v.is_finite() {
            m.insert(k, v);
        }
    };
    let z = Prestress::Zero;
    for v in Variant::ALL {
        let key = v.key();
        for (eta, suffix) in [(1.2, ""), (1.5, "_h1.5")] {
            for p in Prestress::ALL {
                if let Some(c) = st.case(2, 8, eta, false, v, p) {
                    put(
                        format!("negative_eigenvalues_{key}_{}{suffix}", p.name()),
                        c.negative as f64,
                    );
                }
                if p != z {
                    if let Some(b) = st.bloch(2, eta, v, p) {
                        put(
                            format!("bz_min_softening_{key}_{}{suffix}", p.name()),
                            b.bz_softening.0,
                        );
                    }
                }
            }
            if let Some(c) = st.case(2, 8, eta, false, v, z) {
                put(format!("spurious_zero_modes_{key}{suffix}"), c.spurious as f64);
                put(
                    format!("softest_nonzero_ratio_{key}{suffix}"),
                    c.softest_nonzero_ratio,
                );
            }
            if let Some(b) = st.bloch(2, eta, v, z) {
                put(format!("long_wave_cL_rel_err_{key}{suffix}"), b.long_wave.0.abs());
                if let Some(s) = b.long_wave.1 {
                    put(format!("long_wave_cS_rel_err_{key}{suffix}"), s.abs());
                }
            }
        }
    }
    let fpm = Variant::Fpm;
    if let Some(c) = st.case(2, 8, 1.2, false, fpm, z) {
        put("negative_eigenvalues_fpm_unstressed".into(), c.negative as f64);
        if let Some(a) = c.acoustic_ratio {
            put("acoustic_mode_ratio_fpm".into(), a);
        }
    }
    let unstressed_fpm: Vec<&CaseResult> = st
        .cases
        .iter()
        .filter(|c| {
            c.spec.variant == fpm && c.spec.prestress == z && c.spec.volume == VolumeModel::Continuity
        })
        .collect();
    if !unstressed_fpm.is_empty() {
        put(
            "negative_eigenvalues_fpm_unstressed_all".into(),
            unstressed_fpm.iter().map(|c| c.negative).max().unwrap_or(0) as f64,
        );
        put(
            "min_eigenvalue_ratio_fpm_unstressed".into(),
            unstressed_fpm
                .iter()
                .map(|c| c.min_ratio)
                .fold(f64::INFINITY, f64::min),
        );
    }
    put(
        "complex_eigenvalues_max".into(),
        st.cases.iter().map(|c| c.complex).max().unwrap_or(0) as f64,
    );
    for (eta, suffix) in [(1.5, ""), (1.2, "_h1.2")] {
        if let Some(c) = st.case(2, 8, eta, true, fpm, z) {
            put(
                format!("spurious_zero_modes_fpm_jittered{suffix}"),
                c.spurious as f64,
            );
            put(format!("zero_mode_ratio_jittered{suffix}"), c.cluster.1);
            put(format!("zero_mode_ratio_jittered_min{suffix}"), c.cluster.0);
            put(format!("softest_mode_ratio_jittered{suffix}"), c.after_cluster);
            if let Some((r, _)) = c.softest_non_nyquist {
                put(format!("softest_non_nyquist_ratio_jittered{suffix}"), r);
            }
            if let Some(a) = c.acoustic_ratio {
                put(format!("acoustic_mode_ratio_jittered{suffix}"), a);
            }
        }
        if let Some(c) = st.case(2, 8, eta, true, Variant::FpmStabilised, z) {
            put(
                format!("spurious_zero_modes_fpm_stabilised_jittered{suffix}"),
                c.spurious as f64,
            );
            put(
                format!("softest_nonzero_ratio_fpm_stabilised_jittered{suffix}"),
                c.softest_nonzero_ratio,
            );
        }
    }
    for (dim, n, key) in [(2usize, 12usize, "12x12"), (1, 16, "1d"), (3, 6, "3d")] {
        if let Some(c) = st.case(dim, n, 1.2, false, fpm, z) {
            put(format!("spurious_zero_modes_fpm_{key}"), c.spurious as f64);
        }
        if let Some(c) = st.case(dim, n, 1.2, false, Variant::FpmStabilised, z) {
            put(
                format!("spurious_zero_modes_fpm_stabilised_{key}"),
                c.spurious as f64,
            );
        }
    }
    for (dim, key) in [(1usize, "1d"), (3, "3d")] {
        if let Some(b) = st.bloch(dim, 1.2, fpm, z) {
            put(format!("long_wave_cL_rel_err_fpm_{key}"), b.long_wave.0.abs());
        }
    }
    let maxf = |f: &dyn Fn(&CaseResult) -> Option<f64>| -> f64 {
        st.cases.iter().filter_map(f).fold(f64::NAN, f64::max)
    };
    put(
        "stiffness_asymmetry_unstressed_max".into(),
        maxf(&|c| (c.spec.prestress == z).then_some(c.asymmetry)),
    );
    if let Some(c) = st.case(2, 8, 1.2, false, fpm, Prestress::Tension) {
        put("stiffness_asymmetry_fpm_tension".into(), c.asymmetry);
    }
    put("fd_vs_analytic_max".into(), maxf(&|c| c.fd_vs_analytic));
    put("bloch_vs_full_max".into(), maxf(&|c| c.bloch_vs_full));
    put(
        "zero_mode_gradient_ratio_max".into(),
        maxf(&|c| {
            if c.spec.lattice.jitter == 0.0 {
                c.zero_mode_gradient_ratio
            } else {
                None
            }
        }),
    );
    put("hourglass_alpha".into(), HOURGLASS_ALPHA);
    // Long-wave effect of the pre-stress (tension), 2D fpm h = 1.2 dx: shift of omega_L / (c_L k)
    // at k dx = LONG_WAVE_KDX against the unstressed value, with continuity and fixed volumes.
    if let Some(b0) = st.bloch(2, 1.2, fpm, z) {
        if let Some(b) = st.bloch(2, 1.2, fpm, Prestress::Tension) {
            put(
                "prestress_long_wave_shift_fpm".into(),
                b.long_wave.0 - b0.long_wave.0,
            );
        }
        if let Some(b) = st.bloch_fixed(1.2, fpm, Prestress::Tension) {
            put(
                "prestress_long_wave_shift_fpm_fixed_volume".into(),
                b.long_wave.0 - b0.long_wave.0,
            );
        }
    }
}

/// Continuum shift of `omega_L / (c_L k)` under the tension pre-stress with fixed volumes:
/// `sqrt(1 - s / (rho c_L^2)) - 1`.
pub fn fixed_volume_shift_continuum() -> f64 {
    (1.0 - PRESTRESS * SHEAR / (RHO * c_l() * c_l())).sqrt() - 1.0
}

/// One acceptance criterion: (what, measured, ok).
type Criterion = (String, String, bool);

fn acceptance(st: &Study, m: &BTreeMap<String, f64>) -> (bool, String, Vec<Criterion>) {
    let get = |k: &str| m.get(k).copied();
    let num = |k: &str| get(k).map_or("missing".to_owned(), fmt_num);
    let mut c: Vec<Criterion> = Vec::new();
    let complex_unstressed_fpm = st
        .cases
        .iter()
        .filter(|r| r.spec.variant == Variant::Fpm && r.spec.prestress == Prestress::Zero)
        .map(|r| r.complex)
        .max()
        .unwrap_or(0);
    c.push((
        format!(
            "unstressed fpm: no eigenvalue below -{} lambda_max (every lattice, jittered set and dimension), none complex",
            fmt_num(NEGATIVE_TOL)
        ),
        format!(
            "{} negative, {} complex; most negative ratio {}",
            num("negative_eigenvalues_fpm_unstressed_all"),
            complex_unstressed_fpm,
            num("min_eigenvalue_ratio_fpm_unstressed")
        ),
        get("negative_eigenvalues_fpm_unstressed_all") == Some(0.0) && complex_unstressed_fpm == 0,
    ));
    c.push((
        format!(
            "unstressed K symmetric to round-off (asymmetry ≤ {})",
            fmt_num(SYMMETRY_TOL)
        ),
        format!("largest asymmetry {}", num("stiffness_asymmetry_unstressed_max")),
        get("stiffness_asymmetry_unstressed_max").is_some_and(|a| a <= SYMMETRY_TOL),
    ));
    c.push((
        format!("long-wave branches of unstressed fpm within 1 % of c_L and c_S (2D, h = 1.2 dx, k dx = {LONG_WAVE_KDX})"),
        format!(
            "c_L {}, c_S {}",
            num("long_wave_cL_rel_err_fpm"),
            num("long_wave_cS_rel_err_fpm")
        ),
        get("long_wave_cL_rel_err_fpm").is_some_and(|e| e < 0.01)
            && get("long_wave_cS_rel_err_fpm").is_some_and(|e| e < 0.01),
    ));
    let nq = nyquist_spurious(2) as f64;
    c.push((
        "8x8 periodic lattice, fpm, h = 1.2 dx and 1.5 dx: 6 spurious zero modes (METHOD.md §10.1)".into(),
        format!(
            "{} and {}",
            num("spurious_zero_modes_fpm"),
            num("spurious_zero_modes_fpm_h1.5")
        ),
        get("spurious_zero_modes_fpm") == Some(nq) && get("spurious_zero_modes_fpm_h1.5") == Some(nq),
    ));
    c.push((
        "hourglass control (alpha = 0.1) leaves no spurious zero mode (8x8, both h, lattice and jittered)"
            .into(),
        format!(
            "{}, {}, {}, {}",
            num("spurious_zero_modes_fpm_stabilised"),
            num("spurious_zero_modes_fpm_stabilised_h1.5"),
            num("spurious_zero_modes_fpm_stabilised_jittered_h1.2"),
            num("spurious_zero_modes_fpm_stabilised_jittered")
        ),
        [
            "spurious_zero_modes_fpm_stabilised",
            "spurious_zero_modes_fpm_stabilised_h1.5",
            "spurious_zero_modes_fpm_stabilised_jittered_h1.2",
            "spurious_zero_modes_fpm_stabilised_jittered",
        ]
        .iter()
        .all(|k| get(k) == Some(0.0)),
    ));
    c.push((
        "the analysis itself: central differences = analytic material stiffness, Bloch = full spectrum (≤ 1e-10)".into(),
        format!("{}, {}", num("fd_vs_analytic_max"), num("bloch_vs_full_max")),
        get("fd_vs_analytic_max").is_some_and(|e| e <= 1e-10) && get("bloch_vs_full_max").is_some_and(|e| e <= 1e-10),
    ));
    let cont = fixed_volume_shift_continuum();
    c.push((
        format!(
            "geometric stiffness at long waves (2D fpm, h = 1.2 dx, tension): the pre-stress shifts \
             omega_L/(c_L k) by 0 with continuity volumes (|shift| < 1e-5) and by the continuum {} with \
             fixed volumes (within 5 %)",
            fmt_num(cont)
        ),
        format!(
            "{} and {}",
            num("prestress_long_wave_shift_fpm"),
            num("prestress_long_wave_shift_fpm_fixed_volume")
        ),
        get("prestress_long_wave_shift_fpm").is_some_and(|x| x.abs() < 1e-5)
            && get("prestress_long_wave_shift_fpm_fixed_volume")
                .is_some_and(|x| ((x - cont) / cont).abs() < 0.05),
    ));
    let pass = c.iter().all(|x| x.2);
    let verdict = format!(
        "8x8 lattice h=1.2dx: {} spurious zero modes (fpm; gradient-only {}, none {}; {} with hourglass control); \
         unstressed fpm {} negative eigenvalues; ±1e-3 G pre-stress: fpm {} negative in tension, {} in compression \
         (h=1.5dx: {}, {}); long-wave c_L error {}",
        num("spurious_zero_modes_fpm"),
        num("spurious_zero_modes_gradient_only"),
        num("spurious_zero_modes_none"),
        num("spurious_zero_modes_fpm_stabilised"),
        num("negative_eigenvalues_fpm_unstressed_all"),
        num("negative_eigenvalues_fpm_tension"),
        num("negative_eigenvalues_fpm_compression"),
        num("negative_eigenvalues_fpm_tension_h1.5"),
        num("negative_eigenvalues_fpm_compression_h1.5"),
        num("long_wave_cL_rel_err_fpm"),
    );
    (pass, verdict, c)
}

fn yes_no(b: bool) -> String {
    if b {
        "yes".into()
    } else {
        "**no**".into()
    }
}

fn opt(x: Option<f64>) -> String {
    x.map_or("-".to_owned(), fmt_num)
}

fn lattice_label(c: &CaseSpec) -> String {
    let n = c.lattice.n;
    let size = match c.dim {
        1 => format!("{n}"),
        2 => format!("{n}x{n}"),
        _ => format!("{n}^3"),
    };
    format!("{}D {size}", c.dim)
}

/// `omega / (c k)` of a curve point nearest to `kdx`.
fn curve_at(b: &BlochResult, dir: usize, kdx: f64) -> Option<(f64, Option<f64>)> {
    let (_, pts) = b.curves.get(dir)?;
    pts.iter()
        .min_by(|a, c| (a.0 - kdx).abs().total_cmp(&(c.0 - kdx).abs()))
        .map(|p| (p.1, p.2))
}

fn markdown(st: &Study, m: &BTreeMap<String, f64>, acc: &[Criterion], tier: Tier) -> String {
    let num = |k: &str| m.get(k).copied().map_or("-".to_owned(), fmt_num);
    let mut md = String::new();
    let _ = writeln!(
        md,
        "## Linear stability of the discrete operator (METHOD.md §15.4)\n"
    );
    let _ = writeln!(
        md,
        "**Setup.** Periodic lattices of spacing `dx = 1` (1D {:?}, 2D {:?}{}), regular and jittered by \
         ±{JITTER} dx (uniform per coordinate, fixed seed), constant scalar smoothing `h = 1.2 dx` and \
         `1.5 dx` (cubic spline), volumes `dx^D`. Nondimensional material `rho = 1`, `G = 1`, `nu = {POISSON}` \
         (`lambda = {}`), linear elastic `sigma = sigma0 + lambda tr(eps) I + 2 G eps`, plane strain in 2D, \
         uniaxial strain in 1D: `c_L = {}`, `c_S = {}`. Uniform isotropic pre-stress `sigma0 = s I` with \
         `s = +{PRESTRESS} G` (tension), 0, `-{PRESTRESS} G` (compression). For a displacement `u` the \
         operator is rebuilt at `x0 + u` (neighbour search and weights), with volumes from the solver's \
         continuity equation linearised, `V = V0 (1 + tr L0(u))`; `eps = sym(L(u))` from the rebuilt \
         operator, `F = -L^T(V sigma)` (plus the hourglass forces for `fpm-stabilised`, \
         [`sph_core::hourglass`] with `alpha = {HOURGLASS_ALPHA}` and the shear modulus). \
         `K = -dF/du` by central differences with step `2^-23 dx ≈ 1.2e-7 dx` (truncation \
         `(delta/h)^2 ≈ 1e-14`; the `O(1)` pre-stress term loses `eps dx/delta ≈ 2e-9` of itself, \
         `≈ 2e-12` of `K`; the hourglass forces, linear in `x`, use `2^-10 dx`), the geometric stiffness \
         of the pre-stress included. Eigenvalues `omega^2` of `M^-1/2 K M^-1/2` with faer: self-adjoint \
         solver when `K` is symmetric to `{}` (relative), general eigenvalues otherwise. **Zero mode**: \
         `|lambda| < {} lambda_max`; **spurious**: zero modes beyond the `D` translations; **negative**: \
         `Re lambda < -{} lambda_max` (the round-off bound: central differences ≤ 2e-12 and eigen-solver \
         `n eps ≈ 3e-13`, relative to `lambda_max`). Tier `{tier}`.\n",
        plan(tier).d1,
        plan(tier).d2,
        if plan(tier).d3.is_empty() {
            String::new()
        } else {
            format!(", 3D {:?} as (n, h/dx)", plan(tier).d3)
        },
        fmt_num(lame_lambda()),
        fmt_num(c_l()),
        fmt_num(c_s()),
        fmt_num(SYMMETRY_TOL),
        fmt_num(ZERO_TOL),
        fmt_num(NEGATIVE_TOL),
    );

    // ---- acceptance
    let _ = writeln!(md, "### Acceptance\n");
    let rows: Vec<Vec<String>> = acc
        .iter()
        .map(|(w, meas, ok)| vec![w.clone(), meas.clone(), yes_no(*ok)])
        .collect();
    md.push_str(&md_table(&["criterion", "measured", "met"], &rows));

    // ---- METHOD.md §10.1 claims
    let _ = writeln!(
        md,
        "\n### METHOD.md §10.1 \"spurious zero-energy modes\" against our numbers\n"
    );
    let z = Prestress::Zero;
    let mut rows: Vec<Vec<String>> = Vec::new();
    for eta in ETAS {
        let counts: Vec<(Variant, usize)> = [Variant::Fpm, Variant::GradientOnly, Variant::None]
            .iter()
            .filter_map(|&v| st.case(2, 8, eta, false, v, z).map(|c| (v, c.zero)))
            .collect();
        let text = counts
            .iter()
            .map(|(v, n)| format!("{} {n}", v.name()))
            .collect::<Vec<_>>()
            .join(", ");
        rows.push(vec![
            format!("8x8 periodic 2D lattice, h = {eta} dx: 8 zero eigenvalues, 2 translations + 6 spurious"),
            format!("zero eigenvalues: {text}"),
            yes_no(counts.len() == 3 && counts.iter().all(|(_, n)| *n == 8)),
        ]);
    }
    let grad = m.get("zero_mode_gradient_ratio_max").copied();
    let share = st
        .cases
        .iter()
        .filter(|c| c.spec.lattice.jitter == 0.0 && c.spec.prestress == z && c.spec.dim == 2)
        .filter(|c| !c.spec.variant.stabilised())
        .filter_map(|c| c.cluster_nyquist_share)
        .fold(f64::NAN, f64::min);
    rows.push(vec![
        "the odd-even (Nyquist) pattern has an exactly zero corrected gradient; artificial viscosity \
         (from the same L) does not see it"
            .into(),
        format!(
            "every zero mode: |L(phi)| / |L(phi_max)| ≤ {} (strain rate and tr L, hence the bulk \
             viscosity, vanish); the non-translation part of the null space lies on the Nyquist wave \
             vectors (components in {{0, pi/dx}}): share {} (1 = entirely, smallest over the 2D lattices)",
            opt(grad),
            fmt_num(share)
        ),
        yes_no(grad.is_some_and(|g| g < 1e-10) && share > 0.99),
    ]);
    if let Some(c) = st.case(2, 8, 1.5, true, Variant::Fpm, z) {
        rows.push(vec![
            "jittered ±0.2 dx, h = 1.5 dx: near-zero ones, about 1e-5 of the largest eigenvalue".into(),
            format!(
                "the 6 lowest beyond the translations: {} to {} of lambda_max (Nyquist share {}, \
                 zone-edge share {}: perturbed zone-edge waves, not only the Nyquist points)",
                fmt_num(c.cluster.0),
                fmt_num(c.cluster.1),
                opt(c.cluster_nyquist_share),
                opt(c.cluster_edge_share)
            ),
            yes_no(c.cluster.0 >= 1e-6 && c.cluster.1 <= 1e-4),
        ]);
        let lat = st.case(2, 8, 1.5, false, Variant::Fpm, z);
        let lat12 = st.case(2, 8, 1.2, false, Variant::Fpm, z);
        rows.push(vec![
            "... against about 1e-3 for the softest physical mode".into(),
            format!(
                "jittered h = 1.5 dx: the next eigenvalue is {} and the softest mode dominated by a \
                 non-Nyquist wave is {} (|k| dx = {}), i.e. no gap; the longest wave is at {}. Regular \
                 lattice: softest non-zero {} at h = 1.5 dx (the whole zone edge k_x = pi/dx is nearly \
                 zero-energy there: its largest omega^2 is {} of the zone's), {} at h = 1.2 dx",
                fmt_num(c.after_cluster),
                opt(c.softest_non_nyquist.map(|x| x.0)),
                opt(c.softest_non_nyquist.map(|x| x.1)),
                opt(c.acoustic_ratio),
                opt(lat.map(|l| l.softest_nonzero_ratio)),
                opt(st.bloch(2, 1.5, Variant::Fpm, z).and_then(|b| b.edge_band)),
                opt(lat12.map(|l| l.softest_nonzero_ratio)),
            ),
            yes_no((1e-4..=1e-2).contains(&c.after_cluster)),
        ]);
    }
    if let Some(c) = st.case(2, 8, 1.2, false, Variant::FpmStabilised, z) {
        let fl = st.bloch(2, 1.2, Variant::Fpm, z).map(|b| b.long_wave.0);
        let sl = st.bloch(2, 1.2, Variant::FpmStabilised, z).map(|b| b.long_wave.0);
        rows.push(vec![
            "the stabilisation removes them and vanishes on linear fields".into(),
            format!(
                "fpm-stabilised (alpha = {HOURGLASS_ALPHA}): {} spurious zero modes, softest non-zero {}; \
                 long-wave c_L error {} (fpm {})",
                c.spurious,
                fmt_num(c.softest_nonzero_ratio),
                opt(sl),
                opt(fl)
            ),
            yes_no(c.spurious == 0),
        ]);
    }
    md.push_str(&md_table(&["METHOD.md says", "measured", "agrees"], &rows));
    let _ = writeln!(
        md,
        "\n\"Agrees\" uses: counts exactly; \"exactly zero\" = below 1e-10 and Nyquist share > 0.99; \
         \"about 1e-5\" = within [1e-6, 1e-4]; \"about 1e-3\" = within [1e-4, 1e-2]. The near-Nyquist \
         waves are resolved lattice waves whose frequency the particle-collocated gradient underestimates \
         badly (`omega/(c k)` → 0 towards `k dx = pi`, see the dispersion below), so \"softest physical \
         mode\" depends on what one calls physical: here, the longest wave the lattice holds (`{}` of the \
         largest on the 8x8 h = 1.2 dx lattice) is far stiffer than 1e-3; the first mode after the zero \
         cluster is 1e-3 at h = 1.2 dx on the regular lattice only.",
        num("acoustic_mode_ratio_fpm")
    );

    // ---- zero modes
    let _ = writeln!(md, "\n### Spurious zero-energy modes (unstressed)\n");
    let _ = writeln!(
        md,
        "`cluster` = the `(2^D - 1) D` eigenvalues after the `D` lowest (the translations; on a regular \
         lattice these are the spurious modes), over `lambda_max`; `next` = the eigenvalue after them; \
         `softest non-Nyquist` = the softest mode whose dominant plane wave is not a Nyquist vector \
         (`|k*| dx` in brackets); `longest wave` = the softest mode dominated by `|k| = 2 pi / (n dx)`; `Nyquist share` / `edge share` \
         = power of the lowest `D + (2^D - 1) D` modes on the Nyquist wave vectors / on the zone edges \
         (some component `pi/dx`), divided by `(2^D - 1) D` (1: the spurious modes are exactly those \
         patterns).\n"
    );
    let mut rows = Vec::new();
    for c in st.cases.iter().filter(|c| {
        c.spec.prestress == z
            && c.spec.volume == VolumeModel::Continuity
            && (!c.spec.variant.stabilised() || c.spec.alpha == HOURGLASS_ALPHA)
    }) {
        rows.push(vec![
            lattice_label(&c.spec),
            fmt_num(c.spec.lattice.eta),
            c.spec.lattice.set_name(),
            c.spec.variant.name().into(),
            c.zero.to_string(),
            c.spurious.to_string(),
            format!("{} .. {}", fmt_num(c.cluster.0), fmt_num(c.cluster.1)),
            fmt_num(c.after_cluster),
            c.softest_non_nyquist
                .map_or("-".into(), |(r, k)| format!("{} ({})", fmt_num(r), fmt_num(k))),
            opt(c.acoustic_ratio),
            opt(c.cluster_nyquist_share),
            opt(c.cluster_edge_share),
        ]);
    }
    md.push_str(&md_table(
        &[
            "lattice",
            "h/dx",
            "set",
            "variant",
            "zero",
            "spurious",
            "cluster",
            "next",
            "softest non-Nyquist",
            "longest wave",
            "Nyquist share",
            "edge share",
        ],
        &rows,
    ));

    // ---- tensile instability
    let _ = writeln!(
        md,
        "\n### Tensile instability: negative eigenvalues under pre-stress\n"
    );
    let _ = writeln!(
        md,
        "Counts of `Re lambda < -{} lambda_max` (most negative `lambda / lambda_max` in brackets) at \
         `sigma0 = ±{PRESTRESS} G I`; `asym` = asymmetry of `K` under pre-stress (the geometric stiffness of \
         a rebuilt corrected operator is not symmetric: `fpm` and `gradient-only` use general eigenvalues); \
         `residual` = `max |F(0)| / (|s| dx)`: a jittered set under uniform pre-stress is not in equilibrium, \
         so its linearisation is about a non-equilibrium state (reported, not interpreted).\n",
        fmt_num(NEGATIVE_TOL)
    );
    let mut rows = Vec::new();
    for c in st.cases.iter().filter(|c| {
        c.spec.prestress == Prestress::Tension
            && c.spec.volume == VolumeModel::Continuity
            && (!c.spec.variant.stabilised() || c.spec.alpha == HOURGLASS_ALPHA)
    }) {
        let s = &c.spec;
        let comp = st.case(
            s.dim,
            s.lattice.n,
            s.lattice.eta,
            s.lattice.jitter > 0.0,
            s.variant,
            Prestress::Compression,
        );
        let zero = st.case(
            s.dim,
            s.lattice.n,
            s.lattice.eta,
            s.lattice.jitter > 0.0,
            s.variant,
            z,
        );
        rows.push(vec![
            lattice_label(s),
            fmt_num(s.lattice.eta),
            s.lattice.set_name(),
            s.variant.name().into(),
            format!("{} ({})", c.negative, fmt_num(c.min_ratio)),
            zero.map_or("-".into(), |z| z.negative.to_string()),
            comp.map_or("-".into(), |k| {
                format!("{} ({})", k.negative, fmt_num(k.min_ratio))
            }),
            fmt_num(c.asymmetry),
            (c.complex + comp.map_or(0, |k| k.complex)).to_string(),
            fmt_num(c.residual),
        ]);
    }
    md.push_str(&md_table(
        &[
            "lattice",
            "h/dx",
            "set",
            "variant",
            "tension",
            "zero",
            "compression",
            "asym",
            "complex",
            "residual",
        ],
        &rows,
    ));
    let _ = writeln!(
        md,
        "\nThe infinite regular lattice (Bloch analysis on a {}-particle-per-side box, larger than the `6 h` \
         stencil of `K` under pre-stress): smallest `omega^2` over the Brillouin zone (`c_S^2 / dx^2` units; \
         largest ≈ {}), where, and the share of the zone that is unstable.\n",
        bloch_box(1.2),
        st.bloch(2, 1.2, Variant::Fpm, z).map_or("-".into(), |b| fmt_num(b.bz_max))
    );
    let mut rows = Vec::new();
    for b in st.blochs.iter().filter(|b| {
        b.spec.prestress == Prestress::Tension
            && b.spec.volume == VolumeModel::Continuity
            && (!b.spec.variant.stabilised() || b.spec.alpha == HOURGLASS_ALPHA)
    }) {
        let s = &b.spec;
        let comp = st.bloch(s.dim, s.eta, s.variant, Prestress::Compression);
        let kfmt = |k: &[f64]| {
            format!(
                "({})",
                k.iter().map(|x| fmt_num(*x)).collect::<Vec<_>>().join(", ")
            )
        };
        let cell = |b: &BlochResult| {
            format!(
                "{} at {}; {} at {}",
                fmt_num(b.bz_min),
                kfmt(&b.bz_min_k),
                fmt_num(b.bz_softening.0),
                kfmt(&b.bz_softening.1)
            )
        };
        rows.push(vec![
            format!("{}D", s.dim),
            fmt_num(s.eta),
            s.variant.name().into(),
            cell(b),
            fmt_num(b.bz_negative_fraction),
            comp.map_or("-".into(), cell),
            comp.map_or("-".into(), |c| fmt_num(c.bz_negative_fraction)),
        ]);
    }
    md.push_str(&md_table(
        &[
            "dim",
            "h/dx",
            "variant",
            "tension: min omega^2 at k dx; min omega^2/(c_S k)^2 at k dx",
            "unstable share",
            "compression: the same",
            "unstable share",
        ],
        &rows,
    ));
    let _ = writeln!(
        md,
        "
The unstable waves are the (near-)zero-energy ones: the Nyquist points `(pi, 0)`, `(0, pi)` in \
         tension, and in compression at h = 1.5 dx the soft zone-edge band next to `(pi, pi)`. Their \
         material stiffness vanishes or nearly so, so the geometric stiffness of a `1e-3 G` pre-stress \
         decides the sign. At h = 1.5 dx in 1D the Nyquist mode is marginal in tension too \
         (`~-2e-11`): its odd neighbours sit at `q = 2/3`, the inflection point of the cubic spline, and \
         `q = 2`, where Swegle's criterion `sigma W''` vanishes."
    );

    // ---- dispersion
    let _ = writeln!(md, "\n### Dispersion against the continuum (unstressed)\n");
    let _ = writeln!(
        md,
        "`omega / (c k)` of the Bloch matrix of the infinite regular lattice along `x` (continuum: 1). On \
         a regular lattice every variant gives `omega^2 = c^2 |s(k)|^2` for both branches, `s(k) = sum_d V \
         g(d) sin(k . d)` the gradient's symbol, so the longitudinal and shear ratios coincide (the \
         stabilised variant adds shear stiffness at short waves). `edge band` = largest `omega^2` on the \
         zone edge `k_x = pi/dx` over the largest in the zone.\n"
    );
    let mut rows = Vec::new();
    for b in st.blochs.iter().filter(|b| {
        b.spec.prestress == z
            && b.spec.volume == VolumeModel::Continuity
            && (!b.spec.variant.stabilised() || b.spec.alpha == HOURGLASS_ALPHA)
    }) {
        let s = &b.spec;
        let at = |kdx: f64| {
            curve_at(b, 0, kdx).map_or("-".into(), |(l, sh)| match sh {
                Some(sh) => format!("{} / {}", fmt_num(l), fmt_num(sh)),
                None => fmt_num(l),
            })
        };
        rows.push(vec![
            format!("{}D", s.dim),
            fmt_num(s.eta),
            s.variant.name().into(),
            fmt_num(b.long_wave.0),
            opt(b.long_wave.1),
            at(std::f64::consts::PI / 4.0),
            at(std::f64::consts::PI / 2.0),
            at(3.0 * std::f64::consts::PI / 4.0),
            opt(b.edge_band),
        ]);
    }
    md.push_str(&md_table(
        &[
            "dim",
            "h/dx",
            "variant",
            &format!("c_L error at k dx = {LONG_WAVE_KDX}"),
            "c_S error",
            "L / S at k dx = pi/4",
            "pi/2",
            "3 pi/4",
            "edge band",
        ],
        &rows,
    ));
    let _ = writeln!(
        md,
        "\nThe continuum dispersion is met at long waves (`c_L` error {} for fpm at h = 1.2 dx, growing like \
         `(k h)^2`); plain SPH (`none`) does not converge to `c` (its gradient is not normalised: {} at \
         h = 1.2 dx). All variants fall to `omega = 0` at the Nyquist points. On jittered lattices the \
         eigenvectors are projected on the lattice's plane waves (plot `linear_stability_jittered_modes_*`).",
        num("long_wave_cL_rel_err_fpm"),
        num("long_wave_cL_rel_err_none")
    );

    // ---- hourglass control
    let _ = writeln!(md, "\n### Hourglass control (`sph_core::hourglass`)\n");
    let _ = writeln!(
        md,
        "`fpm-stabilised` adds the conservative hourglass forces (energy over the reference \
         configuration, zero on affine motion) to `F(u)`. Per coefficient `alpha` (8x8 lattices; Bloch \
         for the long-wave error and the shear ratio at `k dx = pi`): spurious zero modes that remain, \
         softest non-zero eigenvalue, negative eigenvalues under ±{PRESTRESS} G.\n"
    );
    let mut alphas: Vec<f64> = st
        .cases
        .iter()
        .filter(|c| c.spec.variant.stabilised())
        .map(|c| c.spec.alpha)
        .collect();
    alphas.sort_by(f64::total_cmp);
    alphas.dedup();
    let mut rows = Vec::new();
    for &a in &alphas {
        for eta in ETAS {
            let v = Variant::FpmStabilised;
            let l = st.case_alpha(2, 8, eta, false, v, z, a);
            let j = st.case_alpha(2, 8, eta, true, v, z, a);
            let t = st.case_alpha(2, 8, eta, false, v, Prestress::Tension, a);
            let c = st.case_alpha(2, 8, eta, false, v, Prestress::Compression, a);
            let b = st.bloch_alpha(2, eta, v, z, a);
            rows.push(vec![
                fmt_num(a),
                fmt_num(eta),
                l.map_or("-".into(), |x| x.spurious.to_string()),
                l.map_or("-".into(), |x| fmt_num(x.softest_nonzero_ratio)),
                j.map_or("-".into(), |x| x.spurious.to_string()),
                j.map_or("-".into(), |x| fmt_num(x.softest_nonzero_ratio)),
                t.map_or("-".into(), |x| x.negative.to_string()),
                c.map_or("-".into(), |x| x.negative.to_string()),
                b.map_or("-".into(), |x| fmt_num(x.long_wave.0)),
                b.and_then(|x| curve_at(x, 0, std::f64::consts::PI))
                    .and_then(|x| x.1)
                    .map_or("-".into(), fmt_num),
            ]);
        }
    }
    md.push_str(&md_table(
        &[
            "alpha",
            "h/dx",
            "spurious (lattice)",
            "softest (lattice)",
            "spurious (jittered)",
            "softest (jittered)",
            "negative, tension",
            "negative, compression",
            "c_L error at k dx = 0.1",
            "omega_S/(c_S k) at k dx = pi",
        ],
        &rows,
    ));

    // ---- fixed volumes
    let _ = writeln!(md, "\n### Sensitivity: volumes held fixed\n");
    let _ = writeln!(
        md,
        "With `V = V0` instead of the continuity update (not what the solver does). Negative eigenvalues \
         (most negative ratio) on the 8x8 lattices: the same counts, nearly the same values, because the \
         unstable modes are the (near-)zero-energy ones, whose divergence vanishes, so the volume update does \
         not act on them. It acts on the long waves: in the continuum the pre-stress terms of \
         `int V sigma : grad(dv)` cancel for a uniform `sigma0` when `V` follows `det F`, and leave \
         `omega_L^2 = c_L^2 k^2 - s k^2 / rho` (shear unchanged) when `V` is fixed. The shift of \
         `omega / (c k)` at `k dx = {LONG_WAVE_KDX}` caused by the pre-stress (Bloch, against the \
         unstressed value) checks the geometric stiffness against that: continuum `0` with continuity \
         volumes, `sqrt(1 -+ {PRESTRESS} / {}) - 1 = -+{}` (tension / compression) for the longitudinal \
         branch with fixed volumes.\n",
        fmt_num(RHO * c_l() * c_l()),
        fmt_num(1.0 - (1.0 - PRESTRESS * SHEAR / (RHO * c_l() * c_l())).sqrt()),
    );
    let mut rows = Vec::new();
    for eta in ETAS {
        for v in [Variant::Fpm, Variant::None] {
            let mut row = vec![fmt_num(eta), v.name().to_owned()];
            for p in [Prestress::Tension, Prestress::Compression] {
                let f = st.fixed_volume(eta, v, p);
                let c = st.case(2, 8, eta, false, v, p);
                row.push(c.map_or("-".into(), |x| {
                    format!("{} ({})", x.negative, fmt_num(x.min_ratio))
                }));
                row.push(f.map_or("-".into(), |x| {
                    format!("{} ({})", x.negative, fmt_num(x.min_ratio))
                }));
            }
            let base = st.bloch(2, eta, v, z).map(|b| b.long_wave);
            for p in [Prestress::Tension, Prestress::Compression] {
                for b in [st.bloch(2, eta, v, p), st.bloch_fixed(eta, v, p)] {
                    let cell = match (b, base) {
                        (Some(b), Some(b0)) => format!(
                            "{} / {}",
                            fmt_num(b.long_wave.0 - b0.0),
                            match (b.long_wave.1, b0.1) {
                                (Some(a), Some(c)) => fmt_num(a - c),
                                _ => "-".into(),
                            }
                        ),
                        _ => "-".into(),
                    };
                    row.push(cell);
                }
            }
            rows.push(row);
        }
    }
    md.push_str(&md_table(
        &[
            "h/dx",
            "variant",
            "negative, tension, continuity",
            "tension, fixed",
            "compression, continuity",
            "compression, fixed",
            "long-wave shift L / S, tension, continuity",
            "tension, fixed",
            "compression, continuity",
            "compression, fixed",
        ],
        &rows,
    ));
    let _ = writeln!(
        md,
        "\nfpm matches the continuum: shift {} with fixed volumes against {}, {} with continuity volumes \
         against 0 (h = 1.2 dx, tension). `none` misses both: its gradient is not linearly consistent.",
        num("prestress_long_wave_shift_fpm_fixed_volume"),
        fmt_num(fixed_volume_shift_continuum()),
        num("prestress_long_wave_shift_fpm"),
    );

    // ---- checks of the analysis
    let assembly: f64 = st.cases.iter().map(|c| c.assembly_s).sum();
    let eigen: f64 = st.cases.iter().map(|c| c.eigen_s).sum();
    let bloch: f64 = st.blochs.iter().map(|b| b.seconds).sum();
    let imag = st.blochs.iter().map(|b| b.imag_rel).fold(0.0, f64::max);
    let fallbacks: usize = st.cases.iter().map(|c| c.fallbacks).sum();
    let _ = writeln!(
        md,
        "\n### Checks of the analysis\n\n\
         - central-difference `K` against the analytically assembled material stiffness (unstressed, \
           unstabilised): max relative difference {};\n\
         - Bloch spectrum at the lattice's own wave vectors against the full eigen-solution (regular \
           lattices, symmetric `K`): {} of `lambda_max`;\n\
         - largest asymmetry of an unstressed `K`: {}; under pre-stress (fpm, 8x8, h = 1.2 dx): {};\n\
         - imaginary part of the Bloch matrix (centrosymmetric lattice): ≤ {} of its real part;\n\
         - correction fallbacks at `x0`: {fallbacks};\n\
         - {} eigen-analyses ({} s assembling `K`, {} s eigen-solving), {} Bloch analyses ({} s).\n",
        num("fd_vs_analytic_max"),
        num("bloch_vs_full_max"),
        num("stiffness_asymmetry_unstressed_max"),
        num("stiffness_asymmetry_fpm_tension"),
        fmt_num(imag),
        st.cases.len(),
        fmt_num(assembly),
        fmt_num(eigen),
        st.blochs.len(),
        fmt_num(bloch),
    );
    let _ = writeln!(
        md,
        "Full tables: `linear_stability_spectra.csv` (every eigen-analysis), `linear_stability_bloch.csv`, \
         `linear_stability_dispersion.csv`, `linear_stability_modes.csv` (plane-wave projection of every \
         mode of the 2D unstressed fpm analyses)."
    );
    md
}

fn tables(st: &Study) -> Vec<Table> {
    let mut spectra = Table::new(
        "linear_stability_spectra",
        &[
            "dim",
            "n",
            "eta",
            "set",
            "variant",
            "prestress",
            "volume",
            "alpha",
            "particles",
            "dof",
            "mean_neighbours",
            "fallbacks",
            "asymmetry",
            "symmetric",
            "lambda_max",
            "min_ratio",
            "imag_max_ratio",
            "negative",
            "complex",
            "zero",
            "spurious",
            "cluster_min",
            "cluster_max",
            "after_cluster",
            "softest_nonzero",
            "softest_non_nyquist",
            "softest_non_nyquist_kdx",
            "longest_wave_ratio",
            "cluster_nyquist_share",
            "cluster_edge_share",
            "zero_mode_gradient_ratio",
            "equilibrium_residual",
            "fd_vs_analytic",
            "bloch_vs_full",
            "assembly_s",
            "eigen_s",
        ],
    );
    let o = |x: Option<f64>| -> Cell { x.map_or(Cell::Text(String::new()), Cell::Num) };
    let nz = |x: f64| -> Cell {
        if x.is_finite() {
            Cell::Num(x)
        } else {
            Cell::Text(String::new())
        }
    };
    for c in &st.cases {
        let s = &c.spec;
        spectra.push(vec![
            s.dim.into(),
            s.lattice.n.into(),
            s.lattice.eta.into(),
            s.lattice.set_name().into(),
            s.variant.name().into(),
            s.prestress.name().into(),
            s.volume.name().into(),
            if s.variant.stabilised() {
                Cell::Num(s.alpha)
            } else {
                Cell::Text(String::new())
            },
            c.particles.into(),
            c.dof.into(),
            c.mean_neighbours.into(),
            c.fallbacks.into(),
            c.asymmetry.into(),
            (if c.symmetric { "yes" } else { "no" }).into(),
            c.lambda_max.into(),
            c.min_ratio.into(),
            c.imag_max_ratio.into(),
            c.negative.into(),
            c.complex.into(),
            c.zero.into(),
            c.spurious.into(),
            nz(c.cluster.0),
            nz(c.cluster.1),
            nz(c.after_cluster),
            nz(c.softest_nonzero_ratio),
            o(c.softest_non_nyquist.map(|x| x.0)),
            o(c.softest_non_nyquist.map(|x| x.1)),
            o(c.acoustic_ratio),
            o(c.cluster_nyquist_share),
            o(c.cluster_edge_share),
            o(c.zero_mode_gradient_ratio),
            c.residual.into(),
            o(c.fd_vs_analytic),
            o(c.bloch_vs_full),
            c.assembly_s.into(),
            c.eigen_s.into(),
        ]);
    }
    let mut bloch = Table::new(
        "linear_stability_bloch",
        &[
            "dim",
            "eta",
            "variant",
            "prestress",
            "volume",
            "alpha",
            "box_n",
            "stencil_extent_dx",
            "long_wave_cL_err",
            "long_wave_cS_err",
            "bz_min_omega2",
            "bz_min_k",
            "bz_max_omega2",
            "bz_negative_fraction",
            "bz_min_softening",
            "bz_min_softening_k",
            "edge_band",
            "imag_rel",
            "seconds",
        ],
    );
    for b in &st.blochs {
        let s = &b.spec;
        bloch.push(vec![
            s.dim.into(),
            s.eta.into(),
            s.variant.name().into(),
            s.prestress.name().into(),
            s.volume.name().into(),
            if s.variant.stabilised() {
                Cell::Num(s.alpha)
            } else {
                Cell::Text(String::new())
            },
            b.box_n.into(),
            b.extent.into(),
            b.long_wave.0.into(),
            o(b.long_wave.1),
            b.bz_min.into(),
            b.bz_min_k
                .iter()
                .map(|x| format!("{x:.4}"))
                .collect::<Vec<_>>()
                .join(" ")
                .into(),
            b.bz_max.into(),
            b.bz_negative_fraction.into(),
            b.bz_softening.0.into(),
            b.bz_softening
                .1
                .iter()
                .map(|x| format!("{x:.4}"))
                .collect::<Vec<_>>()
                .join(" ")
                .into(),
            o(b.edge_band),
            b.imag_rel.into(),
            b.seconds.into(),
        ]);
    }
    let mut disp = Table::new(
        "linear_stability_dispersion",
        &[
            "dim",
            "eta",
            "variant",
            "prestress",
            "volume",
            "alpha",
            "direction",
            "k_dx",
            "omega_L_over_cL_k",
            "omega_S_over_cS_k",
        ],
    );
    for b in &st.blochs {
        let s = &b.spec;
        for (dir, pts) in &b.curves {
            for &(k, l, sh) in pts {
                disp.push(vec![
                    s.dim.into(),
                    s.eta.into(),
                    s.variant.name().into(),
                    s.prestress.name().into(),
                    s.volume.name().into(),
                    if s.variant.stabilised() {
                        Cell::Num(s.alpha)
                    } else {
                        Cell::Text(String::new())
                    },
                    dir.as_str().into(),
                    k.into(),
                    l.into(),
                    o(sh),
                ]);
            }
        }
    }
    let mut modes = Table::new(
        "linear_stability_modes",
        &[
            "dim",
            "n",
            "eta",
            "set",
            "variant",
            "index",
            "lambda_over_max",
            "k_dx",
            "nyquist",
            "nyquist_share",
            "edge_share",
            "weight",
            "longitudinal",
            "omega_over_c_k",
        ],
    );
    for c in st.cases.iter().filter(|c| {
        c.spec.dim == 2
            && matches!(c.spec.variant, Variant::Fpm | Variant::FpmStabilised)
            && (!c.spec.variant.stabilised() || c.spec.alpha == HOURGLASS_ALPHA)
    }) {
        let s = &c.spec;
        for mi in &c.modes {
            let cc = if mi.longitudinal > 0.5 { c_l() } else { c_s() };
            modes.push(vec![
                s.dim.into(),
                s.lattice.n.into(),
                s.lattice.eta.into(),
                s.lattice.set_name().into(),
                s.variant.name().into(),
                mi.index.into(),
                mi.ratio.into(),
                mi.k.into(),
                (if mi.nyquist { "yes" } else { "no" }).into(),
                mi.nyquist_share.into(),
                mi.edge_share.into(),
                mi.weight.into(),
                mi.longitudinal.into(),
                if mi.k > 0.0 {
                    Cell::Num(mi.omega / (cc * mi.k / DX))
                } else {
                    Cell::Text(String::new())
                },
            ]);
        }
    }
    vec![spectra, bloch, disp, modes]
}

/// A scatter plot (markers) with optional lines, linear axes.
fn scatter_plot(
    title: &str,
    x_label: &str,
    y_label: &str,
    lines: &[Series],
    markers: &[Series],
) -> Result<String, PlotError> {
    use plotters::prelude::*;
    let ok = |p: &&(f64, f64)| p.0.is_finite() && p.1.is_finite();
    let all: Vec<(f64, f64)> = lines
        .iter()
        .chain(markers)
        .flat_map(|s| s.points.iter().filter(ok).copied())
        .collect();
    if all.is_empty() {
        return linear(title, x_label, y_label, &[]);
    }
    let (mut x0, mut x1, mut y0, mut y1) =
        (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for (x, y) in &all {
        x0 = x0.min(*x);
        x1 = x1.max(*x);
        y0 = y0.min(*y);
        y1 = y1.max(*y);
    }
    let pad = |a: f64, b: f64| {
        let d = if b > a { 0.05 * (b - a) } else { 0.5 };
        (a - d, b + d)
    };
    let (x0, x1) = pad(x0, x1);
    let (y0, y1) = pad(y0, y1);
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, crate::plot::PLOT_SIZE).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(14)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        let fmt = |v: &f64| fmt_num(*v);
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .x_label_formatter(&fmt)
            .y_label_formatter(&fmt)
            .light_line_style(RGBColor(232, 232, 232))
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 16))
            .draw()?;
        for (i, s) in lines.iter().enumerate() {
            let c = crate::plot::palette(i);
            let pts: Vec<(f64, f64)> = s.points.iter().filter(ok).copied().collect();
            chart
                .draw_series(LineSeries::new(pts, c.stroke_width(2)))?
                .label(s.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x - 10, y), (x + 10, y)], c.stroke_width(2)));
        }
        for (j, s) in markers.iter().enumerate() {
            let c = crate::plot::palette(lines.len() + j);
            chart
                .draw_series(s.points.iter().filter(ok).map(|&p| Circle::new(p, 3, c.filled())))?
                .label(s.label.clone())
                .legend(move |(x, y)| Circle::new((x, y), 4, c.filled()));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .label_font(("sans-serif", 14))
            .draw()?;
        root.present()?;
    }
    Ok(buf)
}

fn plots(st: &Study) -> Result<Vec<Plot>, PlotError> {
    let z = Prestress::Zero;
    let mut out = Vec::new();
    // Dispersion ratio along x per h.
    for eta in ETAS {
        let mut series = Vec::new();
        for v in Variant::ALL {
            let Some(b) = st.bloch(2, eta, v, z) else { continue };
            let (_, pts) = &b.curves[0];
            series.push(Series::new(
                format!("{} L", v.name()),
                pts.iter().map(|p| (p.0, p.1)).collect(),
            ));
            if v == Variant::FpmStabilised {
                series.push(Series::new(
                    format!("{} S", v.name()),
                    pts.iter().filter_map(|p| p.2.map(|s| (p.0, s))).collect(),
                ));
            }
            if v == Variant::Fpm {
                if let Some((name, pts)) = b.curves.get(1) {
                    series.push(Series::new(
                        format!("fpm L, {name}"),
                        pts.iter().map(|p| (p.0, p.1)).collect(),
                    ));
                }
            }
        }
        let svg = linear(
            &format!("2D, h = {eta} dx: omega / (c k) along x (L = S unless stabilised)"),
            "k dx",
            "omega / (c k)",
            &series,
        )?;
        out.push(Plot::new(format!("linear_stability_dispersion_h{eta}"), svg));
    }
    // omega against k, with the continuum.
    {
        let mut series = Vec::new();
        let kmax = std::f64::consts::PI;
        series.push(Series::new("continuum L", vec![(0.0, 0.0), (kmax, c_l() * kmax)]));
        series.push(Series::new("continuum S", vec![(0.0, 0.0), (kmax, c_s() * kmax)]));
        for (eta, v) in [
            (1.2, Variant::Fpm),
            (1.5, Variant::Fpm),
            (1.2, Variant::FpmStabilised),
        ] {
            let Some(b) = st.bloch(2, eta, v, z) else { continue };
            let (_, pts) = &b.curves[0];
            let w = |r: f64, c: f64, k: f64| r * c * k;
            series.push(Series::new(
                format!("{} h={eta} L", v.name()),
                std::iter::once((0.0, 0.0))
                    .chain(pts.iter().map(|p| (p.0, w(p.1, c_l(), p.0))))
                    .collect(),
            ));
            series.push(Series::new(
                format!("{} h={eta} S", v.name()),
                std::iter::once((0.0, 0.0))
                    .chain(pts.iter().filter_map(|p| p.2.map(|s| (p.0, w(s, c_s(), p.0)))))
                    .collect(),
            ));
        }
        let svg = linear(
            "2D dispersion along x: omega (units c_S / dx) against k dx",
            "k dx",
            "omega dx / c_S",
            &series,
        )?;
        out.push(Plot::new("linear_stability_omega", svg));
    }
    // Sorted spectra of the 8x8 lattices.
    {
        let mut series = Vec::new();
        for (eta, jit, v) in [
            (1.2, false, Variant::Fpm),
            (1.5, false, Variant::Fpm),
            (1.2, true, Variant::Fpm),
            (1.5, true, Variant::Fpm),
            (1.2, false, Variant::None),
            (1.5, false, Variant::FpmStabilised),
            (1.5, true, Variant::FpmStabilised),
        ] {
            let Some(c) = st.case(2, 8, eta, jit, v, z) else {
                continue;
            };
            series.push(Series::new(
                format!("{} h={eta} {}", v.name(), c.spec.lattice.set_name()),
                c.ratios
                    .iter()
                    .enumerate()
                    .map(|(i, r)| ((i + 1) as f64, r.abs().max(1e-17)))
                    .collect(),
            ));
        }
        let svg = crate::plot::loglog(
            "8x8 periodic lattice, unstressed: |lambda| / lambda_max (ascending; floored at 1e-17)",
            "mode number",
            "|lambda| / lambda_max",
            &series,
        )?;
        out.push(Plot::new("linear_stability_spectrum_8x8", svg));
    }
    // Jittered modes against the lattice curve.
    for eta in ETAS {
        let n = st
            .cases
            .iter()
            .filter(|c| c.spec.dim == 2 && c.spec.lattice.jitter > 0.0 && !c.modes.is_empty())
            .map(|c| c.spec.lattice.n)
            .max();
        let Some(n) = n else { continue };
        let Some(c) = st.case(2, n, eta, true, Variant::Fpm, z) else {
            continue;
        };
        let mut lp = Vec::new();
        let mut sp = Vec::new();
        for mi in c.modes.iter().filter(|m| m.k > 0.0 && m.weight >= 0.5) {
            if mi.longitudinal > 0.5 {
                lp.push((mi.k, mi.omega / (c_l() * mi.k / DX)));
            } else {
                sp.push((mi.k, mi.omega / (c_s() * mi.k / DX)));
            }
        }
        let mut lines = Vec::new();
        if let Some(b) = st.bloch(2, eta, Variant::Fpm, z) {
            for (name, pts) in &b.curves {
                lines.push(Series::new(
                    format!("regular lattice, {name}"),
                    pts.iter().map(|p| (p.0, p.1)).collect(),
                ));
            }
        }
        let shown = lp.len() + sp.len();
        let markers = vec![
            Series::new("jittered, longitudinal", lp),
            Series::new("jittered, shear", sp),
        ];
        let svg = scatter_plot(
            &format!(
                "{n}x{n} jittered ±{JITTER}dx, h={eta}dx, fpm: {shown} of {} modes (share ≥ 0.5)",
                c.modes.len()
            ),
            "dominant |k| dx",
            "omega / (c |k|)",
            &lines,
            &markers,
        )?;
        out.push(Plot::new(format!("linear_stability_jittered_modes_h{eta}"), svg));
    }
    // Brillouin-zone maps of the unstable regions.
    for (eta, p) in [(1.2, Prestress::Tension), (1.5, Prestress::Compression)] {
        let Some(b) = st.bloch(2, eta, Variant::Fpm, p) else {
            continue;
        };
        let mut pts = Vec::new();
        let mut vals = Vec::new();
        for &((kx, ky), v) in &b.map {
            for (sx, sy) in [(1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)] {
                if (sx < 0.0 && kx == 0.0) || (sy < 0.0 && ky == 0.0) {
                    continue;
                }
                pts.push((sx * kx, sy * ky));
                vals.push(v);
            }
        }
        // Colour range: twice the most negative value, so the unstable region stands out.
        let most_negative = b.map.iter().map(|x| x.1).fold(0.0, f64::min);
        let lim = if most_negative < 0.0 {
            -2.0 * most_negative
        } else {
            b.map.iter().map(|x| x.1).fold(0.0, f64::max).clamp(1e-12, 1e-2)
        };
        let svg = crate::plot::scatter_particles(
            &format!(
                "fpm h={eta}dx {}: min omega^2/max, k dx in [-pi, pi]^2 (colours ±{})",
                p.name(),
                fmt_num(lim)
            ),
            &pts,
            &vals,
            crate::plot::ColourMode::Continuous { min: -lim, max: lim },
            760,
            640,
            4,
        );
        out.push(Plot::new(
            format!("linear_stability_bz_fpm_{}_h{eta}", p.name()),
            svg,
        ));
    }
    Ok(out)
}
