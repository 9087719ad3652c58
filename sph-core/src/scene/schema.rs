//! The public scene types: one per table of the schema (`cases/README.md`).

use std::num::NonZeroUsize;
use std::path::PathBuf;

use serde::{Deserialize, Serialize};

#[cfg(doc)]
use super::Scene;
use crate::geometry::{Lattice, Shape};
use crate::material::Material;
use crate::operator::Correction;
use crate::output::VtkFormat;
use crate::smoothing::AnisotropyLimiter;
#[cfg(doc)]
use crate::smoothing::SmoothingModel;
use crate::solver::{EnergyUpdate, IsolatedParticles};

/// `[domain]`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneDomain {
    /// `periodic = { x = [lo, hi], y = .., z = .. }`: the periodic interval `[lo, hi)` of each
    /// axis (index 0 = x); `None` = open. Each periodic interval must be at least 2 support
    /// radii (`2 * 2h`) long (METHOD.md §4; the solver stops a run whose supports grow past
    /// half of it), and every particle must lie inside it.
    pub periodic: [Option<(f64, f64)>; 3],
}

/// How the smoothing tensor evolves (`discretisation.smoothing`). See
/// [`Scene::smoothing_model`] for the [`SmoothingModel`] each one becomes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SmoothingKind {
    /// `"constant-scalar"`: `h = h_over_dx * dx` for all time.
    ConstantScalar,
    /// `"density-scaled"`: `h = eta (m/rho)^(1/D)`, with `eta` such that `h = h_over_dx * dx`
    /// at the initial density.
    DensityScaled,
    /// `"tensor"`: the paper's tensor (eq. 18).
    Tensor,
    /// `"tensor-limited"`: the tensor with the anisotropy limiter `discretisation.limiter`.
    TensorLimited,
}

impl SmoothingKind {
    /// The name used in scene files.
    pub fn name(&self) -> &'static str {
        match self {
            Self::ConstantScalar => "constant-scalar",
            Self::DensityScaled => "density-scaled",
            Self::Tensor => "tensor",
            Self::TensorLimited => "tensor-limited",
        }
    }
}

/// `[discretisation]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Discretisation {
    /// `dx`: lattice spacing (nearest-neighbour distance), m.
    pub dx: f64,
    /// `lattice`: `"square"` or `"hexagonal"` (2D hexagonal, 3D fcc).
    pub lattice: Lattice,
    /// `lattice_origin` (optional): a point (`dimension` finite components) at which every
    /// body's lattice is anchored, the points at `origin + (k + 1/2) dx` for integer `k`
    /// (hexagonal: see [`crate::geometry`]), so that bodies meeting at a plane through it
    /// share one lattice. Default (`None`): each body's lattice is anchored at the lower
    /// corner of its bounding box.
    pub lattice_origin: Option<Vec<f64>>,
    /// `h_over_dx`: initial smoothing length over `dx`.
    pub h_over_dx: f64,
    /// `smoothing`.
    pub smoothing: SmoothingKind,
    /// `limiter = { max_aspect_ratio, min_length, max_length }`: only (and required) with
    /// `smoothing = "tensor-limited"`; at least one limit; all positive, `max_aspect_ratio >= 1`,
    /// `min_length <= max_length`.
    pub limiter: Option<AnisotropyLimiter>,
    /// `correction`: `"fpm"`, `"gradient-only"` or `"none"`.
    pub correction: Correction,
    /// `rcond_threshold` (optional, default `1e-4`): reciprocal condition number below which
    /// a particle's correction falls back; in `(0, 1)`.
    pub rcond_threshold: f64,
    /// `neighbour_skin` (optional, default 0.15): relative enlargement of the supports for
    /// the neighbour candidate search (`SolverConfig::neighbour_skin`); in `[0, 1]`, 0 =
    /// search every step. Results do not depend on it.
    pub neighbour_skin: f64,
}

