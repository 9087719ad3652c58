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

mod eos;
mod johnson_cook;
mod plastic_return;
mod presets;
mod strength;

pub use eos::{Eos, SOUND_SPEED_SQ_FLOOR_FRACTION};
pub use plastic_return::{deviatoric_part, elastic_deviatoric_update, von_mises_stress};
pub use presets::{
    aluminium_howell_ball, copper_taylor, paper_steel, paper_steel_elastic, paper_steel_printed_yield,
    preset, preset_names, steel_howell_ball, steel_mie_gruneisen,
};
pub use strength::{PlasticState, PlasticUpdate, Strength, DEFAULT_TEMPERATURE};

use serde::{Deserialize, Serialize};
use thiserror::Error;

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

#[cfg(test)]
mod tests;
