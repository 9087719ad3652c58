//! Material presets (METHOD.md §8.6).

use super::{Eos, Material, Strength};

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
