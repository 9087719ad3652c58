//! The scene file as serde reads it: optional fields still optional, names not yet resolved.

use serde::Deserialize;

use super::SmoothingKind;
use crate::geometry::Lattice;
use crate::material::{Eos, Strength};
use crate::operator::Correction;
use crate::output::VtkFormat;
use crate::smoothing::AnisotropyLimiter;
use crate::solver::{ContactMode, EnergyUpdate, Geometry, IsolatedParticles, Viscosity};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawFile {
    pub(super) scene: RawHeader,
    pub(super) domain: Option<RawDomain>,
    pub(super) discretisation: RawDiscretisation,
    pub(super) time: RawTime,
    pub(super) viscosity: Option<Viscosity>,
    pub(super) contact: Option<RawContact>,
    pub(super) stabilisation: Option<RawStabilisation>,
    #[serde(default)]
    pub(super) materials: Vec<RawMaterial>,
    #[serde(default)]
    pub(super) bodies: Vec<RawBody>,
    #[serde(default)]
    pub(super) groups: Vec<RawGroup>,
    #[serde(default)]
    pub(super) walls: Vec<RawWall>,
    #[serde(default)]
    pub(super) probes: Vec<RawProbe>,
    #[serde(default)]
    pub(super) profiles: Vec<RawProfile>,
    pub(super) output: Option<RawOutput>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawHeader {
    pub(super) name: String,
    pub(super) dimension: i64,
    pub(super) geometry: Option<Geometry>,
    pub(super) description: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawDomain {
    pub(super) periodic: Option<RawPeriodic>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawPeriodic {
    pub(super) x: Option<Vec<f64>>,
    pub(super) y: Option<Vec<f64>>,
    pub(super) z: Option<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawDiscretisation {
    pub(super) dx: f64,
    pub(super) lattice: Lattice,
    pub(super) lattice_origin: Option<Vec<f64>>,
    pub(super) h_over_dx: f64,
    pub(super) smoothing: SmoothingKind,
    pub(super) limiter: Option<AnisotropyLimiter>,
    pub(super) correction: Correction,
    pub(super) rcond_threshold: Option<f64>,
    pub(super) neighbour_skin: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawTime {
    pub(super) end: f64,
    pub(super) cfl: Option<f64>,
    pub(super) dt: Option<f64>,
    pub(super) output_times: Option<Vec<f64>>,
    pub(super) output_every: Option<f64>,
    pub(super) energy_update: Option<EnergyUpdate>,
    pub(super) isolated: Option<IsolatedParticles>,
    pub(super) max_steps: Option<u64>,
    pub(super) energy_growth_limit: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawContact {
    pub(super) mode: Option<ContactMode>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawStabilisation {
    pub(super) hourglass: Option<f64>,
    pub(super) reset_strain: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawMaterial {
    pub(super) name: String,
    pub(super) preset: Option<String>,
    pub(super) rho0: Option<f64>,
    pub(super) eos: Option<Eos>,
    pub(super) strength: Option<Strength>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawBody {
    pub(super) name: String,
    pub(super) material: String,
    pub(super) velocity: Option<Vec<f64>>,
    pub(super) velocity_field: Option<RawVelocityField>,
    pub(super) shapes: Vec<RawShape>,
    pub(super) masses: Option<RawMassRule>,
}

#[derive(Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub(super) enum RawMassRule {
    Nominal,
    Lattice,
}

#[derive(Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub(super) enum ShapeKind {
    Box,
    Disk,
    Sphere,
    Cylinder,
}

// A flat struct rather than an internally tagged enum: serde buffers internally tagged enums,
// which loses the source positions (and so the field paths) of errors inside them.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawShape {
    #[serde(rename = "type")]
    pub(super) kind: ShapeKind,
    pub(super) min: Option<Vec<f64>>,
    pub(super) max: Option<Vec<f64>>,
    pub(super) centre: Option<Vec<f64>>,
    pub(super) radius: Option<f64>,
    pub(super) inner_radius: Option<f64>,
    pub(super) axis: Option<Vec<f64>>,
    pub(super) length: Option<f64>,
}

#[derive(Clone, Copy, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub(super) enum FieldKind {
    Sine,
    Expression,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawVelocityField {
    #[serde(rename = "type")]
    pub(super) kind: FieldKind,
    pub(super) amplitude: Option<f64>,
    pub(super) wavelength: Option<f64>,
    pub(super) direction: Option<i64>,
    pub(super) component: i64,
    pub(super) expression: Option<String>,
}

#[derive(Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
pub(super) enum GroupKindName {
    Fixed,
    Velocity,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawGroup {
    pub(super) body: String,
    pub(super) region: RawShape,
    pub(super) kind: GroupKindName,
    pub(super) velocity: Option<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawWall {
    pub(super) point: Vec<f64>,
    pub(super) normal: Vec<f64>,
    pub(super) kind: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawProbe {
    pub(super) name: String,
    pub(super) point: Vec<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawProfile {
    pub(super) name: String,
    pub(super) from: Vec<f64>,
    pub(super) to: Vec<f64>,
    pub(super) points: Option<u32>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct RawOutput {
    pub(super) vtk: Option<bool>,
    pub(super) directory: Option<String>,
    pub(super) vtk_format: Option<VtkFormat>,
    pub(super) vtk_every_particle: Option<i64>,
    pub(super) checkpoint_every: Option<f64>,
}
