//! Scenes: the TOML case files in `cases/` (read with serde and the `toml` crate), validated,
//! and the initial particle state they describe.
//!
//! A scene declares its dimension, domain, discretisation (lattice, smoothing model, gradient
//! correction), time control, optional viscosity, contact mode, optional stabilisation
//! (`[stabilisation] hourglass`), materials (presets of
//! [`crate::material::preset`] or inline definitions), bodies (unions of [`Shape`]s filled
//! with a lattice), prescribed-particle groups, rigid walls and output settings. The schema is
//! documented field by field on the types below and, as a commented example, in
//! `cases/README.md`.
//!
//! * [`Scene::from_file`] / [`Scene::from_toml_str`] parse and validate; every error is a
//!   [`SceneError`] naming the file, the field as a dotted path
//!   (`bodies[1].shapes[0].radius`) and the reason (with `line L, column C` for errors the
//!   TOML reader locates). No input panics.
//! * [`Scene::validate`] re-checks a scene changed in code (e.g. `dx` in a convergence study).
//! * [`Scene::build`] fills the bodies with particles (the anchoring rule is in [`geometry`]).
//!
//! Unknown fields are errors everywhere (a typo must not silently fall back to a default).
//!
//! [`geometry`]: crate::geometry

use std::collections::HashMap;
use std::ops::Range;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};
use thiserror::Error;
use toml::de::{DeTable, DeValue};
use toml::Spanned;

use crate::domain::Domain;
use crate::geometry::{self, Lattice, Shape, BOUNDARY_TOLERANCE, MAX_LATTICE_POINTS};
use crate::linalg::Vect;
use crate::material::{self, Eos, Material, Strength};
use crate::operator::{Correction, OperatorConfig};
use crate::particles::Particles;
use crate::smoothing::{AnisotropyLimiter, SmoothingModel};
pub use crate::solver::{ContactMode, EnergyUpdate, Viscosity};
use crate::solver::{IsolatedParticles, SolverConfig};

// ---------------------------------------------------------------------------------------------
// Errors
// ---------------------------------------------------------------------------------------------

/// An invalid scene: the file (or source name), the field as a dotted path
/// (`bodies[1].shapes[0].radius`; empty if the error concerns the whole file, e.g. it cannot
/// be read) and the reason. Displayed as ``<file>: field `<field>`: <reason>``.
#[derive(Clone, Debug, PartialEq, Eq, Error)]
#[error("{file}: {}{reason}", field_prefix(.field))]
pub struct SceneError {
    /// The scene file (or the source name given to [`Scene::from_toml_str`]).
    pub file: String,
    /// Dotted path of the offending field, e.g. `bodies[1].shapes[0].radius`.
    pub field: String,
    /// What is wrong, with the offending value.
    pub reason: String,
}

fn field_prefix(field: &str) -> String {
    if field.is_empty() {
        String::new()
    } else {
        format!("field `{field}`: ")
    }
}

// ---------------------------------------------------------------------------------------------
// The typed scene
// ---------------------------------------------------------------------------------------------

/// A validated scene. Fields mirror the TOML schema (`cases/README.md`) with defaults filled;
/// vectors have `dimension` components. After changing fields in code, call
/// [`Scene::validate`] (or [`Scene::build`], which validates).
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// `[scene] name`: used for output folder names (ASCII letters, digits, `-`, `_`, `.`;
    /// not starting with `.`).
    pub name: String,
    /// `[scene] dimension`: 1 (uniaxial strain), 2 (plane strain) or 3.
    pub dimension: usize,
    /// `[scene] description` (optional).
    pub description: Option<String>,
    /// `[domain]`: open, or periodic along some axes.
    pub domain: SceneDomain,
    /// `[discretisation]`.
    pub discretisation: Discretisation,
    /// `[time]`.
    pub time: TimeControl,
    /// `[viscosity]`: bulk artificial viscosity; `None` (table absent) = off.
    pub viscosity: Option<Viscosity>,
    /// `[contact] mode` (default `continuum`).
    pub contact: ContactMode,
    /// `[stabilisation] hourglass`: the hourglass-control coefficient `alpha`
    /// (`SolverConfig::hourglass`, see [`crate::hourglass`]); `None` (key or table absent) =
    /// off. Finite and `>= 0` (`0` runs the control's bookkeeping with no force).
    pub hourglass: Option<f64>,
    /// `[[materials]]`, in file order (a particle's material id indexes this list).
    pub materials: Vec<SceneMaterial>,
    /// `[[bodies]]`, in file order (a particle's body id indexes this list).
    pub bodies: Vec<Body>,
    /// `[[groups]]`: prescribed particles.
    pub groups: Vec<Group>,
    /// `[[walls]]`: rigid frictionless walls.
    pub walls: Vec<Wall>,
    /// `[output]`.
    pub output: Output,
    /// File name (or source name) for messages.
    pub source: String,
}

/// `[domain]`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SceneDomain {
    /// `periodic = { x = [lo, hi], y = .., z = .. }`: the periodic interval `[lo, hi)` of each
    /// axis (index 0 = x); `None` = open. Each periodic interval must be at least 4 support
    /// radii (`4 * 2h`) long, and every particle must lie inside it.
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
}

/// A non-uniform initial velocity (`bodies[i].velocity_field`), added to the body's uniform
/// `velocity`.
#[derive(Clone, Debug, PartialEq)]
pub enum VelocityField {
    /// `{ type = "sine", amplitude, wavelength, direction, component }`:
    /// `v[component] += amplitude * sin(2 pi x[direction] / wavelength)`, with `x` the
    /// absolute position and axes numbered from 0 (x). `wavelength > 0`; `direction` and
    /// `component` below the dimension.
    Sine {
        /// Amplitude, m/s.
        amplitude: f64,
        /// Wavelength, m.
        wavelength: f64,
        /// Axis index of the coordinate the sine depends on.
        direction: usize,
        /// Axis index of the velocity component it sets.
        component: usize,
    },
}