/// `[time]`.
#[derive(Clone, Debug, PartialEq)]
pub struct TimeControl {
    /// `end`: end time, s.
    pub end: f64,
    /// `cfl` (optional, default 0.3): Courant number, `0 < cfl <= 1`. Not used when `dt` is
    /// given (a file may not give both).
    pub cfl: f64,
    /// `dt` (optional): fixed time step instead of the CFL condition, s.
    pub dt: Option<f64>,
    /// `output_times` (optional): times of output, each in `(0, end]`; sorted on load.
    pub output_times: Vec<f64>,
    /// `output_every` (optional): output interval, s.
    pub output_every: Option<f64>,
    /// `energy_update` (optional, default `"compatible"`).
    pub energy_update: EnergyUpdate,
    /// `isolated` (optional, default `"stop"`): what a particle that loses all its
    /// neighbours does: `"stop"` the run, or fly on `"ballistic"` (counted).
    pub isolated: IsolatedParticles,
    /// `max_steps` (optional, >= 1): the run stops with an error when it has taken this many
    /// steps before the end time (`SolverConfig::max_steps`).
    pub max_steps: Option<u64>,
    /// `energy_growth_limit` (optional, default 1e3, > 1): the run stops when the kinetic or
    /// `|internal|` energy exceeds this multiple of the initial energy scale plus the boundary
    /// work (`SolverConfig::energy_growth_limit`).
    pub energy_growth_limit: f64,
}

// `time.energy_update`, `[viscosity]` and `[contact] mode` use the solver's types:
// `EnergyUpdate` ("compatible" | "explicit"), `Viscosity { linear, quadratic }` (a viscous
// pressure `q = rho (linear c h |div v| + quadratic h^2 (div v)^2)` in compression; both
// coefficients required, finite and >= 0) and `ContactMode` ("continuum" | "separable").

/// A `[[materials]]` entry, resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct SceneMaterial {
    /// `name`: how bodies refer to it (unique in the scene). Also the `name` of `material`.
    pub name: String,
    /// `preset`: the preset it came from, if any (`None` = defined inline).
    pub preset: Option<String>,
    /// The material (from the preset, or from the inline `rho0`, `eos`, `strength`).
    pub material: Material,
}

/// A `[[bodies]]` entry.
#[derive(Clone, Debug, PartialEq)]
pub struct Body {
    /// `name` (unique in the scene).
    pub name: String,
    /// `material`: index into [`Scene::materials`] (the file gives the material's name).
    pub material: usize,
    /// `velocity` (optional, default zero): uniform initial velocity, m/s.
    pub velocity: Vec<f64>,
    /// `velocity_field` (optional): added to `velocity`.
    pub velocity_field: Option<VelocityField>,
    /// `shapes`: the body is the union of these primitives (non-empty).
    pub shapes: Vec<Shape>,
    /// `masses` (optional, default `"nominal"`): how the particle masses are set.
    pub masses: MassRule,
}

/// How a body's particle masses are set (`bodies[i].masses`; METHOD.md §14.5).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum MassRule {
    /// `"nominal"` (the default): the lattice masses scaled by one factor so that the body's
    /// mass is `rho0` times its nominal volume (what its shape says), where the body is one
    /// shape with a closed-form volume ([`Scene::body_volumes`]); lattice masses otherwise,
    /// and where the lattice already fills the nominal volume to 1e-9 (round-off: those
    /// bodies keep their lattice masses bit for bit).
    #[default]
    Nominal,
    /// `"lattice"`: `rho0` times the volume per lattice point (per radian in RZ, times `r`),
    /// so the body's mass is that of the cells its particles fill.
    Lattice,
}

/// The parameters of a sine velocity field (`VelocityField::Sine`):
/// `v[component] += amplitude * sin(2 pi x[direction] / wavelength)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SineField {
    /// Amplitude, m/s.
    pub amplitude: f64,
    /// Wavelength, m.
    pub wavelength: f64,
    /// Axis index of the coordinate the sine depends on.
    pub direction: usize,
    /// Axis index of the velocity component it sets.
    pub component: usize,
}

