//! Scenes of axis-aligned boxes built in code: how the checks that run a solver on lattice
//! blocks get it. A [`BoxScene`] becomes scene text (the same reader and validation as a case
//! file), its material and the run's settings are then set on the [`Scene`] value, and the
//! solver comes from [`sph_core::run::build_solver`]: one lattice builder for every check.

use sph_core::material::Material;
use sph_core::scene::{Scene, SceneMaterial, SmoothingKind};
use sph_core::SmoothingModel;

/// One body: the box `min < x < max` moving at `velocity`.
#[derive(Clone, Debug)]
pub struct BoxBody {
    /// Body name.
    pub name: String,
    /// Lower corner (`dim` components).
    pub min: Vec<f64>,
    /// Upper corner.
    pub max: Vec<f64>,
    /// Uniform initial velocity.
    pub velocity: Vec<f64>,
}

impl BoxBody {
    /// The body `name` in the box `[min, max]`, moving at `velocity`.
    pub fn new(name: &str, min: Vec<f64>, max: Vec<f64>, velocity: Vec<f64>) -> Self {
        Self {
            name: name.to_owned(),
            min,
            max,
            velocity,
        }
    }
}

/// Boxes of one material on one square lattice of spacing `dx` (`h = h_over_dx dx`, mass
/// `rho0 dx^D`), anchored at `origin` (`discretisation.lattice_origin`) or, without one, at
/// each body's lower corner.
#[derive(Clone, Debug)]
pub struct BoxScene {
    /// Scene name (in messages).
    pub name: String,
    /// Dimension, 1 to 3.
    pub dim: usize,
    /// Lattice spacing (m).
    pub dx: f64,
    /// Smoothing length over `dx`.
    pub h_over_dx: f64,
    /// The global lattice origin, if any.
    pub origin: Option<Vec<f64>>,
    /// The material of every body.
    pub material: Material,
    /// The bodies.
    pub bodies: Vec<BoxBody>,
}

/// A TOML array of numbers (`{:e}` prints the shortest text that reads back to the same f64).
fn toml_vec(v: &[f64]) -> String {
    let c: Vec<String> = v.iter().map(|c| format!("{c:e}")).collect();
    format!("[{}]", c.join(", "))
}

impl BoxScene {
    /// The scene, validated, with end time 1 s and no outputs (the checks step it
    /// themselves) and the defaults of every other key (fpm, tensor smoothing, `cfl` 0.3);
    /// change fields and call [`Scene::validate`] again.
    pub fn scene(&self) -> Result<Scene, String> {
        let mut text = format!(
            "[scene]\nname = \"{}\"\ndimension = {}\n\
             [discretisation]\ndx = {:e}\nlattice = \"square\"\nh_over_dx = {:e}\n\
             smoothing = \"tensor\"\ncorrection = \"fpm\"\n",
            self.name, self.dim, self.dx, self.h_over_dx
        );
        if let Some(o) = &self.origin {
            text += &format!("lattice_origin = {}\n", toml_vec(o));
        }
        // A placeholder preset: the material is set on the value below.
        text += "[time]\nend = 1.0\n[[materials]]\nname = \"m\"\npreset = \"paper-steel\"\n";
        for b in &self.bodies {
            text += &format!(
                "[[bodies]]\nname = \"{}\"\nmaterial = \"m\"\nvelocity = {}\n\
                 shapes = [ {{ type = \"box\", min = {}, max = {} }} ]\n",
                b.name,
                toml_vec(&b.velocity),
                toml_vec(&b.min),
                toml_vec(&b.max)
            );
        }
        let mut s = Scene::from_toml_str(&text, &self.name).map_err(|e| e.to_string())?;
        s.materials[0] = SceneMaterial {
            name: self.material.name.clone(),
            preset: None,
            material: self.material.clone(),
        };
        s.validate().map_err(|e| e.to_string())?;
        Ok(s)
    }
}

/// The scene's smoothing key of a model: `constant-scalar` or `tensor` (the models whose
/// scene mapping [`Scene::smoothing_model`] gives back exactly; the others carry parameters
/// the scene derives).
pub fn smoothing_kind(m: SmoothingModel) -> Result<SmoothingKind, String> {
    match m {
        SmoothingModel::ConstantScalar => Ok(SmoothingKind::ConstantScalar),
        SmoothingModel::Tensor => Ok(SmoothingKind::Tensor),
        other => Err(format!("no scene smoothing key gives exactly {other:?}")),
    }
}
