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
//!   ([`crate::hourglass`]) for the stabilised variant.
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

mod bloch;
mod lattice;
mod model;
mod modes;
mod spectrum;

pub use bloch::{bloch_lattice_spectrum, lattice_wave_vectors, BlochPoint, BlochSymbol};
pub use lattice::{periodic_lattice, Lattice, LatticeSpec};
pub use model::{Model, Prestress, Variant, VolumeModel};
pub use modes::{is_nyquist, project_modes, ModeInfo};
pub use spectrum::{nyquist_spurious, relative_difference, spectrum, Spectrum};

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

/// Continuum shift of `omega_L / (c_L k)` under the tension pre-stress with fixed volumes:
/// `sqrt(1 - s / (rho c_L^2)) - 1`.
pub fn fixed_volume_shift_continuum() -> f64 {
    (1.0 - PRESTRESS * SHEAR / (RHO * c_l() * c_l())).sqrt() - 1.0
}