/// A non-uniform initial velocity (`bodies[i].velocity_field`), added to the body's uniform
/// `velocity`.
#[derive(Clone, Debug, PartialEq)]
pub enum VelocityField {
    /// `{ type = "sine", amplitude, wavelength, direction, component }`:
    /// `v[component] += amplitude * sin(2 pi x[direction] / wavelength)`, with `x` the
    /// absolute position and axes numbered from 0 (x). `wavelength > 0`; `direction` and
    /// `component` below the dimension.
    Sine(SineField),
    /// `{ type = "expression", expression, component }`: `v[component] += f(x, y, z)`, the
    /// expression of the absolute position (m) in m/s, e.g.
    /// `"0.01 * (cos(9.4 * x) - cosh(9.4 * x))"`: `+ - * / ^`, parentheses, `sin cos tan sinh
    /// cosh tanh exp ln sqrt abs` and the like, the constants `PI` and `E`; numbers are f64
    /// (`1/2` is 0.5, `8e-3` allowed). A unary minus binds tighter than `^` (`-x^2` is
    /// `(-x)^2`: write `-(x^2)`). The variables are the coordinates of the scene's dimension.
    Expression {
        /// The expression text.
        expression: String,
        /// Axis index of the velocity component it sets.
        component: usize,
    },
}

impl VelocityField {
    /// The velocity component the field sets.
    pub fn component(&self) -> usize {
        match *self {
            VelocityField::Sine(SineField { component, .. })
            | VelocityField::Expression { component, .. } => component,
        }
    }

    /// The field made ready to evaluate: an expression is parsed once here. Errors (a
    /// malformed expression, a variable other than the coordinates of a `dim`-dimensional
    /// scene) are the reason, for the caller to name the field.
    pub fn compile(&self, dim: usize) -> Result<CompiledField, String> {
        Ok(match self {
            VelocityField::Sine(f) => CompiledField::Sine(*f),
            VelocityField::Expression {
                expression,
                component,
            } => {
                use exmex::prelude::*;
                let ex = Expr::parse(expression).map_err(|e| format!("cannot parse `{expression}`: {e}"))?;
                let mut coords = Vec::new();
                for name in ex.var_names() {
                    match super::AXES[..dim].iter().position(|a| *a == name.as_str()) {
                        Some(k) => coords.push(k),
                        None => {
                            return Err(format!(
                                "`{expression}` uses the variable `{name}`; the variables are the \
                                 coordinates {} (m)",
                                super::AXES[..dim].join(", ")
                            ))
                        }
                    }
                }
                CompiledField::Expression {
                    ex: Box::new(ex),
                    coords,
                    component: *component,
                }
            }
        })
    }
}

// Numbers with exponents (`8e-3`): exmex's default literal pattern has none.
use exmex::MatchLiteral;
exmex::literal_matcher_from_pattern!(SciNumber, r"^([0-9]+\.?[0-9]*|\.[0-9]+)([eE][+-]?[0-9]+)?");

/// A parsed expression of f64 with scientific-notation numbers.
pub type Expr = exmex::FlatEx<f64, exmex::FloatOpsFactory<f64>, SciNumber>;

/// A [`VelocityField`] ready to evaluate ([`VelocityField::compile`]).
pub enum CompiledField {
    /// See [`VelocityField::Sine`].
    Sine(SineField),
    /// See [`VelocityField::Expression`].
    Expression {
        /// The parsed expression (boxed: it is large beside a sine).
        ex: Box<Expr>,
        /// The axis of each of its variables, in the expression's variable order.
        coords: Vec<usize>,
        /// Axis of the velocity component.
        component: usize,
    },
}

impl CompiledField {
    /// Add the field at position `x` to the velocity `v`; errors if the value is not a finite
    /// number (the reason names the value).
    pub fn add_to(&self, x: &[f64], v: &mut [f64]) -> Result<(), String> {
        let (value, component) = match self {
            CompiledField::Sine(SineField {
                amplitude,
                wavelength,
                direction,
                component,
            }) => (
                amplitude * (2.0 * std::f64::consts::PI * x[*direction] / wavelength).sin(),
                *component,
            ),
            CompiledField::Expression {
                ex,
                coords,
                component,
            } => {
                use exmex::prelude::*;
                let args: Vec<f64> = coords.iter().map(|&k| x[k]).collect();
                let value = ex.eval(&args).map_err(|e| e.to_string())?;
                (value, *component)
            }
        };
        if !value.is_finite() {
            return Err(format!("evaluates to {value} (m/s)"));
        }
        v[component] += value;
        Ok(())
    }
}

