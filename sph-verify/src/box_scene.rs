//! Scenes of boxes (and disks and annuli) built in code: how the checks that run a solver on lattice
//! blocks get it. A [`BoxScene`] becomes scene text (the same reader and validation as a case
//! file), its materials and the run's settings are then set on the [`Scene`] value, and the
//! solver comes from [`sph_core::run::build_solver`]: one lattice builder for every check.

use sph_core::geometry::Shape;
use sph_core::material::Material;
use sph_core::scene::{Scene, SceneMaterial, SmoothingKind};
use sph_core::SmoothingModel;

/// One body: a shape of material `material` (an index into [`BoxScene::materials`]) moving at
/// `velocity`.
#[derive(Clone, Debug)]
pub struct BoxBody {
    /// Body name.
    pub name: String,
    /// Its shape: a box, or a disk (or annulus) in 2D.
    pub shape: Shape,
    /// Index of its material.
    pub material: usize,
    /// Uniform initial velocity.
    pub velocity: Vec<f64>,
}

impl BoxBody {
    /// The body `name` in the box `[min, max]` of material 0, moving at `velocity`.
    pub fn new(name: &str, min: Vec<f64>, max: Vec<f64>, velocity: Vec<f64>) -> Self {
        Self {
            name: name.to_owned(),
            shape: Shape::Box { min, max },
            material: 0,
            velocity,
        }
    }

    /// The body `name` in the disk of `centre` and `radius` (2D) of material 0, moving at
    /// `velocity`.
    pub fn disk(name: &str, centre: Vec<f64>, radius: f64, velocity: Vec<f64>) -> Self {
        Self::annulus(name, centre, 0.0, radius, velocity)
    }

    /// The body `name` in the annulus `inner < |x - centre| < radius` (2D; `inner = 0`: the
    /// disk) of material 0, moving at `velocity`.
    pub fn annulus(name: &str, centre: Vec<f64>, inner: f64, radius: f64, velocity: Vec<f64>) -> Self {
        Self {
            name: name.to_owned(),
            shape: Shape::Disk {
                centre,
                radius,
                inner_radius: inner,
            },
            material: 0,
            velocity,
        }
    }

    /// The same body of material `k`.
    pub fn of_material(self, k: usize) -> Self {
        Self { material: k, ..self }
    }
}

/// Bodies on one square lattice of spacing `dx` (`h = h_over_dx dx`, mass `rho0 dx^D`),
/// anchored at `origin` (`discretisation.lattice_origin`) or, without one, at each body's
/// lower bounding-box corner.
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
    /// The materials (distinct names).
    pub materials: Vec<Material>,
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
    /// themselves), lattice masses (`masses = "lattice"`) and the defaults of every other
    /// key (fpm, tensor smoothing, `cfl` 0.3);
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
        text += "[time]\nend = 1.0\n";
        // Placeholder presets: the materials are set on the value below.
        for k in 0..self.materials.len() {
            text += &format!("[[materials]]\nname = \"m{k}\"\npreset = \"paper-steel\"\n");
        }
        for b in &self.bodies {
            let shape = match &b.shape {
                Shape::Box { min, max } => {
                    format!("type = \"box\", min = {}, max = {}", toml_vec(min), toml_vec(max))
                }
                Shape::Disk {
                    centre,
                    radius,
                    inner_radius,
                } => {
                    format!(
                        "type = \"disk\", centre = {}, radius = {radius:e}, \
                         inner_radius = {inner_radius:e}",
                        toml_vec(centre)
                    )
                }
                other => return Err(format!("BoxScene has no {} bodies", other.kind())),
            };
            // Lattice masses: these blocks stand for the checks' former hand-built lattices
            // (rho0 dx^D per particle), whose committed results they reproduce; case files
            // get the nominal masses (METHOD.md §14.5).
            text += &format!(
                "[[bodies]]\nname = \"{}\"\nmaterial = \"m{}\"\nvelocity = {}\n\
                 masses = \"lattice\"\nshapes = [ {{ {shape} }} ]\n",
                b.name,
                b.material,
                toml_vec(&b.velocity),
            );
        }
        let mut s = Scene::from_toml_str(&text, &self.name).map_err(|e| e.to_string())?;
        for (sm, m) in s.materials.iter_mut().zip(&self.materials) {
            *sm = SceneMaterial {
                name: m.name.clone(),
                preset: None,
                material: m.clone(),
            };
        }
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
