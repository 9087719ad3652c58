//! Exact solution of the symmetric one-dimensional elastic-plastic plate impact
//! (uniaxial strain), the reference for the plate-impact verification checks.
//!
//! # Setting
//!
//! Two identical plates collide with relative speed `V`. In the centre-of-mass frame each
//! moves toward the interface at `V/2` and the interface is at rest, so each plate is a
//! half-space of material at rest (in its own frame) driven by a piston with particle-velocity
//! jump `u_p = V/2`. The solution is self-similar in `xi = x/t` (`x` the distance from the
//! interface) and consists of constant states separated by shocks.
//!
//! # Constitutive model
//!
//! * Compression variable `eta = 1 - rho0/rho` (so `v0 - v = eta/rho0` exactly, `mu =
//!   rho/rho0 - 1 = eta/(1 - eta)`); every jump is computed in `eta` to avoid cancellation.
//! * EOS, affine in the specific internal energy `e`: `p = p_c(rho) + b e` with
//!   `Linear`: `p_c = K mu`, `b = 0`; `MieGruneisen`: `p_c = rho0 c0^2 mu [1 + (1 - Gamma0/2)
//!   mu] / [1 - (s - 1) mu]^2` (compression), `rho0 c0^2 mu` (expansion), `b = Gamma0 rho0`.
//! * Hypoelastic deviator in uniaxial strain: `ds_xx/dt = (4/3) G eps_dot_xx`, `eps_dot_xx =
//!   -(drho/dt)/rho`, hence on the elastic path `s_xx = -(4/3) G ln(rho/rho0)` (a function of
//!   the density alone), `s_yy = s_zz = -s_xx/2`, von Mises `sqrt(3/2 s:s) = (3/2)|s_xx|`.
//!   Yield (perfect plasticity, constant `Y`) at `|s_xx| = 2Y/3`, i.e. `ln(rho_HEL/rho0) =
//!   Y/(2G)`; beyond it, under monotone compression, `s_xx = -2Y/3`. So on every state reached
//!   here `s_xx(rho) = -(4/3) G min(ln(rho/rho0), Y/(2G))` and the longitudinal stress
//!   (positive in compression) is `P_x = p(rho, e) - s_xx(rho)`.
//! * `e` is the *total* specific internal energy (elastic shear energy + plastic work + EOS
//!   energy), as in a hydrocode whose energy equation is `de/dt = sigma : eps_dot / rho`.
//!
//! # Jump conditions and Hugoniot
//!
//! Across a shock of lab speed `U` (lab = frame of the undisturbed plate) from state `a` (ahead)
//! to `b` (behind): `rho_a (U - u_a) = rho_b (U - u_b) = j`, `P_b - P_a = j (u_b - u_a)`,
//! `e_b - e_a = (P_a + P_b)/2 (v_a - v_b)`. Hence `j^2 = (P_b - P_a)/(v_a - v_b)` and
//! `(u_b - u_a)^2 = (P_b - P_a)(v_a - v_b)`. Because `p` is affine in `e`, the energy jump
//! gives the Hugoniot in closed form for a given `rho_b` (`dv = v_a - v_b`):
//! `P_b = [p_c(rho_b) - s_xx(rho_b) + b (e_a + P_a dv/2)] / (1 - b dv/2)`. The density behind
//! a shock with prescribed `u_b` is the root of `g = (P_b - P_a) dv - (u_b - u_a)^2`, found by
//! bracketing (bisection-safeguarded Illinois secant, relative tolerance `1e-13` on the
//! compression jump) on `[eta_a, eta_lim)`: `g(eta_a) < 0` and `g -> +inf` at `eta_lim =
//! min(1, 1/s, eta_a + 2/Gamma0)` (infinite density, the Mie-Grueneisen pole, the energy
//! denominator). `u_b` and `U` are then evaluated from the jump conditions themselves, so those
//! hold to round-off and `u_b` matches `V/2` to the root tolerance.
//!
//! # Wave structure
//!
//! The HEL state is the elastic Hugoniot from rest at `eta_HEL = 1 - exp(-Y/(2G))` (closed
//! form, no root). If `V/2 <= u_HEL` (or `Y = inf`): a single elastic shock. Otherwise an
//! elastic precursor (rest -> HEL) followed by a plastic shock from the HEL state to `u = V/2`,
//! whose jump conditions are written in the frame of the moving, pre-compressed HEL state. If
//! that plastic shock would be at least as fast as the precursor, the two-wave structure is
//! impossible: a single *overdriven* shock from rest to the plastic final state. A wave of lab
//! speed `U` sits at `xi = U - V/2` from the interface. As `V -> 0` the precursor speed tends
//! to `c_L = sqrt((K0 + 4G/3)/rho0)`, `K0 = K` or `rho0 c0^2`.
//!
//! [`derivation_markdown`] returns the same derivation, with the assumptions, as Markdown for
//! reports.

use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Relative tolerance of the Hugoniot root (on the compression jump across the wave).
const ROOT_RTOL: f64 = 1e-13;
/// Iteration cap of the bracketing root finder (worst case ~ 2 log2(1/ROOT_RTOL) = 90).
const ROOT_MAX_ITER: usize = 400;

/// Equation of state of the exact solution (same forms as the solver's).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum ExactEos {
    /// `p = K (rho/rho0 - 1)`, no energy dependence.
    Linear {
        /// Bulk modulus `K` (Pa).
        k: f64,
    },
    /// Mie-Grueneisen with linear `U_s = c0 + s u_p` reference Hugoniot and `Gamma rho =
    /// Gamma0 rho0`.
    MieGruneisen {
        /// Bulk sound speed at rest (m/s).
        c0: f64,
        /// Slope of the shock-velocity / particle-velocity relation.
        s: f64,
        /// Grueneisen parameter at the reference density.
        gamma0: f64,
    },
}

impl ExactEos {
    /// Pressure `p(rho, e)` with `e` the specific internal energy (J/kg).
    pub fn pressure(&self, rho0: f64, rho: f64, e: f64) -> f64 {
        self.cold_pressure(rho0, rho / rho0 - 1.0) + self.energy_coefficient(rho0) * e
    }

    /// Bulk modulus at the reference state (`K` or `rho0 c0^2`).
    pub fn bulk_modulus_at_rest(&self, rho0: f64) -> f64 {
        match *self {
            ExactEos::Linear { k } => k,
            ExactEos::MieGruneisen { c0, .. } => rho0 * c0 * c0,
        }
    }

    /// The energy-independent part of the pressure as a function of `mu = rho/rho0 - 1`.
    fn cold_pressure(&self, rho0: f64, mu: f64) -> f64 {
        match *self {
            ExactEos::Linear { k } => k * mu,
            ExactEos::MieGruneisen { c0, s, gamma0 } => {
                let k0 = rho0 * c0 * c0;
                if mu > 0.0 {
                    let den = 1.0 - (s - 1.0) * mu;
                    k0 * mu * (1.0 + (1.0 - 0.5 * gamma0) * mu) / (den * den)
                } else {
                    k0 * mu
                }
            }
        }
    }

    /// `dp/de` at fixed density (`Gamma0 rho0`, or 0).
    fn energy_coefficient(&self, rho0: f64) -> f64 {
        match *self {
            ExactEos::Linear { .. } => 0.0,
            ExactEos::MieGruneisen { gamma0, .. } => gamma0 * rho0,
        }
    }

