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

mod build;
mod convert;
pub mod limits;
mod raw;
mod schema;
#[cfg(test)]
mod test_scenes;
mod toml_errors;
mod validate;

use std::path::Path;

use serde::Deserialize;
use thiserror::Error;
use toml::de::DeTable;
use toml::Spanned;

#[cfg(doc)]
use crate::geometry::Shape;
use crate::operator::OperatorConfig;
use crate::smoothing::SmoothingModel;
use crate::solver::Geometry;
pub use crate::solver::{ContactMode, EnergyUpdate, Viscosity};

use build::FillCache;
pub use build::{BodyVolume, InitialState};
pub use schema::{
    Body, Discretisation, Group, GroupKind, MassRule, Output, Probe, Profile, SceneDomain, SceneMaterial,
    SineField, SmoothingKind, TimeControl, VelocityField, Wall,
};

use convert::Ctx;
use raw::RawFile;
use toml_errors::toml_error;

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

/// A validated scene. Fields mirror the TOML schema (`cases/README.md`) with defaults filled;
/// vectors have `dimension` components. After changing fields in code, call
/// [`Scene::validate`] (or [`Scene::build`], which validates).
#[derive(Clone, Debug, PartialEq)]
pub struct Scene {
    /// `[scene] name`: used for output folder names (ASCII letters, digits, `-`, `_`, `.`;
    /// not starting with `.`).
    pub name: String,
    /// `[scene] dimension`: 1 (uniaxial strain), 2 (plane strain, or axisymmetric with
    /// `geometry = "rz"`) or 3.
    pub dimension: usize,
    /// `[scene] geometry` (optional, default `"cartesian"`): `"rz"` (or `"axisymmetric"`, with
    /// `dimension = 2`) puts the particles in the meridional half-plane: coordinates `(r, z)`
    /// (axis 0 is `r >= 0`, axis 1 is `z`), a box is a cylinder or a tube, a disk centred on
    /// the axis a sphere; the parts of shapes at `r < 0` are ignored, and particle masses are
    /// per radian, `rho0 r A` (METHOD.md §16).
    pub geometry: Geometry,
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
    /// `[stabilisation] reset_strain`: renew the hourglass reference when a particle's Green
    /// strain since the reference exceeds this (`SolverConfig::hourglass_reset_strain`);
    /// `None` = never. Finite and `> 0`, only with `hourglass`.
    pub hourglass_reset_strain: Option<f64>,
    /// `[[materials]]`, in file order (a particle's material id indexes this list).
    pub materials: Vec<SceneMaterial>,
    /// `[[bodies]]`, in file order (a particle's body id indexes this list).
    pub bodies: Vec<Body>,
    /// `[[groups]]`: prescribed particles.
    pub groups: Vec<Group>,
    /// `[[walls]]`: rigid frictionless walls.
    pub walls: Vec<Wall>,
    /// `[[probes]]`: material points whose history is written at every output.
    pub probes: Vec<Probe>,
    /// `[[profiles]]`: segments along which fields are sampled at every output.
    pub profiles: Vec<Profile>,
    /// `[output]`.
    pub output: Output,
    /// File name (or source name) for messages.
    pub source: String,
    /// The bodies filled by the last [`Scene::validate`], for the next [`Scene::build`].
    fill_cache: FillCache,
}

const AXES: [&str; 3] = ["x", "y", "z"];

impl Scene {
    /// Parse and validate a scene file. The file name is used in messages. Files larger than
    /// [`limits::MAX_SCENE_FILE_BYTES`] are refused without being read whole (a bounded read,
    /// so that `/dev/zero` or a huge file cannot exhaust memory).
    pub fn from_file(path: &Path) -> Result<Scene, SceneError> {
        use std::io::Read;
        let source = path.display().to_string();
        let err = |reason: String| SceneError {
            file: source.clone(),
            field: String::new(),
            reason,
        };
        let cap = limits::MAX_SCENE_FILE_BYTES;
        let file = std::fs::File::open(path).map_err(|e| err(format!("cannot read the scene file: {e}")))?;
        if let Ok(meta) = file.metadata() {
            if meta.is_file() && meta.len() > cap {
                return Err(err(format!(
                    "the scene file is {} bytes, more than the limit of {cap} bytes",
                    meta.len()
                )));
            }
        }
        // Devices and pipes report no size: read at most one byte past the cap.
        let mut bytes = Vec::new();
        file.take(cap + 1)
            .read_to_end(&mut bytes)
            .map_err(|e| err(format!("cannot read the scene file: {e}")))?;
        if bytes.len() as u64 > cap {
            return Err(err(format!(
                "the scene file holds more than {cap} bytes, the limit for a scene file"
            )));
        }
        let text = String::from_utf8(bytes).map_err(|e| err(format!("not UTF-8 text: {e}")))?;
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
}

#[cfg(test)]
mod tests {
    use super::test_scenes::*;
    use super::*;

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
    fn display_format() {
        let e = parse(&edit("dx = 1.0", "dx = -1.0")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "test.toml: field `discretisation.dx`: must be finite and > 0, got -1"
        );
    }
}
