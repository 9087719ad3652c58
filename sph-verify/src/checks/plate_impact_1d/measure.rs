//! Measurements on the right plate: the profile, wave positions and plateau means, the
//! relative errors against the exact solution, and the mirror symmetry of the two plates.

use sph_core::solver::Solver;

use super::{Errors, Plateau, Profile};

/// `P_x = p - s_xx` of particle `i` at the last force evaluation (viscous pressure excluded).
fn longitudinal_stress(solver: &Solver<1>, i: usize) -> f64 {
    let sxx = solver.state.deviatoric_stress().map_or(0.0, |s| s[i][(0, 0)]);
    solver.pressure()[i] - sxx
}

impl Profile {
    pub(super) fn of(solver: &Solver<1>, speed: f64) -> Self {
        let p = &solver.state.particles;
        let mut idx: Vec<usize> = (0..p.len()).filter(|&i| p.body[i] == 1).collect();
        idx.sort_by(|&a, &b| p.x[a][0].total_cmp(&p.x[b][0]));
        let mut out = Profile::default();
        for i in idx {
            out.x.push(p.x[i][0]);
            out.stress.push(longitudinal_stress(solver, i));
            out.rho.push(p.rho[i]);
            out.u.push(0.5 * speed + p.v[i][0]);
            out.sxx
                .push(solver.state.deviatoric_stress().map_or(0.0, |s| s[i][(0, 0)]));
        }
        out
    }

    /// The leading crossing of `level`: scanning inward from the rear surface, the first
    /// interval where the stress rises through `level`.
    pub(super) fn leading_crossing(&self, level: f64) -> Option<f64> {
        let n = self.x.len();
        let k = (0..n).rev().find(|&k| self.stress[k] >= level)?;
        if k + 1 >= n {
            return None;
        }
        Some(interp(
            self.x[k],
            self.stress[k],
            self.x[k + 1],
            self.stress[k + 1],
            level,
        ))
    }

    /// Scanning outward from the first particle at or beyond `x_start` (which must be at or
    /// above `level`), the first interval where the stress falls through `level`.
    pub(super) fn crossing_outward_from(&self, x_start: f64, level: f64) -> Option<f64> {
        let n = self.x.len();
        let k0 = self.x.iter().position(|&x| x >= x_start)?;
        if self.stress[k0] < level {
            return None;
        }
        let k = (k0..n).find(|&k| self.stress[k] < level)?;
        Some(interp(
            self.x[k - 1],
            self.stress[k - 1],
            self.x[k],
            self.stress[k],
            level,
        ))
    }

    /// The largest `|u_k - (u_(k-1) + u_(k+1))/2|` over the particles with `x <= hi`: the
    /// amplitude of an odd-even (Nyquist) velocity pattern, zero on a linear profile.
    pub(super) fn odd_even_velocity(&self, hi: f64) -> f64 {
        (1..self.x.len().saturating_sub(1))
            .filter(|&k| self.x[k] <= hi)
            .map(|k| (self.u[k] - 0.5 * (self.u[k - 1] + self.u[k + 1])).abs())
            .fold(0.0, f64::max)
    }

    pub(super) fn plateau(&self, lo: f64, hi: f64) -> Option<Plateau> {
        let mut p = Plateau::default();
        for k in 0..self.x.len() {
            if self.x[k] >= lo && self.x[k] <= hi {
                p.stress += self.stress[k];
                p.density += self.rho[k];
                p.velocity += self.u[k];
                p.sxx += self.sxx.get(k).copied().unwrap_or(0.0);
                p.count += 1;
            }
        }
        if p.count == 0 {
            return None;
        }
        let c = p.count as f64;
        p.stress /= c;
        p.density /= c;
        p.velocity /= c;
        p.sxx /= c;
        Some(p)
    }
}

fn interp(xa: f64, pa: f64, xb: f64, pb: f64, level: f64) -> f64 {
    if pb == pa {
        0.5 * (xa + xb)
    } else {
        xa + (level - pa) * (xb - xa) / (pb - pa)
    }
}
fn max_abs(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    Some(a?.abs().max(b?.abs()))
}

impl Errors {
    pub(super) fn plateau_stress(&self) -> Option<f64> {
        max_abs(self.hel_stress, self.final_stress)
    }
    pub(super) fn plateau_density(&self) -> Option<f64> {
        max_abs(self.hel_density, self.final_density)
    }
    pub(super) fn plateau_velocity(&self) -> Option<f64> {
        max_abs(self.hel_velocity, self.final_velocity)
    }

    /// The headline quantities (absolute values) with their metric names.
    pub(super) fn headline(&self) -> [(&'static str, Option<f64>); 5] {
        [
            ("precursor_speed_rel_err", self.precursor_speed.map(f64::abs)),
            ("plastic_wave_speed_rel_err", self.plastic_speed.map(f64::abs)),
            ("plateau_stress_rel_err", self.plateau_stress()),
            ("plateau_density_rel_err", self.plateau_density()),
            ("plateau_velocity_rel_err", self.plateau_velocity()),
        ]
    }

    /// Every quantity (signed), with its name: speeds, then the final plateau, then the HEL
    /// plateau.
    pub(super) fn all(&self) -> [(&'static str, Option<f64>); 8] {
        [
            ("precursor_speed", self.precursor_speed),
            ("plastic_wave_speed", self.plastic_speed),
            ("final_stress", self.final_stress),
            ("final_density", self.final_density),
            ("final_velocity", self.final_velocity),
            ("hel_stress", self.hel_stress),
            ("hel_density", self.hel_density),
            ("hel_velocity", self.hel_velocity),
        ]
    }
}

/// Largest `|P_x(x) - P_x(-x)|` over mirror pairs (the `k`-th particle from the interface in
/// each plate), relative to `scale`.
pub(super) fn symmetry_error(solver: &Solver<1>, scale: f64) -> f64 {
    let p = &solver.state.particles;
    let mut left: Vec<usize> = (0..p.len()).filter(|&i| p.body[i] == 0).collect();
    let mut right: Vec<usize> = (0..p.len()).filter(|&i| p.body[i] == 1).collect();
    left.sort_by(|&a, &b| p.x[b][0].total_cmp(&p.x[a][0]));
    right.sort_by(|&a, &b| p.x[a][0].total_cmp(&p.x[b][0]));
    left.iter()
        .zip(&right)
        .map(|(&a, &b)| (longitudinal_stress(solver, a) - longitudinal_stress(solver, b)).abs())
        .fold(0.0, f64::max)
        / scale
}
