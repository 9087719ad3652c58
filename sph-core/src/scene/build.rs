//! Filling the bodies with lattices and the checks that need the particles; the initial
//! state for the solver.

use std::collections::HashMap;
use std::fmt;
use std::sync::{Arc, Mutex, MutexGuard, PoisonError};

use super::schema::MassRule;
use super::validate::{fmt_point, num};
use super::{Scene, SceneError, AXES};
use crate::domain::Domain;
use crate::geometry::{self, BOUNDARY_TOLERANCE, MAX_LATTICE_POINTS};
use crate::linalg::Vect;
use crate::material::Material;
use crate::particles::Particles;
use crate::smoothing::SmoothingModel;
use crate::solver::Geometry;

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

/// A body's nominal volume (what its shapes say) against the volume its lattice points fill
/// and the volume its masses give (`sum m / rho0`); per radian in RZ. See
/// [`Scene::body_volumes`] and METHOD.md §14.5.
#[derive(Clone, Debug, PartialEq)]
pub struct BodyVolume {
    /// Body name.
    pub name: String,
    /// The shapes' volume, if the body is one shape with a closed form (a union of several
    /// shapes may overlap: `None`).
    pub nominal: Option<f64>,
    /// The lattice's volume: the volume per lattice point summed over the body's particles
    /// (in RZ weighted by each particle's initial `r`).
    pub lattice: f64,
    /// `sum m_i / rho0` over the body's particles: `nominal` where the masses were scaled
    /// to it, `lattice` otherwise.
    pub filled: f64,
    /// `sum m_i`.
    pub mass: f64,
    /// The factor the lattice masses were multiplied by (1 where they were kept).
    pub mass_scale: f64,
}

impl BodyVolume {
    /// `lattice / nominal - 1`, if the nominal volume is known: how far the lattice misses
    /// the geometry.
    pub fn rel_diff(&self) -> Option<f64> {
        self.nominal.map(|v| self.lattice / v - 1.0)
    }

    /// `filled / nominal - 1`, if the nominal volume is known: how far the body's mass is
    /// from `rho0` times its nominal volume (0 to round-off where the masses were scaled).
    pub fn mass_rel_diff(&self) -> Option<f64> {
        self.nominal.map(|v| self.filled / v - 1.0)
    }
}

/// Lattice fits closer than this to the nominal volume are round-off: such bodies keep
/// their lattice masses bit for bit ([`MassRule::Nominal`]).
const MASS_SCALE_ROUNDOFF: f64 = 1e-9;

/// The particles of a scene before they become `Particles<D>`.
pub(super) struct Filled {
    x: Vec<[f64; 3]>,
    body: Vec<u32>,
    prescribed: Vec<Option<Vec<f64>>>,
}

/// The bodies as [`Scene::validate`] last filled them, keyed by the scene fields the fill
/// reads ([`Scene::fill_key`]), so that [`Scene::build`] of the unchanged scene takes them
/// instead of filling the lattice again (callers validate a scene after changing it in code,
/// then build it). Not part of the scene's value: every cache compares equal.
#[derive(Default)]
pub(super) struct FillCache(Mutex<Option<(String, Arc<Filled>)>>);

impl FillCache {
    fn slot(&self) -> MutexGuard<'_, Option<(String, Arc<Filled>)>> {
        // The slot is only ever replaced whole, so a poisoned lock still holds a valid value.
        self.0.lock().unwrap_or_else(PoisonError::into_inner)
    }

    fn put(&self, key: String, filled: Arc<Filled>) {
        *self.slot() = Some((key, filled));
    }

    /// The cached fill if it was made for `key`; the cache is emptied either way (a built
    /// scene does not keep a second copy of its particles).
    fn take(&self, key: &str) -> Option<Arc<Filled>> {
        self.slot().take().filter(|(k, _)| k == key).map(|(_, f)| f)
    }

    #[cfg(test)]
    fn holds(&self, key: &str) -> bool {
        self.slot().as_ref().is_some_and(|(k, _)| k == key)
    }
}

impl Clone for FillCache {
    fn clone(&self) -> Self {
        Self(Mutex::new(self.slot().clone()))
    }
}