    /// Compression `eta = 1 - rho0/rho` where the cold pressure diverges.
    fn pole_compression(&self) -> f64 {
        match *self {
            ExactEos::Linear { .. } => 1.0,
            ExactEos::MieGruneisen { s, .. } => {
                if s > 1.0 {
                    1.0 / s
                } else {
                    1.0
                }
            }
        }
    }
}

/// A plate material for the exact solution.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PlateMaterial {
    /// Reference (initial) density (kg/m^3).
    pub rho0: f64,
    /// Equation of state.
    pub eos: ExactEos,
    /// Shear modulus `G` (Pa), constant.
    pub shear_modulus: f64,
    /// Von Mises yield stress `Y` (Pa), perfect plasticity; `f64::INFINITY` for purely
    /// elastic material.
    pub yield_stress: f64,
}

impl PlateMaterial {
    /// The paper's stainless steel: `rho0 = 7870`, linear EOS with `K = E G / (3 (3G - E))`
    /// from `E = 200 GPa`, `G = 70 GPa` (`K = 466.67 GPa`), yield 1.2 GPa (METHOD.md §8.6).
    pub fn paper_steel() -> Self {
        let (e, g) = (200e9, 70e9);
        PlateMaterial {
            rho0: 7870.0,
            eos: ExactEos::Linear {
                k: e * g / (3.0 * (3.0 * g - e)),
            },
            shear_modulus: g,
            yield_stress: 1.2e9,
        }
    }

    /// Mie-Grueneisen stainless steel (Steinberg 1996): `rho0 = 7900`, `c0 = 4570`, `s = 1.49`,
    /// `Gamma0 = 1.93`, `G = 77 GPa`, with a constant yield stress `Y` chosen by the caller
    /// (the exact solution has perfect plasticity, not Steinberg-Guinan hardening).
    pub fn mie_gruneisen_steel(yield_stress: f64) -> Self {
        PlateMaterial {
            rho0: 7900.0,
            eos: ExactEos::MieGruneisen {
                c0: 4570.0,
                s: 1.49,
                gamma0: 1.93,
            },
            shear_modulus: 77e9,
            yield_stress,
        }
    }

    /// Longitudinal (uniaxial-strain) sound speed at rest, `sqrt((K0 + 4G/3)/rho0)`.
    pub fn longitudinal_sound_speed(&self) -> f64 {
        ((self.eos.bulk_modulus_at_rest(self.rho0) + 4.0 / 3.0 * self.shear_modulus) / self.rho0).sqrt()
    }

    /// Bulk sound speed at rest, `sqrt(K0/rho0)`.
    pub fn bulk_sound_speed(&self) -> f64 {
        (self.eos.bulk_modulus_at_rest(self.rho0) / self.rho0).sqrt()
    }

    /// Logarithmic compression at the Hugoniot elastic limit, `ln(rho_HEL/rho0) = Y/(2G)`
    /// (infinite if the material never yields).
    pub fn hel_log_compression(&self) -> f64 {
        if self.shear_modulus == 0.0 || self.yield_stress == f64::INFINITY {
            f64::INFINITY
        } else {
            self.yield_stress / (2.0 * self.shear_modulus)
        }
    }

    /// Deviatoric stress `s_xx` (negative in compression) on the monotone uniaxial compression
    /// path from rest, at density `rho >= rho0`.
    pub fn deviatoric_stress(&self, rho: f64) -> f64 {
        self.deviatoric_stress_eta(1.0 - self.rho0 / rho)
    }

    fn deviatoric_stress_eta(&self, eta: f64) -> f64 {
        let log_compression = -(-eta).ln_1p();
        if log_compression >= self.hel_log_compression() {
            -2.0 / 3.0 * self.yield_stress
        } else {
            -4.0 / 3.0 * self.shear_modulus * log_compression
        }
    }

    fn validate(&self) -> Result<(), ExactError> {
        let bad = |what: &str| Err(ExactError::InvalidMaterial(what.to_string()));
        if !(self.rho0.is_finite() && self.rho0 > 0.0) {
            return bad("rho0 must be finite and positive");
        }
        if !(self.shear_modulus.is_finite() && self.shear_modulus >= 0.0) {
            return bad("shear modulus must be finite and non-negative");
        }
        if self.yield_stress.is_nan() || self.yield_stress < 0.0 {
            return bad("yield stress must be non-negative (or +inf)");
        }
        match self.eos {
            ExactEos::Linear { k } => {
                if !(k.is_finite() && k > 0.0) {
                    return bad("linear EOS: K must be finite and positive");
                }
            }
            ExactEos::MieGruneisen { c0, s, gamma0 } => {
                if !(c0.is_finite() && c0 > 0.0) {
                    return bad("Mie-Grueneisen: c0 must be finite and positive");
                }
                if !(s.is_finite() && s >= 0.0) {
                    return bad("Mie-Grueneisen: s must be finite and non-negative");
                }
                if !(gamma0.is_finite() && gamma0 >= 0.0) {
                    return bad("Mie-Grueneisen: Gamma0 must be finite and non-negative");
                }
            }
        }
        Ok(())
    }
}

/// Errors of the exact solver.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ExactError {
    /// A material parameter is out of range.
    #[error("invalid plate material: {0}")]
    InvalidMaterial(String),
    /// The impact speed is negative or not finite.
    #[error("invalid impact speed {0} m/s (must be finite and >= 0)")]
    InvalidImpactSpeed(f64),
    /// No compression below the EOS limit reaches the required particle velocity.
    #[error("no Hugoniot state reaches particle velocity {target} m/s ({wave})")]
    NoBracket {
        /// Which wave was being solved.
        wave: &'static str,
        /// The particle velocity behind the wave that was required.
        target: f64,
    },
    /// The root finder did not converge.
    #[error("Hugoniot root did not converge for {wave} (bracket [{lo}, {hi}] in compression)")]
    NoConvergence {
        /// Which wave was being solved.
        wave: &'static str,
        /// Final bracket, lower end (compression jump).
        lo: f64,
        /// Final bracket, upper end (compression jump).
        hi: f64,
    },
}

/// A uniform state of the exact solution.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct State {
    /// Density (kg/m^3).
    pub density: f64,
    /// Compression `eta = 1 - rho0/rho` (use it for accurate specific-volume jumps:
    /// `v_a - v_b = (eta_b - eta_a)/rho0`).
    pub compression: f64,
    /// Particle velocity in the frame of the undisturbed plate, positive in the direction of
    /// wave propagation (away from the interface, into the plate): the magnitude of the jump
    /// from rest, `V/2` in the final state. In the centre-of-mass frame the material moves
    /// toward the interface at `V/2 - particle_velocity`.
    pub particle_velocity: f64,
    /// Longitudinal stress `P_x = -sigma_xx = p - s_xx` (Pa, positive in compression).
    pub longitudinal_stress: f64,
    /// Pressure `p` (Pa).
    pub pressure: f64,
    /// Deviatoric stress `s_xx` (Pa, negative in compression).
    pub deviatoric_stress_xx: f64,
    /// Specific internal energy (J/kg), zero at rest.
    pub internal_energy: f64,
}

impl State {
    fn rest(rho0: f64) -> Self {
        State {
            density: rho0,
            compression: 0.0,
            particle_velocity: 0.0,
            longitudinal_stress: 0.0,
            pressure: 0.0,
            deviatoric_stress_xx: 0.0,
            internal_energy: 0.0,
        }
    }
}

