//! Materials: equations of state (EOS) for the pressure and strength models for the
//! deviatoric stress.
//!
//! Conventions (METHOD.md §1, §8, §13):
//!
//! * SI units throughout; specific internal energy `e` in J/kg; temperature in K.
//! * Cauchy stress `sigma = -p I + s`, with the deviatoric stress `s` stored as a full symmetric
//!   3x3 tensor in every dimension. In 1D (uniaxial strain) and 2D (plane strain) the velocity
//!   gradient passed to [`Strength::update_deviatoric`] is the 3x3 embedding of the lower-
//!   dimensional one, with zero out-of-plane rows and columns; the out-of-plane deviatoric
//!   components (e.g. `s_zz` in plane strain) are then tracked automatically.
//! * Velocity gradient `L_jk = dv_j / dx_k`, strain rate `D = sym(L)`, spin `W = (L - L^T)/2`.
//! * The von Mises equivalent stress `sqrt(3/2 s:s)` is what this module compares with the
//!   yield stress (often loosely called `J2`; it is `sqrt(3 J2)` in the usual invariant notation).
//!
//! The module is self-contained: it depends on no other `sph-core` module.
//!
//! Choice made here: the objective stress rate is the Jaumann rate integrated by forward Euler,
//! `s* = s + dt [2G dev(D) + W s - s W]` (METHOD.md §8.3). Under a rigid rotation the first-order
//! part of the update preserves the invariants exactly; the second-order remainder makes
//! `|s|` grow by exactly `dt^2 |W s - s W|^2` per step (see the objectivity tests), i.e. an
//! O(dt) drift over a fixed rotation angle.

use nalgebra::Matrix3;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Floor of the squared bulk sound speed, as a fraction of the squared reference value
/// (`K_ref / rho0`): [`Eos::bulk_sound_speed_sq`] never returns less than
/// `SOUND_SPEED_SQ_FLOOR_FRACTION * K_ref / rho0`, i.e. the bulk sound speed never drops below
/// 10 % of its reference value. The isentropic derivative can become small or negative in
/// strong expansion (tension with `p / rho^2 dp/de < 0`); the floor keeps the time step and the
/// artificial viscosity well defined there.
pub const SOUND_SPEED_SQ_FLOOR_FRACTION: f64 = 0.01;

/// Default temperature (K) of a [`PlasticState`] for models that do not track temperature.
pub const DEFAULT_TEMPERATURE: f64 = 293.15;

/// Relative tolerance of the Johnson-Cook consistency solve (on the plastic strain increment).
const JC_REL_TOL: f64 = 1e-12;
/// Iteration cap of the Johnson-Cook consistency solve (safeguarded Newton/bisection; the
/// bracket halves at least every other iteration, so this is never reached in practice).
const JC_MAX_ITER: usize = 200;

// ---------------------------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------------------------

/// An invalid material parameter: names the field (a path relative to [`Material`], e.g.
/// `strength.yield_stress`) and the reason.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
#[error("field `{field}`: {reason}")]
pub struct MaterialError {
    /// The offending field, e.g. `rho0`, `eos.c0`, `strength.hardening_modulus`.
    pub field: String,
    /// Why it was rejected, with the value.
    pub reason: String,
}

impl MaterialError {
    fn new(field: &str, reason: impl Into<String>) -> Self {
        Self {
            field: field.to_string(),
            reason: reason.into(),
        }
    }
}

/// The Mie-Grueneisen compression denominator `1 - (s - 1) mu` is not positive: the state is
/// beyond the EOS's compression limit `mu = 1 / (s - 1)` (the linear `U_s - u_p` Hugoniot's
/// singularity).
#[derive(Debug, Clone, Copy, PartialEq, Error)]
#[error(
    "Mie-Grueneisen compression limit exceeded: mu = rho/rho0 - 1 = {mu} but the EOS is singular at mu = 1/(s - 1) = {mu_limit}"
)]
pub struct EosError {
    /// The compression `rho / rho0 - 1` that was asked for.
    pub mu: f64,
    /// The singular compression `1 / (s - 1)`.
    pub mu_limit: f64,
}

fn check_finite(field: &str, v: f64) -> Result<(), MaterialError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(MaterialError::new(field, format!("must be finite, got {v}")))
    }
}

fn check_positive(field: &str, v: f64) -> Result<(), MaterialError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(MaterialError::new(
            field,
            format!("must be finite and > 0, got {v}"),
        ))
    }
}

fn check_non_negative(field: &str, v: f64) -> Result<(), MaterialError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(MaterialError::new(
            field,
            format!("must be finite and >= 0, got {v}"),
        ))
    }
}

/// Bulk and shear moduli `(K, G)` from Young's modulus and Poisson's ratio:
/// `K = E / (3 (1 - 2 nu))`, `G = E / (2 (1 + nu))`.
///
/// Errors (fields `youngs_modulus`, `poisson_ratio`) when `E` is not finite and positive or
/// `nu` is outside the open interval `(-1, 0.5)`.
pub fn from_young_poisson(youngs_modulus: f64, poisson_ratio: f64) -> Result<(f64, f64), MaterialError> {
    check_positive("youngs_modulus", youngs_modulus)?;
    if !(poisson_ratio > -1.0 && poisson_ratio < 0.5) {
        return Err(MaterialError::new(
            "poisson_ratio",
            format!("must lie in (-1, 0.5), got {poisson_ratio}"),
        ));
    }
    let k = youngs_modulus / (3.0 * (1.0 - 2.0 * poisson_ratio));
    let g = youngs_modulus / (2.0 * (1.0 + poisson_ratio));
    Ok((k, g))
}

/// Bulk modulus from Young's and shear moduli: `K = E G / (3 (3 G - E))`.
///
/// Errors when either modulus is not finite and positive, or when the implied Poisson's ratio
/// `nu = E / (2G) - 1` is outside `(-1, 0.5)` (i.e. unless `0 < E < 3G`; field
/// `youngs_modulus`).
pub fn bulk_from_young_shear(youngs_modulus: f64, shear_modulus: f64) -> Result<f64, MaterialError> {
    check_positive("youngs_modulus", youngs_modulus)?;
    check_positive("shear_modulus", shear_modulus)?;
    if youngs_modulus >= 3.0 * shear_modulus {
        return Err(MaterialError::new(
            "youngs_modulus",
            format!(
                "E = {youngs_modulus} >= 3 G = {}: implied Poisson's ratio >= 0.5",
                3.0 * shear_modulus
            ),
        ));
    }
    Ok(youngs_modulus * shear_modulus / (3.0 * (3.0 * shear_modulus - youngs_modulus)))
}

// ---------------------------------------------------------------------------------------------
// Equations of state
// ---------------------------------------------------------------------------------------------

/// Equation of state `p(rho, e)`.
///
/// TOML: `type = "linear"` or `type = "mie-gruneisen"` plus the variant's fields.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Eos {
    /// Linear (barotropic) EOS `p = K (rho / rho0 - 1)`, independent of `e`.
    ///
    /// Used for the elastic checks (wave speeds, energy identities) and the paper-literal cases
    /// (the paper's steel: `K = 466.67 GPa` from `E = 200 GPa`, `G = 70 GPa`).
    Linear {
        /// Bulk modulus `K` (Pa).
        bulk_modulus: f64,
    },
    /// Mie-Grueneisen EOS referenced to the linear `U_s = c0 + s u_p` Hugoniot, with
    /// `mu = rho / rho0 - 1`:
    ///
    /// * compression (`mu > 0`):
    ///   `p = rho0 c0^2 mu [1 + (1 - gamma0/2) mu] / [1 - (s - 1) mu]^2 + gamma0 rho0 e`,
    /// * expansion (`mu <= 0`): `p = rho0 c0^2 mu + gamma0 rho0 e`.
    ///
    /// Value and slope are continuous at `mu = 0` (`dp/drho = c0^2` from both sides). The
    /// compression branch is singular at `mu = 1 / (s - 1)`; [`Eos::try_pressure`] reports an
    /// [`EosError`] there and beyond. Reference bulk modulus `rho0 c0^2`.
    MieGruneisen {
        /// Bulk sound speed at the reference state (m/s).
        c0: f64,
        /// Slope of the linear `U_s - u_p` Hugoniot (dimensionless).
        s: f64,
        /// Grueneisen parameter (dimensionless; `Gamma rho = gamma0 rho0` held constant).
        gamma0: f64,
    },
}

