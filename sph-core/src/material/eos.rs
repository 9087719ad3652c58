//! Equations of state: [`Eos`] (linear, Mie-Grueneisen), the pressure, its derivatives and the
//! bulk sound speed.

use serde::{Deserialize, Serialize};

use super::{check_non_negative, check_positive, EosError, MaterialError};

/// Floor of the squared bulk sound speed, as a fraction of the squared reference value
/// (`K_ref / rho0`): [`Eos::bulk_sound_speed_sq`] never returns less than
/// `SOUND_SPEED_SQ_FLOOR_FRACTION * K_ref / rho0`, i.e. the bulk sound speed never drops below
/// 10 % of its reference value. The isentropic derivative can become small or negative in
/// strong expansion (tension with `p / rho^2 dp/de < 0`); the floor keeps the time step and the
/// artificial viscosity well defined there.
pub const SOUND_SPEED_SQ_FLOOR_FRACTION: f64 = 0.01;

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
