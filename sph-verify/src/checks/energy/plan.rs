//! The study plan of `energy`: the sizes of each tier, the runs of parts 2 and 3, the
//! diagnosis reruns, and the names of corrections, smoothings and energy updates in the report.

use sph_core::operator::Correction;
use sph_core::solver::EnergyUpdate;
use sph_core::SmoothingModel;

use super::runs::build_solver;
use super::{
    Case, MatChoice, Plan, RunSpec, DEFAULT_CFL, DIAGNOSIS_HOURGLASS, DIAG_HALF_CFL, DIAG_HOURGLASS,
};
use crate::check::{CheckError, Tier};

pub(super) fn plan(tier: Tier) -> Plan {
    match tier {
        Tier::Quick => Plan {
            id_n: [32, 10, 5],
            id_seeds: 2,
            vib2: (10, 100),
            imp2: ([12, 6], [6, 6], 60),
            vib3: (5, 40),
            imp3: ([6, 6, 3], [3, 3, 3], 30),
            speeds: vec![200.0, 800.0],
            drift: (8, 20, 3),
        },
        Tier::Standard => Plan {
            id_n: [64, 20, 8],
            id_seeds: 4,
            vib2: (20, 400),
            imp2: ([24, 12], [12, 12], 250),
            vib3: (8, 100),
            imp3: ([10, 10, 5], [5, 5, 5], 80),
            speeds: vec![200.0, 800.0],
            drift: (12, 40, 4),
        },
        Tier::Full => Plan {
            id_n: [128, 40, 12],
            id_seeds: 8,
            vib2: (30, 1000),
            imp2: ([40, 20], [20, 20], 600),
            vib3: (10, 300),
            imp3: ([16, 16, 8], [8, 8, 8], 200),
            speeds: vec![200.0, 400.0, 800.0],
            drift: (14, 50, 5),
        },
    }
}

pub(super) fn variant_key(v: Correction) -> &'static str {
    match v {
        Correction::Fpm => "fpm",
        Correction::GradientOnly => "gradient_only",
        Correction::None => "none",
    }
}

/// Angular momentum is a target for this variant.
pub(super) fn angular_required(v: Correction) -> bool {
    v != Correction::None
}

pub(super) fn smoothing_name(s: SmoothingModel) -> &'static str {
    match s {
        SmoothingModel::ConstantScalar => "constant-scalar",
        SmoothingModel::Tensor => "tensor",
        SmoothingModel::DensityScaled { .. } => "density-scaled",
        SmoothingModel::TensorLimited(_) => "tensor-limited",
    }
}

/// The runs of part 2.
pub(super) fn run_specs(plan: &Plan) -> Vec<RunSpec> {
    let mut specs = Vec::new();
    let base = |case: Case, dim, variant, smoothing, viscosity, target, projectile, steps| RunSpec {
        case,
        material: match case {
            Case::Vibration => MatChoice::PaperSteelElastic,
            Case::Impact { .. } => MatChoice::PaperSteel,
        },
        dim,
        variant,
        smoothing,
        viscosity,
        update: EnergyUpdate::Compatible,
        target,
        projectile,
        steps,
        fixed_dt: None,
        cfl: DEFAULT_CFL,
        hourglass: None,
    };
    let smoothings = [SmoothingModel::ConstantScalar, SmoothingModel::Tensor];
    let fastest = plan.speeds.iter().copied().fold(0.0, f64::max);
    let (t2, p2, steps_i2) = plan.imp2;
    let (t2, p2) = ([t2[0], t2[1], 0], [p2[0], p2[1], 0]);
    for v in Correction::ALL {
        for sm in smoothings {
            for visc in [false, true] {
                let (n, steps) = plan.vib2;
                specs.push(base(Case::Vibration, 2, v, sm, visc, [n, n, 0], [0; 3], steps));
                for &speed in &plan.speeds {
                    specs.push(base(Case::Impact { speed }, 2, v, sm, visc, t2, p2, steps_i2));
                }
            }
        }
        // A pressure that depends on the internal energy (Mie-Grueneisen steel).
        specs.push(RunSpec {
            material: MatChoice::SteelMieGruneisen,
            ..base(
                Case::Impact { speed: fastest },
                2,
                v,
                SmoothingModel::Tensor,
                true,
                t2,
                p2,
                steps_i2,
            )
        });
    }
    // 3D subset: tensor smoothing, vibration without viscosity, impact (fastest speed) with.
    for v in Correction::ALL {
        let (n, steps) = plan.vib3;
        specs.push(base(
            Case::Vibration,
            3,
            v,
            SmoothingModel::Tensor,
            false,
            [n, n, n],
            [0; 3],
            steps,
        ));
        let (t, p, steps) = plan.imp3;
        specs.push(base(
            Case::Impact { speed: fastest },
            3,
            v,
            SmoothingModel::Tensor,
            true,
            t,
            p,
            steps,
        ));
    }
    specs
}

/// The drift study: base spec and the CFL time step of its first step.
pub(super) fn drift_base(plan: &Plan) -> Result<(RunSpec, f64), CheckError> {
    let (n, steps, _) = plan.drift;
    let spec = RunSpec {
        case: Case::Vibration,
        material: MatChoice::PaperSteelElastic,
        dim: 2,
        variant: Correction::Fpm,
        smoothing: SmoothingModel::Tensor,
        viscosity: false,
        update: EnergyUpdate::Compatible,
        target: [n, n, 0],
        projectile: [0; 3],
        steps,
        fixed_dt: None,
        cfl: DEFAULT_CFL,
        hourglass: None,
    };
    let s = build_solver::<2>(&spec).map_err(CheckError::Solver)?;
    Ok((spec, s.time_step()))
}

pub(super) fn update_name(u: EnergyUpdate) -> &'static str {
    match u {
        EnergyUpdate::Compatible => "compatible",
        EnergyUpdate::Explicit => "explicit",
    }
}

/// The diagnosis reruns of an unstable run: half the Courant number with twice the steps
/// (about the same end time), and the default Courant number with hourglass control.
pub(super) fn diagnosis_specs(spec: &RunSpec) -> Vec<(&'static str, RunSpec)> {
    vec![
        (
            DIAG_HALF_CFL,
            RunSpec {
                cfl: spec.cfl / 2.0,
                steps: 2 * spec.steps,
                ..spec.clone()
            },
        ),
        (
            DIAG_HOURGLASS,
            RunSpec {
                hourglass: Some(DIAGNOSIS_HOURGLASS),
                ..spec.clone()
            },
        ),
    ]
}