/// What a wave of the solution is.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum WaveKind {
    /// Elastic shock from rest to the HEL state (leading wave of the two-wave structure).
    ElasticPrecursor,
    /// Plastic shock from the HEL state to the final state.
    PlasticShock,
    /// Single elastic shock from rest to a final state below the HEL.
    ElasticShock,
    /// Single shock from rest to a plastic final state (plastic shock would outrun the
    /// precursor).
    OverdrivenShock,
}

/// Which wave structure the impact produces.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Regime {
    /// `V/2` at or below the HEL particle velocity: one elastic shock.
    Elastic,
    /// Elastic precursor followed by a slower plastic shock.
    TwoWave,
    /// One shock from rest straight to the plastic state.
    Overdriven,
}

/// One shock of the solution.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Wave {
    /// What the wave is.
    pub kind: WaveKind,
    /// Lab-frame speed (frame of the undisturbed plate, material at rest ahead of the leading
    /// wave) (m/s).
    pub speed: f64,
    /// Speed relative to the impact interface, `speed - V/2`: the wave is at `x = xi t`.
    pub xi: f64,
    /// State ahead of the wave.
    pub ahead: State,
    /// State behind the wave.
    pub behind: State,
}

/// The exact solution of one symmetric impact.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlateImpactSolution {
    /// The material of both plates.
    pub material: PlateMaterial,
    /// Relative impact speed `V` (m/s).
    pub impact_speed: f64,
    /// Particle-velocity jump from rest to the final state, `V/2`.
    pub piston_velocity: f64,
    /// Wave structure.
    pub regime: Regime,
    /// Waves, leading (fastest) first.
    pub waves: Vec<Wave>,
    /// The material's HEL state (elastic Hugoniot from rest at the yield density), whether
    /// or not this impact reaches it; `None` if the material never yields.
    pub hel: Option<State>,
    /// Lab speed of an elastic shock from rest to the HEL state; `None` with `hel`.
    pub hel_shock_speed: Option<f64>,
    /// `sqrt((K0 + 4G/3)/rho0)`.
    pub longitudinal_sound_speed: f64,
    /// `sqrt(K0/rho0)`.
    pub bulk_sound_speed: f64,
}

impl PlateImpactSolution {
    /// State at similarity coordinate `xi = x/t`, `x` the distance from the impact interface.
    /// The solution is symmetric about the interface, so a negative `xi` (the other plate)
    /// returns the state at `|xi|`. Ahead of the leading wave (`xi >= its xi`) the rest state;
    /// a point exactly on a wave gets the state ahead of it.
    pub fn sample(&self, xi: f64) -> State {
        let xi = xi.abs();
        let mut state = State::rest(self.material.rho0);
        for wave in &self.waves {
            if xi < wave.xi {
                state = wave.behind;
            } else {
                break;
            }
        }
        state
    }

    /// The state behind the slowest wave (next to the interface).
    pub fn final_state(&self) -> &State {
        &self.waves[self.waves.len() - 1].behind
    }

    /// The fastest wave.
    pub fn leading_wave(&self) -> &Wave {
        &self.waves[0]
    }

    /// The plastic shock of the two-wave structure, if any.
    pub fn plastic_wave(&self) -> Option<&Wave> {
        self.waves.iter().find(|w| w.kind == WaveKind::PlasticShock)
    }

    /// True for the single overdriven shock.
    pub fn is_overdriven(&self) -> bool {
        self.regime == Regime::Overdriven
    }

    /// True for the single elastic shock.
    pub fn is_elastic(&self) -> bool {
        self.regime == Regime::Elastic
    }

    /// Speed toward the interface of the material in `state`, in the centre-of-mass frame
    /// (`V/2` at rest ahead of the waves, 0 in the final state).
    pub fn speed_toward_interface(&self, state: &State) -> f64 {
        self.piston_velocity - state.particle_velocity
    }
}

/// Internal state, keyed by the compression `eta`.
#[derive(Debug, Clone, Copy)]
struct Pt {
    eta: f64,
    u: f64,
    px: f64,
    p: f64,
    sxx: f64,
    e: f64,
}

impl Pt {
    const REST: Pt = Pt {
        eta: 0.0,
        u: 0.0,
        px: 0.0,
        p: 0.0,
        sxx: 0.0,
        e: 0.0,
    };

    fn to_state(self, rho0: f64) -> State {
        State {
            density: rho0 / (1.0 - self.eta),
            compression: self.eta,
            particle_velocity: self.u,
            longitudinal_stress: self.px,
            pressure: self.p,
            deviatoric_stress_xx: self.sxx,
            internal_energy: self.e,
        }
    }
}

/// Largest compression jump from `ahead` for which the Hugoniot is defined: the EOS pole and
/// the energy denominator `1 - b dv/2 > 0`.
fn jump_limit(mat: &PlateMaterial, ahead: &Pt) -> f64 {
    let mut lim = mat.eos.pole_compression() - ahead.eta;
    if let ExactEos::MieGruneisen { gamma0, .. } = mat.eos {
        if gamma0 > 0.0 {
            lim = lim.min(2.0 / gamma0);
        }
    }
    lim
}

/// Hugoniot state from `ahead` at compression `ahead.eta + dx` (`u` not yet set). `None` where
/// the Hugoniot is undefined (beyond a pole) or not finite.
fn hugoniot(mat: &PlateMaterial, ahead: &Pt, dx: f64) -> Option<Pt> {
    let rho0 = mat.rho0;
    let eta = ahead.eta + dx;
    if eta >= 1.0 {
        return None;
    }
    let dv = dx / rho0;
    let b = mat.eos.energy_coefficient(rho0);
    let den = 1.0 - 0.5 * b * dv;
    if den <= 0.0 {
        return None;
    }
    let mu = eta / (1.0 - eta);
    if let ExactEos::MieGruneisen { s, .. } = mat.eos {
        if mu > 0.0 && 1.0 - (s - 1.0) * mu <= 0.0 {
            return None;
        }
    }
    let pc = mat.eos.cold_pressure(rho0, mu);
    let sxx = mat.deviatoric_stress_eta(eta);
    let px = (pc - sxx + b * (ahead.e + 0.5 * ahead.px * dv)) / den;
    let e = ahead.e + 0.5 * (ahead.px + px) * dv;
    let p = px + sxx;
    if !(px.is_finite() && e.is_finite()) {
        return None;
    }
    Some(Pt {
        eta,
        u: f64::NAN,
        px,
        p,
        sxx,
        e,
    })
}

/// Complete a Hugoniot state behind a shock from `ahead` with the jump conditions: returns the
/// state with its particle velocity, and the lab speed of the shock.
fn close_shock(mat: &PlateMaterial, ahead: &Pt, mut behind: Pt) -> (Pt, f64) {
    let dv = (behind.eta - ahead.eta) / mat.rho0;
    let dp = behind.px - ahead.px;
    let rho_a = mat.rho0 / (1.0 - ahead.eta);
    let j = (dp / dv).sqrt();
    behind.u = ahead.u + (dp * dv).sqrt();
    (behind, ahead.u + j / rho_a)
}