impl PartialEq for FillCache {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl fmt::Debug for FillCache {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("FillCache")
    }
}

impl Scene {
    /// Everything [`Scene::fill`] reads, exactly: `Debug` prints every `f64` so that it reads
    /// back to the same value (and `-0.0` apart from `0.0`), so equal keys give equal fills.
    fn fill_key(&self) -> String {
        format!(
            "{:?}",
            (
                self.dimension,
                self.geometry,
                self.discretisation.dx,
                self.discretisation.lattice,
                &self.discretisation.lattice_origin,
                &self.domain,
                &self.bodies,
                &self.groups,
                &self.walls,
            )
        )
    }

    /// Fill the bodies (with the checks that need the particles) and keep the result for the
    /// next [`Scene::build`] of this scene. Assumes `check_fields`.
    pub(super) fn fill_and_keep(&self) -> Result<(), SceneError> {
        let filled = self.fill()?;
        self.fill_cache.put(self.fill_key(), Arc::new(filled));
        Ok(())
    }

    /// Fill the bodies and run the checks that need the particles. Assumes `check_fields`.
    pub(super) fn fill(&self) -> Result<Filled, SceneError> {
        let dim = self.dimension;
        let dx = self.discretisation.dx;
        let lattice = self.discretisation.lattice;
        let tol = BOUNDARY_TOLERANCE * dx;
        let origin = self.discretisation.lattice_origin.as_ref().map(|o| {
            let mut p = [0.0; 3];
            p[..dim].copy_from_slice(o);
            p
        });
        // Memory and output volume from the estimated count, before any particle exists.
        self.check_limits()?;

        let mut x = Vec::new();
        let mut body = Vec::new();
        let mut first = Vec::with_capacity(self.bodies.len() + 1);
        for (i, b) in self.bodies.iter().enumerate() {
            first.push(x.len());
            let pts = if self.geometry == Geometry::Axisymmetric {
                geometry::fill_half_plane(lattice, dx, origin.as_ref(), &b.shapes)
            } else {
                geometry::fill_from(lattice, dim, dx, origin.as_ref(), &b.shapes)
            };
            let pts =
                pts.map_err(|r| self.err(format!("bodies[{i}].shapes"), format!("body `{}`: {r}", b.name)))?;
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

    /// The nominal volume of body `k` (per radian in RZ): its one shape's closed form, or
    /// `None` for a union of shapes or a shape without one.
    fn nominal_volume(&self, k: usize) -> Option<f64> {
        match self.bodies[k].shapes.as_slice() {
            [s] if self.geometry == Geometry::Axisymmetric => s.measure_rz(),
            [s] => Some(s.measure(self.dimension)),
            _ => None,
        }
    }

    /// The lattice volume of one particle at `x` (per radian in RZ: the cell area times `r`).
    fn lattice_volume_at(&self, x: &[f64]) -> f64 {
        let vol = self.volume_per_particle();
        if self.geometry == Geometry::Axisymmetric {
            vol * x[0]
        } else {
            vol
        }
    }

    /// The factor body `k`'s lattice masses are multiplied by ([`MassRule`]), given the
    /// volume its lattice points fill.
    fn mass_scale(&self, k: usize, lattice: f64) -> f64 {
        match (self.bodies[k].masses, self.nominal_volume(k)) {
            (MassRule::Nominal, Some(v)) if lattice > 0.0 => {
                let f = v / lattice;
                if (f - 1.0).abs() > MASS_SCALE_ROUNDOFF {
                    f
                } else {
                    1.0
                }
            }
            _ => 1.0,
        }
    }

    /// Nominal, lattice and filled volume and the mass of every body of a built initial
    /// state (how honestly the lattice resolves the geometry, and whether the masses were
    /// scaled to the nominal volume; in RZ per radian).
    pub fn body_volumes<const D: usize>(&self, init: &InitialState<D>) -> Vec<BodyVolume> {
        let p = &init.particles;
        self.bodies
            .iter()
            .enumerate()
            .map(|(k, b)| {
                let rho0 = self.materials[b.material].material.rho0;
                let of_body = || (0..p.len()).filter(|&i| p.body[i] as usize == k);
                let mass: f64 = of_body().map(|i| p.m[i]).sum();
                let lattice: f64 = of_body().map(|i| self.lattice_volume_at(p.x[i].as_slice())).sum();
                BodyVolume {
                    name: b.name.clone(),
                    nominal: self.nominal_volume(k),
                    lattice,
                    filled: mass / rho0,
                    mass,
                    mass_scale: self.mass_scale(k, lattice),
                }
            })
            .collect()
    }

    /// Validate and fill the bodies: particles in body order, each body in lattice order
    /// (see [`crate::geometry`] for the anchoring); mass `rho0 * volume per lattice point`
    /// (in RZ per radian, `rho0 r` times the cell area), times the body's [`MassRule`]
    /// factor (METHOD.md §14.5),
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
        let filled = match self.fill_cache.take(&self.fill_key()) {
            Some(f) => f,
            None => Arc::new(self.fill()?),
        };
        // One factor per body scales its lattice masses to its nominal volume (MassRule).
        let mut lattice = vec![0.0; self.bodies.len()];
        for (i, p) in filled.x.iter().enumerate() {
            lattice[filled.body[i] as usize] += self.lattice_volume_at(p);
        }
        let scale: Vec<f64> = (0..self.bodies.len())
            .map(|k| self.mass_scale(k, lattice[k]))
            .collect();
        let vol = self.volume_per_particle();
        let rz = self.geometry == Geometry::Axisymmetric;
        let model = self.smoothing_model();
        let h = self.h();
        let fields = self
            .bodies
            .iter()
            .enumerate()
            .map(|(k, b)| {
                b.velocity_field
                    .as_ref()
                    .map(|f| f.compile(D))
                    .transpose()
                    .map_err(|r| self.err(format!("bodies[{k}].velocity_field"), r))
            })
            .collect::<Result<Vec<_>, _>>()?;
        let mut particles = Particles::<D>::new();
        for (i, p) in filled.x.iter().enumerate() {
            let k = filled.body[i] as usize;
            let b = &self.bodies[k];
            let mat = &self.materials[b.material].material;
            let mut v = b.velocity.clone();
            if let Some(f) = &fields[k] {
                f.add_to(p, &mut v).map_err(|r| {
                    self.err(
                        format!("bodies[{k}].velocity_field"),
                        format!("at the particle at {p:?}: {r}"),
                    )
                })?;
            }
            // In RZ the lattice cell is an area and the mass is per radian: rho0 r A.
            let lattice_m = mat.rho0 * vol * if rz { p[0] } else { 1.0 };
            let (m, h_i) = if scale[k] == 1.0 {
                (lattice_m, h)
            } else {
                // Density-scaled smoothing follows the particle volume m / rho (in RZ the
                // meridional area m / (rho r), as the smoothing package reads it): start it
                // where the model puts it, h = eta (m / rho0)^(1/D).
                let h_i = match model {
                    SmoothingModel::DensityScaled { eta } => {
                        let mass = lattice_m * scale[k];
                        let mass = if rz { mass / p[0] } else { mass };
                        eta * (mass / mat.rho0).powf(1.0 / D as f64)
                    }
                    _ => h,
                };
                (lattice_m * scale[k], h_i)
            };
            particles.push(
                Vect::<D>::from_fn(|k, _| p[k]),
                Vect::<D>::from_fn(|k, _| v[k]),
                m,
                mat.rho0,
                h_i,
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

#[cfg(test)]
mod tests {
    use super::super::test_scenes::*;
    use crate::geometry::Shape;
    use crate::linalg::Vect;
    use crate::smoothing::SmoothingModel;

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
                // The masses are scaled to the disk's area (MassRule::Nominal).
                let mass: f64 = st.particles.m.iter().sum();
                assert!((mass - rho0 * area).abs() < 1e-9 * mass);
                // Density-scaled smoothing gives h = h_over_dx dx at the initial density.
                let SmoothingModel::DensityScaled { eta } = s.smoothing_model() else {
                    panic!()
                };
                assert!((eta * v.sqrt() - 1.3 * 0.5).abs() < 1e-12);
            }
        }
    }

    /// The RZ Taylor bar at R0/dx = 8 fills its nominal volume exactly (the midpoint rule is
    /// exact for the r weight); the 3D bar at R0/dx = 4 does not (40 layers for 40.5, and the
    /// lattice disk's area), and the report says by how much.
    #[test]
    fn body_volumes_report_nominal_against_filled() {
        let rz =
            super::super::Scene::from_toml_str(include_str!("../../../cases/taylor-anvil-rz.toml"), "rz")
                .unwrap();
        let init = rz.build::<2>().unwrap();
        let v = &rz.body_volumes(&init)[0];
        let nominal = 0.5 * 3.2e-3f64.powi(2) * 32.4e-3;
        assert!((v.nominal.unwrap() - nominal).abs() < 1e-15 * nominal);
        assert!(v.rel_diff().unwrap().abs() < 1e-12, "{:?}", v.rel_diff());
        let d3 =
            super::super::Scene::from_toml_str(include_str!("../../../cases/taylor-anvil-3d.toml"), "3d")
                .unwrap();
        let init = d3.build::<3>().unwrap();
        let v = &d3.body_volumes(&init)[0];
        // 2080 particles of 0.8 mm cubes against pi R0^2 L0.
        let nominal = std::f64::consts::PI * 3.2e-3f64.powi(2) * 32.4e-3;
        assert!((v.nominal.unwrap() - nominal).abs() < 1e-12 * nominal);
        let expected = 2080.0 * 0.8e-3f64.powi(3) / nominal - 1.0;
        assert!(
            (v.rel_diff().unwrap() - expected).abs() < 1e-9,
            "{:?}",
            v.rel_diff()
        );
        assert!(expected > 0.02, "{expected}");
        // By default the masses are scaled to the nominal volume (METHOD.md §14.5).
        assert!(
            v.mass_rel_diff().unwrap().abs() < 1e-12,
            "{:?}",
            v.mass_rel_diff()
        );
        assert!((v.mass_scale * (1.0 + expected) - 1.0).abs() < 1e-12);
        // The RZ bar needs no factor: its masses stay the lattice's bit for bit.
        assert_eq!(rz.body_volumes(&rz.build::<2>().unwrap())[0].mass_scale, 1.0);
    }

    /// `masses = "nominal"` (the default) scales a disk's lattice masses to `rho0 pi R^2`,
    /// `"lattice"` keeps `rho0 dx^2` per particle; a box the lattice fills exactly keeps
    /// its masses bit for bit either way; density-scaled smoothing starts each scaled
    /// particle at `h = eta (m / rho0)^(1/2)`; a bad value names the field.
    #[test]
    fn body_masses_scale_to_the_nominal_volume_unless_lattice() {
        let text = |masses: &str| {
            format!(
                r#"
[scene]
name = "masses"
dimension = 2
[discretisation]
dx = 0.1
lattice = "square"
h_over_dx = 1.3
smoothing = "density-scaled"
correction = "fpm"
[time]
end = 1.0
[[materials]]
name = "m"
preset = "aluminium-howell-ball"
[[bodies]]
name = "disk"
material = "m"
{masses}
shapes = [ {{ type = "disk", centre = [0.0, 0.0], radius = 0.73 }} ]
[[bodies]]
name = "plate"
material = "m"
{masses}
shapes = [ {{ type = "box", min = [-1.0, -2.0], max = [1.0, -1.0] }} ]
"#
            )
        };
        let rho0 = 2785.0;
        let nominal = parse(&text("")).unwrap();
        let lattice = parse(&text("masses = \"lattice\"")).unwrap();
        let (a, b) = (nominal.build::<2>().unwrap(), lattice.build::<2>().unwrap());
        let (va, vb) = (nominal.body_volumes(&a), lattice.body_volumes(&b));
        let disk_area = std::f64::consts::PI * 0.73 * 0.73;
        assert!((va[0].mass - rho0 * disk_area).abs() < 1e-12 * va[0].mass);
        assert!(va[0].rel_diff().unwrap().abs() > 1e-3, "{:?}", va[0]);
        assert_eq!(va[0].lattice, vb[0].lattice);
        assert!((vb[0].filled - vb[0].lattice).abs() < 1e-12 * vb[0].lattice);
        assert_eq!(vb[0].mass_scale, 1.0);
        let n_disk = (0..a.particles.len())
            .filter(|&i| a.particles.body[i] == 0)
            .count();
        let eta = 1.3;
        for i in 0..a.particles.len() {
            assert_eq!(a.particles.x[i], b.particles.x[i]);
            if i < n_disk {
                assert!((b.particles.m[i] - rho0 * 0.01).abs() < 1e-12 * rho0);
                let h = eta * (a.particles.m[i] / rho0).sqrt();
                let h_built = 1.0 / a.particles.g[i][(0, 0)];
                assert!((h_built - h).abs() < 1e-12 * h, "{h_built} {h}");
            } else {
                // 20 x 10 cells of 0.1: filled exactly, so no factor.
                assert_eq!(a.particles.m[i].to_bits(), b.particles.m[i].to_bits());
                assert_eq!(a.particles.g[i], b.particles.g[i]);
            }
        }
        assert_eq!(va[1].mass_scale, 1.0);
        // In RZ the model reads the meridional area m / (rho r): a sphere of radius 0.73 on
        // the axis (not a whole number of cells) starts at h = eta (m / (rho0 r))^(1/2).
        let rz_text = text("")
            .replace("dimension = 2\n", "dimension = 2\ngeometry = \"rz\"\n")
            .replace("centre = [0.0, 0.0]", "centre = [0.0, 3.0]")
            .replace(
                "min = [-1.0, -2.0], max = [1.0, -1.0]",
                "min = [0.0, 0.0], max = [1.0, 1.0]",
            );
        let rz = parse(&rz_text).unwrap();
        let init = rz.build::<2>().unwrap();
        let vr = rz.body_volumes(&init);
        assert!((vr[0].mass_scale - 1.0).abs() > 1e-3, "{:?}", vr[0]);
        assert!(
            (vr[0].filled - 2.0 / 3.0 * 0.73f64.powi(3)).abs() < 1e-12,
            "{:?}",
            vr[0]
        );
        let p = &init.particles;
        for i in (0..p.len()).filter(|&i| p.body[i] == 0) {
            let h = eta * (p.m[i] / (rho0 * p.x[i][0])).sqrt();
            let h_built = 1.0 / p.g[i][(0, 0)];
            assert!((h_built - h).abs() < 1e-12 * h, "{h_built} {h}");
            assert!((h - eta * 0.1).abs() < 0.05 * h, "{h}");
        }
        let e = parse(&text("masses = \"cells\"")).unwrap_err().to_string();
        assert!(e.contains("bodies[0].masses") && e.contains("lattice"), "{e}");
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
        // Lattice mass rho0 sqrt(3)/2 dx^2, times body 0's factor to its nominal volume.
        let scale = s.body_volumes(&st)[0].mass_scale;
        assert!((st.particles.m[0] / scale - 7870.0 * 0.5 * 3f64.sqrt()).abs() < 1e-9);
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
    fn velocity_field_expression() {
        let text = edit(
            "velocity = [0.0, -1.0]",
            "velocity = [0.0, -1.0]\nvelocity_field = { type = \"expression\", expression = \"1/2 * x + cosh(y) * PI\", component = 1 }",
        );
        let st = parse(&text).unwrap().build::<2>().unwrap();
        for i in 0..st.particles.len() {
            let (x, v) = (st.particles.x[i], st.particles.v[i]);
            if st.particles.body[i] == 1 {
                let expect = -1.0 + 0.5 * x[0] + x[1].cosh() * std::f64::consts::PI;
                assert!((v[1] - expect).abs() < 1e-12 * expect.abs().max(1.0) && v[0] == 0.0);
            }
        }
        let field = "bodies[1].velocity_field.expression";
        for (from, to, reason) in [
            ("1/2 * x", "1/2 * r", "uses the variable `r`"),
            ("1/2 * x", "1/2 * z", "coordinates x, y"),
            ("1/2 * x", "1/2 * (x", "cannot parse"),
        ] {
            let e = parse(&text.replace(from, to)).unwrap_err();
            assert_eq!(e.field, field, "{e}");
            assert!(e.reason.contains(reason), "{e}");
        }
        // A value that is not a finite number is refused at the particle that produced it.
        let e = parse(&text.replace("1/2 * x", "1/(x - x)"))
            .unwrap()
            .build::<2>()
            .unwrap_err();
        assert_eq!(e.field, "bodies[1].velocity_field", "{e}");
        assert!(e.reason.contains("at the particle at"), "{e}");
        // Keys of the other type are refused, missing ones named.
        let e = parse(&text.replace("component = 1", "component = 1, wavelength = 2.0")).unwrap_err();
        assert_eq!(e.field, "bodies[1].velocity_field.wavelength", "{e}");
        let e = parse(&text.replace("expression = \"1/2 * x + cosh(y) * PI\", ", "")).unwrap_err();
        assert_eq!(e.field, "bodies[1].velocity_field.expression", "{e}");
        let e = parse(&text.replace(
            "type = \"expression\", expression = \"1/2 * x + cosh(y) * PI\"",
            "type = \"sine\", amplitude = 1.0, direction = 0",
        ))
        .unwrap_err();
        assert_eq!(e.field, "bodies[1].velocity_field.wavelength", "{e}");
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

    /// `validate` keeps its fill for the next `build` of the unchanged scene, so the lattice
    /// is filled once per build; `build` takes it (the scene keeps no copy) and gives the
    /// same state as a fresh fill.
    #[test]
    fn build_after_validate_reuses_the_fill() {
        let s = parse(BASE).unwrap();
        assert!(s.fill_cache.holds(&s.fill_key()));
        let first = s.build::<2>().unwrap();
        assert!(!s.fill_cache.holds(&s.fill_key()), "build takes the kept fill");
        let fresh = s.build::<2>().unwrap();
        assert_eq!(first.particles.x, fresh.particles.x);
        assert_eq!(first.particles.v, fresh.particles.v);
        assert_eq!(first.particles.m, fresh.particles.m);
        assert_eq!(first.particles.body, fresh.particles.body);
        assert_eq!(first.prescribed, fresh.prescribed);
        s.validate().unwrap();
        let copy = s.clone();
        assert!(copy.fill_cache.holds(&copy.fill_key()));
        assert_eq!(copy, s);
        // Fields the fill does not read keep the kept fill.
        let mut later = s.clone();
        later.time.end = 2.0;
        later.materials[1].material.rho0 = 2000.0;
        assert!(later.fill_cache.holds(&later.fill_key()));
        let st = later.build::<2>().unwrap();
        assert!((st.particles.m[80] - 2000.0).abs() < 1e-9);
    }

    /// A scene changed in code after validation is filled again when built: the fill kept for
    /// the old scene is never used.
    #[test]
    fn changed_scene_is_not_built_from_a_stale_fill() {
        let mut s = parse(BASE).unwrap();
        s.discretisation.dx = 0.5;
        assert!(!s.fill_cache.holds(&s.fill_key()));
        // Twice the resolution in each direction: 4 x (80 + 32) particles.
        assert_eq!(s.build::<2>().unwrap().particles.len(), 4 * (80 + 32));
        // The bar moved into the substrate, not validated: build finds the overlap.
        let mut s = parse(BASE).unwrap();
        s.bodies[1].shapes = vec![Shape::Box {
            min: vec![-2.0, -2.0],
            max: vec![2.0, 6.0],
        }];
        assert_eq!(s.build::<2>().unwrap_err().field, "bodies[1].shapes");
        // The key tells -0.0 from 0.0 (equal under `==`), so it never confuses two values.
        let mut s = parse(BASE).unwrap();
        let key = s.fill_key();
        s.walls[0].point[0] = -0.0;
        assert_ne!(s.fill_key(), key);
    }
}