impl Eos {
    /// Pressure, first derivatives `dp/drho` (at constant `e`) and `dp/de` (at constant `rho`).
    #[inline]
    fn state(&self, rho0: f64, rho: f64, e: f64) -> Result<(f64, f64, f64), EosError> {
        match *self {
            Eos::Linear { bulk_modulus } => Ok((bulk_modulus * (rho / rho0 - 1.0), bulk_modulus / rho0, 0.0)),
            Eos::MieGruneisen { c0, s, gamma0 } => {
                let mu = rho / rho0 - 1.0;
                let c0sq = c0 * c0;
                // f(mu): the cold part is rho0 c0^2 f(mu); df = df/dmu.
                let (f, df) = if mu > 0.0 {
                    let b = s - 1.0;
                    let denom = 1.0 - b * mu;
                    if denom <= 0.0 || denom.is_nan() {
                        return Err(EosError {
                            mu,
                            mu_limit: 1.0 / b,
                        });
                    }
                    let a = 1.0 - 0.5 * gamma0;
                    let num = mu * (1.0 + a * mu);
                    let f = num / (denom * denom);
                    // d/dmu [N / D^2] = (N' D + 2 b N) / D^3 with D' = -b.
                    let df = ((1.0 + 2.0 * a * mu) * denom + 2.0 * b * num) / (denom * denom * denom);
                    (f, df)
                } else {
                    (mu, 1.0)
                };
                let dpde = gamma0 * rho0;
                Ok((rho0 * c0sq * f + dpde * e, c0sq * df, dpde))
            }
        }
    }

    /// Pressure `p(rho, e)` (Pa), or an [`EosError`] beyond the Mie-Grueneisen compression
    /// limit `1 - (s - 1) mu <= 0`.
    #[inline]
    pub fn try_pressure(&self, rho0: f64, rho: f64, e: f64) -> Result<f64, EosError> {
        self.state(rho0, rho, e).map(|(p, _, _)| p)
    }

    /// Pressure `p(rho, e)` (Pa).
    ///
    /// Beyond the Mie-Grueneisen compression limit this returns `f64::INFINITY` (a value any
    /// finiteness check catches); use [`Eos::try_pressure`] to get the error instead.
    #[inline]
    pub fn pressure(&self, rho0: f64, rho: f64, e: f64) -> f64 {
        self.try_pressure(rho0, rho, e).unwrap_or(f64::INFINITY)
    }

    /// `(dp/drho at constant e, dp/de at constant rho)`, or an [`EosError`] beyond the
    /// compression limit. For the Mie-Grueneisen EOS the first is one-sided at `mu = 0`; both
    /// sides give `c0^2`.
    pub fn pressure_derivatives(&self, rho0: f64, rho: f64, e: f64) -> Result<(f64, f64), EosError> {
        self.state(rho0, rho, e).map(|(_, a, b)| (a, b))
    }

    /// Squared isentropic bulk sound speed `c_b^2 = dp/drho|_e + (p / rho^2) dp/de` (m^2/s^2).
    ///
    /// Never below `SOUND_SPEED_SQ_FLOOR_FRACTION * reference_bulk_modulus(rho0) / rho0`
    /// (see [`SOUND_SPEED_SQ_FLOOR_FRACTION`]). Linear EOS: `K / rho0` everywhere. At the
    /// Mie-Grueneisen reference state (`rho = rho0`, `e = 0`): `c0^2`. Beyond the compression
    /// limit: `f64::INFINITY` (the pressure evaluation reports that state as an error).
    /// NaN inputs give NaN.
    #[inline]
    pub fn bulk_sound_speed_sq(&self, rho0: f64, rho: f64, e: f64) -> f64 {
        match self.state(rho0, rho, e) {
            Err(_) => f64::INFINITY,
            Ok((p, dpdrho, dpde)) => {
                let c2 = dpdrho + p / (rho * rho) * dpde;
                let floor = SOUND_SPEED_SQ_FLOOR_FRACTION * self.reference_bulk_modulus(rho0) / rho0;
                if c2.is_nan() {
                    c2
                } else {
                    c2.max(floor)
                }
            }
        }
    }

    /// Bulk modulus at the reference state: `K` (linear) or `rho0 c0^2` (Mie-Grueneisen).
    #[inline]
    pub fn reference_bulk_modulus(&self, rho0: f64) -> f64 {
        match *self {
            Eos::Linear { bulk_modulus } => bulk_modulus,
            Eos::MieGruneisen { c0, .. } => rho0 * c0 * c0,
        }
    }

    /// The compression `mu = rho/rho0 - 1` at which the EOS becomes singular, if any:
    /// `1 / (s - 1)` for Mie-Grueneisen with `s > 1`, else `None`.
    pub fn compression_limit(&self) -> Option<f64> {
        match *self {
            Eos::MieGruneisen { s, .. } if s > 1.0 => Some(1.0 / (s - 1.0)),
            _ => None,
        }
    }

    /// Checks the parameters; field names are prefixed `eos.`.
    ///
    /// Linear: `bulk_modulus` finite and > 0. Mie-Grueneisen: `c0` finite and > 0, `s` and
    /// `gamma0` finite and >= 0.
    pub fn validate(&self) -> Result<(), MaterialError> {
        match *self {
            Eos::Linear { bulk_modulus } => check_positive("eos.bulk_modulus", bulk_modulus),
            Eos::MieGruneisen { c0, s, gamma0 } => {
                check_positive("eos.c0", c0)?;
                check_non_negative("eos.s", s)?;
                check_non_negative("eos.gamma0", gamma0)
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Strength models
// ---------------------------------------------------------------------------------------------

/// Per-particle internal variables of the strength model.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlasticState {
    /// Equivalent plastic strain (dimensionless, non-decreasing).
    pub eps_p: f64,
    /// Temperature (K). Only Johnson-Cook evolves it (plastic heating); the other models
    /// leave it at its initial value.
    pub temperature: f64,
}

impl Default for PlasticState {
    /// `eps_p = 0`, `temperature = DEFAULT_TEMPERATURE`. Prefer [`Strength::initial_state`],
    /// which starts a Johnson-Cook material at its `t_room`.
    fn default() -> Self {
        Self {
            eps_p: 0.0,
            temperature: DEFAULT_TEMPERATURE,
        }
    }
}

/// What one deviatoric update did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PlasticUpdate {
    /// Increment of the equivalent plastic strain in this step (>= 0).
    pub d_eps_p: f64,
    /// Plastic work per unit mass in this step, `Y_final d_eps_p / rho` (J/kg). This is
    /// already contained in the stress power `sigma : D / rho` that the integrator books to the
    /// internal energy; it is reported for diagnostics (and Johnson-Cook heating).
    pub plastic_work_per_mass: f64,
    /// Whether the trial stress was outside the yield surface (a return was made).
    pub yielded: bool,
}

/// Deviatoric strength model.
///
/// TOML: `type = "none" | "elastic" | "perfect-plastic" | "linear-hardening" | "johnson-cook"`
/// plus the variant's fields.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "type", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Strength {
    /// No strength (a fluid): `s = 0`, `G = 0`.
    None,
    /// Hypo-elastic (Jaumann rate), no yield.
    Elastic {
        /// Shear modulus `G` (Pa).
        shear_modulus: f64,
    },
    /// Elastic-perfectly plastic, von Mises yield, radial return.
    PerfectPlastic {
        /// Shear modulus `G` (Pa).
        shear_modulus: f64,
        /// Yield stress `Y` (Pa, von Mises equivalent).
        yield_stress: f64,
    },
    /// Von Mises with linear isotropic hardening: `Y = Y0 + H eps_p`, where `H` is the
    /// *plastic* modulus (slope of the flow stress against plastic strain, not the tangent
    /// modulus `E_t` of the stress-total-strain curve; `H = E E_t / (E - E_t)`).
    LinearHardening {
        /// Shear modulus `G` (Pa).
        shear_modulus: f64,
        /// Initial yield stress `Y0` (Pa).
        yield_stress: f64,
        /// Plastic hardening modulus `H` (Pa), `>= 0`.
        hardening_modulus: f64,
    },
    /// Johnson-Cook flow stress
    /// `Y = (A + B eps_p^n) (1 + C ln(max(eps_dot_p / eps_dot0, 1))) (1 - T*^m)` with
    /// `T* = (T - t_room) / (t_melt - t_room)` clamped to `[0, 1]`, and adiabatic plastic
    /// heating `dT = taylor_quinney * (plastic work per mass) / heat_capacity`.
    ///
    /// The return solves the consistency condition with the plastic strain rate
    /// `d_eps_p / dt` and the temperature at the start of the step.
    JohnsonCook {
        /// Shear modulus `G` (Pa).
        shear_modulus: f64,
        /// `A`: quasi-static yield stress at zero plastic strain (Pa).
        a: f64,
        /// `B`: hardening coefficient (Pa).
        b: f64,
        /// `n`: hardening exponent.
        n: f64,
        /// `C`: strain-rate coefficient.
        c: f64,
        /// Reference plastic strain rate (1/s).
        eps_dot0: f64,
        /// `m`: thermal softening exponent.
        m: f64,
        /// Room (reference) temperature (K).
        t_room: f64,
        /// Melting temperature (K).
        t_melt: f64,
        /// Specific heat capacity (J/(kg K)).
        heat_capacity: f64,
        /// Taylor-Quinney coefficient: fraction of plastic work converted to heat, in `[0, 1]`.
        taylor_quinney: f64,
    },
}

/// Johnson-Cook flow-stress parameters, unpacked from [`Strength::JohnsonCook`].
#[derive(Debug, Clone, Copy)]
struct JohnsonCookFlow {
    a: f64,
    b: f64,
    n: f64,
    c: f64,
    eps_dot0: f64,
    m: f64,
    t_room: f64,
    t_melt: f64,
}

impl JohnsonCookFlow {
    #[inline]
    fn thermal_factor(&self, temperature: f64) -> f64 {
        let t_star = ((temperature - self.t_room) / (self.t_melt - self.t_room)).clamp(0.0, 1.0);
        1.0 - t_star.powf(self.m)
    }

