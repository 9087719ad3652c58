//! Particle-scale velocity noise (METHOD.md §10.3): the part of the velocity field that no
//! linear field through a particle's neighbours explains. The corrected gradient is exact for
//! linear fields, so each neighbour `j` predicts `v_j + L_j (x_i - x_j)` at particle `i`; the
//! residual `r_i = v_i - mean_j [v_j + L_j (x_i - x_j)]` (mean over the neighbours other than
//! `i`) vanishes for any linear velocity, is `O(h^2 |grad grad v|)` for a smooth one, and is of
//! the order of the velocity itself for the odd-even patterns that the corrected gradient does
//! not see (its spurious zero-energy modes, which `L` maps to nearly zero).

use crate::linalg::Vect;

/// The noise ratio above which `sph-verify scene` warns, for a scene with strength and no
/// stabilisation: the particle-scale pattern is half as large as the motion itself.
pub const NOISE_WARN_RATIO: f64 = 0.5;
use crate::solver::Solver;

/// The noise ratio `sqrt(sum m_i |r_i|^2 / sum m_i |v_i - v_cm|^2)` of the solver's current
/// state (`v_cm` the centre-of-mass velocity), with `r_i` as in the module docs, from the
/// last computed velocity gradients. `None` when nothing moves relative to the centre of mass.
/// A smooth motion resolved by a few particles per wavelength gives a few percent; a ratio
/// near or above 1 means the particle-scale pattern is as large as the motion.
pub fn velocity_noise_ratio<const D: usize>(solver: &Solver<D>) -> Option<f64> {
    let p = &solver.state.particles;
    let l = solver.velocity_gradient();
    let nl = solver.neighbours();
    let n = p.len();
    if n == 0 || l.len() != n {
        return None;
    }
    let mass: f64 = p.m.iter().sum();
    let mut vcm = Vect::<D>::zeros();
    for i in 0..n {
        vcm += p.v[i] * p.m[i];
    }
    vcm /= mass;
    let (mut noise, mut motion) = (0.0, 0.0);
    for i in 0..n {
        let mut pred = Vect::<D>::zeros();
        let mut count = 0usize;
        for &j in nl.of(i) {
            let j = j as usize;
            if j == i {
                continue;
            }
            let dij = solver.domain.delta(&p.x[j], &p.x[i]);
            pred += p.v[j] + l[j] * dij;
            count += 1;
        }
        if count > 0 {
            let r = p.v[i] - pred / count as f64;
            noise += p.m[i] * r.norm_squared();
        }
        motion += p.m[i] * (p.v[i] - vcm).norm_squared();
    }
    (motion > 0.0).then(|| (noise / motion).sqrt())
}
