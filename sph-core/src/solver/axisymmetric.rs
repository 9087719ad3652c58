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
//! The axis needs no ghosts: the corrected operator is linearly consistent with a one-sided
//! neighbourhood (as at a free surface), and the per-radian volumes `V = r A` weight the axis
//! out of the weak form (its boundary term `r sigma_rr v_r` vanishes at `r = 0`). Particles
//! start at `r >= dx/2`; one reaching `r <= 0` stops the run (`FailureCause::CrossedAxis`).

use rayon::prelude::*;

use crate::linalg::Vect;

/// Hoop strain rate `eps_dot_tt,i = v_r,i / r_i` of every particle (METHOD.md §16.2).
pub fn hoop_rates<const D: usize>(x: &[Vect<D>], v: &[Vect<D>], out: &mut Vec<f64>) {
    out.resize(x.len(), 0.0);
    out.par_iter_mut()
        .enumerate()
        .for_each(|(i, h)| *h = v[i][0] / x[i][0]);
}

/// The hoop part of the adjoint force (METHOD.md §16.3): `F_n -= (V_n sigma_tt,n / r_n) e_r`,
/// with `sv_hoop[n] = V_n sigma_tt,n`, so that `sum_n v_n . F_n` gains
/// `-sum_n V_n sigma_tt,n v_r,n / r_n`, minus the hoop power.
pub fn add_hoop_forces<const D: usize>(x: &[Vect<D>], sv_hoop: &[f64], force: &mut [Vect<D>]) {
    force
        .par_iter_mut()
        .enumerate()
        .for_each(|(n, f)| f[0] -= sv_hoop[n] / x[n][0]);
}

/// Hoop stress power of particle `i` at the mean of two hoop rates, times `dt/2`: the hoop
/// share of the compatible energy update of one half kick (METHOD.md §16.3).
#[inline]
pub fn hoop_half_kick_work(dt: f64, sv_hoop: f64, hoop_a: f64, hoop_b: f64) -> f64 {
    0.25 * dt * sv_hoop * (hoop_a + hoop_b)
}

#[cfg(test)]
mod tests;
