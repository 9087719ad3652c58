//! The axisymmetric (RZ) terms (METHOD.md §16): what the hoop direction adds to the plane
//! operator in the meridional half-plane `(r, z)`, `r = x[0] > 0`, with masses and volumes
//! per radian.
//!
//! The strain rate of particle `i` is the in-plane corrected gradient `L_i` plus the hoop rate
//! `v_r,i / r_i` ([`hoop_rates`]). The stress power is
//! `P = sum_i V_i (sigma_i : L_i + sigma_tt,i v_r,i / r_i)`, so the force (the exact adjoint,
//! `F_n = -dP/dv_n`) is the plane variational force plus [`add_hoop_forces`]; the compatible
//! energy update books the hoop power with the same two velocities as the in-plane power, and
//! energy is conserved to round-off exactly as in the plane. Momentum along `z` is conserved;
//! radial momentum is not (the hoop stress acts like a body force in the half-plane).
//!
//! **The axis** (METHOD.md §16.4) is a line of symmetry. Particles start at `r >= dx/2` and
//! see a one-sided neighbourhood there; the corrected operator stays linearly consistent
//! (as at a free surface), but its adjoint does not: with the exact `1/r`, a uniformly
//! compressed cylinder feels a spurious outward force of about 0.54 `p V / dx` on the first
//! column (a third of a free surface's), and a Taylor bar at R0/dx = 32 drives a particle
//! across the axis. Mirror ghosts across the axis make it worse (1.49 `p V / dx`: the
//! per-radian measure `|r|` has a kink there that no symmetric stencil differentiates).
//! So within one support of the axis the hoop factor `k_n` that replaces `1/r_n` is the
//! operator's own: `k_n = -(sum_i V_i g_in)_r`, the radial column sum, which makes any
//! uniform stress with `sigma_rr = sigma_tt` exactly force-free in the radial direction
//! ([`hoop_factors`]); beyond one support `k_n = 1/r_n`. The hoop rate is `k_n v_r,n` and the
//! hoop force its exact adjoint, so energy is still conserved to round-off. The price is the
//! hoop rate's consistency on the first columns (for `v_r = b r` the first three columns read
//! `0.73 b`, `1.27 b`, `1.03 b` on the square lattice at h = 1.3 dx); see METHOD.md §16.4.
//! One particle reaching `r <= 0` stops the run (`FailureCause::CrossedAxis`).

use rayon::prelude::*;

use crate::linalg::{Mat, Vect};
use crate::operator::CorrectedOperator;

/// The hoop factors `k_n` (module docs): `-(sum_i V_i g_in)_r` for particles with
/// `r_n < reach` (one support of the axis), clamped to `[0.5, 2] / r_n`, else `1 / r_n`
/// (0 for a particle at `r <= 0`, which the step's guard then reports).
/// `s` and `f` are scratch arrays.
pub fn hoop_factors<const D: usize>(
    op: &CorrectedOperator<D>,
    x: &[Vect<D>],
    vol: &[f64],
    reach: f64,
    k: &mut Vec<f64>,
    s: &mut Vec<Mat<D>>,
    f: &mut Vec<Vect<D>>,
) {
    let n = x.len();
    s.resize(n, Mat::<D>::zeros());
    s.par_iter_mut()
        .zip(vol.par_iter())
        .for_each(|(s, v)| *s = Mat::<D>::identity() * *v);
    f.resize(n, Vect::<D>::zeros());
    // f_n = sum_i V_i (V_n g_in): the column sums times V_n.
    op.apply_transpose(s, f);
    k.resize(n, 0.0);
    k.par_iter_mut().enumerate().for_each(|(i, k)| {
        let r = x[i][0];
        *k = if r.is_nan() || r <= 0.0 {
            // Across the axis: no hoop term; the step's guard stops the run (CrossedAxis).
            0.0
        } else if r < reach {
            (-f[i][0] / vol[i]).clamp(0.5 / r, 2.0 / r)
        } else {
            1.0 / r
        };
    });
}

/// Hoop strain rate `eps_dot_tt,i = k_i v_r,i` (`k_i = 1/r_i` away from the axis, see
/// [`hoop_factors`]) of every particle (METHOD.md §16.2).
pub fn hoop_rates<const D: usize>(k: &[f64], v: &[Vect<D>], out: &mut Vec<f64>) {
    out.resize(v.len(), 0.0);
    out.par_iter_mut()
        .enumerate()
        .for_each(|(i, h)| *h = k[i] * v[i][0]);
}

/// The hoop part of the adjoint force (METHOD.md §16.3): `F_n -= (V_n sigma_tt,n k_n) e_r`,
/// with `sv_hoop[n] = V_n sigma_tt,n`, so that `sum_n v_n . F_n` gains
/// `-sum_n V_n sigma_tt,n k_n v_r,n`, minus the hoop power.
pub fn add_hoop_forces<const D: usize>(k: &[f64], sv_hoop: &[f64], force: &mut [Vect<D>]) {
    force
        .par_iter_mut()
        .enumerate()
        .for_each(|(n, f)| f[0] -= sv_hoop[n] * k[n]);
}

/// Hoop stress power of particle `i` at the mean of two hoop rates, times `dt/2`: the hoop
/// share of the compatible energy update of one half kick (METHOD.md §16.3).
#[inline]
pub fn hoop_half_kick_work(dt: f64, sv_hoop: f64, hoop_a: f64, hoop_b: f64) -> f64 {
    0.25 * dt * sv_hoop * (hoop_a + hoop_b)
}

#[cfg(test)]
mod tests;
