//! Contact between bodies and rigid walls (paper §1.1, end; METHOD.md §11).
//!
//! * `ContactMode::Continuum` (the paper's condition) runs no code here: particles of all
//!   bodies share one corrected operator, so normal stress and velocity are continuous across
//!   the interface; the bodies keep their ids so that mixing can be measured.
//! * `ContactMode::Separable`: each body has its own operator (its neighbour lists hold only
//!   particles of the same body, so a body interface is a free surface of each body), and
//!   bodies interact only through a repulsive pair penalty: particles `i`, `j` of different
//!   bodies closer than `r_c = (l_i + l_j)/2`, `l = V^(1/D)` the particle spacing, feel the
//!   potential `U = k/2 (r_c - r)^2` with `k = kappa rho c^2 l^(D-2)` (the stiffness of the
//!   material over one spacing; `kappa` is `ContactSettings::penalty`). No tension can cross
//!   the interface, so bodies can separate and rebound.
//! * A rigid frictionless wall (Taylor anvil): particles closer than `l/2` to the plane feel
//!   `U = k/2 (l/2 - d)^2` along its normal, `k = kappa rho c^2 l^(D-2)`. A *sliding* wall
//!   (METHOD.md §11.3) also holds the particles that start within one spacing of it (the
//!   contact face) where they are when they would separate from it: from then on their normal
//!   velocity is zero, they slide freely along it and never separate
//!   (`solver/packages/sliding.rs`).
//!
//! The integrator books the work of these forces (`(dt/2) v_bar . F` per half kick) as
//! boundary work, so `kinetic + internal - boundary work` stays exact to round-off; the
//! penalty's stored potential energy is reported separately (`Diagnostics::penalty_energy`).
//! `kinetic + internal + penalty energy` is conserved to O(dt^2) only while each particle's
//! `l` and `c` stay fixed: they follow the current density and sound speed, so the penalty
//! is not a conservative potential of the positions alone. The `stability` check measures a
//! drift of up to 7.7 % of the initial kinetic energy for steel on a 1000x softer block in
//! separable contact (a penalty built on reference spacing and modulus would remove it).

use crate::domain::Domain;
use crate::linalg::Vect;
use crate::neighbours::NeighbourList;

/// A rigid plane. Material lies on the side `normal` points to.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wall<const D: usize> {
    /// A point on the plane.
    pub point: Vect<D>,
    /// Unit normal pointing into the material side.
    pub normal: Vect<D>,
    /// Hold the particles that start within one spacing of the plane where they are once they
    /// would separate from it (zero normal velocity, free tangential motion); the penalty
    /// acts on the others, and on these until then (METHOD.md §11.3).
    pub sliding: bool,
}

/// Keep only pairs whose two particles belong to the same body; rebuilds the transpose.
pub fn same_body_lists(full: &NeighbourList, body: &[u32], out: &mut NeighbourList) {
    let n = full.len();
    out.offsets.clear();
    out.j.clear();
    out.offsets.push(0);
    for i in 0..n {
        for &j in full.of(i) {
            if body[j as usize] == body[i] {
                out.j.push(j);
            }
        }
        out.offsets.push(out.j.len());
    }
    out.rebuild_transpose();
}

/// Pairs `(i, j)`, `i < j`, of different bodies closer than their contact distance
/// `(l_i + l_j)/2`, found in the gather lists (which hold every particle within
/// `2 h_min` of `i`, so every contact pair as long as `l <= 2 h_min`).
pub fn contact_pairs<const D: usize>(
    full: &NeighbourList,
    x: &[Vect<D>],
    body: &[u32],
    spacing: &[f64],
    domain: &Domain<D>,
    out: &mut Vec<(u32, u32)>,
) {
    out.clear();
    for i in 0..full.len() {
        for &j in full.of(i) {
            let ju = j as usize;
            if ju <= i || body[ju] == body[i] {
                continue;
            }
            let rc = 0.5 * (spacing[i] + spacing[ju]);
            if domain.delta(&x[i], &x[ju]).norm_squared() < rc * rc {
                out.push((i as u32, j));
            }
        }
    }
}

/// Penalty stiffness `k = kappa rho c^2 l^(D-2)` of a particle.
#[inline]
pub fn stiffness<const D: usize>(kappa: f64, rho: f64, c: f64, l: f64) -> f64 {
    kappa * rho * c * c * l.powi(D as i32 - 2)
}

/// Add the pair penalty forces to `force`; returns the stored potential energy.
/// `k[i]` is each particle's stiffness; a pair uses the harmonic mean.
pub fn add_pair_penalty<const D: usize>(
    pairs: &[(u32, u32)],
    x: &[Vect<D>],
    spacing: &[f64],
    k: &[f64],
    domain: &Domain<D>,
    force: &mut [Vect<D>],
) -> f64 {
    let mut energy = 0.0;
    for &(i, j) in pairs {
        let (i, j) = (i as usize, j as usize);
        let d = domain.delta(&x[i], &x[j]); // x_j - x_i
        let r = d.norm();
        let rc = 0.5 * (spacing[i] + spacing[j]);
        if r >= rc || r == 0.0 {
            continue;
        }
        let kij = 2.0 * k[i] * k[j] / (k[i] + k[j]);
        let pen = rc - r;
        energy += 0.5 * kij * pen * pen;
        let f = d * (kij * pen / r); // pushes j away from i
        force[j] += f;
        force[i] -= f;
    }
    energy
}

/// Add the wall penalty forces to `force`, except where `held(i, k)` says particle `i` is
/// held on wall `k` (a sliding wall's face, `solver/packages/sliding.rs`); returns the stored
/// potential energy.
pub fn add_wall_penalty<const D: usize>(
    walls: &[Wall<D>],
    x: &[Vect<D>],
    spacing: &[f64],
    k: &[f64],
    held: impl Fn(usize, usize) -> bool,
    force: &mut [Vect<D>],
) -> f64 {
    let mut energy = 0.0;
    for (wk, w) in walls.iter().enumerate() {
        for i in 0..x.len() {
            if held(i, wk) {
                continue;
            }
            let d = (x[i] - w.point).dot(&w.normal);
            let reach = 0.5 * spacing[i];
            if d < reach {
                let pen = reach - d;
                energy += 0.5 * k[i] * pen * pen;
                force[i] += w.normal * (k[i] * pen);
            }
        }
    }
    energy
}