    /// Flow stress at plastic strain `eps_p`, plastic strain rate `rate`, temperature `t`.
    #[inline]
    fn flow(&self, eps_p: f64, rate: f64, temperature: f64) -> f64 {
        let hard = self.a + self.b * eps_p.max(0.0).powf(self.n);
        let ratio = rate / self.eps_dot0;
        let rate_factor = if ratio > 1.0 {
            1.0 + self.c * ratio.ln()
        } else {
            1.0
        };
        hard * rate_factor * self.thermal_factor(temperature)
    }

    /// Flow stress and its derivative with respect to the increment `d`, at plastic strain
    /// `eps_p + d` and rate `d / dt`.
    #[inline]
    fn flow_and_slope(&self, eps_p: f64, d: f64, dt: f64, thermal: f64) -> (f64, f64) {
        let ep = eps_p + d;
        let ep_n = ep.powf(self.n);
        let hard = self.a + self.b * ep_n;
        let dhard = if ep > 0.0 {
            self.b * self.n * ep_n / ep
        } else {
            f64::INFINITY
        };
        let (rate_factor, drate) = if dt > 0.0 {
            let ratio = d / (dt * self.eps_dot0);
            if ratio > 1.0 {
                (1.0 + self.c * ratio.ln(), self.c / d)
            } else {
                (1.0, 0.0)
            }
        } else {
            (1.0, 0.0)
        };
        (
            hard * rate_factor * thermal,
            thermal * (dhard * rate_factor + hard * drate),
        )
    }

    /// Solves `j2_trial - 3 G d = Y(eps_p + d, d / dt, T)` for `d > 0` by a Newton iteration
    /// safeguarded by a bracket (bisection whenever Newton leaves the bracket or does not
    /// halve the residual). Requires `j2_trial > Y(eps_p, 0, T)`. Returns `(d, Y_final)`.
    fn solve_consistency(
        &self,
        j2_trial: f64,
        three_g: f64,
        eps_p: f64,
        temperature: f64,
        dt: f64,
    ) -> (f64, f64) {
        let thermal = self.thermal_factor(temperature);
        let y_static = self.flow(eps_p, 0.0, temperature);
        // f(d) = j2 - 3G d - Y(d) is strictly decreasing (Y is non-decreasing in d),
        // f(0) = j2 - y_static > 0 and f(d_perfect) = y_static - Y(d_perfect) <= 0.
        let mut lo = 0.0;
        let mut hi = (j2_trial - y_static) / three_g;
        let mut d = hi;
        let mut prev_abs_f = f64::INFINITY;
        for _ in 0..JC_MAX_ITER {
            let (y, dy) = self.flow_and_slope(eps_p, d, dt, thermal);
            let f = j2_trial - three_g * d - y;
            if f > 0.0 {
                lo = d;
            } else if f < 0.0 {
                hi = d;
            } else {
                return (d, y);
            }
            let fp = -three_g - dy;
            let newton = d - f / fp;
            let next = if fp.is_finite() && newton > lo && newton < hi && f.abs() <= 0.5 * prev_abs_f {
                newton
            } else {
                0.5 * (lo + hi)
            };
            prev_abs_f = f.abs();
            let converged = (next - d).abs() <= JC_REL_TOL * next || hi - lo <= JC_REL_TOL * hi;
            d = next;
            if converged {
                break;
            }
        }
        let (y, _) = self.flow_and_slope(eps_p, d, dt, thermal);
        (d, y)
    }
}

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
    /// Shear modulus `G` (Pa); 0 for [`Strength::None`].
    #[inline]
    pub fn shear_modulus(&self) -> f64 {
        match *self {
            Strength::None => 0.0,
            Strength::Elastic { shear_modulus }
            | Strength::PerfectPlastic { shear_modulus, .. }
            | Strength::LinearHardening { shear_modulus, .. }
            | Strength::JohnsonCook { shear_modulus, .. } => shear_modulus,
        }
    }

    /// Whether the model can yield (perfect plasticity, linear hardening, Johnson-Cook).
    #[inline]
    pub fn has_plasticity(&self) -> bool {
        matches!(
            self,
            Strength::PerfectPlastic { .. } | Strength::LinearHardening { .. } | Strength::JohnsonCook { .. }
        )
    }

    /// Initial internal variables: `eps_p = 0` and the temperature `t_room` for Johnson-Cook,
    /// [`DEFAULT_TEMPERATURE`] otherwise.
    pub fn initial_state(&self) -> PlasticState {
        let temperature = match *self {
            Strength::JohnsonCook { t_room, .. } => t_room,
            _ => DEFAULT_TEMPERATURE,
        };
        PlasticState {
            eps_p: 0.0,
            temperature,
        }
    }

    fn johnson_cook_flow(&self) -> Option<JohnsonCookFlow> {
        match *self {
            Strength::JohnsonCook {
                a,
                b,
                n,
                c,
                eps_dot0,
                m,
                t_room,
                t_melt,
                ..
            } => Some(JohnsonCookFlow {
                a,
                b,
                n,
                c,
                eps_dot0,
                m,
                t_room,
                t_melt,
            }),
            _ => None,
        }
    }

    /// Flow stress (Pa) at plastic strain `eps_p`, plastic strain rate `eps_dot_p` (1/s) and
    /// temperature (K): 0 for [`Strength::None`], `f64::INFINITY` for [`Strength::Elastic`],
    /// `Y`, `Y0 + H eps_p`, or the Johnson-Cook formula.
    pub fn flow_stress(&self, eps_p: f64, eps_dot_p: f64, temperature: f64) -> f64 {
        match *self {
            Strength::None => 0.0,
            Strength::Elastic { .. } => f64::INFINITY,
            Strength::PerfectPlastic { yield_stress, .. } => yield_stress,
            Strength::LinearHardening {
                yield_stress,
                hardening_modulus,
                ..
            } => yield_stress + hardening_modulus * eps_p,
            Strength::JohnsonCook { .. } => self
                .johnson_cook_flow()
                .map_or(f64::NAN, |jc| jc.flow(eps_p, eps_dot_p, temperature)),
        }
    }

    /// Current (quasi-static) yield stress of a particle: `flow_stress(eps_p, 0, T)`, the value
    /// the trial stress is compared with.
    #[inline]
    pub fn yield_stress(&self, state: &PlasticState) -> f64 {
        self.flow_stress(state.eps_p, 0.0, state.temperature)
    }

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
                Some(jc) => jc.solve_consistency(j2, three_g, state.eps_p, state.temperature, dt),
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

