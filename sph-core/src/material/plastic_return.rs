//! The deviatoric update: the Jaumann-rate elastic trial step and the radial return of the
//! plastic models.

use nalgebra::Matrix3;

use super::{PlasticState, PlasticUpdate, Strength};

/// Equivalent (von Mises) stress `sqrt(3/2 s:s)` of a deviatoric tensor.
#[inline]
pub fn von_mises_stress(s: &Matrix3<f64>) -> f64 {
    (1.5 * s.component_mul(s).sum()).sqrt()
}

/// Deviatoric part `a - tr(a)/3 I`.
#[inline]
pub fn deviatoric_part(a: &Matrix3<f64>) -> Matrix3<f64> {
    let mut d = *a;
    let t = a.trace() / 3.0;
    for i in 0..3 {
        d[(i, i)] -= t;
    }
    d
}

/// Makes `s` exactly symmetric and removes its trace (round-off drift).
#[inline]
fn clean_deviator(s: &mut Matrix3<f64>) {
    let sym = (*s + s.transpose()) * 0.5;
    *s = deviatoric_part(&sym);
}

/// Elastic (hypo-elastic, Jaumann-rate) update of the deviatoric stress:
/// `s <- s + dt [2G dev(D) + W s - s W]`, then symmetrised and made traceless.
///
/// This is the whole update of [`Strength::Elastic`] and the trial step of the plastic models.
/// A solver that knows once per run that a material is elastic may call it directly.
#[inline]
pub fn elastic_deviatoric_update(s: &mut Matrix3<f64>, l: &Matrix3<f64>, dt: f64, shear_modulus: f64) {
    let lt = l.transpose();
    let d = (l + lt) * 0.5;
    let w = (l - lt) * 0.5;
    let rate = deviatoric_part(&d) * (2.0 * shear_modulus) + w * *s - *s * w;
    *s += rate * dt;
    clean_deviator(s);
}

impl Strength {
    /// Advances the deviatoric stress `s` by one step `dt` with velocity gradient `l`
    /// (`l[(j, k)] = dv_j/dx_k`, the 3x3 embedding in 1D/2D) at density `rho`.
    ///
    /// 1. Trial (Jaumann rate, forward Euler): `s* = s + dt [2G dev(D) + W s - s W]`.
    /// 2. If the plastic models find `sqrt(3/2 s*:s*)` above the current yield stress, a radial
    ///    return: `s = s* Y_final / sqrt(3/2 s*:s*)`, with
    ///    * perfect plasticity: `d_eps_p = (J2* - Y) / (3G)`, `Y_final = Y`;
    ///    * linear hardening: `d_eps_p = (J2* - Y) / (3G + H)`, `Y_final = Y + H d_eps_p`;
    ///    * Johnson-Cook: `J2* - 3G d_eps_p = Y(eps_p + d_eps_p, d_eps_p/dt, T)` solved to
    ///      1e-12 relative (safeguarded Newton/bisection), then
    ///      `T += taylor_quinney * Y_final d_eps_p / (rho heat_capacity)`.
    ///
    /// `s` stays exactly symmetric and traceless to round-off. [`Strength::None`] sets `s = 0`;
    /// [`Strength::Elastic`] runs only [`elastic_deviatoric_update`] (no return-mapping code).
    /// With `dt <= 0` the Johnson-Cook rate factor is taken as 1.
    #[inline]
    pub fn update_deviatoric(
        &self,
        s: &mut Matrix3<f64>,
        state: &mut PlasticState,
        l: &Matrix3<f64>,
        dt: f64,
        rho: f64,
    ) -> PlasticUpdate {
        match *self {
            Strength::None => {
                *s = Matrix3::zeros();
                PlasticUpdate::default()
            }
            Strength::Elastic { shear_modulus } => {
                elastic_deviatoric_update(s, l, dt, shear_modulus);
                PlasticUpdate::default()
            }
            _ => self.plastic_update(s, state, l, dt, rho),
        }
    }

    /// Trial step plus return mapping, for the models with plasticity.
    #[inline(never)]
    fn plastic_update(
        &self,
        s: &mut Matrix3<f64>,
        state: &mut PlasticState,
        l: &Matrix3<f64>,
        dt: f64,
        rho: f64,
    ) -> PlasticUpdate {
        let g = self.shear_modulus();
        elastic_deviatoric_update(s, l, dt, g);
        let j2 = von_mises_stress(s);
        let y = self.yield_stress(state);
        // Not above yield (NaN also takes this path; the caller's finiteness checks see it).
        if j2 <= y || j2.is_nan() || y.is_nan() {
            return PlasticUpdate::default();
        }
        let three_g = 3.0 * g;
        let (d_eps_p, y_final) = match *self {
            Strength::LinearHardening {
                hardening_modulus, ..
            } => {
                let d = (j2 - y) / (three_g + hardening_modulus);
                (d, y + hardening_modulus * d)
            }
            Strength::JohnsonCook { .. } => match self.johnson_cook_flow() {
                Some(jc) => jc.solve_consistency(j2, three_g, state.eps_p, state.temperature, dt, y),
                None => ((j2 - y) / three_g, y),
            },
            // Perfect plasticity (the only other model that reaches here).
            _ => ((j2 - y) / three_g, y),
        };
        *s *= y_final / j2;
        state.eps_p += d_eps_p;
        let plastic_work_per_mass = y_final * d_eps_p / rho;
        if let Strength::JohnsonCook {
            heat_capacity,
            taylor_quinney,
            ..
        } = *self
        {
            state.temperature += taylor_quinney * plastic_work_per_mass / heat_capacity;
        }
        PlasticUpdate {
            d_eps_p,
            plastic_work_per_mass,
            yielded: true,
        }
    }
}