/// Bracketing root finder: Illinois-modified regula falsi (secant on the bracket) with a
/// forced bisection whenever a step fails to halve the bracket. Requires `f(lo) < 0 < f(hi)`
/// (`f(hi)` may be `+inf`). Stops when the bracket is below `rtol` relative to its upper end.
fn find_root(
    f: impl Fn(f64) -> f64,
    mut lo: f64,
    mut hi: f64,
    rtol: f64,
    wave: &'static str,
) -> Result<f64, ExactError> {
    let mut flo = f(lo);
    let mut fhi = f(hi);
    if flo == 0.0 {
        return Ok(lo);
    }
    if fhi == 0.0 {
        return Ok(hi);
    }
    let mut force_bisect = false;
    // Which end was kept in the previous step (-1 lo, +1 hi), for the Illinois rule.
    let mut kept = 0i32;
    for _ in 0..ROOT_MAX_ITER {
        let width = hi - lo;
        if width <= rtol * hi.abs().max(lo.abs()) {
            return Ok(if flo.abs() < fhi.abs() { lo } else { hi });
        }
        let mut x = if force_bisect || !fhi.is_finite() {
            f64::NAN
        } else {
            hi - fhi * (hi - lo) / (fhi - flo)
        };
        if !(x.is_finite() && x > lo && x < hi) {
            x = 0.5 * (lo + hi);
            if !(x > lo && x < hi) {
                // No float strictly inside: the bracket is as small as it gets.
                return Ok(if flo.abs() < fhi.abs() { lo } else { hi });
            }
        }
        let fx = f(x);
        if fx == 0.0 {
            return Ok(x);
        }
        if fx.is_nan() {
            return Err(ExactError::NoConvergence { wave, lo, hi });
        }
        if fx < 0.0 {
            lo = x;
            flo = fx;
            if kept == 1 {
                fhi *= 0.5;
            }
            kept = 1;
        } else {
            hi = x;
            fhi = fx;
            if kept == -1 {
                flo *= 0.5;
            }
            kept = -1;
        }
        force_bisect = hi - lo > 0.5 * width;
    }
    Err(ExactError::NoConvergence { wave, lo, hi })
}

/// Shock from `ahead` to the Hugoniot state with particle velocity `u_target`, the compression
/// jump searched in `[dx_lo, dx_hi]` (`dx_hi = None`: up to the Hugoniot limit).
fn shock_to_velocity(
    mat: &PlateMaterial,
    ahead: &Pt,
    u_target: f64,
    dx_lo: f64,
    dx_hi: Option<f64>,
    wave: &'static str,
) -> Result<(Pt, f64), ExactError> {
    let du2 = (u_target - ahead.u).powi(2);
    let g = |dx: f64| -> f64 {
        if dx == 0.0 {
            return -du2;
        }
        match hugoniot(mat, ahead, dx) {
            Some(b) => (b.px - ahead.px) * (dx / mat.rho0) - du2,
            None => f64::INFINITY,
        }
    };
    let hi = match dx_hi {
        Some(h) => h,
        None => {
            // Approach the limit geometrically until the residual turns positive.
            let lim = jump_limit(mat, ahead);
            let mut found = None;
            let mut frac = 0.5;
            for _ in 0..200 {
                let h = dx_lo + (lim - dx_lo) * (1.0 - frac);
                if h <= dx_lo {
                    break;
                }
                let gh = g(h);
                if gh > 0.0 && gh.is_finite() {
                    found = Some(h);
                    break;
                }
                frac *= 0.5;
            }
            found.ok_or(ExactError::NoBracket {
                wave,
                target: u_target,
            })?
        }
    };
    if g(dx_lo) > 0.0 || g(hi) < 0.0 {
        return Err(ExactError::NoBracket {
            wave,
            target: u_target,
        });
    }
    let dx = find_root(g, dx_lo, hi, ROOT_RTOL, wave)?;
    let behind = hugoniot(mat, ahead, dx).ok_or(ExactError::NoBracket {
        wave,
        target: u_target,
    })?;
    Ok(close_shock(mat, ahead, behind))
}

fn make_wave(kind: WaveKind, speed: f64, up: f64, ahead: &Pt, behind: &Pt, rho0: f64) -> Wave {
    Wave {
        kind,
        speed,
        xi: speed - up,
        ahead: ahead.to_state(rho0),
        behind: behind.to_state(rho0),
    }
}

/// Solve the symmetric impact of two plates of `mat` with relative speed `impact_speed` (m/s).
///
/// See the module documentation for the method; [`PlateImpactSolution::regime`] tells which
/// wave structure was found.
pub fn solve_symmetric_impact(
    mat: &PlateMaterial,
    impact_speed: f64,
) -> Result<PlateImpactSolution, ExactError> {
    mat.validate()?;
    if !(impact_speed.is_finite() && impact_speed >= 0.0) {
        return Err(ExactError::InvalidImpactSpeed(impact_speed));
    }
    let rho0 = mat.rho0;
    let up = 0.5 * impact_speed;
    let c_l = mat.longitudinal_sound_speed();
    let rest = Pt::REST;

    // The HEL state: elastic Hugoniot from rest at the yield compression (closed form).
    let lam = mat.hel_log_compression();
    let hel: Option<(Pt, f64)> = if lam.is_finite() {
        let eta_hel = -(-lam).exp_m1();
        if eta_hel == 0.0 {
            // Y = 0: zero-amplitude precursor at the acoustic speed.
            Some((rest, c_l))
        } else if eta_hel < jump_limit(mat, &rest) {
            hugoniot(mat, &rest, eta_hel).map(|b| close_shock(mat, &rest, b))
        } else {
            None
        }
    } else {
        None
    };

    let mut solution = PlateImpactSolution {
        material: *mat,
        impact_speed,
        piston_velocity: up,
        regime: Regime::Elastic,
        waves: Vec::new(),
        hel: hel.map(|(h, _)| h.to_state(rho0)),
        hel_shock_speed: hel.map(|(_, u)| u),
        longitudinal_sound_speed: c_l,
        bulk_sound_speed: mat.bulk_sound_speed(),
    };

    let elastic = match hel {
        None => true,
        Some((h, _)) => up <= h.u,
    };
    if elastic {
        let (behind, speed) = if up == 0.0 {
            (rest, c_l)
        } else {
            let dx_hi = hel.map(|(h, _)| h.eta);
            shock_to_velocity(mat, &rest, up, 0.0, dx_hi, "elastic shock")?
        };
        solution.regime = Regime::Elastic;
        solution
            .waves
            .push(make_wave(WaveKind::ElasticShock, speed, up, &rest, &behind, rho0));
        return Ok(solution);
    }

    let (h, u_hel_shock) = hel.expect("plastic regime has an HEL");
    let (fin, u_plastic) = shock_to_velocity(mat, &h, up, 0.0, None, "plastic shock")?;
    if u_plastic < u_hel_shock {
        solution.regime = Regime::TwoWave;
        solution.waves.push(make_wave(
            WaveKind::ElasticPrecursor,
            u_hel_shock,
            up,
            &rest,
            &h,
            rho0,
        ));
        solution
            .waves
            .push(make_wave(WaveKind::PlasticShock, u_plastic, up, &h, &fin, rho0));
    } else {
        let (fin, speed) = shock_to_velocity(mat, &rest, up, h.eta, None, "overdriven shock")?;
        solution.regime = Regime::Overdriven;
        solution
            .waves
            .push(make_wave(WaveKind::OverdrivenShock, speed, up, &rest, &fin, rho0));
    }
    Ok(solution)
}