impl VelocityField {
    /// Add the field at position `x` to the velocity `v`.
    pub fn add_to(&self, x: &[f64], v: &mut [f64]) {
        match *self {
            VelocityField::Sine {
                amplitude,
                wavelength,
                direction,
                component,
            } => {
                v[component] += amplitude * (2.0 * std::f64::consts::PI * x[direction] / wavelength).sin();
            }
        }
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
    fn velocity(&self, dim: usize) -> Vec<f64> {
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
}

/// `[output]`.
#[derive(Clone, Debug, PartialEq)]
pub struct Output {
    /// `vtk` (optional, default false): write particle dumps (`.vtu`).
    pub vtk: bool,
    /// `directory` (optional, default `"runs"`): where large dumps go (git-ignored), relative
    /// to the working directory of the run.
    pub directory: PathBuf,
}

impl Default for Output {
    fn default() -> Self {
        Self {
            vtk: false,
            directory: PathBuf::from("runs"),
        }
    }
}

/// The particles a scene describes, ready for the solver.
#[derive(Clone, Debug)]
pub struct InitialState<const D: usize> {
    /// Particles in body order, each body in lattice order (`x` fastest); `id` = index.
    pub particles: Particles<D>,
    /// Per particle: `None` = free; `Some(v)` = prescribed velocity (`Some(0)` for fixed).
    pub prescribed: Vec<Option<Vect<D>>>,
    /// Body names, indexed by the particles' body id.
    pub body_names: Vec<String>,
    /// Materials, indexed by the particles' material id (each named as in the scene).
    pub materials: Vec<Material>,
    /// The domain (periodic axes).
    pub domain: Domain<D>,
}

const AXES: [&str; 3] = ["x", "y", "z"];

// ---------------------------------------------------------------------------------------------
// Raw (serde) schema
// ---------------------------------------------------------------------------------------------

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    scene: RawHeader,
    domain: Option<RawDomain>,
    discretisation: RawDiscretisation,
    time: RawTime,
    viscosity: Option<Viscosity>,
    contact: Option<RawContact>,
    stabilisation: Option<RawStabilisation>,
    #[serde(default)]
    materials: Vec<RawMaterial>,
    #[serde(default)]
    bodies: Vec<RawBody>,
    #[serde(default)]
    groups: Vec<RawGroup>,
    #[serde(default)]
    walls: Vec<RawWall>,
    output: Option<RawOutput>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawHeader {
    name: String,
    dimension: i64,
    description: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDomain {
    periodic: Option<RawPeriodic>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawPeriodic {
    x: Option<Vec<f64>>,
    y: Option<Vec<f64>>,
    z: Option<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDiscretisation {
    dx: f64,
    lattice: Lattice,
    h_over_dx: f64,
    smoothing: SmoothingKind,
    limiter: Option<AnisotropyLimiter>,
    correction: Correction,
    rcond_threshold: Option<f64>,
    neighbour_skin: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTime {
    end: f64,
    cfl: Option<f64>,
    dt: Option<f64>,
    output_times: Option<Vec<f64>>,
    output_every: Option<f64>,
    energy_update: Option<EnergyUpdate>,
    isolated: Option<IsolatedParticles>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawContact {
    mode: Option<ContactMode>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawStabilisation {
    hourglass: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawMaterial {
    name: String,
    preset: Option<String>,
    rho0: Option<f64>,
    eos: Option<Eos>,
    strength: Option<Strength>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawBody {
    name: String,
    material: String,
    velocity: Option<Vec<f64>>,
    velocity_field: Option<RawVelocityField>,
    shapes: Vec<RawShape>,
}

#[derive(Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
enum ShapeKind {
    Box,
    Disk,
    Sphere,
    Cylinder,
}

// A flat struct rather than an internally tagged enum: serde buffers internally tagged enums,
// which loses the source positions (and so the field paths) of errors inside them.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawShape {
    #[serde(rename = "type")]
    kind: ShapeKind,
    min: Option<Vec<f64>>,
    max: Option<Vec<f64>>,
    centre: Option<Vec<f64>>,
    radius: Option<f64>,
    axis: Option<Vec<f64>>,
    length: Option<f64>,
}

#[derive(Clone, Copy, Deserialize)]
#[serde(rename_all = "kebab-case")]
enum FieldKind {
    Sine,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawVelocityField {
    #[serde(rename = "type")]
    kind: FieldKind,
    amplitude: f64,
    wavelength: f64,
    direction: i64,
    component: i64,
}

#[derive(Clone, Copy, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "kebab-case")]
enum GroupKindName {
    Fixed,
    Velocity,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawGroup {
    body: String,
    region: RawShape,
    kind: GroupKindName,
    velocity: Option<Vec<f64>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawWall {
    point: Vec<f64>,
    normal: Vec<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOutput {
    vtk: Option<bool>,
    directory: Option<String>,
}

// ---------------------------------------------------------------------------------------------
// TOML errors -> SceneError
// ---------------------------------------------------------------------------------------------

#[derive(Clone, Debug, PartialEq)]
enum Seg {
    Key(String),
    Index(usize),
}

fn render_path(path: &[Seg]) -> String {
    let mut s = String::new();
    for seg in path {
        match seg {
            Seg::Key(k) => {
                if !s.is_empty() {
                    s.push('.');
                }
                s.push_str(k);
            }
            Seg::Index(i) => s.push_str(&format!("[{i}]")),
        }
    }
    s
}

/// 1-based line and column (in characters) of byte offset `off`.
fn line_col(text: &str, off: usize) -> (usize, usize) {
    let bytes = text.as_bytes();
    let off = off.min(bytes.len());
    let line = 1 + bytes[..off].iter().filter(|&&b| b == b'\n').count();
    let start = bytes[..off]
        .iter()
        .rposition(|&b| b == b'\n')
        .map_or(0, |i| i + 1);
    // Count characters: every byte that is not a UTF-8 continuation byte starts one.
    let col = 1 + bytes[start..off].iter().filter(|&&b| (b & 0xC0) != 0x80).count();
    (line, col)
}

struct Best {
    depth: usize,
    len: usize,
    path: Vec<Seg>,
}

fn span_holds(span: &Range<usize>, err: &Range<usize>) -> bool {
    if err.is_empty() {
        // An empty span is the whole document's (e.g. a missing top-level table).
        return span == err;
    }
    span.start <= err.start && err.end <= span.end
}

fn consider(span: Range<usize>, path: &[Seg], err: &Range<usize>, best: &mut Option<Best>) {
    if !span_holds(&span, err) {
        return;
    }
    let better = match best {
        None => true,
        Some(b) => path.len() > b.depth || (path.len() == b.depth && span.len() < b.len),
    };
    if better {
        *best = Some(Best {
            depth: path.len(),
            len: span.len(),
            path: path.to_vec(),
        });
    }
}

fn walk_value(v: &DeValue<'_>, path: &mut Vec<Seg>, err: &Range<usize>, best: &mut Option<Best>) {
    match v {
        DeValue::Table(t) => walk_table(t, path, err, best),
        DeValue::Array(a) => {
            for (i, item) in a.iter().enumerate() {
                path.push(Seg::Index(i));
                consider(item.span(), path, err, best);
                walk_value(item.get_ref(), path, err, best);
                path.pop();
            }
        }
        _ => {}
    }
}

fn walk_table(t: &DeTable<'_>, path: &mut Vec<Seg>, err: &Range<usize>, best: &mut Option<Best>) {
    for (k, v) in t.iter() {
        path.push(Seg::Key(k.get_ref().to_string()));
        consider(k.span(), path, err, best);
        consider(v.span(), path, err, best);
        walk_value(v.get_ref(), path, err, best);
        path.pop();
    }
}

/// The deepest key or value of the parsed document whose source span holds `err`. (Spans of
/// `[table]` and `[[array]]` headers cover the header only, so the whole tree is searched.)
fn locate(root: &DeTable<'_>, err: &Range<usize>) -> Vec<Seg> {
    let mut best = None;
    walk_table(root, &mut Vec::new(), err, &mut best);
    best.map(|b| b.path).unwrap_or_default()
}

/// For a syntax error (no parsed document): the path of the table header above the error and
/// the key on the error line, read from the text.
fn syntax_path(text: &str, off: usize) -> Vec<Seg> {
    let mut off = off.min(text.len());
    while !text.is_char_boundary(off) {
        off -= 1;
    }
    let line_start = text[..off].rfind('\n').map_or(0, |i| i + 1);
    let mut counts: HashMap<String, usize> = HashMap::new();
    let header_path = |name: &str, counts: &HashMap<String, usize>| {
        let mut path = Vec::new();
        let mut prefix = String::new();
        for part in name.split('.') {
            let part = part.trim().trim_matches('"');
            if !prefix.is_empty() {
                prefix.push('.');
            }
            prefix.push_str(part);
            path.push(Seg::Key(part.to_string()));
            if let Some(&c) = counts.get(&prefix) {
                path.push(Seg::Index(c.saturating_sub(1)));
            }
        }
        path
    };
    // `[name]` or `[[name]]`; an unclosed header is read up to the first space or comment.
    let parse_header = |t: &str| -> Option<(bool, String)> {
        let (array, rest) = if let Some(rest) = t.strip_prefix("[[") {
            (true, rest)
        } else {
            (false, t.strip_prefix('[')?)
        };
        let end = rest.find([']', '#', ' ', '\t']).unwrap_or(rest.len());
        Some((array, rest[..end].trim().to_string()))
    };
    let mut current = Vec::new();
    for line in text[..line_start].lines() {
        if let Some((array, name)) = parse_header(line.trim()) {
            if array {
                let child = format!("{name}.");
                counts.retain(|k, _| !k.starts_with(&child));
                *counts.entry(name.clone()).or_insert(0) += 1;
            }
            current = header_path(&name, &counts);
        }
    }
    // The error line; at a blank line (e.g. an error reported at the end of the file), the
    // last non-blank line before it.
    let mut line = text[line_start..].lines().next().unwrap_or("").trim();
    let mut previous = false;
    if line.is_empty() {
        if let Some(prev) = text[..line_start]
            .lines()
            .rev()
            .map(str::trim)
            .find(|l| !l.is_empty())
        {
            line = prev;
            previous = true;
        }
    }
    if let Some((array, name)) = parse_header(line) {
        if previous {
            // Already counted above.
            return current;
        }
        if array {
            *counts.entry(name.clone()).or_insert(0) += 1;
        }
        return header_path(&name, &counts);
    }
    if let Some(eq) = line.find('=') {
        let key = line[..eq].trim();
        if !key.is_empty()
            && key
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "_-. \"".contains(c))
        {
            for part in key.split('.') {
                current.push(Seg::Key(part.trim().trim_matches('"').to_string()));
            }
        }
    }
    current
}

/// The field a serde "missing field `x`" / "unknown field `x`" message names.
fn named_field(msg: &str) -> Option<&str> {
    let rest = msg
        .strip_prefix("missing field `")
        .or_else(|| msg.strip_prefix("unknown field `"))?;
    rest.split('`').next()
}

fn toml_error(source: &str, text: &str, doc: Option<&DeTable<'_>>, e: &toml::de::Error) -> SceneError {
    let msg = e.message().trim().replace('\n', "; ");
    let span = e.span();
    let mut path = match (&span, doc) {
        (Some(s), Some(doc)) => locate(doc, s),
        (Some(s), None) => syntax_path(text, s.start),
        (None, _) => Vec::new(),
    };
    if let Some(name) = named_field(&msg) {
        if path.last() != Some(&Seg::Key(name.to_string())) {
            path.push(Seg::Key(name.to_string()));
        }
    }
    let reason = match span {
        // An empty span of a syntax error is a position; of a data error, the whole document.
        Some(s) if !s.is_empty() || doc.is_none() => {
            let (l, c) = line_col(text, s.start);
            format!("{msg} (line {l}, column {c})")
        }
        _ => msg,
    };
    SceneError {
        file: source.to_string(),
        field: render_path(&path),
        reason,
    }
}

// ---------------------------------------------------------------------------------------------
// Raw -> typed
// ---------------------------------------------------------------------------------------------

struct Ctx<'a> {
    source: &'a str,
}

impl Ctx<'_> {
    fn err(&self, field: impl Into<String>, reason: impl Into<String>) -> SceneError {
        SceneError {
            file: self.source.to_string(),
            field: field.into(),
            reason: reason.into(),
        }
    }

    fn shape(&self, raw: RawShape, path: &str) -> Result<Shape, SceneError> {
        let given: [(&str, bool); 6] = [
            ("min", raw.min.is_some()),
            ("max", raw.max.is_some()),
            ("centre", raw.centre.is_some()),
            ("radius", raw.radius.is_some()),
            ("axis", raw.axis.is_some()),
            ("length", raw.length.is_some()),
        ];
        let (name, takes): (&str, &[&str]) = match raw.kind {
            ShapeKind::Box => ("box", &["min", "max"]),
            ShapeKind::Disk => ("disk", &["centre", "radius"]),
            ShapeKind::Sphere => ("sphere", &["centre", "radius"]),
            ShapeKind::Cylinder => ("cylinder", &["centre", "axis", "radius", "length"]),
        };
        for (field, present) in given {
            if present && !takes.contains(&field) {
                return Err(self.err(
                    format!("{path}.{field}"),
                    format!("not a field of a {name} (a {name} takes {})", takes.join(", ")),
                ));
            }
        }
        for field in takes {
            if !given.iter().any(|(f, p)| f == field && *p) {
                return Err(self.err(
                    format!("{path}.{field}"),
                    format!("missing field `{field}` (a {name} takes {})", takes.join(", ")),
                ));
            }
        }
        let v = |o: Option<Vec<f64>>| o.unwrap_or_default();
        let s = |o: Option<f64>| o.unwrap_or(f64::NAN);
        Ok(match raw.kind {
            ShapeKind::Box => Shape::Box {
                min: v(raw.min),
                max: v(raw.max),
            },
            ShapeKind::Disk => Shape::Disk {
                centre: v(raw.centre),
                radius: s(raw.radius),
            },
            ShapeKind::Sphere => Shape::Sphere {
                centre: v(raw.centre),
                radius: s(raw.radius),
            },
            ShapeKind::Cylinder => {
                let mut axis = v(raw.axis);
                let n = axis.iter().map(|c| c * c).sum::<f64>().sqrt();
                if n > 0.0 && n.is_finite() {
                    axis.iter_mut().for_each(|c| *c /= n);
                }
                Shape::Cylinder {
                    centre: v(raw.centre),
                    axis,
                    radius: s(raw.radius),
                    length: s(raw.length),
                }
            }
        })
    }

    fn convert(&self, raw: RawFile) -> Result<Scene, SceneError> {
        let dimension = match raw.scene.dimension {
            d @ 1..=3 => d as usize,
            d => return Err(self.err("scene.dimension", format!("must be 1, 2 or 3, got {d}"))),
        };

        let mut periodic = [None; 3];
        if let Some(p) = raw.domain.and_then(|d| d.periodic) {
            for (k, iv) in [p.x, p.y, p.z].into_iter().enumerate() {
                if let Some(iv) = iv {
                    if iv.len() != 2 {
                        return Err(self.err(
                            format!("domain.periodic.{}", AXES[k]),
                            format!("must be an interval [lo, hi], got {} numbers", iv.len()),
                        ));
                    }
                    periodic[k] = Some((iv[0], iv[1]));
                }
            }
        }

        let d = raw.discretisation;
        let discretisation = Discretisation {
            dx: d.dx,
            lattice: d.lattice,
            h_over_dx: d.h_over_dx,
            smoothing: d.smoothing,
            limiter: d.limiter,
            correction: d.correction,
            rcond_threshold: d
                .rcond_threshold
                .unwrap_or(OperatorConfig::default().rcond_threshold),
            neighbour_skin: d.neighbour_skin.unwrap_or(SolverConfig::default().neighbour_skin),
        };

        let t = raw.time;
        if t.cfl.is_some() && t.dt.is_some() {
            return Err(self.err(
                "time.dt",
                "give either `dt` (a fixed time step) or `cfl` (the CFL condition), not both",
            ));
        }
        let mut output_times = t.output_times.unwrap_or_default();
        output_times.sort_by(f64::total_cmp);
        let time = TimeControl {
            end: t.end,
            cfl: t.cfl.unwrap_or(0.3),
            dt: t.dt,
            output_times,
            output_every: t.output_every,
            energy_update: t.energy_update.unwrap_or_default(),
            isolated: t.isolated.unwrap_or_default(),
        };

        let mut materials = Vec::with_capacity(raw.materials.len());
        for (i, m) in raw.materials.into_iter().enumerate() {
            let path = format!("materials[{i}]");
            let inline = [
                ("rho0", m.rho0.is_some()),
                ("eos", m.eos.is_some()),
                ("strength", m.strength.is_some()),
            ];
            let material = match (&m.preset, m.rho0, m.eos, m.strength) {
                (Some(p), None, None, None) => {
                    let Some(mut mat) = material::preset(p) else {
                        return Err(self.err(
                            format!("{path}.preset"),
                            format!(
                                "unknown preset `{p}` (presets: {})",
                                material::preset_names().join(", ")
                            ),
                        ));
                    };
                    mat.name = m.name.clone();
                    mat
                }
                (Some(_), ..) => {
                    let (f, _) = inline
                        .iter()
                        .find(|(_, g)| *g)
                        .copied()
                        .unwrap_or(("preset", true));
                    return Err(self.err(
                        format!("{path}.{f}"),
                        "give either `preset` or an inline definition (rho0, eos, strength), not both",
                    ));
                }
                (None, Some(rho0), Some(eos), Some(strength)) => Material {
                    name: m.name.clone(),
                    rho0,
                    eos,
                    strength,
                },
                (None, ..) => {
                    if inline.iter().all(|(_, g)| !g) {
                        return Err(self.err(
                            path,
                            format!(
                                "needs either `preset` (one of {}) or an inline definition \
                                 (rho0, eos, strength)",
                                material::preset_names().join(", ")
                            ),
                        ));
                    }
                    let (f, _) = inline
                        .iter()
                        .find(|(_, g)| !*g)
                        .copied()
                        .unwrap_or(("rho0", false));
                    return Err(self.err(
                        format!("{path}.{f}"),
                        format!(
                            "missing field `{f}`: an inline material needs rho0, eos and strength \
                             (or give `preset`)"
                        ),
                    ));
                }
            };
            if let Some(j) = materials.iter().position(|o: &SceneMaterial| o.name == m.name) {
                return Err(self.err(
                    format!("{path}.name"),
                    format!("`{}` is already the name of materials[{j}]", m.name),
                ));
            }
            materials.push(SceneMaterial {
                name: m.name,
                preset: m.preset,
                material,
            });
        }

        let mut bodies = Vec::with_capacity(raw.bodies.len());
        for (i, b) in raw.bodies.into_iter().enumerate() {
            let path = format!("bodies[{i}]");
            let Some(material) = materials.iter().position(|m| m.name == b.material) else {
                let names: Vec<_> = materials.iter().map(|m| format!("`{}`", m.name)).collect();
                return Err(self.err(
                    format!("{path}.material"),
                    format!(
                        "no material named `{}` (materials: {})",
                        b.material,
                        if names.is_empty() {
                            "none".to_string()
                        } else {
                            names.join(", ")
                        }
                    ),
                ));
            };
            let velocity_field = match b.velocity_field {
                None => None,
                Some(f) => {
                    let fpath = format!("{path}.velocity_field");
                    let axis = |name: &str, v: i64| {
                        usize::try_from(v).map_err(|_| {
                            self.err(
                                format!("{fpath}.{name}"),
                                format!("must be an axis index 0..{}, got {v}", dimension - 1),
                            )
                        })
                    };
                    Some(match f.kind {
                        FieldKind::Sine => VelocityField::Sine {
                            amplitude: f.amplitude,
                            wavelength: f.wavelength,
                            direction: axis("direction", f.direction)?,
                            component: axis("component", f.component)?,
                        },
                    })
                }
            };
            let mut shapes = Vec::with_capacity(b.shapes.len());
            for (j, s) in b.shapes.into_iter().enumerate() {
                shapes.push(self.shape(s, &format!("{path}.shapes[{j}]"))?);
            }
            if let Some(j) = bodies.iter().position(|o: &Body| o.name == b.name) {
                return Err(self.err(
                    format!("{path}.name"),
                    format!("`{}` is already the name of bodies[{j}]", b.name),
                ));
            }
            bodies.push(Body {
                name: b.name,
                material,
                velocity: b.velocity.unwrap_or_else(|| vec![0.0; dimension]),
                velocity_field,
                shapes,
            });
        }

        let mut groups = Vec::with_capacity(raw.groups.len());
        for (i, g) in raw.groups.into_iter().enumerate() {
            let path = format!("groups[{i}]");
            let Some(body) = bodies.iter().position(|b| b.name == g.body) else {
                let names: Vec<_> = bodies.iter().map(|b| format!("`{}`", b.name)).collect();
                return Err(self.err(
                    format!("{path}.body"),
                    format!(
                        "no body named `{}` (bodies: {})",
                        g.body,
                        if names.is_empty() {
                            "none".to_string()
                        } else {
                            names.join(", ")
                        }
                    ),
                ));
            };
            let kind = match (g.kind, g.velocity) {
                (GroupKindName::Fixed, None) => GroupKind::Fixed,
                (GroupKindName::Fixed, Some(_)) => {
                    return Err(self.err(
                        format!("{path}.velocity"),
                        "only with kind = \"velocity\" (a fixed group has zero velocity)",
                    ))
                }
                (GroupKindName::Velocity, Some(v)) => GroupKind::Velocity(v),
                (GroupKindName::Velocity, None) => {
                    return Err(self.err(format!("{path}.velocity"), "required with kind = \"velocity\""))
                }
            };
            groups.push(Group {
                body,
                region: self.shape(g.region, &format!("{path}.region"))?,
                kind,
            });
        }

        let walls = raw
            .walls
            .into_iter()
            .map(|w| {
                let mut normal = w.normal;
                let n = normal.iter().map(|c| c * c).sum::<f64>().sqrt();
                if n > 0.0 && n.is_finite() {
                    normal.iter_mut().for_each(|c| *c /= n);
                }
                Wall {
                    point: w.point,
                    normal,
                }
            })
            .collect();

        let output = match raw.output {
            None => Output::default(),
            Some(o) => Output {
                vtk: o.vtk.unwrap_or(false),
                directory: o
                    .directory
                    .map_or_else(|| Output::default().directory, PathBuf::from),
            },
        };

        Ok(Scene {
            name: raw.scene.name,
            dimension,
            description: raw.scene.description,
            domain: SceneDomain { periodic },
            discretisation,
            time,
            viscosity: raw.viscosity,
            contact: raw.contact.and_then(|c| c.mode).unwrap_or_default(),
            hourglass: raw.stabilisation.and_then(|s| s.hourglass),
            materials,
            bodies,
            groups,
            walls,
            output,
            source: self.source.to_string(),
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Validation helpers
// ---------------------------------------------------------------------------------------------

fn positive(v: f64) -> Result<(), String> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(format!("must be finite and > 0, got {v}"))
    }
}

fn non_negative(v: f64) -> Result<(), String> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(format!("must be finite and >= 0, got {v}"))
    }
}

fn vector(v: &[f64], dim: usize) -> Result<(), String> {
    if v.len() != dim {
        return Err(format!(
            "has {} components, but the scene has dimension {dim}",
            v.len()
        ));
    }
    if let Some(k) = v.iter().position(|c| !c.is_finite()) {
        return Err(format!("component {k} is not finite ({})", v[k]));
    }
    Ok(())
}

/// A number for messages: plain in `[1e-3, 1e4)`, else in scientific notation.
fn num(v: f64) -> String {
    if v == 0.0 || (1e-3..1e4).contains(&v.abs()) || !v.is_finite() {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

fn fmt_point(p: &[f64; 3], dim: usize) -> String {
    let parts: Vec<String> = p[..dim].iter().map(|&c| num(c)).collect();
    format!("({})", parts.join(", "))
}

/// The particles of a scene before they become `Particles<D>`.
struct Filled {
    x: Vec<[f64; 3]>,
    body: Vec<u32>,
    prescribed: Vec<Option<Vec<f64>>>,
}

impl Scene {
    /// Parse and validate a scene file. The file name is used in messages.
    pub fn from_file(path: &Path) -> Result<Scene, SceneError> {
        let source = path.display().to_string();
        let bytes = std::fs::read(path).map_err(|e| SceneError {
            file: source.clone(),
            field: String::new(),
            reason: format!("cannot read the scene file: {e}"),
        })?;
        let text = String::from_utf8(bytes).map_err(|e| SceneError {
            file: source.clone(),
            field: String::new(),
            reason: format!("not UTF-8 text: {e}"),
        })?;
        Self::from_toml_str(&text, &source)
    }

    /// Parse and validate a scene from TOML text; `source_name` names it in messages.
    pub fn from_toml_str(text: &str, source_name: &str) -> Result<Scene, SceneError> {
        let doc = DeTable::parse(text).map_err(|e| toml_error(source_name, text, None, &e))?;
        let raw: RawFile = {
            let de = toml::de::Deserializer::from(Spanned::new(doc.span(), doc.get_ref().clone()));
            RawFile::deserialize(de).map_err(|e| toml_error(source_name, text, Some(doc.get_ref()), &e))?
        };
        let scene = Ctx { source: source_name }.convert(raw)?;
        scene.validate()?;
        Ok(scene)
    }

    fn err(&self, field: impl Into<String>, reason: impl Into<String>) -> SceneError {
        SceneError {
            file: self.source.clone(),
            field: field.into(),
            reason: reason.into(),
        }
    }

    /// Initial smoothing length `h_over_dx * dx`.
    pub fn h(&self) -> f64 {
        self.discretisation.h_over_dx * self.discretisation.dx
    }

    /// Kernel support radius `2h` (M4 spline).
    pub fn support_radius(&self) -> f64 {
        2.0 * self.h()
    }

    /// Volume per particle (per lattice point): `dx^D`, `sqrt(3)/2 dx^2` or `dx^3/sqrt(2)`.
    pub fn volume_per_particle(&self) -> f64 {
        self.discretisation
            .lattice
            .volume_per_point(self.dimension, self.discretisation.dx)
    }

    /// The smoothing model: `constant-scalar` -> `ConstantScalar`; `density-scaled` ->
    /// `DensityScaled { eta }` with `eta = h / (volume per particle)^(1/D)` so that the model
    /// gives `h = h_over_dx * dx` at the initial density (`eta = h_over_dx` on the square
    /// lattice); `tensor` -> `Tensor`; `tensor-limited` -> `TensorLimited(limiter)`.
    pub fn smoothing_model(&self) -> SmoothingModel {
        match self.discretisation.smoothing {
            SmoothingKind::ConstantScalar => SmoothingModel::ConstantScalar,
            SmoothingKind::DensityScaled => SmoothingModel::DensityScaled {
                eta: self.h() / self.volume_per_particle().powf(1.0 / self.dimension as f64),
            },
            SmoothingKind::Tensor => SmoothingModel::Tensor,
            SmoothingKind::TensorLimited => {
                SmoothingModel::TensorLimited(self.discretisation.limiter.unwrap_or_default())
            }
        }
    }

    /// The operator settings (`correction`, `rcond_threshold`).
    pub fn operator_config(&self) -> OperatorConfig {
        OperatorConfig {
            correction: self.discretisation.correction,
            rcond_threshold: self.discretisation.rcond_threshold,
        }
    }

    /// All output times: `output_times` and the multiples of `output_every` up to `end`,
    /// sorted, duplicates (within `1e-9 end`) removed.
    pub fn output_schedule(&self) -> Vec<f64> {
        let end = self.time.end;
        let mut out = self.time.output_times.clone();
        if let Some(every) = self.time.output_every {
            if every > 0.0 && every.is_finite() && end.is_finite() {
                let n = (end / every * (1.0 + 1e-12)).floor().min(1e7) as usize;
                out.extend((1..=n).map(|k| k as f64 * every));
            }
        }
        out.sort_by(f64::total_cmp);
        out.dedup_by(|a, b| (*a - *b).abs() <= 1e-9 * end);
        out
    }

    /// Check every rule of the schema (the same checks as on load), including filling the
    /// bodies: non-empty, not overlapping, groups capturing particles, no particle behind a
    /// wall or outside a periodic interval.
    pub fn validate(&self) -> Result<(), SceneError> {
        self.check_fields()?;
        self.fill().map(|_| ())
    }

    fn check_fields(&self) -> Result<(), SceneError> {
        let dim = self.dimension;
        let e = |f: &str, r: String| self.err(f, r);

        if self.name.is_empty()
            || self.name.starts_with('.')
            || !self
                .name
                .chars()
                .all(|c| c.is_ascii_alphanumeric() || "-_.".contains(c))
        {
            return Err(e(
                "scene.name",
                format!(
                    "`{}` is not usable as a folder name (ASCII letters, digits, '-', '_', '.'; \
                     not empty, not starting with '.')",
                    self.name
                ),
            ));
        }
        if !(1..=3).contains(&dim) {
            return Err(e("scene.dimension", format!("must be 1, 2 or 3, got {dim}")));
        }

        // Discretisation first: the periodic check needs h.
        let d = &self.discretisation;
        positive(d.dx).map_err(|r| e("discretisation.dx", r))?;
        positive(d.h_over_dx).map_err(|r| e("discretisation.h_over_dx", r))?;
        if !d.lattice.supports(dim) {
            return Err(e(
                "discretisation.lattice",
                format!(
                    "\"{}\" needs dimension 2 or 3 (in 1D the only lattice is \"square\")",
                    d.lattice.name()
                ),
            ));
        }
        match (d.smoothing, &d.limiter) {
            (SmoothingKind::TensorLimited, None) => return Err(e(
                "discretisation.limiter",
                "required with smoothing = \"tensor-limited\" (e.g. limiter = { max_aspect_ratio = 4.0 })"
                    .into(),
            )),
            (SmoothingKind::TensorLimited, Some(lim)) => {
                if lim.is_off() {
                    return Err(e(
                        "discretisation.limiter",
                        "sets no limit: give max_aspect_ratio, min_length and/or max_length".into(),
                    ));
                }
                for (name, v) in [
                    ("max_aspect_ratio", lim.max_aspect_ratio),
                    ("min_length", lim.min_length),
                    ("max_length", lim.max_length),
                ] {
                    if let Some(v) = v {
                        positive(v).map_err(|r| e(&format!("discretisation.limiter.{name}"), r))?;
                    }
                }
                if let Some(a) = lim.max_aspect_ratio {
                    if a < 1.0 {
                        return Err(e(
                            "discretisation.limiter.max_aspect_ratio",
                            format!("must be >= 1 (longest over shortest axis), got {a}"),
                        ));
                    }
                }
                if let (Some(lo), Some(hi)) = (lim.min_length, lim.max_length) {
                    if lo > hi {
                        return Err(e(
                            "discretisation.limiter.min_length",
                            format!("min_length = {lo} exceeds max_length = {hi}"),
                        ));
                    }
                }
            }
            (s, Some(_)) => {
                return Err(e(
                    "discretisation.limiter",
                    format!(
                        "only with smoothing = \"tensor-limited\" (smoothing is \"{}\")",
                        s.name()
                    ),
                ))
            }
            (_, None) => {}
        }
        if !(d.rcond_threshold.is_finite() && d.rcond_threshold > 0.0 && d.rcond_threshold < 1.0) {
            return Err(e(
                "discretisation.rcond_threshold",
                format!("must lie in (0, 1), got {}", d.rcond_threshold),
            ));
        }
        if !(d.neighbour_skin.is_finite() && (0.0..=1.0).contains(&d.neighbour_skin)) {
            return Err(e(
                "discretisation.neighbour_skin",
                format!("must lie in [0, 1], got {}", d.neighbour_skin),
            ));
        }

        for (k, iv) in self.domain.periodic.iter().enumerate() {
            let Some((lo, hi)) = *iv else { continue };
            let f = format!("domain.periodic.{}", AXES[k]);
            if k >= dim {
                return Err(e(
                    &f,
                    format!("axis {} does not exist in a {dim}D scene", AXES[k]),
                ));
            }
            if !(lo.is_finite() && hi.is_finite() && lo < hi) {
                return Err(e(&f, format!("needs finite lo < hi, got [{lo}, {hi}]")));
            }
            let min_len = 4.0 * self.support_radius();
            if hi - lo < min_len {
                return Err(e(
                    &f,
                    format!(
                        "length {} is shorter than 4 support radii (4 x 2h = {}): a \
                         particle would see its own periodic image",
                        num(hi - lo),
                        num(min_len)
                    ),
                ));
            }
        }

        let t = &self.time;
        positive(t.end).map_err(|r| e("time.end", r))?;
        if !(t.cfl.is_finite() && t.cfl > 0.0 && t.cfl <= 1.0) {
            return Err(e("time.cfl", format!("must satisfy 0 < cfl <= 1, got {}", t.cfl)));
        }
        if let Some(dt) = t.dt {
            positive(dt).map_err(|r| e("time.dt", r))?;
        }
        for (i, &ot) in t.output_times.iter().enumerate() {
            let f = format!("time.output_times[{i}]");
            positive(ot).map_err(|r| e(&f, r))?;
            if ot > t.end {
                return Err(e(&f, format!("{} is after the end time {}", num(ot), num(t.end))));
            }
        }
        if let Some(every) = t.output_every {
            positive(every).map_err(|r| e("time.output_every", r))?;
            if t.end / every > 1e6 {
                return Err(e(
                    "time.output_every",
                    format!(
                        "{} would give more than a million outputs up to end = {}",
                        num(every),
                        num(t.end)
                    ),
                ));
            }
        }

        if let Some(v) = &self.viscosity {
            non_negative(v.linear).map_err(|r| e("viscosity.linear", r))?;
            non_negative(v.quadratic).map_err(|r| e("viscosity.quadratic", r))?;
        }
        if let Some(alpha) = self.hourglass {
            non_negative(alpha).map_err(|r| e("stabilisation.hourglass", r))?;
        }

        if self.materials.is_empty() {
            return Err(e(
                "materials",
                "at least one [[materials]] entry is required".into(),
            ));
        }
        for (i, m) in self.materials.iter().enumerate() {
            let p = format!("materials[{i}]");
            if m.name.trim().is_empty() {
                return Err(e(&format!("{p}.name"), "must not be empty".into()));
            }
            if let Some(j) = self.materials[..i].iter().position(|o| o.name == m.name) {
                return Err(e(
                    &format!("{p}.name"),
                    format!("`{}` is already the name of materials[{j}]", m.name),
                ));
            }
            m.material.validate().map_err(|me| {
                // The material carries the scene's name; an empty-name error is reported above.
                e(&format!("{p}.{}", me.field), me.reason)
            })?;
        }

        if self.bodies.is_empty() {
            return Err(e("bodies", "at least one [[bodies]] entry is required".into()));
        }
        for (i, b) in self.bodies.iter().enumerate() {
            let p = format!("bodies[{i}]");
            if b.name.trim().is_empty() {
                return Err(e(&format!("{p}.name"), "must not be empty".into()));
            }
            if let Some(j) = self.bodies[..i].iter().position(|o| o.name == b.name) {
                return Err(e(
                    &format!("{p}.name"),
                    format!("`{}` is already the name of bodies[{j}]", b.name),
                ));
            }
            if b.material >= self.materials.len() {
                return Err(e(
                    &format!("{p}.material"),
                    format!("material index {} out of range", b.material),
                ));
            }
            vector(&b.velocity, dim).map_err(|r| e(&format!("{p}.velocity"), r))?;
            if let Some(VelocityField::Sine {
                amplitude,
                wavelength,
                direction,
                component,
            }) = b.velocity_field
            {
                let fp = format!("{p}.velocity_field");
                if !amplitude.is_finite() {
                    return Err(e(
                        &format!("{fp}.amplitude"),
                        format!("must be finite, got {amplitude}"),
                    ));
                }
                positive(wavelength).map_err(|r| e(&format!("{fp}.wavelength"), r))?;
                for (name, axis) in [("direction", direction), ("component", component)] {
                    if axis >= dim {
                        return Err(e(
                            &format!("{fp}.{name}"),
                            format!("must be an axis index 0..{}, got {axis}", dim - 1),
                        ));
                    }
                }
            }
            if b.shapes.is_empty() {
                return Err(e(&format!("{p}.shapes"), "needs at least one shape".into()));
            }
            for (j, s) in b.shapes.iter().enumerate() {
                s.check(dim)
                    .map_err(|se| e(&format!("{p}.shapes[{j}].{}", se.field), se.reason))?;
            }
        }

        for (i, g) in self.groups.iter().enumerate() {
            let p = format!("groups[{i}]");
            if g.body >= self.bodies.len() {
                return Err(e(
                    &format!("{p}.body"),
                    format!("body index {} out of range", g.body),
                ));
            }
            g.region
                .check(dim)
                .map_err(|se| e(&format!("{p}.region.{}", se.field), se.reason))?;
            if let GroupKind::Velocity(v) = &g.kind {
                vector(v, dim).map_err(|r| e(&format!("{p}.velocity"), r))?;
            }
        }

        for (i, w) in self.walls.iter().enumerate() {
            let p = format!("walls[{i}]");
            vector(&w.point, dim).map_err(|r| e(&format!("{p}.point"), r))?;
            vector(&w.normal, dim).map_err(|r| e(&format!("{p}.normal"), r))?;
            let n = w.normal.iter().map(|c| c * c).sum::<f64>().sqrt();
            if n.is_nan() || n <= 0.0 {
                return Err(e(&format!("{p}.normal"), "must be a non-zero vector".into()));
            }
            for k in 0..dim {
                if self.domain.periodic[k].is_some() && w.normal[k].abs() > 1e-12 * n {
                    return Err(e(
                        &format!("{p}.normal"),
                        format!("must be perpendicular to the periodic axis {}", AXES[k]),
                    ));
                }
            }
        }

        if self.output.directory.as_os_str().is_empty() {
            return Err(e("output.directory", "must not be empty".into()));
        }
        Ok(())
    }

    /// Fill the bodies and run the checks that need the particles. Assumes `check_fields`.
    fn fill(&self) -> Result<Filled, SceneError> {
        let dim = self.dimension;
        let dx = self.discretisation.dx;
        let lattice = self.discretisation.lattice;
        let tol = BOUNDARY_TOLERANCE * dx;

        let mut x = Vec::new();
        let mut body = Vec::new();
        let mut first = Vec::with_capacity(self.bodies.len() + 1);
        for (i, b) in self.bodies.iter().enumerate() {
            first.push(x.len());
            let pts = geometry::fill(lattice, dim, dx, &b.shapes)
                .map_err(|r| self.err(format!("bodies[{i}].shapes"), format!("body `{}`: {r}", b.name)))?;
            if pts.is_empty() {
                let (lo, hi) = geometry::union_bounding_box(&b.shapes, dim).unwrap_or_default();
                return Err(self.err(
                    format!("bodies[{i}].shapes"),
                    format!(
                        "body `{}`: no lattice point of spacing dx = {} falls inside (bounding \
                         box {} to {}; a {} lattice puts points at cell centres, so every extent \
                         must be at least about dx)",
                        b.name,
                        num(dx),
                        fmt_point(&lo, dim),
                        fmt_point(&hi, dim),
                        lattice.name()
                    ),
                ));
            }
            if (x.len() + pts.len()) as f64 > MAX_LATTICE_POINTS {
                return Err(self.err(
                    "discretisation.dx",
                    format!(
                        "the bodies would hold more than {MAX_LATTICE_POINTS:e} particles at dx = {}",
                        num(dx)
                    ),
                ));
            }
            for (k, iv) in self.domain.periodic.iter().enumerate().take(dim) {
                let Some((lo, hi)) = *iv else { continue };
                if let Some(p) = pts.iter().find(|p| p[k] < lo - tol || p[k] > hi + tol) {
                    return Err(self.err(
                        format!("bodies[{i}].shapes"),
                        format!(
                            "body `{}` has a particle at {} outside the periodic interval \
                             domain.periodic.{} = [{}, {}]",
                            b.name,
                            fmt_point(p, dim),
                            AXES[k],
                            num(lo),
                            num(hi)
                        ),
                    ));
                }
            }
            body.extend(std::iter::repeat_n(i as u32, pts.len()));
            x.extend(pts);
        }
        first.push(x.len());

        self.check_overlaps(&x, &body)?;

        for (k, w) in self.walls.iter().enumerate() {
            let behind = x.iter().position(|p| {
                let s: f64 = (0..dim).map(|c| (p[c] - w.point[c]) * w.normal[c]).sum();
                s < -tol
            });
            if let Some(i) = behind {
                return Err(self.err(
                    format!("walls[{k}].normal"),
                    format!(
                        "particle {} of body `{}` is behind the wall; the normal must point into \
                         the material side",
                        fmt_point(&x[i], dim),
                        self.bodies[body[i] as usize].name
                    ),
                ));
            }
        }

        let mut prescribed: Vec<Option<Vec<f64>>> = vec![None; x.len()];
        let mut owner: Vec<Option<usize>> = vec![None; x.len()];
        for (gi, g) in self.groups.iter().enumerate() {
            let v = g.kind.velocity(dim);
            let mut captured = 0usize;
            for i in first[g.body]..first[g.body + 1] {
                if !g.region.contains(&x[i], tol) {
                    continue;
                }
                captured += 1;
                if let (Some(prev), Some(other)) = (&prescribed[i], owner[i]) {
                    if *prev != v {
                        return Err(self.err(
                            format!("groups[{gi}].region"),
                            format!(
                                "captures the particle {} that groups[{other}] prescribes \
                                 differently",
                                fmt_point(&x[i], dim)
                            ),
                        ));
                    }
                }
                prescribed[i] = Some(v.clone());
                owner[i] = Some(gi);
            }
            if captured == 0 {
                return Err(self.err(
                    format!("groups[{gi}].region"),
                    format!("captures no particle of body `{}`", self.bodies[g.body].name),
                ));
            }
        }

        Ok(Filled { x, body, prescribed })
    }

    /// Two bodies overlap if a particle of one lies inside a shape of the other ("claims the
    /// same lattice point"), or if particles of different bodies are closer than `0.5 dx`
    /// (minimum image across periodic axes; across a periodic boundary this also applies to
    /// particles of one body).
    fn check_overlaps(&self, x: &[[f64; 3]], body: &[u32]) -> Result<(), SceneError> {
        let dim = self.dimension;
        let dx = self.discretisation.dx;
        let r = 0.5 * dx;
        let tol = BOUNDARY_TOLERANCE * dx;
        let nb = self.bodies.len();
        let periodic: Vec<(usize, f64, f64)> = (0..dim)
            .filter_map(|k| self.domain.periodic[k].map(|(lo, hi)| (k, lo, hi)))
            .collect();
        if nb < 2 && periodic.is_empty() {
            return Ok(());
        }
        let boxes: Vec<([f64; 3], [f64; 3])> = self
            .bodies
            .iter()
            .map(|b| geometry::union_bounding_box(&b.shapes, dim).unwrap_or_default())
            .collect();
        let name = |b: u32| {
            let b = b as usize;
            format!("`{}` (bodies[{b}])", self.bodies[b].name)
        };

        // Candidates: particles near another body's bounding box or a periodic boundary.
        let mut cand: Vec<(usize, [f64; 3])> = Vec::new();
        for (i, p) in x.iter().enumerate() {
            let b = body[i];
            let mut near = false;
            for (c, (lo, hi)) in boxes.iter().enumerate() {
                if c == b as usize || !(0..dim).all(|k| p[k] >= lo[k] - r && p[k] <= hi[k] + r) {
                    continue;
                }
                near = true;
                if self.bodies[c].shapes.iter().any(|s| s.contains(p, tol)) {
                    let (first, second) = if (b as usize) < c {
                        (b, c as u32)
                    } else {
                        (c as u32, b)
                    };
                    return Err(self.err(
                        format!("bodies[{}].shapes", first.max(second)),
                        format!(
                            "bodies {} and {} overlap: the lattice point {} of {} lies inside {}",
                            name(first),
                            name(second),
                            fmt_point(p, dim),
                            name(b),
                            name(c as u32)
                        ),
                    ));
                }
            }
            if periodic
                .iter()
                .any(|&(k, lo, hi)| p[k] - lo < r + tol || hi - p[k] < r + tol)
            {
                near = true;
            }
            if near {
                cand.push((i, *p));
            }
        }
        // Periodic images of the candidates near the lower bound, moved past the upper one.
        for &(k, lo, hi) in &periodic {
            let m = cand.len();
            for j in 0..m {
                let (i, mut q) = cand[j];
                if q[k] - lo < r + tol {
                    q[k] += hi - lo;
                    cand.push((i, q));
                }
            }
        }
        let cell = |q: &[f64; 3]| -> [i64; 3] {
            let mut c = [0i64; 3];
            for k in 0..dim {
                c[k] = (q[k] / r).floor() as i64;
            }
            c
        };
        let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
        for (a, (_, q)) in cand.iter().enumerate() {
            grid.entry(cell(q)).or_default().push(a);
        }
        let reach = |k: usize| if k < dim { -1..=1 } else { 0..=0 };
        for (a, (ia, qa)) in cand.iter().enumerate() {
            let ca = cell(qa);
            for o0 in reach(0) {
                for o1 in reach(1) {
                    for o2 in reach(2) {
                        let key = [ca[0] + o0, ca[1] + o1, ca[2] + o2];
                        let Some(list) = grid.get(&key) else { continue };
                        for &bidx in list {
                            let (ib, qb) = &cand[bidx];
                            if bidx <= a || ia == ib {
                                continue;
                            }
                            let d: f64 = (0..dim).map(|k| (qa[k] - qb[k]).powi(2)).sum::<f64>().sqrt();
                            if d >= r - tol {
                                continue;
                            }
                            let (ba, bb) = (body[*ia], body[*ib]);
                            let (lo, hi) = (ia.min(ib), ia.max(ib));
                            return Err(if ba != bb {
                                self.err(
                                    format!("bodies[{}].shapes", ba.max(bb)),
                                    format!(
                                        "bodies {} and {} overlap: particles at {} and {} are \
                                         {:.3} dx apart (closer than 0.5 dx)",
                                        name(body[*lo]),
                                        name(body[*hi]),
                                        fmt_point(&x[*lo], dim),
                                        fmt_point(&x[*hi], dim),
                                        d / dx
                                    ),
                                )
                            } else {
                                self.err(
                                    format!("bodies[{ba}].shapes"),
                                    format!(
                                        "body {} meets itself across a periodic boundary: \
                                         particles at {} and {} are {:.3} dx apart (closer than \
                                         0.5 dx; make the periodic length fit the lattice)",
                                        name(ba),
                                        fmt_point(&x[*lo], dim),
                                        fmt_point(&x[*hi], dim),
                                        d / dx
                                    ),
                                )
                            });
                        }
                    }
                }
            }
        }
        Ok(())
    }

    /// Validate and fill the bodies: particles in body order, each body in lattice order
    /// (see [`crate::geometry`] for the anchoring); mass `rho0 * volume per lattice point`,
    /// density `rho0`, `G = I / (h_over_dx * dx)`, body id = index in `bodies`, material id =
    /// index in `materials`, velocity = the body's `velocity` plus its `velocity_field`;
    /// prescribed velocities from the groups. Errors if `D` is not the scene's dimension.
    pub fn build<const D: usize>(&self) -> Result<InitialState<D>, SceneError> {
        if D != self.dimension {
            return Err(self.err(
                "scene.dimension",
                format!("the scene is {}D but was built as {D}D", self.dimension),
            ));
        }
        self.check_fields()?;
        let filled = self.fill()?;
        let vol = self.volume_per_particle();
        let h = self.h();
        let mut particles = Particles::<D>::new();
        for (i, p) in filled.x.iter().enumerate() {
            let b = &self.bodies[filled.body[i] as usize];
            let mat = &self.materials[b.material].material;
            let mut v = b.velocity.clone();
            if let Some(f) = &b.velocity_field {
                f.add_to(p, &mut v);
            }
            particles.push(
                Vect::<D>::from_fn(|k, _| p[k]),
                Vect::<D>::from_fn(|k, _| v[k]),
                mat.rho0 * vol,
                mat.rho0,
                h,
                filled.body[i],
                b.material as u32,
            );
        }
        let prescribed = filled
            .prescribed
            .iter()
            .map(|o| o.as_ref().map(|v| Vect::<D>::from_fn(|k, _| v[k])))
            .collect();
        let mut domain = Domain::<D>::open();
        for k in 0..D {
            domain.periodic[k] = self.domain.periodic[k];
        }
        Ok(InitialState {
            particles,
            prescribed,
            body_names: self.bodies.iter().map(|b| b.name.clone()).collect(),
            materials: self.materials.iter().map(|m| m.material.clone()).collect(),
            domain,
        })
    }
}

// ---------------------------------------------------------------------------------------------
// Tests
// ---------------------------------------------------------------------------------------------

#[cfg(test)]
mod tests {
    use super::*;

    const CASES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../cases");

    /// A small valid 2D scene: a bar on a substrate, fixed bottom row, a wall below.
    const BASE: &str = r#"
[scene]
name = "base"
dimension = 2
description = "test scene"

[discretisation]
dx = 1.0
lattice = "square"
h_over_dx = 1.3
smoothing = "tensor"
correction = "fpm"

[time]
end = 1.0
output_times = [0.5]

[[materials]]
name = "steel"
preset = "paper-steel"

[[materials]]
name = "soft"
rho0 = 1000.0
eos = { type = "linear", bulk_modulus = 1e9 }
strength = { type = "elastic", shear_modulus = 1e8 }

[[bodies]]
name = "substrate"
material = "steel"
shapes = [ { type = "box", min = [-10.0, -4.0], max = [10.0, 0.0] } ]

[[bodies]]
name = "bar"
material = "soft"
velocity = [0.0, -1.0]
shapes = [ { type = "box", min = [-2.0, 0.0], max = [2.0, 8.0] } ]

[[groups]]
body = "substrate"
region = { type = "box", min = [-10.0, -4.0], max = [10.0, -3.0] }
kind = "fixed"

[[walls]]
point = [0.0, -4.0]
normal = [0.0, 2.0]
"#;

    fn parse(text: &str) -> Result<Scene, SceneError> {
        Scene::from_toml_str(text, "test.toml")
    }

    /// Replace the first occurrence of `from` in BASE by `to` (panics if absent: a test typo).
    fn edit(from: &str, to: &str) -> String {
        assert!(BASE.contains(from), "BASE does not contain {from:?}");
        BASE.replacen(from, to, 1)
    }

    fn build_any(scene: &Scene) -> Result<(usize, f64), SceneError> {
        fn go<const D: usize>(s: &Scene) -> Result<(usize, f64), SceneError> {
            let st = s.build::<D>()?;
            assert_eq!(st.prescribed.len(), st.particles.len());
            assert_eq!(st.body_names.len(), s.bodies.len());
            Ok((st.particles.len(), st.particles.m.iter().sum()))
        }
        match scene.dimension {
            1 => go::<1>(scene),
            2 => go::<2>(scene),
            _ => go::<3>(scene),
        }
    }

    #[test]
    fn every_case_parses_validates_and_builds() {
        let mut files: Vec<_> = std::fs::read_dir(CASES)
            .expect("cases/ directory")
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        files.sort();
        assert!(files.len() >= 3, "expected the example cases in {CASES}");
        for f in files {
            let scene = Scene::from_file(&f).unwrap_or_else(|e| panic!("{e}"));
            let stem = f.file_stem().unwrap().to_str().unwrap();
            assert_eq!(scene.name, stem, "scene.name should match the file name");
            let (n, mass) = build_any(&scene).unwrap_or_else(|e| panic!("{e}"));
            assert!(n > 0 && mass > 0.0);
        }
    }

    /// The commented example in `cases/README.md` uses every field at once: it must get
    /// through the TOML reader (every key known, every type right) and fail only at the first
    /// cross-field rule (`cfl` and `dt` together), so the documentation matches the schema.
    #[test]
    fn readme_example_matches_the_schema() {
        let readme = std::fs::read_to_string(format!("{CASES}/README.md")).unwrap();
        let start = readme.find("```toml\n").expect("a toml block") + "```toml\n".len();
        let block = &readme[start..start + readme[start..].find("```").unwrap()];
        let e = parse(block).unwrap_err();
        assert_eq!(e.field, "time.dt", "{e}");
        // Without dt, and with the limiter's smoothing, it gets to the geometric checks.
        let fixed = block
            .replace("dt = 1e-9 ", "# dt")
            .replace("smoothing = \"tensor\"", "smoothing = \"tensor-limited\"");
        let e = parse(&fixed).unwrap_err();
        assert!(
            e.field.starts_with("bodies") || e.field.starts_with("groups"),
            "{e}"
        );
    }

    #[test]
    fn base_scene_values_and_defaults() {
        let s = parse(BASE).unwrap();
        assert_eq!(s.dimension, 2);
        assert_eq!(s.time.cfl, 0.3);
        assert_eq!(s.time.energy_update, EnergyUpdate::Compatible);
        assert_eq!(s.contact, ContactMode::Continuum);
        assert_eq!(s.viscosity, None);
        assert_eq!(s.output, Output::default());
        assert_eq!(s.discretisation.rcond_threshold, 1e-4);
        assert_eq!(s.materials[0].preset.as_deref(), Some("paper-steel"));
        assert_eq!(s.materials[0].material.name, "steel");
        assert_eq!(s.bodies[0].velocity, vec![0.0, 0.0]);
        assert_eq!(s.walls[0].normal, vec![0.0, 1.0]);
        assert_eq!(s.smoothing_model(), SmoothingModel::Tensor);
        assert_eq!(s.operator_config().correction, Correction::Fpm);

        let st = s.build::<2>().unwrap();
        let p = &st.particles;
        // Substrate 20 x 4 cells, bar 4 x 8 cells (square lattice, unit spacing).
        assert_eq!(p.len(), 80 + 32);
        assert!(p.body[..80].iter().all(|&b| b == 0) && p.body[80..].iter().all(|&b| b == 1));
        assert!(p.material[..80].iter().all(|&m| m == 0) && p.material[80..].iter().all(|&m| m == 1));
        assert!((p.m[0] - 7870.0).abs() < 1e-9 && (p.m[80] - 1000.0).abs() < 1e-9);
        assert!((p.g[0][(0, 0)] - 1.0 / 1.3).abs() < 1e-15 && p.g[0][(0, 1)] == 0.0);
        assert_eq!(p.v[80], Vect::<2>::new(0.0, -1.0));
        assert_eq!(p.id, (0..p.len() as u32).collect::<Vec<_>>());
        // Fixed: the bottom row of the substrate (y = -3.5), 20 particles.
        let fixed: Vec<usize> = (0..p.len()).filter(|&i| st.prescribed[i].is_some()).collect();
        assert_eq!(fixed.len(), 20);
        assert!(fixed.iter().all(|&i| (p.x[i][1] + 3.5).abs() < 1e-12));
        assert_eq!(st.prescribed[fixed[0]], Some(Vect::<2>::zeros()));
        assert_eq!(st.body_names, vec!["substrate", "bar"]);
        assert!(st.domain.is_open());
        // Deterministic.
        let again = s.build::<2>().unwrap();
        assert_eq!(again.particles.x, p.x);
        // Wrong dimension.
        assert_eq!(s.build::<3>().unwrap_err().field, "scene.dimension");
    }

    /// `[stabilisation] hourglass` is off when absent (key or table), read as given, and
    /// reaches the solver configuration.
    #[test]
    fn stabilisation_hourglass_option() {
        assert_eq!(parse(BASE).unwrap().hourglass, None);
        assert_eq!(
            parse(&edit("[time]", "[stabilisation]\n[time]"))
                .unwrap()
                .hourglass,
            None
        );
        let s = parse(&edit("[time]", "[stabilisation]\nhourglass = 0.1\n[time]")).unwrap();
        assert_eq!(s.hourglass, Some(0.1));
        assert_eq!(crate::run::solver_config(&s).hourglass, Some(0.1));
        assert_eq!(crate::run::solver_config(&parse(BASE).unwrap()).hourglass, None);
        // A scene changed in code is re-checked.
        let mut bad = s.clone();
        bad.hourglass = Some(f64::NAN);
        assert_eq!(bad.validate().unwrap_err().field, "stabilisation.hourglass");
    }

    /// `neighbour_skin` and `isolated` default to the solver's defaults, are read as given
    /// and reach the solver configuration; a wrong `isolated` value names its field.
    #[test]
    fn neighbour_skin_and_isolated_options() {
        let base = parse(BASE).unwrap();
        let cfg = crate::run::solver_config(&base);
        assert_eq!(cfg.neighbour_skin, SolverConfig::default().neighbour_skin);
        assert_eq!(cfg.isolated, IsolatedParticles::Stop);
        let s = parse(&edit(
            "correction = \"fpm\"",
            "correction = \"fpm\"\nneighbour_skin = 0.0",
        ))
        .unwrap();
        assert_eq!(crate::run::solver_config(&s).neighbour_skin, 0.0);
        let s = parse(&edit("end = 1.0", "end = 1.0\nisolated = \"ballistic\"")).unwrap();
        assert_eq!(
            crate::run::solver_config(&s).isolated,
            IsolatedParticles::Ballistic
        );
        let e = parse(&edit("end = 1.0", "end = 1.0\nisolated = \"fly\"")).unwrap_err();
        assert!(e.field.contains("isolated"), "{e}");
    }

    #[test]
    fn display_format() {
        let e = parse(&edit("dx = 1.0", "dx = -1.0")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "test.toml: field `discretisation.dx`: must be finite and > 0, got -1"
        );
    }

    /// One case per validation rule: (edit of BASE: from, to), expected field path, a word of
    /// the reason.
    #[test]
    fn validation_errors_name_the_field() {
        let cases: &[(&str, &str, &str, &str)] = &[
            ("dimension = 2", "dimension = 4", "scene.dimension", "1, 2 or 3"),
            ("dimension = 2", "dimension = 0", "scene.dimension", "1, 2 or 3"),
            ("name = \"base\"", "name = \"a/b\"", "scene.name", "folder"),
            ("dx = 1.0", "dx = 0.0", "discretisation.dx", "> 0"),
            ("dx = 1.0", "dx = nan", "discretisation.dx", "finite"),
            ("dx = 1.0", "dx = inf", "discretisation.dx", "finite"),
            (
                "h_over_dx = 1.3",
                "h_over_dx = -1.3",
                "discretisation.h_over_dx",
                "> 0",
            ),
            ("end = 1.0", "end = 0.0", "time.end", "> 0"),
            ("end = 1.0", "end = 1.0\ncfl = 1.5", "time.cfl", "cfl <= 1"),
            ("end = 1.0", "end = 1.0\ncfl = 0.0", "time.cfl", "0 < cfl"),
            ("end = 1.0", "end = 1.0\ndt = -1e-9", "time.dt", "> 0"),
            (
                "end = 1.0",
                "end = 1.0\ndt = 1e-3\ncfl = 0.3",
                "time.dt",
                "not both",
            ),
            (
                "output_times = [0.5]",
                "output_times = [0.5, 2.0]",
                "time.output_times[1]",
                "after the end",
            ),
            (
                "output_times = [0.5]",
                "output_times = [-0.5]",
                "time.output_times[0]",
                "> 0",
            ),
            (
                "output_times = [0.5]",
                "output_every = 0.0",
                "time.output_every",
                "> 0",
            ),
            (
                "velocity = [0.0, -1.0]",
                "velocity = [0.0, -1.0, 0.0]",
                "bodies[1].velocity",
                "3 components",
            ),
            (
                "velocity = [0.0, -1.0]",
                "velocity = [nan, -1.0]",
                "bodies[1].velocity",
                "not finite",
            ),
            (
                "material = \"soft\"",
                "material = \"wood\"",
                "bodies[1].material",
                "no material named `wood`",
            ),
            (
                "name = \"soft\"",
                "name = \"steel\"",
                "materials[1].name",
                "already",
            ),
            (
                "preset = \"paper-steel\"",
                "preset = \"paper-steel\"\nrho0 = 7000.0",
                "materials[0].rho0",
                "not both",
            ),
            ("preset = \"paper-steel\"", "", "materials[0]", "either `preset`"),
            (
                "preset = \"paper-steel\"",
                "preset = \"unobtainium\"",
                "materials[0].preset",
                "unknown preset",
            ),
            ("rho0 = 1000.0\n", "", "materials[1].rho0", "missing field `rho0`"),
            ("rho0 = 1000.0", "rho0 = -1000.0", "materials[1].rho0", "> 0"),
            (
                "shear_modulus = 1e8",
                "shear_modulus = -1e8",
                "materials[1].strength.shear_modulus",
                "> 0",
            ),
            (
                "type = \"box\", min = [-2.0, 0.0], max = [2.0, 8.0]",
                "type = \"disk\", centre = [0.0, 4.0], radius = 0.0",
                "bodies[1].shapes[0].radius",
                "> 0",
            ),
            (
                "type = \"box\", min = [-2.0, 0.0], max = [2.0, 8.0]",
                "type = \"box\", min = [-2.0, 0.0], max = [2.0, 0.0]",
                "bodies[1].shapes[0].max",
                "must exceed",
            ),
            (
                "type = \"box\", min = [-2.0, 0.0], max = [2.0, 8.0]",
                "type = \"box\", min = [-2.0, 0.0], max = [2.0]",
                "bodies[1].shapes[0].max",
                "1 components",
            ),
            (
                "type = \"box\", min = [-2.0, 0.0], max = [2.0, 8.0]",
                "type = \"cylinder\", centre = [0.0, 4.0], axis = [0.0, 1.0], radius = 1.0, length = 2.0",
                "bodies[1].shapes[0].type",
                "only in 3D",
            ),
            (
                "type = \"box\", min = [-2.0, 0.0], max = [2.0, 8.0]",
                "type = \"disk\", centre = [0.0, 4.0]",
                "bodies[1].shapes[0].radius",
                "missing field `radius`",
            ),
            (
                "type = \"box\", min = [-2.0, 0.0], max = [2.0, 8.0]",
                "type = \"disk\", centre = [0.0, 4.0], radius = 1.0, min = [0.0, 0.0]",
                "bodies[1].shapes[0].min",
                "not a field of a disk",
            ),
            (
                "shapes = [ { type = \"box\", min = [-2.0, 0.0], max = [2.0, 8.0] } ]",
                "shapes = [ ]",
                "bodies[1].shapes",
                "at least one shape",
            ),
            (
                "type = \"box\", min = [-2.0, 0.0], max = [2.0, 8.0]",
                "type = \"box\", min = [-2.0, 0.0], max = [2.0, 0.4]",
                "bodies[1].shapes",
                "no lattice point of spacing dx",
            ),
            (
                "type = \"box\", min = [-2.0, 0.0], max = [2.0, 8.0]",
                "type = \"box\", min = [-2.0, -1.0], max = [2.0, 8.0]",
                "bodies[1].shapes",
                "`substrate` (bodies[0]) and `bar` (bodies[1]) overlap",
            ),
            (
                "smoothing = \"tensor\"",
                "smoothing = \"tensor\"\nlimiter = { max_aspect_ratio = 4.0 }",
                "discretisation.limiter",
                "only with",
            ),
            (
                "smoothing = \"tensor\"",
                "smoothing = \"tensor-limited\"",
                "discretisation.limiter",
                "required",
            ),
            (
                "smoothing = \"tensor\"",
                "smoothing = \"tensor-limited\"\nlimiter = { max_aspect_ratio = 0.5 }",
                "discretisation.limiter.max_aspect_ratio",
                ">= 1",
            ),
            (
                "smoothing = \"tensor\"",
                "smoothing = \"tensor-limited\"\nlimiter = { min_length = -1.0 }",
                "discretisation.limiter.min_length",
                "> 0",
            ),
            (
                "smoothing = \"tensor\"",
                "smoothing = \"tensor-limited\"\nlimiter = {}",
                "discretisation.limiter",
                "no limit",
            ),
            (
                "correction = \"fpm\"",
                "correction = \"fpm\"\nrcond_threshold = 2.0",
                "discretisation.rcond_threshold",
                "(0, 1)",
            ),
            (
                "correction = \"fpm\"",
                "correction = \"fpm\"\nneighbour_skin = -0.1",
                "discretisation.neighbour_skin",
                "[0, 1]",
            ),
            (
                "correction = \"fpm\"",
                "correction = \"fpm\"\nneighbour_skin = 2.0",
                "discretisation.neighbour_skin",
                "[0, 1]",
            ),
            (
                "body = \"substrate\"",
                "body = \"table\"",
                "groups[0].body",
                "no body named `table`",
            ),
            (
                "min = [-10.0, -4.0], max = [10.0, -3.0]",
                "min = [-10.0, -4.0], max = [10.0, -3.9]",
                "groups[0].region",
                "captures no particle",
            ),
            (
                "kind = \"fixed\"",
                "kind = \"velocity\"",
                "groups[0].velocity",
                "required",
            ),
            (
                "kind = \"fixed\"",
                "kind = \"fixed\"\nvelocity = [0.0, 0.0]",
                "groups[0].velocity",
                "only with",
            ),
            (
                "kind = \"fixed\"",
                "kind = \"velocity\"\nvelocity = [1.0]",
                "groups[0].velocity",
                "1 components",
            ),
            (
                "normal = [0.0, 2.0]",
                "normal = [0.0, 0.0]",
                "walls[0].normal",
                "non-zero",
            ),
            (
                "normal = [0.0, 2.0]",
                "normal = [0.0, -1.0]",
                "walls[0].normal",
                "behind the wall",
            ),
            (
                "point = [0.0, -4.0]",
                "point = [0.0]",
                "walls[0].point",
                "1 components",
            ),
            (
                "[time]",
                "[domain]\nperiodic = { x = [1.0, -1.0] }\n[time]",
                "domain.periodic.x",
                "lo < hi",
            ),
            (
                "[time]",
                "[domain]\nperiodic = { x = [-10.0, 0.0] }\n[time]",
                "domain.periodic.x",
                "4 support radii",
            ),
            (
                "[time]",
                "[domain]\nperiodic = { z = [-10.0, 10.0] }\n[time]",
                "domain.periodic.z",
                "does not exist",
            ),
            (
                "[time]",
                "[domain]\nperiodic = { y = [-4.0, 20.0] }\n[time]",
                "walls[0].normal",
                "perpendicular",
            ),
            (
                "[time]",
                "[domain]\nperiodic = { x = [-5.0, 20.0] }\n[time]",
                "bodies[0].shapes",
                "outside the periodic",
            ),
            (
                "[time]",
                "[domain]\nperiodic = { x = [-10.0, 10.0, 3.0] }\n[time]",
                "domain.periodic.x",
                "interval",
            ),
            (
                "[time]",
                "[viscosity]\nlinear = -0.5\nquadratic = 1.0\n[time]",
                "viscosity.linear",
                ">= 0",
            ),
            (
                "[time]",
                "[stabilisation]\nhourglass = -0.1\n[time]",
                "stabilisation.hourglass",
                ">= 0",
            ),
            (
                "[time]",
                "[stabilisation]\nhourglass = nan\n[time]",
                "stabilisation.hourglass",
                "finite",
            ),
            (
                "[time]",
                "[stabilisation]\nhourglass = inf\n[time]",
                "stabilisation.hourglass",
                "finite",
            ),
            ("[time]", "[stabilisation]\nhourglass = 0.0\n[time]", "", ""), // valid: off-force
            ("lattice = \"square\"", "lattice = \"hexagonal\"", "", ""),    // valid: see below
            (
                "name = \"bar\"",
                "name = \"substrate\"",
                "bodies[1].name",
                "already",
            ),
            (
                "[[walls]]",
                "[output]\ndirectory = \"\"\n[[walls]]",
                "output.directory",
                "empty",
            ),
        ];
        for (from, to, field, word) in cases {
            let text = edit(from, to);
            match parse(&text) {
                Ok(_) if field.is_empty() => {}
                Ok(_) => panic!("{from:?} -> {to:?}: expected an error at {field}"),
                Err(e) => {
                    assert_eq!(&e.field, field, "{from:?} -> {to:?}: {e}");
                    assert!(
                        e.reason.contains(word),
                        "{from:?} -> {to:?}: reason {:?} lacks {word:?}",
                        e.reason
                    );
                    assert_eq!(e.file, "test.toml");
                }
            }
        }
    }

    #[test]
    fn validation_errors_in_1d_and_3d() {
        let one_d = r#"
[scene]
name = "one"
dimension = 1
[discretisation]
dx = 1.0
lattice = "square"
h_over_dx = 1.3
smoothing = "constant-scalar"
correction = "fpm"
[time]
end = 1.0
[[materials]]
name = "m"
preset = "paper-steel"
[[bodies]]
name = "b"
material = "m"
velocity = [1.0]
shapes = [ { type = "box", min = [0.0], max = [10.0] } ]
"#;
        let s = parse(one_d).unwrap();
        assert_eq!(s.build::<1>().unwrap().particles.len(), 10);
        for (from, to, field) in [
            (
                "lattice = \"square\"",
                "lattice = \"hexagonal\"",
                "discretisation.lattice",
            ),
            (
                "{ type = \"box\", min = [0.0], max = [10.0] }",
                "{ type = \"sphere\", centre = [0.0], radius = 3.0 }",
                "bodies[0].shapes[0].type",
            ),
            ("velocity = [1.0]", "velocity = [1.0, 0.0]", "bodies[0].velocity"),
        ] {
            let e = parse(&one_d.replacen(from, to, 1)).unwrap_err();
            assert_eq!(e.field, field, "{e}");
        }
        let three_d = one_d
            .replace("dimension = 1", "dimension = 3")
            .replace("velocity = [1.0]", "velocity = [0.0, 0.0, 1.0]")
            .replace(
                "{ type = \"box\", min = [0.0], max = [10.0] }",
                "{ type = \"cylinder\", centre = [0.0, 0.0, 0.0], axis = [0.0, 0.0, 2.0], radius = 3.0, length = 6.0 }",
            );
        let s = parse(&three_d).unwrap();
        match &s.bodies[0].shapes[0] {
            Shape::Cylinder { axis, .. } => assert_eq!(axis, &vec![0.0, 0.0, 1.0]),
            other => panic!("{other:?}"),
        }
        s.build::<3>().unwrap();
        for (from, to, field) in [
            ("axis = [0.0, 0.0, 2.0]", "axis = [0.0, 0.0, 0.0]", "bodies[0].shapes[0].axis"),
            ("length = 6.0", "length = 0.0", "bodies[0].shapes[0].length"),
            (
                "type = \"cylinder\", centre = [0.0, 0.0, 0.0], axis = [0.0, 0.0, 2.0], radius = 3.0, length = 6.0",
                "type = \"disk\", centre = [0.0, 0.0, 0.0], radius = 3.0",
                "bodies[0].shapes[0].type",
            ),
        ] {
            let e = parse(&three_d.replacen(from, to, 1)).unwrap_err();
            assert_eq!(e.field, field, "{e}");
        }
    }

    /// Errors the TOML reader finds: syntax, wrong types, unknown and missing fields.
    #[test]
    fn toml_errors_name_the_field() {
        let cases: &[(&str, &str, &str, &str)] = &[
            ("dx = 1.0", "dx = \"one\"", "discretisation.dx", "invalid type"),
            (
                "dimension = 2",
                "dimension = 2.0",
                "scene.dimension",
                "invalid type",
            ),
            (
                "dimension = 2",
                "dimension = 2\ncolour = \"red\"",
                "scene.colour",
                "unknown field",
            ),
            ("[time]", "[tiem]\nend = 1.0\n[time]", "tiem", "unknown field"),
            ("dx = 1.0\n", "", "discretisation.dx", "missing field `dx`"),
            ("end = 1.0\n", "", "time.end", "missing field `end`"),
            (
                "velocity = [0.0, -1.0]",
                "velocity = [0.0, \"down\"]",
                "bodies[1].velocity[1]",
                "invalid type",
            ),
            (
                "velocity = [0.0, -1.0]",
                "velocity = -1.0",
                "bodies[1].velocity",
                "invalid type",
            ),
            (
                "type = \"box\", min = [-2.0, 0.0], max = [2.0, 8.0]",
                "type = \"box\", min = [-2.0, 0.0], max = [2.0, 8.0], colour = 1",
                "bodies[1].shapes[0].colour",
                "unknown field",
            ),
            (
                "type = \"box\", min = [-2.0, 0.0], max = [2.0, 8.0]",
                "type = \"boxx\", min = [-2.0, 0.0], max = [2.0, 8.0]",
                "bodies[1].shapes[0].type",
                "unknown variant",
            ),
            (
                "type = \"box\", min = [-2.0, 0.0], max = [2.0, 8.0]",
                "type = \"disk\", centre = [0.0, 4.0], radius = \"big\"",
                "bodies[1].shapes[0].radius",
                "invalid type",
            ),
            (
                "smoothing = \"tensor\"",
                "smoothing = \"tensorial\"",
                "discretisation.smoothing",
                "unknown variant",
            ),
            (
                "correction = \"fpm\"",
                "correction = 3",
                "discretisation.correction",
                "",
            ),
            (
                "eos = { type = \"linear\", bulk_modulus = 1e9 }",
                "eos = { type = \"linear\" }",
                "materials[1].eos.bulk_modulus",
                "missing field",
            ),
            (
                "eos = { type = \"linear\", bulk_modulus = 1e9 }",
                "eos = { type = \"linear\", bulk_modulus = 1e9, c0 = 1.0 }",
                "materials[1].eos.c0",
                "unknown field",
            ),
            (
                "eos = { type = \"linear\", bulk_modulus = 1e9 }",
                "eos = { type = \"stiffened-gas\" }",
                "materials[1].eos.type",
                "unknown variant",
            ),
            (
                "kind = \"fixed\"",
                "kind = \"glued\"",
                "groups[0].kind",
                "unknown variant",
            ),
            (
                "[[walls]]",
                "[output]\nvtk = \"yes\"\n[[walls]]",
                "output.vtk",
                "invalid type",
            ),
            (
                "[[walls]]",
                "[contact]\nmode = \"sticky\"\n[[walls]]",
                "contact.mode",
                "unknown variant",
            ),
            (
                "[[walls]]",
                "[viscosity]\nlinear = 0.5\n[[walls]]",
                "viscosity.quadratic",
                "missing field",
            ),
            (
                "[[walls]]",
                "[stabilisation]\nhourglas = 0.1\n[[walls]]",
                "stabilisation.hourglas",
                "unknown field",
            ),
            (
                "[[walls]]",
                "[stabilisation]\nhourglass = \"on\"\n[[walls]]",
                "stabilisation.hourglass",
                "",
            ),
            ("normal = [0.0, 2.0]\n", "", "walls[0].normal", "missing field"),
            (
                "[scene]\nname = \"base\"\n",
                "[scene]\n",
                "scene.name",
                "missing field",
            ),
            (
                "dimension = 2",
                "dimension = 99999999999999999999",
                "scene.dimension",
                "",
            ),
            // Syntax errors: located by the text around them.
            ("dx = 1.0", "dx = 1.0.0", "discretisation.dx", "line "),
            ("dx = 1.0", "dx = ", "discretisation.dx", "line "),
            ("[time]", "[time", "time", "line "),
            (
                "normal = [0.0, 2.0]",
                "normal = [0.0, 2.0",
                "walls[0].normal",
                "line ",
            ),
            ("dx = 1.0", "dx = 1.0\ndx = 2.0", "discretisation.dx", "line "),
        ];
        for (from, to, field, word) in cases {
            let text = edit(from, to);
            let e = parse(&text).expect_err(&format!("{from:?} -> {to:?} should fail"));
            assert_eq!(&e.field, field, "{from:?} -> {to:?}: {e}");
            assert!(e.reason.contains(word), "{from:?} -> {to:?}: {e}");
        }
        // Positions are reported.
        let e = parse(&edit("dx = 1.0", "dx = \"one\"")).unwrap_err();
        let line = BASE.lines().position(|l| l.starts_with("dx = ")).unwrap() + 1;
        assert!(e.reason.ends_with(&format!("(line {line}, column 6)")), "{e}");
        // Empty and missing sections.
        let e = parse("").unwrap_err();
        assert_eq!(e.field, "scene", "{e}");
        let e = parse("[scene]\nname = \"x\"\ndimension = 2\n").unwrap_err();
        assert_eq!(e.field, "discretisation", "{e}");
    }

    /// No input panics: every truncation of a valid file, and every single-byte corruption at
    /// a sample of positions, gives a scene or a SceneError.
    #[test]
    fn never_panics_on_mangled_input() {
        let text = BASE;
        let mut errors = 0;
        for cut in (0..=text.len()).filter(|&i| text.is_char_boundary(i)) {
            if parse(&text[..cut]).is_err() {
                errors += 1;
            }
        }
        assert!(errors > 0);
        let bytes = text.as_bytes();
        for pos in (0..bytes.len()).step_by(3) {
            for b in [b'"', b'[', b'=', b'\n', b'-', b'9', b'x', 0xFF] {
                let mut m = bytes.to_vec();
                m[pos] = b;
                if let Ok(s) = String::from_utf8(m) {
                    let _ = parse(&s);
                }
            }
        }
        // Absurd but syntactically valid values.
        for (from, to) in [
            ("dx = 1.0", "dx = 1e-300"),
            ("dx = 1.0", "dx = 1e300"),
            ("max = [2.0, 8.0]", "max = [1e308, 8.0]"),
            ("h_over_dx = 1.3", "h_over_dx = 1e308"),
            ("[time]", "[domain]\nperiodic = { x = [-1e308, 1e308] }\n[time]"),
            ("[time]", "[domain]\nperiodic = { x = [-inf, inf] }\n[time]"),
            ("end = 1.0", "end = 1.0\noutput_every = 1e-300"),
        ] {
            let s = parse(&edit(from, to));
            if let Ok(s) = s {
                let _ = s.output_schedule();
            }
        }
        assert!(Scene::from_file(Path::new("/nonexistent/scene.toml")).is_err());
        // Deep nesting (the reader's recursion limit) and a long line.
        for depth in [50, 100_000] {
            let deep = format!("{}\nx = {}{}\n", BASE, "[".repeat(depth), "]".repeat(depth));
            assert!(parse(&deep).is_err());
            let deep = format!(
                "{}\nx = {}1{}\n",
                BASE,
                "{ a = ".repeat(depth),
                " }".repeat(depth)
            );
            assert!(parse(&deep).is_err());
        }
        assert!(parse(&format!("{BASE}\n# {}\n", "é".repeat(100_000))).is_ok());
    }

    #[test]
    fn box_and_disk_count_and_mass() {
        // Square lattice, dx = 0.5: a 6 x 4 box holds exactly 12 x 8 particles and its mass
        // rho0 * 24 exactly; a disk of radius R holds N with |N dx^2 - pi R^2| <= 4 pi R d,
        // d = dx / sqrt(2) (the shell of cells the boundary cuts, see geometry::fill), and the
        // mass is rho0 N dx^2.
        let text = |shape: &str, lattice: &str| {
            format!(
                r#"
[scene]
name = "count"
dimension = 2
[discretisation]
dx = 0.5
lattice = "{lattice}"
h_over_dx = 1.3
smoothing = "density-scaled"
correction = "gradient-only"
[time]
end = 1.0
[[materials]]
name = "m"
preset = "aluminium-howell-ball"
[[bodies]]
name = "b"
material = "m"
shapes = [ {shape} ]
"#
            )
        };
        let rho0 = 2785.0;
        let s = parse(&text(
            "{ type = \"box\", min = [1.0, -2.0], max = [7.0, 2.0] }",
            "square",
        ))
        .unwrap();
        let st = s.build::<2>().unwrap();
        assert_eq!(st.particles.len(), 12 * 8);
        let mass: f64 = st.particles.m.iter().sum();
        assert!((mass - rho0 * 24.0).abs() < 1e-9 * mass);
        let SmoothingModel::DensityScaled { eta } = s.smoothing_model() else {
            panic!()
        };
        assert!((eta - 1.3).abs() < 1e-14);

        for lattice in ["square", "hexagonal"] {
            for (r, c) in [(5.0, "[0.0, 0.0]"), (7.3, "[0.1, 0.35]")] {
                let shape = format!("{{ type = \"disk\", centre = {c}, radius = {r} }}");
                let s = parse(&text(&shape, lattice)).unwrap();
                let st = s.build::<2>().unwrap();
                let v = s.volume_per_particle();
                let d = s.discretisation.lattice.cell_circumradius(2, 0.5);
                let area = std::f64::consts::PI * r * r;
                let n = st.particles.len() as f64;
                assert!(
                    (n * v - area).abs() <= 4.0 * std::f64::consts::PI * r * d,
                    "{lattice} r {r}: {n}"
                );
                let mass: f64 = st.particles.m.iter().sum();
                assert!((mass - rho0 * n * v).abs() < 1e-9 * mass);
                // Density-scaled smoothing gives h = h_over_dx dx at the initial density.
                let SmoothingModel::DensityScaled { eta } = s.smoothing_model() else {
                    panic!()
                };
                assert!((eta * v.sqrt() - 1.3 * 0.5).abs() < 1e-12);
            }
        }
    }

    #[test]
    fn hexagonal_nearest_neighbour_distance_is_dx() {
        let s = parse(&edit("lattice = \"square\"", "lattice = \"hexagonal\"")).unwrap();
        let st = s.build::<2>().unwrap();
        let x = &st.particles.x;
        // Within the bar (body 1): every particle's nearest neighbour is at dx = 1.
        let bar: Vec<_> = (0..x.len()).filter(|&i| st.particles.body[i] == 1).collect();
        for &i in &bar {
            let nearest = bar
                .iter()
                .filter(|&&j| j != i)
                .map(|&j| (x[i] - x[j]).norm())
                .fold(f64::INFINITY, f64::min);
            assert!((nearest - 1.0).abs() < 1e-12, "{nearest}");
        }
        assert!((st.particles.m[0] - 7870.0 * 0.5 * 3f64.sqrt()).abs() < 1e-9);
    }

    #[test]
    fn overlap_by_distance_names_both_bodies() {
        // Hexagonal rows: the substrate's top row at y = -0.03 and the bar's first row at
        // y = sqrt(3)/4 = 0.433, straight above it: 0.463 dx apart although the boxes only touch.
        let text = edit("lattice = \"square\"", "lattice = \"hexagonal\"").replace(
            "min = [-10.0, -4.0], max = [10.0, 0.0]",
            "min = [-10.0, -3.927], max = [10.0, 0.0]",
        );
        let e = parse(&text).unwrap_err();
        assert_eq!(e.field, "bodies[1].shapes", "{e}");
        assert!(
            e.reason
                .contains("`substrate` (bodies[0]) and `bar` (bodies[1]) overlap"),
            "{e}"
        );
        assert!(e.reason.contains("closer than 0.5 dx"), "{e}");
    }

    #[test]
    fn velocity_field_and_schedule() {
        let text = edit(
            "velocity = [0.0, -1.0]",
            "velocity = [0.0, -1.0]\nvelocity_field = { type = \"sine\", amplitude = 2.0, wavelength = 8.0, direction = 1, component = 0 }",
        )
        .replace("output_times = [0.5]", "output_times = [0.5, 0.25]\noutput_every = 0.25");
        let s = parse(&text).unwrap();
        assert_eq!(s.time.output_times, vec![0.25, 0.5]);
        assert_eq!(s.output_schedule(), vec![0.25, 0.5, 0.75, 1.0]);
        let st = s.build::<2>().unwrap();
        for i in 0..st.particles.len() {
            let (x, v) = (st.particles.x[i], st.particles.v[i]);
            if st.particles.body[i] == 1 {
                let expect = 2.0 * (2.0 * std::f64::consts::PI * x[1] / 8.0).sin();
                assert!((v[0] - expect).abs() < 1e-12 && v[1] == -1.0);
            } else {
                assert_eq!(v, Vect::<2>::zeros());
            }
        }
        let bad = text.replace("direction = 1", "direction = -1");
        assert_eq!(
            parse(&bad).unwrap_err().field,
            "bodies[1].velocity_field.direction"
        );
        let bad = text.replace("component = 0", "component = 2");
        assert_eq!(
            parse(&bad).unwrap_err().field,
            "bodies[1].velocity_field.component"
        );
        let bad = text.replace("wavelength = 8.0", "wavelength = 0.0");
        assert_eq!(
            parse(&bad).unwrap_err().field,
            "bodies[1].velocity_field.wavelength"
        );
    }

    #[test]
    fn periodic_domain_and_groups() {
        // Periodic in x over the substrate's width: allowed (the wall normal is along y).
        let text = edit("[time]", "[domain]\nperiodic = { x = [-10.0, 10.0] }\n[time]");
        let s = parse(&text).unwrap();
        let st = s.build::<2>().unwrap();
        assert_eq!(st.domain.periodic[0], Some((-10.0, 10.0)));
        assert_eq!(st.domain.periodic[1], None);
        // A periodic length that does not fit the lattice: hexagonal rows are sqrt(3)/2 dx
        // apart, the first half a row above the lower bound; 21 rows in a period of 17.8 dx
        // put the last row 0.48 dx below the image of the first, with the same shift.
        let hex = |period: f64| {
            format!(
                r#"
[scene]
name = "hex"
dimension = 2
[domain]
periodic = {{ y = [0.0, {period}] }}
[discretisation]
dx = 1.0
lattice = "hexagonal"
h_over_dx = 1.3
smoothing = "tensor"
correction = "fpm"
[time]
end = 1.0
[[materials]]
name = "m"
preset = "paper-steel"
[[bodies]]
name = "slab"
material = "m"
shapes = [ {{ type = "box", min = [0.0, 0.0], max = [20.0, {period}] }} ]
"#
            )
        };
        let e = parse(&hex(17.8)).unwrap_err();
        assert!(e.reason.contains("meets itself"), "{e}");
        assert_eq!(e.field, "bodies[0].shapes");
        // 20 rows in 20 row spacings fit exactly.
        let st = parse(&hex(20.0 * 0.5 * 3f64.sqrt()))
            .unwrap()
            .build::<2>()
            .unwrap();
        assert_eq!(st.particles.len(), 10 * 20 + 10 * 19);
        // Two groups prescribing a particle differently.
        let two = edit(
            "[[walls]]",
            "[[groups]]\nbody = \"substrate\"\nregion = { type = \"box\", min = [-10.0, -4.0], max = [0.0, 0.0] }\nkind = \"velocity\"\nvelocity = [1.0, 0.0]\n\n[[walls]]",
        );
        assert_eq!(parse(&two).unwrap_err().field, "groups[1].region");
        // Overlapping fixed groups are fine.
        let same = two.replace("kind = \"velocity\"\nvelocity = [1.0, 0.0]", "kind = \"fixed\"");
        let st = parse(&same).unwrap().build::<2>().unwrap();
        assert_eq!(
            st.prescribed.iter().filter(|p| p.is_some()).count(),
            20 + 10 * 4 - 10
        );
    }
}
