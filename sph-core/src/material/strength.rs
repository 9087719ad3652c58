//! Strength models: [`Strength`] (none, elastic, perfect plasticity, linear hardening,
//! Johnson-Cook), the per-particle [`PlasticState`], the flow and yield stress, validation.
//! The deviatoric update is in `plastic_return`, the Johnson-Cook flow in `johnson_cook`.

use serde::{Deserialize, Serialize};

use super::{check_finite, check_non_negative, check_positive, MaterialError};

/// Default temperature (K) of a [`PlasticState`] for models that do not track temperature.
pub const DEFAULT_TEMPERATURE: f64 = 293.15;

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