const DERIVATION_MD: &str = r#"## Exact solution: symmetric elastic-plastic plate impact in uniaxial strain

**Setting.** Two identical plates collide with relative speed `V`. In the centre-of-mass frame
each moves toward the interface at `V/2` and the interface stays at rest, so each plate is a
half-space of material initially at rest (in its own frame) driven by a piston whose
particle-velocity jump is `u_p = V/2`. Until release waves from a free rear surface or a lateral
edge arrive, the motion is one-dimensional in uniaxial strain (`eps_yy = eps_zz = 0`) and
self-similar in `xi = x/t` (`x` the distance from the interface): constant states separated by
shocks. Below, wave speeds `U` are lab-frame speeds (frame of the undisturbed plate) and `u` the
particle velocity in that frame, positive in the direction of propagation; a wave sits at
`x = (U - V/2) t` from the interface.

**Material.**

- Compression variable `eta = 1 - rho0/rho`, so `v0 - v = eta/rho0` exactly and
  `mu = rho/rho0 - 1 = eta/(1 - eta)`; all jumps are evaluated in `eta` (no cancellation for
  weak waves).
- EOS affine in the specific internal energy `e`: `p = p_c(rho) + b e`.
  Linear: `p_c = K mu`, `b = 0`. Mie-Grueneisen: `p_c = rho0 c0^2 mu [1 + (1 - Gamma0/2) mu] /
  [1 - (s - 1) mu]^2` for `mu > 0` (`rho0 c0^2 mu` in expansion), `b = Gamma0 rho0`. (This form
  is built so that its Hugoniot from rest without strength is exactly `U_s = c0 + s u_p`.)
- Strength: hypoelastic deviatoric stress with constant shear modulus `G`. In uniaxial strain
  the deviatoric strain rate is `(2/3) eps_dot_xx` with `eps_dot_xx = -(drho/dt)/rho`, so
  `ds_xx/dt = (4/3) G eps_dot_xx`, `s_yy = s_zz = -s_xx/2`, and the elastic path from rest is
  `s_xx = -(4/3) G ln(rho/rho0)` (logarithmic strain; the Jaumann rotation vanishes in uniaxial
  strain). The von Mises measure is `sqrt(3/2 s:s) = (3/2)|s_xx|`, so yield (`= Y`) is reached
  at `|s_xx| = 2Y/3`, i.e. at the *Hugoniot elastic limit* `ln(rho_HEL/rho0) = Y/(2G)`.
  Perfect plasticity (no hardening, no rate or thermal softening): under continued monotone
  compression `s_xx = -2Y/3`. On every state of the solution, therefore,
  `s_xx(rho) = -(4/3) G min(ln(rho/rho0), Y/(2G))` is a function of the density alone, and the
  longitudinal stress, positive in compression, is `P_x = -sigma_xx = p(rho, e) - s_xx(rho)`.
- `e` is the total specific internal energy (EOS energy + elastic shear energy + plastic work),
  the quantity a hydrocode advances with `de/dt = sigma : eps_dot / rho`; it is what enters the
  Mie-Grueneisen pressure.

**Jump conditions.** Across a shock of lab speed `U` from state `a` (ahead) to `b` (behind),
with `v = 1/rho`:

- mass: `rho_a (U - u_a) = rho_b (U - u_b) = j`,
- momentum: `P_b - P_a = j (u_b - u_a)`,
- energy: `e_b - e_a = (P_a + P_b)/2 (v_a - v_b)`,

written in the frame of the state ahead (for the plastic shock: the moving, pre-compressed HEL
state). Eliminating `U`: `j^2 = (P_b - P_a)/(v_a - v_b)` (Rayleigh line) and
`(u_b - u_a)^2 = (P_b - P_a)(v_a - v_b)`. The total longitudinal stress, not the pressure,
enters all three.

**Hugoniot.** Because `p` is affine in `e`, substituting the energy jump into
`P_b = p_c(rho_b) + b e_b - s_xx(rho_b)` gives the Hugoniot from state `a` in closed form, with
`dv = v_a - v_b = (eta_b - eta_a)/rho0`:

`P_b = [p_c(rho_b) - s_xx(rho_b) + b (e_a + P_a dv/2)] / (1 - b dv/2)`,
`e_b = e_a + (P_a + P_b) dv/2`.

The energy is thus part of every state (no linearisation). The state behind a shock with a
prescribed particle velocity `u_b` is the root in `eta_b` of
`g(eta_b) = (P_b - P_a) dv - (u_b - u_a)^2`. It is bracketed on `[eta_a, eta_lim)`:
`g(eta_a) = -(u_b - u_a)^2 < 0`, and `g -> +inf` as `eta_b -> eta_lim = min(1, 1/s,
eta_a + 2/Gamma0)` (infinite density, the Mie-Grueneisen pole `1 - (s-1) mu = 0`, the energy
denominator `1 - b dv/2 = 0`). The root finder is a bisection-safeguarded secant (Illinois
regula falsi; a bisection whenever a step fails to halve the bracket), converged to `1e-13`
relative in the compression jump `eta_b - eta_a`. `u_b` and `U` are then evaluated from the jump
conditions (`u_b = u_a + sqrt((P_b - P_a) dv)`, `U = u_a + j/rho_a`), so mass, momentum and
energy hold to round-off and `u_b` reproduces `V/2` to the root tolerance. Both Hugoniot
branches are convex in `v` (`p_c` convex, `-ln(v/v0)` convex, plus a constant after yield), so
every compressive wave is a shock; no ramp (centred compression fan) appears.

**Wave structure.**

1. HEL state: the elastic Hugoniot from rest at `eta_HEL = 1 - exp(-Y/(2G))` (closed form, no
   root), giving `P_HEL`, `e_HEL`, `u_HEL` and the precursor speed `U_HEL`. For the linear EOS
   `P_HEL = K (exp(Y/(2G)) - 1) + 2Y/3`, close to the small-strain `(K + 4G/3) Y/(2G)`.
2. Elastic regime, `V/2 <= u_HEL` (always if `Y = inf`): a single elastic shock from rest,
   root in `[0, eta_HEL]`. As `V -> 0` its speed tends to
   `c_L = sqrt((K0 + 4G/3)/rho0)`, `K0 = K` (linear) or `rho0 c0^2` (Mie-Grueneisen).
3. Two-wave regime, `V/2 > u_HEL`: the elastic precursor (rest -> HEL) followed by a plastic
   shock from the HEL state to `u = V/2`, jump conditions written relative to the HEL state
   (`j = rho_HEL (U_2 - u_HEL)`), root in `[eta_HEL, eta_lim)`.
4. Overdriven regime: if that plastic shock would be at least as fast as the precursor
   (`U_2 >= U_HEL`), the two-wave structure is impossible; a single shock runs from rest
   directly to the plastic final state (`s_xx = -2Y/3`), root in `[eta_HEL, eta_lim)` on the
   Hugoniot from rest. At the threshold `U_2 = U_HEL` the final state lies on the Rayleigh line
   through the HEL, so the two descriptions coincide and the final state is continuous in `V`.