/// A `[[groups]]` entry: the particles of `body` inside `region` are prescribed.
#[derive(Clone, Debug, PartialEq)]
pub struct Group {
    /// `body`: index into [`Scene::bodies`] (the file gives the body's name).
    pub body: usize,
    /// `region`: a primitive, same types as body shapes; must capture at least one particle.
    pub region: Shape,
    /// `kind` (and `velocity`).
    pub kind: GroupKind,
}

/// What a group prescribes.
#[derive(Clone, Debug, PartialEq)]
pub enum GroupKind {
    /// `kind = "fixed"`: zero velocity.
    Fixed,
    /// `kind = "velocity"` with `velocity = [..]`: this velocity for all time.
    Velocity(Vec<f64>),
}

impl GroupKind {
    pub(super) fn velocity(&self, dim: usize) -> Vec<f64> {
        match self {
            GroupKind::Fixed => vec![0.0; dim],
            GroupKind::Velocity(v) => v.clone(),
        }
    }
}

/// A `[[walls]]` entry: a rigid frictionless plane.
#[derive(Clone, Debug, PartialEq)]
pub struct Wall {
    /// `point`: a point of the plane.
    pub point: Vec<f64>,
    /// `normal`: unit normal pointing into the material side (normalised on load). No particle
    /// may start behind the wall; the normal must be perpendicular to periodic axes.
    pub normal: Vec<f64>,
    /// `kind = "sliding"` (default `"penalty"`): the particles that start within one spacing
    /// of the plane (the contact face) are held where they are once they would separate
    /// from it (zero normal velocity from then on, free sliding along it, no penalty): a
    /// non-separating frictionless face (METHOD.md §11.3). The penalty acts on every other
    /// particle, and on the face until then.
    pub sliding: bool,
}

/// A `[[probes]]` entry: a material point whose particle's history `sph-verify scene` writes
/// to `probes.csv` at every output (`sph_core::measure`).
#[derive(Clone, Debug, PartialEq)]
pub struct Probe {
    /// `name`: the probe's label in `probes.csv` (unique, letters, digits, `-` and `_`).
    pub name: String,
    /// `point`: a point of the initial configuration; the probe follows the particle whose
    /// initial position is nearest to it.
    pub point: Vec<f64>,
}

/// A `[[profiles]]` entry: fields sampled along a segment at every output (`profiles.csv`,
/// `sph_core::measure::profile_rows`).
#[derive(Clone, Debug, PartialEq)]
pub struct Profile {
    /// `name`: the profile's label (unique, letters, digits, `-` and `_`).
    pub name: String,
    /// `from`: the segment's start point (current configuration).
    pub from: Vec<f64>,
    /// `to`: the segment's end point.
    pub to: Vec<f64>,
    /// `points` (optional, default 101, 2 to 10 000): sample points, ends included.
    pub points: usize,
}

/// `[output]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    /// `vtk` (optional, default false): write particle dumps (`.vtu`).
    pub vtk: bool,
    /// `directory` (optional, default `"runs"`): where large dumps go (git-ignored), relative
    /// to the working directory of the run.
    pub directory: PathBuf,
    /// `vtk_format` (optional, default `"binary"`): `"binary"` (appended raw) or `"ascii"`.
    pub vtk_format: VtkFormat,
    /// `vtk_every_particle` (optional, default 1): write only the particles whose id is a
    /// multiple of this (a sparse output for large runs); an integer >= 1.
    pub vtk_every_particle: NonZeroUsize,
    /// `checkpoint_every` (optional, simulated time, s): write `checkpoint.bin` into the run's
    /// results folder after the first step at or past every multiple of it (the latest one
    /// replaces the previous), for `sph-verify scene FILE --restart CHECKPOINT`.
    pub checkpoint_every: Option<f64>,
}

impl Default for Output {
    fn default() -> Self {
        Self {
            vtk: false,
            directory: PathBuf::from("runs"),
            vtk_format: VtkFormat::Binary,
            vtk_every_particle: NonZeroUsize::MIN,
            checkpoint_every: None,
        }
    }
}