    /// Checks the parameters; field names are prefixed `strength.`.
    ///
    /// Moduli, yield stresses (`+inf` is rejected: use [`Strength::Elastic`]), `a`, `n`,
    /// `eps_dot0`, `m`, `t_room` and `heat_capacity` must be finite and > 0; `hardening_modulus`,
    /// `b` and `c` finite and >= 0; `t_melt > t_room`; `taylor_quinney` in `[0, 1]`.
    pub fn validate(&self) -> Result<(), MaterialError> {
        match *self {
            Strength::None => Ok(()),
            Strength::Elastic { shear_modulus } => check_positive("strength.shear_modulus", shear_modulus),
            Strength::PerfectPlastic {
                shear_modulus,
                yield_stress,
            } => {
                check_positive("strength.shear_modulus", shear_modulus)?;
                check_positive("strength.yield_stress", yield_stress)
            }
            Strength::LinearHardening {
                shear_modulus,
                yield_stress,
                hardening_modulus,
            } => {
                check_positive("strength.shear_modulus", shear_modulus)?;
                check_positive("strength.yield_stress", yield_stress)?;
                check_non_negative("strength.hardening_modulus", hardening_modulus)
            }
            Strength::JohnsonCook {
                shear_modulus,
                a,
                b,
                n,
                c,
                eps_dot0,
                m,
                t_room,
                t_melt,
                heat_capacity,
                taylor_quinney,
            } => {
                check_positive("strength.shear_modulus", shear_modulus)?;
                check_positive("strength.a", a)?;
                check_non_negative("strength.b", b)?;
                check_positive("strength.n", n)?;
                check_non_negative("strength.c", c)?;
                check_positive("strength.eps_dot0", eps_dot0)?;
                check_positive("strength.m", m)?;
                check_positive("strength.t_room", t_room)?;
                check_finite("strength.t_melt", t_melt)?;
                if t_melt <= t_room {
                    return Err(MaterialError::new(
                        "strength.t_melt",
                        format!("must exceed t_room = {t_room}, got {t_melt}"),
                    ));
                }
                check_positive("strength.heat_capacity", heat_capacity)?;
                if !(0.0..=1.0).contains(&taylor_quinney) {
                    return Err(MaterialError::new(
                        "strength.taylor_quinney",
                        format!("must lie in [0, 1], got {taylor_quinney}"),
                    ));
                }
                Ok(())
            }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Material
// ---------------------------------------------------------------------------------------------

/// A material: reference density, EOS and strength model.
///
/// TOML example:
///
/// ```toml
/// name = "steel"
/// rho0 = 7900.0
/// [eos]
/// type = "mie-gruneisen"
/// c0 = 4570.0
/// s = 1.49
/// gamma0 = 1.93
/// [strength]
/// type = "perfect-plastic"
/// shear_modulus = 77e9
/// yield_stress = 0.34e9
/// ```
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Material {
    /// Name used in reports.
    pub name: String,
    /// Reference density `rho0` (kg/m^3).
    pub rho0: f64,
    /// Equation of state.
    pub eos: Eos,
    /// Strength model.
    pub strength: Strength,
}

impl Material {
    /// Rejects an empty name, non-finite or non-positive `rho0`, and invalid EOS or strength
    /// parameters (see [`Eos::validate`], [`Strength::validate`]). The error names the field
    /// (`name`, `rho0`, `eos.*`, `strength.*`) and the reason.
    pub fn validate(&self) -> Result<(), MaterialError> {
        if self.name.trim().is_empty() {
            return Err(MaterialError::new("name", "must not be empty"));
        }
        check_positive("rho0", self.rho0)?;
        self.eos.validate()?;
        self.strength.validate()
    }

    /// Pressure at density `rho` and specific internal energy `e` (see [`Eos::pressure`]).
    #[inline]
    pub fn pressure(&self, rho: f64, e: f64) -> f64 {
        self.eos.pressure(self.rho0, rho, e)
    }

    /// Pressure, or an error beyond the EOS's compression limit (see [`Eos::try_pressure`]).
    #[inline]
    pub fn try_pressure(&self, rho: f64, e: f64) -> Result<f64, EosError> {
        self.eos.try_pressure(self.rho0, rho, e)
    }

    /// Longitudinal sound speed for the time step,
    /// `sqrt((rho c_b^2 + 4G/3) / rho)` with `c_b^2` from [`Eos::bulk_sound_speed_sq`] and
    /// `G = 0` for fluids.
    #[inline]
    pub fn longitudinal_sound_speed(&self, rho: f64, e: f64) -> f64 {
        let cb2 = self.eos.bulk_sound_speed_sq(self.rho0, rho, e);
        (cb2 + 4.0 * self.strength.shear_modulus() / (3.0 * rho)).sqrt()
    }

    /// Initial internal variables for this material's strength model.
    pub fn initial_plastic_state(&self) -> PlasticState {
        self.strength.initial_state()
    }
}

// ---------------------------------------------------------------------------------------------
// Presets (METHOD.md §8.6)
// ---------------------------------------------------------------------------------------------

const PAPER_STEEL_E: f64 = 200e9;
const PAPER_STEEL_G: f64 = 70e9;

/// The paper's stainless steel (Cherepanov & Gerasimov): `rho0 = 7870`, linear EOS with
/// `K = E G / (3 (3G - E)) = 466.67 GPa` from the paper's `E = 200 GPa`, `G = 70 GPa` (which
/// imply `nu = 0.43`, METHOD.md §13), perfect plasticity with `Y = 1.2 GPa` (the
/// project's reading of the printed 1.2 MPa). Uses the paper's bulk modulus, not
/// `rho0 c0^2 ~ 165 GPa` of a Mie-Grueneisen steel.
pub fn paper_steel() -> Material {
    paper_steel_with(
        "paper-steel",
        Strength::PerfectPlastic {
            shear_modulus: PAPER_STEEL_G,
            yield_stress: 1.2e9,
        },
    )
}

/// The paper's stainless steel with the yield stress as printed in the paper, `Y = 1.2 MPa`
/// (Cherepanov & Gerasimov; almost certainly a typo for 1.2 GPa, run for comparison). Otherwise
/// as [`paper_steel`] (linear EOS, `K = 466.67 GPa`).
pub fn paper_steel_printed_yield() -> Material {
    paper_steel_with(
        "paper-steel-printed-yield",
        Strength::PerfectPlastic {
            shear_modulus: PAPER_STEEL_G,
            yield_stress: 1.2e6,
        },
    )
}

/// The paper's stainless steel, purely elastic (Cherepanov & Gerasimov moduli `E = 200 GPa`,
/// `G = 70 GPa`; linear EOS `K = 466.67 GPa`): for the elastic wave and energy checks.
pub fn paper_steel_elastic() -> Material {
    paper_steel_with(
        "paper-steel-elastic",
        Strength::Elastic {
            shear_modulus: PAPER_STEEL_G,
        },
    )
}

fn paper_steel_with(name: &str, strength: Strength) -> Material {
    let k = PAPER_STEEL_E * PAPER_STEEL_G / (3.0 * (3.0 * PAPER_STEEL_G - PAPER_STEEL_E));
    Material {
        name: name.to_string(),
        rho0: 7870.0,
        eos: Eos::Linear { bulk_modulus: k },
        strength,
    }
}

/// Stainless steel with a Mie-Grueneisen EOS: Steinberg (1996) values as used in Spheral's
/// colliding-plates test: `rho0 = 7900`, `c0 = 4570 m/s`, `s = 1.49`, `Gamma0 = 1.93`
/// (reference bulk modulus `rho0 c0^2 = 165 GPa`).
///
/// Approximation: the source's Steinberg-Guinan strength (`G0 = 77 GPa`, `Y0 = 0.34 GPa`,
/// `Ymax = 2.5 GPa`, pressure- and temperature-dependent moduli, work hardening) is replaced by
/// perfect plasticity at `Y0 = 0.34 GPa` with constant `G = 77 GPa`; it underestimates the flow
/// stress of strongly worked or compressed material.
pub fn steel_mie_gruneisen() -> Material {
    Material {
        name: "steel-mie-gruneisen".to_string(),
        rho0: 7900.0,
        eos: Eos::MieGruneisen {
            c0: 4570.0,
            s: 1.49,
            gamma0: 1.93,
        },
        strength: Strength::PerfectPlastic {
            shear_modulus: 77e9,
            yield_stress: 0.34e9,
        },
    }
}

/// Steel from Howell & Ball (2002), table 1: `rho0 = 7900`, Mie-Grueneisen `c0 = 4600 m/s`,
/// `s = 1.49`, `Gamma0 = 2.17` (reference bulk modulus 167 GPa), `G = 85.3 GPa`, perfect
/// plasticity at `Y0 = 0.979 GPa`.
pub fn steel_howell_ball() -> Material {
    Material {
        name: "steel-howell-ball".to_string(),
        rho0: 7900.0,
        eos: Eos::MieGruneisen {
            c0: 4600.0,
            s: 1.49,
            gamma0: 2.17,
        },
        strength: Strength::PerfectPlastic {
            shear_modulus: 85.3e9,
            yield_stress: 0.979e9,
        },
    }
}

/// Aluminium from Howell & Ball (2002), table 1: `rho0 = 2785`, Mie-Grueneisen
/// `c0 = 5328 m/s`, `s = 1.338`, `Gamma0 = 2.0` (reference bulk modulus 79 GPa),
/// `G = 27.6 GPa`, perfect plasticity at `Y0 = 0.3 GPa`.
pub fn aluminium_howell_ball() -> Material {
    Material {
        name: "aluminium-howell-ball".to_string(),
        rho0: 2785.0,
        eos: Eos::MieGruneisen {
            c0: 5328.0,
            s: 1.338,
            gamma0: 2.0,
        },
        strength: Strength::PerfectPlastic {
            shear_modulus: 27.6e9,
            yield_stress: 0.3e9,
        },
    }
}

/// Copper for the Taylor-anvil benchmark (Simo 1992 and later FEM studies): `rho0 = 8930`,
/// linear EOS and shear modulus from `E = 117 GPa`, `nu = 0.35` (`K = 130 GPa`,
/// `G = 43.33 GPa`), linear hardening with `Y0 = 400 MPa` and plastic modulus `H = 100 MPa`.
pub fn copper_taylor() -> Material {
    let e: f64 = 117e9;
    let nu: f64 = 0.35;
    let k = e / (3.0 * (1.0 - 2.0 * nu));
    let g = e / (2.0 * (1.0 + nu));
    Material {
        name: "copper-taylor".to_string(),
        rho0: 8930.0,
        eos: Eos::Linear { bulk_modulus: k },
        strength: Strength::LinearHardening {
            shear_modulus: g,
            yield_stress: 400e6,
            hardening_modulus: 100e6,
        },
    }
}

const PRESET_NAMES: &[&str] = &[
    "paper-steel",
    "paper-steel-printed-yield",
    "paper-steel-elastic",
    "steel-mie-gruneisen",
    "steel-howell-ball",
    "aluminium-howell-ball",
    "copper-taylor",
];

/// Names accepted by [`preset`].
pub fn preset_names() -> &'static [&'static str] {
    PRESET_NAMES
}

/// A material from METHOD.md §8.6 by name (see [`preset_names`]); the material's `name`
/// is the preset name. `None` for an unknown name.
pub fn preset(name: &str) -> Option<Material> {
    Some(match name {
        "paper-steel" => paper_steel(),
        "paper-steel-printed-yield" => paper_steel_printed_yield(),
        "paper-steel-elastic" => paper_steel_elastic(),
        "steel-mie-gruneisen" => steel_mie_gruneisen(),
        "steel-howell-ball" => steel_howell_ball(),
        "aluminium-howell-ball" => aluminium_howell_ball(),
        "copper-taylor" => copper_taylor(),
        _ => return None,
    })
}

// ---------------------------------------------------------------------------------------------
// Tests
// ---------------------------------------------------------------------------------------------

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64) -> f64 {
        (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
    }

    fn frob(a: &Matrix3<f64>) -> f64 {
        a.norm()
    }

    /// A general symmetric traceless tensor (Pa).
    fn sample_deviator() -> Matrix3<f64> {
        deviatoric_part(&Matrix3::new(
            3.0e8, 1.2e8, -0.7e8, //
            1.2e8, -1.0e8, 0.4e8, //
            -0.7e8, 0.4e8, 0.5e8,
        ))
    }

    /// Skew matrix `[w]x` of the angular velocity `w` (so `L = [w]x` for `v = w x r`).
    fn skew(w: [f64; 3]) -> Matrix3<f64> {
        Matrix3::new(
            0.0, -w[2], w[1], //
            w[2], 0.0, -w[0], //
            -w[1], w[0], 0.0,
        )
    }

    /// Rotation `exp(t [w]x)` (Rodrigues).
    fn rotation(w: [f64; 3], t: f64) -> Matrix3<f64> {
        let om = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        let k = skew([w[0] / om, w[1] / om, w[2] / om]);
        let th = om * t;
        Matrix3::identity() + k * th.sin() + k * k * (1.0 - th.cos())
    }

    fn mg_steel() -> Eos {
        Eos::MieGruneisen {
            c0: 4570.0,
            s: 1.49,
            gamma0: 1.93,
        }
    }

    // ----- EOS ---------------------------------------------------------------------------

    #[test]
    fn mie_gruneisen_continuous_value_and_slope_at_reference() {
        let eos = mg_steel();
        let (rho0, c0) = (7900.0, 4570.0);
        for &e in &[0.0, 2.0e5] {
            let p0 = eos.pressure(rho0, rho0, e);
            assert!(rel(p0, 1.93 * rho0 * e) < 1e-15 || (e == 0.0 && p0 == 0.0));
            for &delta in &[1e-6, 1e-7] {
                let rp = rho0 * (1.0 + delta);
                let rm = rho0 * (1.0 - delta);
                let pp = eos.pressure(rho0, rp, e);
                let pm = eos.pressure(rho0, rm, e);
                // Value: both branches tend to p0 (difference O(delta) from the slope only).
                let k = rho0 * c0 * c0;
                assert!(((pp - p0) - k * delta).abs() <= 5.0 * k * delta * delta + 1e-6 * k * delta);
                assert!(((p0 - pm) - k * delta).abs() <= 5.0 * k * delta * delta + 1e-6 * k * delta);
                // Slope: analytic one-sided derivatives both tend to c0^2.
                let (sp, _) = eos.pressure_derivatives(rho0, rp, e).unwrap();
                let (sm, _) = eos.pressure_derivatives(rho0, rm, e).unwrap();
                assert!(rel(sp, c0 * c0) < 10.0 * delta, "{sp}");
                assert!(rel(sm, c0 * c0) < 1e-14, "{sm}");
                // One-sided finite-difference slopes agree with c0^2 to O(delta).
                let fdp = (pp - p0) / (rp - rho0);
                let fdm = (p0 - pm) / (rho0 - rm);
                assert!(rel(fdp, c0 * c0) < 5.0 * delta + 1e-8, "{fdp}");
                assert!(rel(fdm, c0 * c0) < 1e-8, "{fdm}");
            }
        }
    }

    #[test]
    fn mie_gruneisen_derivatives_match_finite_differences() {
        let eos = mg_steel();
        let rho0 = 7900.0;
        for &(mu, e) in &[(0.3, 1.0e5), (1.5, 3.0e6), (-0.2, 5.0e4)] {
            let rho = rho0 * (1.0 + mu);
            let (dpdrho, dpde) = eos.pressure_derivatives(rho0, rho, e).unwrap();
            let h = rho * 1e-6;
            let fd = (eos.pressure(rho0, rho + h, e) - eos.pressure(rho0, rho - h, e)) / (2.0 * h);
            assert!(rel(dpdrho, fd) < 1e-7, "mu {mu}: {dpdrho} vs {fd}");
            let he = 1.0;
            let fde = (eos.pressure(rho0, rho, e + he) - eos.pressure(rho0, rho, e - he)) / (2.0 * he);
            assert!(rel(dpde, fde) < 1e-6);
            assert_eq!(dpde, 1.93 * rho0);
        }
    }

    #[test]
    fn mie_gruneisen_compression_limit_is_an_error() {
        let eos = mg_steel();
        let rho0 = 7900.0;
        let mu_lim = eos.compression_limit().unwrap();
        assert!(rel(mu_lim, 1.0 / 0.49) < 1e-15);
        let ok = eos.try_pressure(rho0, rho0 * (1.0 + 0.99 * mu_lim), 0.0);
        assert!(ok.unwrap().is_finite());
        for &f in &[1.0, 1.01, 3.0] {
            let err = eos
                .try_pressure(rho0, rho0 * (1.0 + f * mu_lim), 0.0)
                .unwrap_err();
            assert!(err.to_string().contains("compression limit"));
            assert!(eos.pressure(rho0, rho0 * (1.0 + f * mu_lim), 0.0).is_infinite());
            assert!(eos
                .bulk_sound_speed_sq(rho0, rho0 * (1.0 + f * mu_lim), 0.0)
                .is_infinite());
        }
        // s <= 1: no limit.
        let soft = Eos::MieGruneisen {
            c0: 1000.0,
            s: 0.9,
            gamma0: 1.0,
        };
        assert_eq!(soft.compression_limit(), None);
        assert!(soft.try_pressure(1000.0, 1.0e4, 0.0).is_ok());
    }

    #[test]
    fn bulk_sound_speed_at_reference() {
        let rho0 = 7900.0;
        let c2 = mg_steel().bulk_sound_speed_sq(rho0, rho0, 0.0);
        assert!(rel(c2, 4570.0 * 4570.0) < 1e-15, "{c2}");
        assert!(rel(mg_steel().reference_bulk_modulus(rho0), rho0 * 4570.0 * 4570.0) < 1e-15);

        let lin = Eos::Linear {
            bulk_modulus: 466.0e9,
        };
        let c2 = lin.bulk_sound_speed_sq(7870.0, 7870.0, 0.0);
        assert!(rel(c2.sqrt(), (466.0e9_f64 / 7870.0).sqrt()) < 1e-15);
        // Linear: K / rho0 at any state.
        assert!(rel(lin.bulk_sound_speed_sq(7870.0, 9000.0, 1e6), 466.0e9 / 7870.0) < 1e-15);
        assert_eq!(lin.pressure(7870.0, 7870.0 * 1.01, 5e5), 466.0e9 * (1.01 - 1.0));
    }

    #[test]
    fn bulk_sound_speed_is_floored_in_strong_expansion() {
        let eos = mg_steel();
        let rho0 = 7900.0;
        let floor = SOUND_SPEED_SQ_FLOOR_FRACTION * 4570.0 * 4570.0;
        // rho = 0.2 rho0: p = -0.8 rho0 c0^2 and c^2 = c0^2 + p gamma0 rho0 / rho^2 < 0.
        let c2 = eos.bulk_sound_speed_sq(rho0, 0.2 * rho0, 0.0);
        assert!(rel(c2, floor) < 1e-15, "{c2} vs {floor}");
        // Mild states are not affected by the floor.
        let c2 = eos.bulk_sound_speed_sq(rho0, 1.1 * rho0, 1e5);
        assert!(c2 > 4570.0 * 4570.0);
    }

    // ----- Elastic path and objectivity ---------------------------------------------------

    #[test]
    fn uniaxial_strain_elastic_path() {
        let g = 70e9;
        let strength = Strength::Elastic { shear_modulus: g };
        let mut s = Matrix3::zeros();
        let mut state = strength.initial_state();
        // 1D uniaxial compression: L = diag(eps_dot, 0, 0) (3x3 embedding).
        let eps_dot = -1.0e3;
        let dt = 1.0e-9;
        let steps = 100;
        let l = Matrix3::new(eps_dot, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0);
        for _ in 0..steps {
            let u = strength.update_deviatoric(&mut s, &mut state, &l, dt, 7870.0);
            assert_eq!(u, PlasticUpdate::default());
        }
        let strain = eps_dot * dt * steps as f64; // -1e-4 (compressive)
        let compressive = -strain;
        // s_xx = -(4/3) G |strain| in compression, s_yy = s_zz = (2/3) G |strain|.
        assert!(
            rel(s[(0, 0)], -(4.0 / 3.0) * g * compressive) < 1e-12,
            "{}",
            s[(0, 0)]
        );
        assert!(rel(s[(1, 1)], (2.0 / 3.0) * g * compressive) < 1e-12);
        assert!(rel(s[(2, 2)], (2.0 / 3.0) * g * compressive) < 1e-12);
        for (i, j) in [(0, 1), (0, 2), (1, 2)] {
            assert_eq!(s[(i, j)], 0.0);
            assert_eq!(s[(j, i)], 0.0);
        }
        assert_eq!(state, Strength::Elastic { shear_modulus: g }.initial_state());
    }

    #[test]
    fn jaumann_rigid_rotation_per_step_norm_identity() {
        // For s symmetric, <s, W s - s W> = 0, so one forward-Euler step of a pure rotation
        // changes |s|^2 by exactly dt^2 |W s - s W|^2: the first-order (objective) part is exact.
        let strength = Strength::Elastic { shear_modulus: 80e9 };
        let w = [3.0e3, -1.0e3, 2.0e3];
        let l = skew(w);
        let dt = 1.0e-8;
        let mut s = sample_deviator();
        let mut state = strength.initial_state();
        for _ in 0..100 {
            let before = s.norm_squared();
            let comm = l * s - s * l;
            let predicted = dt * dt * comm.norm_squared();
            strength.update_deviatoric(&mut s, &mut state, &l, dt, 1.0);
            let growth = s.norm_squared() - before;
            // Round-off of |s|^2 is ~1e-16 |s|^2; predicted growth is ~1e-9 |s|^2.
            assert!(
                (growth - predicted).abs() <= 1e-14 * before,
                "{growth} vs {predicted}"
            );
        }
    }

    #[test]
    fn jaumann_rigid_rotation_small_dt_preserves_invariants_to_1e12() {
        // Bound: each step rotates exactly up to a remainder of norm <= 2 (|w| dt)^2 |s|
        // (second-order term of exp), so after N steps |s_N - R s_0 R^T| <= 2 N (|w| dt)^2 |s_0|
        // (times 1 + O(|w| dt)), and every invariant drifts by at most that relative amount
        // (times its Lipschitz constant). With |w| dt = 1e-8 and N = 2000: 4e-13.
        let strength = Strength::Elastic { shear_modulus: 80e9 };
        let w = [6.0, -2.0, 3.0]; // |w| = 7 rad/s
        let om = 7.0;
        let dt = 1e-8 / om;
        let n = 2000;
        let l = skew(w);
        let s0 = sample_deviator();
        let mut s = s0;
        let mut state = strength.initial_state();
        for _ in 0..n {
            strength.update_deviatoric(&mut s, &mut state, &l, dt, 1.0);
        }
        let bound = 2.0 * n as f64 * (om * dt).powi(2);
        assert!(bound < 1e-12);
        let exact = rotation(w, n as f64 * dt) * s0 * rotation(w, n as f64 * dt).transpose();
        // Round-off allowance: ~1e-16 per step, accumulated.
        let allowance = 1e-12;
        assert!(frob(&(s - exact)) / frob(&s0) <= bound + allowance);
        assert!(rel(von_mises_stress(&s), von_mises_stress(&s0)) <= bound + allowance);
        assert!(rel(s.determinant(), s0.determinant()) <= 3.0 * bound + allowance);
        assert!(s.trace().abs() <= 1e-15 * frob(&s0));
        // It did rotate: the change is far above the tolerance.
        assert!(frob(&(s - s0)) / frob(&s0) > 1e-6);
    }

    #[test]
    fn jaumann_rigid_rotation_finite_angle_drift_is_first_order_in_dt() {
        // One radian of rotation. |s| grows by exactly dt^2 |Ws - sW|^2 <= 4 (|w| dt)^2 |s|^2 per
        // step, so J2_N / J2_0 - 1 lies in [0, (1 + 4 (|w| dt)^2)^(N/2) - 1] ~ 2 N (|w| dt)^2 =
        // 2 theta |w| dt, and halving dt halves the drift.
        let strength = Strength::Elastic { shear_modulus: 80e9 };
        let w = [0.0, 0.0, 1.0e4];
        let om = 1.0e4;
        let theta = 1.0;
        let l = skew(w);
        let s0 = sample_deviator();
        let mut drifts = Vec::new();
        let mut errors = Vec::new();
        for &n in &[2000usize, 4000, 8000] {
            let dt = theta / (om * n as f64);
            let mut s = s0;
            let mut state = strength.initial_state();
            for _ in 0..n {
                strength.update_deviatoric(&mut s, &mut state, &l, dt, 1.0);
                assert!(s.trace().abs() <= 1e-14 * frob(&s0));
            }
            let drift = von_mises_stress(&s) / von_mises_stress(&s0) - 1.0;
            let bound = (1.0 + 4.0 * (om * dt).powi(2)).powf(n as f64 / 2.0) - 1.0;
            assert!(drift >= 0.0 && drift <= bound, "drift {drift} bound {bound}");
            let r = rotation(w, theta / om);
            let err = frob(&(s - r * s0 * r.transpose())) / frob(&s0);
            assert!(err <= 2.2 * n as f64 * (om * dt).powi(2), "{err}");
            drifts.push(drift);
            errors.push(err);
        }
        for k in 0..2 {
            let ratio = drifts[k] / drifts[k + 1];
            assert!((ratio - 2.0).abs() < 0.05, "drift ratio {ratio}");
            let ratio = errors[k] / errors[k + 1];
            assert!((ratio - 2.0).abs() < 0.05, "error ratio {ratio}");
        }
    }

    #[test]
    fn none_strength_keeps_zero_deviator() {
        let strength = Strength::None;
        let mut s = sample_deviator();
        let mut st = strength.initial_state();
        let l = Matrix3::new(1.0, 2.0, 0.0, 0.0, -1.0, 0.0, 0.0, 0.0, 0.0);
        let u = strength.update_deviatoric(&mut s, &mut st, &l, 1e-6, 1000.0);
        assert_eq!(s, Matrix3::zeros());
        assert!(!u.yielded);
        assert_eq!(strength.shear_modulus(), 0.0);
        assert!(!strength.has_plasticity());
    }

    // ----- Return mapping -------------------------------------------------------------------

    fn uniaxial(eps_dot: f64) -> Matrix3<f64> {
        Matrix3::new(eps_dot, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)
    }

    #[test]
    fn perfect_plastic_radial_return_lands_on_yield_surface() {
        let (g, y, rho) = (77e9, 0.34e9, 7900.0);
        let strength = Strength::PerfectPlastic {
            shear_modulus: g,
            yield_stress: y,
        };
        // Below yield: purely elastic, no return.
        let mut s = Matrix3::zeros();
        let mut st = strength.initial_state();
        let dt = 1e-6;
        let u = strength.update_deviatoric(&mut s, &mut st, &uniaxial(-0.25 * y / g / dt), dt, rho);
        assert!(!u.yielded && u.d_eps_p == 0.0 && st.eps_p == 0.0);
        assert!(rel(von_mises_stress(&s), 0.5 * y) < 1e-12);

        // One step to a uniaxial strain of -Y/G from zero: trial J2 = 2G |eps| = 2Y.
        let mut s = Matrix3::zeros();
        let mut st = strength.initial_state();
        let l = uniaxial(-y / g / dt);
        let mut trial = s;
        elastic_deviatoric_update(&mut trial, &l, dt, g);
        assert!(rel(von_mises_stress(&trial), 2.0 * y) < 1e-12);
        let u = strength.update_deviatoric(&mut s, &mut st, &l, dt, rho);
        assert!(u.yielded);
        assert!(rel(von_mises_stress(&s), y) < 1e-12, "{}", von_mises_stress(&s));
        let expected = y / (3.0 * g); // (J2* - Y) / (3G)
        assert!(rel(u.d_eps_p, expected) < 1e-12);
        assert_eq!(st.eps_p, u.d_eps_p);
        assert!(rel(u.plastic_work_per_mass, y * expected / rho) < 1e-12);
        // Radial: same direction as the trial stress.
        assert!(frob(&(s - trial * 0.5)) <= 1e-12 * frob(&s));
        // Temperature is not tracked by this model.
        assert_eq!(st.temperature, DEFAULT_TEMPERATURE);
    }

    #[test]
    fn linear_hardening_yield_grows_by_h_times_plastic_increment() {
        let (e, nu) = (117e9, 0.35);
        let (_, g) = from_young_poisson(e, nu).unwrap();
        let (y0, h, rho) = (400e6, 100e6, 8930.0);
        let strength = Strength::LinearHardening {
            shear_modulus: g,
            yield_stress: y0,
            hardening_modulus: h,
        };
        let mut s = Matrix3::zeros();
        let mut st = strength.initial_state();
        let dt = 1e-6;
        let l = uniaxial(-1.5 * y0 / g / dt); // trial J2 = 3 Y0 after the first step
        let mut y_prev = strength.yield_stress(&st);
        assert_eq!(y_prev, y0);
        for step in 0..4 {
            let mut trial = s;
            elastic_deviatoric_update(&mut trial, &l, dt, g);
            let j2_trial = von_mises_stress(&trial);
            let u = strength.update_deviatoric(&mut s, &mut st, &l, dt, rho);
            assert!(u.yielded, "step {step}");
            let expected = (j2_trial - y_prev) / (3.0 * g + h);
            assert!(rel(u.d_eps_p, expected) < 1e-12);
            let y_now = strength.yield_stress(&st);
            assert!(rel(y_now - y_prev, h * u.d_eps_p) < 1e-9, "step {step}");
            assert!(rel(y_now, y0 + h * st.eps_p) < 1e-15);
            assert!(rel(von_mises_stress(&s), y_now) < 1e-12);
            assert!(rel(u.plastic_work_per_mass, y_now * u.d_eps_p / rho) < 1e-12);
            y_prev = y_now;
        }
        assert!(y_prev > y0);
    }

    fn jc_4340() -> Strength {
        // 4340 steel (Johnson & Cook 1985).
        Strength::JohnsonCook {
            shear_modulus: 77.5e9,
            a: 792e6,
            b: 510e6,
            n: 0.26,
            c: 0.014,
            eps_dot0: 1.0,
            m: 1.03,
            t_room: 293.0,
            t_melt: 1793.0,
            heat_capacity: 477.0,
            taylor_quinney: 0.9,
        }
    }

    #[test]
    fn johnson_cook_consistency_and_heating() {
        let strength = jc_4340();
        strength.validate().unwrap();
        let g = strength.shear_modulus();
        let (beta, cp, rho) = (0.9, 477.0, 7830.0);
        // (initial eps_p, initial T, trial J2 / current yield, dt) covering eps_p = 0 (infinite
        // hardening slope), warm material, rates near and far above eps_dot0.
        let cases = [
            (0.0, 293.0, 2.0, 1e-8),
            (0.05, 293.0, 1.001, 1e-8),
            (0.3, 900.0, 3.0, 1e-7),
            (0.1, 250.0, 1.5, 1e-9),
            (0.02, 500.0, 1.2, 1.0), // slow: rate straddles eps_dot0
            (0.02, 500.0, 1.0 + 1e-9, 1e-3),
        ];
        for &(eps0, t0, factor, dt) in &cases {
            let mut st = PlasticState {
                eps_p: eps0,
                temperature: t0,
            };
            let y_static = strength.yield_stress(&st);
            // Trial J2 = 2G |strain| in uniaxial strain from s = 0.
            let strain = factor * y_static / (2.0 * g);
            let l = uniaxial(-strain / dt);
            let mut s = Matrix3::zeros();
            let mut trial = s;
            elastic_deviatoric_update(&mut trial, &l, dt, g);
            let j2_trial = von_mises_stress(&trial);
            let u = strength.update_deviatoric(&mut s, &mut st, &l, dt, rho);
            assert!(u.yielded);
            let d = u.d_eps_p;
            assert!(d > 0.0);
            let y_final = strength.flow_stress(eps0 + d, d / dt, t0);
            let residual = (j2_trial - 3.0 * g * d - y_final) / y_final;
            assert!(
                residual.abs() < 1e-10,
                "case {eps0} {t0} {factor}: residual {residual}"
            );
            assert!(rel(von_mises_stress(&s), y_final) < 1e-12);
            assert!(rel(st.eps_p, eps0 + d) < 1e-15);
            assert!(rel(u.plastic_work_per_mass, y_final * d / rho) < 1e-12);
            let dtemp = beta * y_final * d / (rho * cp);
            // T is stored in absolute kelvin: compare the rise up to the rounding of T itself.
            let rise = st.temperature - t0;
            assert!(
                (rise - dtemp).abs() <= 1e-12 * dtemp + 4.0 * f64::EPSILON * st.temperature,
                "{rise} vs {dtemp}"
            );
            assert!(dtemp > 0.0);
            // Rate hardening raises the flow stress above the static one at high rates.
            if d / dt > 1.0 {
                assert!(y_final > strength.flow_stress(eps0 + d, 0.0, t0));
            }
        }
    }

    #[test]
    fn johnson_cook_melted_material_carries_no_shear() {
        let strength = jc_4340();
        let mut st = PlasticState {
            eps_p: 0.1,
            temperature: 2000.0,
        };
        assert_eq!(strength.yield_stress(&st), 0.0);
        let mut s = Matrix3::zeros();
        let u = strength.update_deviatoric(&mut s, &mut st, &uniaxial(-1e3), 1e-8, 7830.0);
        assert!(u.yielded);
        assert!(frob(&s) <= 1e-20);
        assert_eq!(u.plastic_work_per_mass, 0.0);
        // T below room: T* clamped to 0, no thermal softening.
        let cold = strength.flow_stress(0.0, 0.0, 100.0);
        assert!(rel(cold, 792e6) < 1e-15);
        // Rate below eps_dot0: factor 1.
        assert_eq!(strength.flow_stress(0.0, 0.5, 293.0), 792e6);
    }

    #[test]
    fn tracelessness_and_symmetry_preserved() {
        // A deterministic sequence of general (non-symmetric, non-solenoidal) velocity
        // gradients.
        let mut seed: u64 = 0x2545_f491_4f6c_dd1d;
        let mut next = || {
            seed ^= seed << 13;
            seed ^= seed >> 7;
            seed ^= seed << 17;
            (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
        };
        let models = [
            Strength::Elastic { shear_modulus: 70e9 },
            Strength::PerfectPlastic {
                shear_modulus: 70e9,
                yield_stress: 1.2e9,
            },
            copper_taylor().strength,
            jc_4340(),
        ];
        for model in models {
            let mut s = Matrix3::zeros();
            let mut st = model.initial_state();
            let mut yielded = 0;
            for _ in 0..3000 {
                let mut l = Matrix3::zeros();
                for i in 0..3 {
                    for j in 0..3 {
                        l[(i, j)] = 1.0e4 * next();
                    }
                }
                let dt = 1e-7;
                let before = st;
                let u = model.update_deviatoric(&mut s, &mut st, &l, dt, 7900.0);
                yielded += u.yielded as usize;
                assert!(s.trace().abs() <= 1e-14 * frob(&s).max(1.0));
                for i in 0..3 {
                    for j in 0..3 {
                        assert_eq!(s[(i, j)], s[(j, i)]);
                    }
                }
                if model.has_plasticity() {
                    // Never outside the flow stress the step used (Johnson-Cook: at the step's
                    // plastic rate and starting temperature).
                    let y = model.flow_stress(st.eps_p, u.d_eps_p / dt, before.temperature);
                    assert!(von_mises_stress(&s) <= y * (1.0 + 1e-12));
                    assert!(st.eps_p >= before.eps_p);
                }
            }
            if model.has_plasticity() {
                assert!(yielded > 0, "{model:?} never yielded");
            }
        }
    }

    // ----- Validation ------------------------------------------------------------------------

    #[test]
    fn validation_errors_name_the_field() {
        let mut m = paper_steel();
        m.rho0 = 0.0;
        let err = m.validate().unwrap_err();
        assert_eq!(err.field, "rho0");
        assert!(err.to_string().starts_with("field `rho0`: "), "{err}");

        let mut m = paper_steel();
        m.rho0 = f64::NAN;
        assert_eq!(m.validate().unwrap_err().field, "rho0");

        let mut m = copper_taylor();
        m.strength = Strength::LinearHardening {
            shear_modulus: 40e9,
            yield_stress: 400e6,
            hardening_modulus: -1.0,
        };
        assert_eq!(m.validate().unwrap_err().field, "strength.hardening_modulus");

        let mut m = paper_steel();
        m.strength = Strength::PerfectPlastic {
            shear_modulus: 70e9,
            yield_stress: f64::INFINITY,
        };
        assert_eq!(m.validate().unwrap_err().field, "strength.yield_stress");

        let mut m = paper_steel();
        m.eos = Eos::Linear { bulk_modulus: -1.0 };
        assert_eq!(m.validate().unwrap_err().field, "eos.bulk_modulus");

        let mut m = steel_mie_gruneisen();
        m.eos = Eos::MieGruneisen {
            c0: 0.0,
            s: 1.49,
            gamma0: 1.93,
        };
        assert_eq!(m.validate().unwrap_err().field, "eos.c0");

        let mut m = paper_steel_elastic();
        m.strength = Strength::Elastic { shear_modulus: 0.0 };
        assert_eq!(m.validate().unwrap_err().field, "strength.shear_modulus");

        let jc_with = |f: &dyn Fn(&mut Strength)| {
            let mut s = jc_4340();
            f(&mut s);
            let m = Material {
                name: "jc".into(),
                rho0: 7830.0,
                eos: Eos::Linear { bulk_modulus: 160e9 },
                strength: s,
            };
            m.validate().unwrap_err()
        };
        let err = jc_with(&|s| {
            if let Strength::JohnsonCook { t_melt, .. } = s {
                *t_melt = 293.0;
            }
        });
        assert_eq!(err.field, "strength.t_melt");
        let err = jc_with(&|s| {
            if let Strength::JohnsonCook { heat_capacity, .. } = s {
                *heat_capacity = 0.0;
            }
        });
        assert_eq!(err.field, "strength.heat_capacity");
        let err = jc_with(&|s| {
            if let Strength::JohnsonCook { taylor_quinney, .. } = s {
                *taylor_quinney = 1.1;
            }
        });
        assert_eq!(err.field, "strength.taylor_quinney");
        assert!(err.to_string().contains("[0, 1]"));

        let mut m = paper_steel();
        m.name = " ".into();
        assert_eq!(m.validate().unwrap_err().field, "name");
    }

    #[test]
    fn young_poisson_conversion() {
        let (k, g) = from_young_poisson(200e9, 0.3).unwrap();
        assert!(rel(k, 200e9 / 1.2) < 1e-15);
        assert!(rel(g, 200e9 / 2.6) < 1e-15);
        assert_eq!(from_young_poisson(200e9, 0.5).unwrap_err().field, "poisson_ratio");
        assert_eq!(
            from_young_poisson(200e9, -1.0).unwrap_err().field,
            "poisson_ratio"
        );
        assert_eq!(from_young_poisson(0.0, 0.3).unwrap_err().field, "youngs_modulus");
        assert_eq!(
            from_young_poisson(f64::NAN, 0.3).unwrap_err().field,
            "youngs_modulus"
        );
        let k = bulk_from_young_shear(200e9, 70e9).unwrap();
        assert!(rel(k, 200e9 * 70e9 / (3.0 * 10e9)) < 1e-15);
        assert!(bulk_from_young_shear(210e9, 70e9).is_err());
        // Round trip: K from (E, G) equals K from (E, nu).
        let (k2, g2) = from_young_poisson(200e9, 200e9 / (2.0 * 70e9) - 1.0).unwrap();
        assert!(rel(k2, k) < 1e-12 && rel(g2, 70e9) < 1e-15);
    }

    // ----- Presets, sound speed, serde ----------------------------------------------------

    #[test]
    fn presets_are_valid_and_named() {
        for &name in preset_names() {
            let m = preset(name).unwrap_or_else(|| panic!("{name}"));
            assert_eq!(m.name, name);
            m.validate().unwrap_or_else(|e| panic!("{name}: {e}"));
            let c = m.longitudinal_sound_speed(m.rho0, 0.0);
            assert!(c.is_finite() && c > 1000.0, "{name}: {c}");
        }
        assert!(preset("unobtainium").is_none());

        let ps = paper_steel();
        assert!(rel(ps.eos.reference_bulk_modulus(ps.rho0), 466.666_666_666_666_7e9) < 1e-12);
        assert_eq!(ps.strength.shear_modulus(), 70e9);
        assert_eq!(
            paper_steel_printed_yield().strength,
            Strength::PerfectPlastic {
                shear_modulus: 70e9,
                yield_stress: 1.2e6
            }
        );
        assert!(!paper_steel_elastic().strength.has_plasticity());
        assert!(ps.strength.has_plasticity());
        let cu = copper_taylor();
        assert!(rel(cu.eos.reference_bulk_modulus(cu.rho0), 130e9) < 1e-12);
        assert!(rel(cu.strength.shear_modulus(), 117e9 / 2.7) < 1e-12);
        let mg = steel_mie_gruneisen();
        assert!(rel(mg.eos.reference_bulk_modulus(mg.rho0), 7900.0 * 4570.0 * 4570.0) < 1e-15);
    }

    #[test]
    fn longitudinal_sound_speed_formula() {
        let ps = paper_steel();
        let k = ps.eos.reference_bulk_modulus(ps.rho0);
        let expected = ((k + 4.0 / 3.0 * 70e9) / 7870.0).sqrt();
        assert!(rel(ps.longitudinal_sound_speed(7870.0, 0.0), expected) < 1e-15);
        // About 8.4 km/s for the paper's moduli.
        assert!((ps.longitudinal_sound_speed(7870.0, 0.0) - 8435.0).abs() < 5.0);
        let mut fluid = steel_mie_gruneisen();
        fluid.strength = Strength::None;
        assert!(rel(fluid.longitudinal_sound_speed(7900.0, 0.0), 4570.0) < 1e-15);
        let mg = steel_mie_gruneisen();
        let cl = ((7900.0 * 4570.0f64.powi(2) + 4.0 / 3.0 * 77e9) / 7900.0).sqrt();
        assert!(rel(mg.longitudinal_sound_speed(7900.0, 0.0), cl) < 1e-15);
    }

    #[test]
    fn serde_toml_round_trip_and_tags() {
        let text = r#"
name = "steel"
rho0 = 7900.0

[eos]
type = "mie-gruneisen"
c0 = 4570.0
s = 1.49
gamma0 = 1.93

[strength]
type = "perfect-plastic"
shear_modulus = 77e9
yield_stress = 0.34e9
"#;
        let m: Material = toml::from_str(text).unwrap();
        let mut expected = steel_mie_gruneisen();
        expected.name = "steel".into();
        assert_eq!(m, expected);

        let fluid: Material = toml::from_str(
            "name = \"w\"\nrho0 = 1000.0\n[eos]\ntype = \"linear\"\nbulk_modulus = 2.2e9\n[strength]\ntype = \"none\"\n",
        )
        .unwrap();
        assert_eq!(fluid.strength, Strength::None);

        // Typos are rejected.
        let typo = text.replace("yield_stress", "yeild_stress");
        assert!(toml::from_str::<Material>(&typo).is_err());

        for &name in preset_names() {
            let m = preset(name).unwrap();
            let s = toml::to_string(&m).unwrap();
            let back: Material = toml::from_str(&s).unwrap();
            assert_eq!(back, m, "{s}");
        }
        let jc = Material {
            name: "jc".into(),
            rho0: 7830.0,
            eos: Eos::Linear { bulk_modulus: 160e9 },
            strength: jc_4340(),
        };
        let s = toml::to_string(&jc).unwrap();
        assert!(s.contains("type = \"johnson-cook\""), "{s}");
        assert_eq!(toml::from_str::<Material>(&s).unwrap(), jc);
        let s = toml::to_string(&copper_taylor()).unwrap();
        assert!(s.contains("type = \"linear-hardening\""), "{s}");
    }
}