**Assumptions and limits.** Half-spaces (valid until rear-surface or edge releases arrive);
shocks as discontinuities (a numerical solution smears them over a few smoothing lengths and
may show ringing); constant `G` and `Y` (no pressure hardening as in Steinberg-Guinan, no
thermal softening, no rate dependence, no Bauschinger effect); the constitutive relation holds
at the end states of each shock (the deviator is a function of density on the monotone
compression path, so the path through the shock does not matter for `s_xx`, while the energy
is fixed by the Rankine-Hugoniot condition, not by the isentrope); the Mie-Grueneisen
compression branch applies to every state (all are compressed). With the paper's moduli
(`E = 200 GPa`, `G = 70 GPa`, hence `K = 466.7 GPa`) the linear-EOS steel has
`c_L = 8435 m/s`; a Mie-Grueneisen steel (`rho0 c0^2 = 165 GPa`, `G = 77 GPa`) has
`c_L = 5821 m/s`, close to the measured 5.8 km/s precursor of 304 stainless.
"#;

/// Markdown description of the exact solution: method and assumptions (for reports).
pub fn derivation_markdown() -> &'static str {
    DERIVATION_MD
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel(a: f64, b: f64, scale: f64) -> f64 {
        (a - b).abs() / scale.abs().max(f64::MIN_POSITIVE)
    }

    /// Residuals of the three jump conditions of `w` (relative), plus constitutive consistency
    /// of the state behind.
    fn check_wave(mat: &PlateMaterial, w: &Wave, tol: f64) {
        let (a, b, u) = (&w.ahead, &w.behind, w.speed);
        let ctx = format!("{:?} {:?}", mat.eos, w.kind);
        // mass
        let ja = a.density * (u - a.particle_velocity);
        let jb = b.density * (u - b.particle_velocity);
        assert!(rel(ja, jb, ja) <= tol, "mass {ctx}: {ja} vs {jb}");
        // momentum
        let dp = b.longitudinal_stress - a.longitudinal_stress;
        let mom = ja * (b.particle_velocity - a.particle_velocity);
        let scale = dp.abs().max(1e-300);
        assert!(rel(dp, mom, scale) <= tol, "momentum {ctx}: {dp} vs {mom}");
        // energy
        let de = b.internal_energy - a.internal_energy;
        let dv = (b.compression - a.compression) / mat.rho0;
        let work = 0.5 * (a.longitudinal_stress + b.longitudinal_stress) * dv;
        assert!(
            rel(de, work, de.abs().max(1e-300)) <= tol || de == work,
            "energy {ctx}: {de} vs {work}"
        );
        // constitutive consistency of both states, evaluated in the compression variable
        // (exact), and from the density (which carries a round-off of about K0 * 1e-16)
        let k0 = mat.eos.bulk_modulus_at_rest(mat.rho0);
        for s in [a, b] {
            assert!(rel(s.density, mat.rho0 / (1.0 - s.compression), s.density) <= 1e-14);
            let pscale = s.longitudinal_stress.abs().max(1.0);
            let mu = s.compression / (1.0 - s.compression);
            let p_eos = mat.eos.cold_pressure(mat.rho0, mu)
                + mat.eos.energy_coefficient(mat.rho0) * s.internal_energy;
            assert!(
                rel(p_eos, s.pressure, pscale) <= tol,
                "EOS {ctx}: {p_eos} vs {}",
                s.pressure
            );
            let p_rho = mat.eos.pressure(mat.rho0, s.density, s.internal_energy);
            assert!(
                (p_rho - s.pressure).abs() <= tol * pscale + 1e-15 * k0,
                "EOS(rho) {ctx}: {p_rho} vs {}",
                s.pressure
            );
            let sxx = mat.deviatoric_stress_eta(s.compression);
            assert!(rel(sxx, s.deviatoric_stress_xx, pscale) <= 1e-14, "s_xx {ctx}");
            let sxx_rho = mat.deviatoric_stress(s.density);
            let g = mat.shear_modulus;
            assert!((sxx_rho - s.deviatoric_stress_xx).abs() <= tol * pscale + 1e-15 * g);
            assert_eq!(s.longitudinal_stress, s.pressure - s.deviatoric_stress_xx);
        }
        assert!(
            w.xi >= 0.0 && w.speed >= b.particle_velocity,
            "{ctx}: wave behind piston"
        );
    }

    fn check_solution(sol: &PlateImpactSolution, tol: f64) {
        let mat = &sol.material;
        for w in &sol.waves {
            check_wave(mat, w, tol);
        }
        // waves are contiguous and ordered
        for pair in sol.waves.windows(2) {
            assert_eq!(pair[0].behind, pair[1].ahead);
            assert!(pair[0].speed > pair[1].speed);
        }
        assert_eq!(sol.waves[0].ahead, State::rest(mat.rho0));
        let fin = sol.final_state();
        let up = sol.piston_velocity;
        assert!(
            (fin.particle_velocity - up).abs() <= 1e-10 * up.max(1e-300) || up == 0.0,
            "final particle velocity {} vs {up}",
            fin.particle_velocity
        );
        match sol.regime {
            Regime::Elastic => {
                assert_eq!(sol.waves.len(), 1);
                assert_eq!(sol.waves[0].kind, WaveKind::ElasticShock);
            }
            Regime::TwoWave => {
                assert_eq!(sol.waves.len(), 2);
                assert_eq!(sol.waves[0].kind, WaveKind::ElasticPrecursor);
                assert_eq!(sol.waves[1].kind, WaveKind::PlasticShock);
                assert_eq!(Some(sol.waves[0].behind), sol.hel);
            }
            Regime::Overdriven => {
                assert_eq!(sol.waves.len(), 1);
                assert_eq!(sol.waves[0].kind, WaveKind::OverdrivenShock);
                assert!(sol.waves[0].speed >= sol.hel_shock_speed.unwrap());
            }
        }
    }

    /// Energy balance of the whole solution: the piston work `P_x u_p` per unit area and time
    /// equals the rate of kinetic plus internal energy of the swept mass.
    fn global_energy_residual(sol: &PlateImpactSolution) -> f64 {
        let fin = sol.final_state();
        let work = fin.longitudinal_stress * sol.piston_velocity;
        let mut energy = 0.0;
        for (k, w) in sol.waves.iter().enumerate() {
            // mass per time between this wave and the next slower one (or the interface)
            let j_this = w.ahead.density * (w.speed - w.ahead.particle_velocity);
            let j_next = match sol.waves.get(k + 1) {
                Some(n) => n.ahead.density * (n.speed - n.ahead.particle_velocity),
                None => 0.0,
            };
            let s = &w.behind;
            energy += (j_this - j_next) * (s.internal_energy + 0.5 * s.particle_velocity.powi(2));
        }
        (energy - work) / work
    }

    fn materials() -> Vec<PlateMaterial> {
        let steel = PlateMaterial::paper_steel();
        let mg = PlateMaterial::mie_gruneisen_steel(1.2e9);
        vec![
            steel,
            PlateMaterial {
                yield_stress: 1.2e6,
                ..steel
            },
            PlateMaterial {
                yield_stress: f64::INFINITY,
                ..steel
            },
            mg,
            PlateMaterial {
                yield_stress: 0.34e9,
                ..mg
            },
            PlateMaterial {
                yield_stress: 0.0,
                ..mg
            },
            PlateMaterial {
                shear_modulus: 0.0,
                yield_stress: f64::INFINITY,
                ..mg
            },
            PlateMaterial {
                eos: ExactEos::MieGruneisen {
                    c0: 5328.0,
                    s: 1.338,
                    gamma0: 2.0,
                },
                rho0: 2785.0,
                shear_modulus: 27.6e9,
                yield_stress: 0.3e9,
            },
        ]
    }

    #[test]
    fn exact_elastic_limit_tends_to_c_l() {
        let steel = PlateMaterial::paper_steel();
        let c_l = ((466.666_666_666_666_7e9 + 4.0 / 3.0 * 70e9) / 7870.0_f64).sqrt();
        assert!(rel(steel.longitudinal_sound_speed(), c_l, c_l) < 1e-14);
        for mat in [
            steel,
            PlateMaterial {
                yield_stress: f64::INFINITY,
                ..steel
            },
        ] {
            let sol = solve_symmetric_impact(&mat, 1e-3).unwrap();
            assert!(sol.is_elastic());
            let u = sol.leading_wave().speed;
            eprintln!("V = 1e-3 m/s: U = {u:.9} m/s, c_L = {c_l:.9} m/s");
            assert!(rel(u, c_l, c_l) < 1e-6, "U = {u}, c_L = {c_l}");
            // weak shock: U = c_L (1 + O(strain)), strain ~ u_p/c_L ~ 6e-8
            assert!(u > c_l);
            check_solution(&sol, 1e-10);
        }
        // and the zero-speed limit is an acoustic wave of zero amplitude
        let sol = solve_symmetric_impact(&steel, 0.0).unwrap();
        assert_eq!(sol.leading_wave().speed, c_l);
        assert_eq!(*sol.final_state(), State::rest(steel.rho0));
    }

    #[test]
    fn exact_jump_conditions_hold_for_every_wave() {
        let mut regimes = std::collections::HashSet::new();
        for mat in materials() {
            for v in [
                1e-3, 1.0, 50.0, 145.0, 150.0, 200.0, 800.0, 2000.0, 5000.0, 20000.0,
            ] {
                let sol = solve_symmetric_impact(&mat, v).unwrap();
                check_solution(&sol, 1e-10);
                let r = global_energy_residual(&sol);
                assert!(r.abs() < 1e-10, "global energy {r} at V = {v}, {mat:?}");
                regimes.insert(format!("{:?}", sol.regime));
            }
        }
        assert_eq!(regimes.len(), 3, "all three regimes exercised: {regimes:?}");
    }

    #[test]
    fn exact_paper_steel_two_waves() {
        let steel = PlateMaterial::paper_steel();
        let c_l = steel.longitudinal_sound_speed();
        assert!((c_l - 8435.0).abs() < 1.0, "c_L = {c_l}");
        let ExactEos::Linear { k } = steel.eos else {
            unreachable!()
        };
        let lam: f64 = 1.2e9 / (2.0 * 70e9);
        let p_hel = k * lam.exp_m1() + 2.0 / 3.0 * 1.2e9;
        let c_b = steel.bulk_sound_speed();
        for v in [200.0, 800.0] {
            let sol = solve_symmetric_impact(&steel, v).unwrap();
            assert_eq!(sol.regime, Regime::TwoWave, "V = {v}");
            let pre = sol.waves[0];
            let pl = sol.waves[1];
            let hel = pre.behind;
            let fin = pl.behind;
            eprintln!(
                "paper steel (linear EOS) V = {v}: c_L = {c_l:.1}, c_B = {c_b:.1} m/s\n  \
                 precursor U = {:.2} m/s (xi = {:.2}), HEL: P_x = {:.4} GPa, p = {:.4} GPa, \
                 s_xx = {:.4} GPa, rho = {:.3}, u = {:.3} m/s, e = {:.3} J/kg\n  \
                 plastic U = {:.2} m/s (xi = {:.2}), final: P_x = {:.4} GPa, p = {:.4} GPa, \
                 s_xx = {:.4} GPa, rho = {:.3}, u = {:.3} m/s, e = {:.3} J/kg",
                pre.speed,
                pre.xi,
                hel.longitudinal_stress / 1e9,
                hel.pressure / 1e9,
                hel.deviatoric_stress_xx / 1e9,
                hel.density,
                hel.particle_velocity,
                hel.internal_energy,
                pl.speed,
                pl.xi,
                fin.longitudinal_stress / 1e9,
                fin.pressure / 1e9,
                fin.deviatoric_stress_xx / 1e9,
                fin.density,
                fin.particle_velocity,
                fin.internal_energy
            );
            assert!(rel(pre.speed, c_l, c_l) < 0.01, "precursor {}", pre.speed);
            assert!(rel(hel.longitudinal_stress, p_hel, p_hel) < 1e-12);
            assert!(rel(hel.density, steel.rho0 * lam.exp(), steel.rho0) < 1e-14);
            assert!((hel.deviatoric_stress_xx + 0.8e9).abs() < 1.0);
            assert!(pl.speed < pre.speed);
            // the plastic shock is supersonic w.r.t. the bulk sound speed ahead of it
            assert!(pl.speed - hel.particle_velocity > c_b, "plastic {}", pl.speed);
            let bound = steel.rho0 * c_l * 0.5 * v;
            assert!(
                fin.longitudinal_stress > hel.longitudinal_stress && fin.longitudinal_stress < bound,
                "P_x = {} not in ({}, {bound})",
                fin.longitudinal_stress,
                hel.longitudinal_stress
            );
            assert_eq!(fin.deviatoric_stress_xx, -0.8e9);
            // sampling: final plateau at the interface, HEL between the waves, rest ahead
            assert_eq!(sol.sample(0.0), fin);
            assert_eq!(sol.sample(-0.5 * pl.xi), fin);
            assert_eq!(sol.sample(0.5 * (pl.xi + pre.xi)), hel);
            assert_eq!(sol.sample(1.01 * pre.xi), State::rest(steel.rho0));
            assert_eq!(sol.speed_toward_interface(&sol.sample(2.0 * pre.xi)), 0.5 * v);
            assert!(sol.speed_toward_interface(&fin).abs() < 1e-10 * v);
        }
    }

    #[test]
    fn exact_mie_gruneisen_steel() {
        let mat = PlateMaterial::mie_gruneisen_steel(1.2e9);
        let ExactEos::MieGruneisen { c0, s, gamma0 } = mat.eos else {
            unreachable!()
        };
        let c_l = mat.longitudinal_sound_speed();
        for (v, tol) in [(200.0, 0.02), (800.0, 0.02)] {
            let sol = solve_symmetric_impact(&mat, v).unwrap();
            assert_eq!(sol.regime, Regime::TwoWave);
            let (pre, pl) = (sol.waves[0], sol.waves[1]);
            let (hel, fin) = (pre.behind, pl.behind);
            let up = 0.5 * v;
            let hydro = c0 + s * up;
            // the same Hugoniot relation applied from the moving HEL state
            let hydro_hel = hel.particle_velocity + c0 + s * (up - hel.particle_velocity);
            eprintln!(
                "MG steel V = {v}: c_L = {c_l:.1} m/s\n  precursor U = {:.2} m/s, HEL: P_x = \
                 {:.4} GPa, p = {:.4} GPa, rho = {:.3}, u = {:.3} m/s, e = {:.3} J/kg\n  \
                 plastic U = {:.2} m/s (c0 + s up = {hydro:.2}, rel. diff {:+.4}; from HEL \
                 u_HEL + c0 + s (up - u_HEL) = {hydro_hel:.2}, rel. diff {:+.4})\n  final: P_x \
                 = {:.4} GPa, p = {:.4} GPa, rho = {:.3}, u = {:.3} m/s, e = {:.3} J/kg \
                 (up^2/2 = {:.3})",
                pre.speed,
                hel.longitudinal_stress / 1e9,
                hel.pressure / 1e9,
                hel.density,
                hel.particle_velocity,
                hel.internal_energy,
                pl.speed,
                pl.speed / hydro - 1.0,
                pl.speed / hydro_hel - 1.0,
                fin.longitudinal_stress / 1e9,
                fin.pressure / 1e9,
                fin.density,
                fin.particle_velocity,
                fin.internal_energy,
                0.5 * up * up
            );
            // c0 + s up is the Hugoniot of this EOS from rest *without* strength. The plastic
            // shock instead runs into material pre-compressed to eta_HEL = 0.78 % and moving at
            // u_HEL = 45.6 m/s, where the bulk sound speed is higher than c0 (dK/dp ~ 4s - 1 ~ 5
            // at p_HEL = 1.3 GPa: about +1.6 %); the constant 2Y/3 after yield does not change
            // the Rayleigh line. So U is above c0 + s up by about +1.4 % (V = 200) and +1.2 %
            // (V = 800), the offset shrinking as the shock strengthens: tolerance 2 %, and
            // the sign is asserted. (Without strength it is exact: the test below.)
            assert!(rel(pl.speed, hydro, hydro) < tol, "{} vs {hydro}", pl.speed);
            assert!(pl.speed > hydro);
            assert!(pl.speed < pre.speed && rel(pre.speed, c_l, c_l) < 0.01);
            // energy: jumps as in the Rankine-Hugoniot relations (checked), whole-solution
            // balance, and the EOS evaluated with that energy
            check_solution(&sol, 1e-10);
            assert!(global_energy_residual(&sol).abs() < 1e-12);
            let p = mat.eos.pressure(mat.rho0, fin.density, fin.internal_energy);
            assert!(rel(p, fin.pressure, fin.pressure) < 1e-12);
            let thermal = gamma0 * mat.rho0 * fin.internal_energy;
            assert!(thermal > 0.0 && thermal < 0.2 * fin.pressure);
        }
    }

    #[test]
    fn exact_mie_gruneisen_without_strength_is_linear_us_up() {
        // Y = 0 (zero-amplitude precursor) and G = 0 (fluid): the plastic / single shock is
        // the hydrodynamic Hugoniot from rest, exactly U_s = c0 + s u_p.
        let mg = PlateMaterial::mie_gruneisen_steel(0.0);
        let ExactEos::MieGruneisen { c0, s, .. } = mg.eos else {
            unreachable!()
        };
        for mat in [
            mg,
            PlateMaterial {
                shear_modulus: 0.0,
                yield_stress: f64::INFINITY,
                ..mg
            },
        ] {
            for v in [10.0, 200.0, 800.0, 5000.0, 20000.0] {
                let sol = solve_symmetric_impact(&mat, v).unwrap();
                let w = sol.waves.last().unwrap();
                let us = c0 + s * 0.5 * v;
                assert!(rel(w.speed, us, us) < 1e-11, "{} vs {us}", w.speed);
                check_solution(&sol, 1e-10);
            }
        }
    }

    #[test]
    fn exact_overdriven_at_high_speed() {
        for mat in [
            PlateMaterial::paper_steel(),
            PlateMaterial::mie_gruneisen_steel(1.2e9),
        ] {
            let sol = solve_symmetric_impact(&mat, 20000.0).unwrap();
            assert!(sol.is_overdriven());
            let w = sol.waves[0];
            eprintln!(
                "{:?} V = 20 km/s: overdriven U = {:.1} m/s (HEL shock {:.1}), P_x = {:.2} GPa, \
                 rho = {:.1}, e = {:.4e} J/kg",
                mat.eos,
                w.speed,
                sol.hel_shock_speed.unwrap(),
                w.behind.longitudinal_stress / 1e9,
                w.behind.density,
                w.behind.internal_energy
            );
            assert_eq!(w.behind.deviatoric_stress_xx, -2.0 / 3.0 * mat.yield_stress);
            check_solution(&sol, 1e-10);
            assert!(global_energy_residual(&sol).abs() < 1e-12);
        }
    }

    #[test]
    fn exact_final_state_continuous_across_regime_changes() {
        for mat in [
            PlateMaterial::paper_steel(),
            PlateMaterial::mie_gruneisen_steel(1.2e9),
        ] {
            // elastic / two-wave: at V/2 = u_HEL
            let u_hel = mat_hel_u(&mat);
            let below = solve_symmetric_impact(&mat, 2.0 * u_hel * (1.0 - 1e-9)).unwrap();
            let above = solve_symmetric_impact(&mat, 2.0 * u_hel * (1.0 + 1e-9)).unwrap();
            assert_eq!(below.regime, Regime::Elastic);
            assert_eq!(above.regime, Regime::TwoWave);
            let (pb, pa) = (
                below.final_state().longitudinal_stress,
                above.final_state().longitudinal_stress,
            );
            assert!(rel(pb, pa, pa) < 1e-6, "{pb} vs {pa}");
            // two-wave / overdriven: bisect the impact speed where the regime switches
            let (mut lo, mut hi) = (2.0 * u_hel * 1.01, 20000.0);
            for _ in 0..60 {
                let mid = 0.5 * (lo + hi);
                if solve_symmetric_impact(&mat, mid).unwrap().is_overdriven() {
                    hi = mid;
                } else {
                    lo = mid;
                }
            }
            let two = solve_symmetric_impact(&mat, lo).unwrap();
            let over = solve_symmetric_impact(&mat, hi).unwrap();
            assert_eq!(two.regime, Regime::TwoWave);
            assert!(over.is_overdriven());
            let (p2, po) = (
                two.final_state().longitudinal_stress,
                over.final_state().longitudinal_stress,
            );
            eprintln!(
                "{:?}: elastic/two-wave at V = {:.3} m/s, overdriven from V = {:.1} m/s \
                 (P_x {:.3} GPa)",
                mat.eos,
                2.0 * u_hel,
                hi,
                po / 1e9
            );
            assert!(rel(p2, po, po) < 1e-8, "{p2} vs {po}");
            assert!(rel(two.waves[1].speed, over.waves[0].speed, over.waves[0].speed) < 1e-8);
        }
    }

    fn mat_hel_u(mat: &PlateMaterial) -> f64 {
        solve_symmetric_impact(mat, 0.0)
            .unwrap()
            .hel
            .unwrap()
            .particle_velocity
    }

    #[test]
    fn exact_rejects_bad_input() {
        let steel = PlateMaterial::paper_steel();
        assert!(matches!(
            solve_symmetric_impact(&steel, -1.0),
            Err(ExactError::InvalidImpactSpeed(_))
        ));
        assert!(matches!(
            solve_symmetric_impact(&steel, f64::NAN),
            Err(ExactError::InvalidImpactSpeed(_))
        ));
        let bad = PlateMaterial { rho0: 0.0, ..steel };
        assert!(matches!(
            solve_symmetric_impact(&bad, 100.0),
            Err(ExactError::InvalidMaterial(_))
        ));
        assert!(derivation_markdown().contains("Hugoniot elastic limit"));
    }
}
