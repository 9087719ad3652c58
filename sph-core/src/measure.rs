//! Measurements of a run (METHOD.md §15.10): per-body extents and radii, the external (wall
//! and contact penalty) force on each body, and probes that follow one material particle.
//! `sph-verify scene` writes them at every output as `bodies.csv` and `probes.csv`.
//!
//! Conventions: the impact axis is the last coordinate (`y` in 2D, `z` in 3D and RZ); the
//! lateral distance of a particle is measured from its body's *axis*, the lateral centroid of
//! the body at `t = 0` (in RZ the axis `r = 0`). Every quantity is of particle centres, with no
//! `dx/2` added: add it yourself when comparing with a continuum boundary.

mod noise;

pub use noise::{velocity_noise_ratio, NOISE_WARN_RATIO};

use crate::linalg::Vect;
use crate::particles::Particles;
use crate::solver::{Geometry, Solver};

/// The axis of each body: its lateral centroid at `t = 0` (zeros in RZ and in 1D).
#[derive(Clone, Debug, PartialEq)]
pub struct BodyAxes {
    /// Per body id: the lateral coordinates (the first `D - 1`) of the axis.
    pub centre: Vec<[f64; 2]>,
    /// True in the axisymmetric geometry: the axis is `r = 0`.
    pub axisymmetric: bool,
}

impl BodyAxes {
    /// The axes of the `bodies` bodies of the initial particles `p`.
    pub fn of<const D: usize>(p: &Particles<D>, bodies: usize, geometry: Geometry) -> Self {
        let axisymmetric = geometry == Geometry::Axisymmetric;
        let mut sum = vec![[0.0; 2]; bodies];
        let mut mass = vec![0.0; bodies];
        for i in 0..p.len() {
            let b = p.body[i] as usize;
            if b >= bodies {
                continue;
            }
            mass[b] += p.m[i];
            for (k, s) in sum[b].iter_mut().enumerate().take(D.saturating_sub(1)) {
                *s += p.m[i] * p.x[i][k];
            }
        }
        let centre = sum
            .iter()
            .zip(&mass)
            .map(|(s, &m)| {
                if axisymmetric || m == 0.0 {
                    [0.0; 2]
                } else {
                    [s[0] / m, s[1] / m]
                }
            })
            .collect();
        Self { centre, axisymmetric }
    }

    /// Distance of `x` from the axis of body `b` in the lateral coordinates.
    pub fn lateral<const D: usize>(&self, b: usize, x: &Vect<D>) -> f64 {
        let c = self.centre.get(b).copied().unwrap_or([0.0; 2]);
        (0..D.saturating_sub(1))
            .map(|k| (x[k] - c[k]).powi(2))
            .sum::<f64>()
            .sqrt()
    }
}

/// What [`body_measures`] reports for one body at one time.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BodyMeasure {
    /// Body id.
    pub body: u32,
    /// Particles of the body.
    pub particles: usize,
    /// Smallest coordinate along the impact axis (last coordinate).
    pub axial_min: f64,
    /// Largest coordinate along the impact axis.
    pub axial_max: f64,
    /// `axial_max - axial_min`: the body's length between particle centres.
    pub length: f64,
    /// Largest lateral distance of a particle from the body's axis (0 in 1D).
    pub radius_outer: f64,
    /// The radius of the uniform body with the same lateral second moment: `sqrt(2 <r^2>)` in
    /// 3D and RZ (a cylinder), `sqrt(3 <x^2>)` in 2D (a slab's half-width); `<.>` weighted by
    /// the particle volumes (per radian in RZ, which is the 3D weighting). 0 in 1D.
    pub radius_equivalent: f64,
    /// Largest lateral distance among the particles within `dx` of `axial_min`: the radius of
    /// the face at the low end (the impact face of a bar moving towards `-axis`).
    pub face_radius_outer: f64,
    /// The second-moment radius (as [`BodyMeasure::radius_equivalent`]) of the same face band:
    /// the Taylor bar's face radius in the `taylor_anvil` and `taylor_rz` checks.
    pub face_radius_equivalent: f64,
    /// Mass-weighted mean velocity along the impact axis (the centre-of-mass velocity; a
    /// change of sign is the rebound).
    pub axial_velocity: f64,
    /// Sum over the body of the external force (wall and contact penalties) along the impact
    /// axis, N (per radian in RZ; N/m in 2D).
    pub axial_force: f64,
    /// Largest equivalent plastic strain in the body.
    pub eps_p_max: f64,
}

/// The extent of one body, of particle centres ([`body_extents`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyExtent {
    /// Particles of the body.
    pub particles: usize,
    /// Smallest coordinate along the impact axis (0 for an empty body).
    pub axial_min: f64,
    /// Largest coordinate along the impact axis (0 for an empty body).
    pub axial_max: f64,
    /// Largest lateral distance of a particle from the body's axis.
    pub radius_outer: f64,
}

/// The extent of every body (ids `0..axes.centre.len()`) of the particles at positions `x`
/// with body ids `body`: the one definition of a body's length and outer radius, used by
/// [`body_measures`] (so by `bodies.csv`) and by the impact checks' bar length and mushroom
/// width.
pub fn body_extents<const D: usize>(x: &[Vect<D>], body: &[u32], axes: &BodyAxes) -> Vec<BodyExtent> {
    let ax = D - 1;
    let mut out = vec![
        BodyExtent {
            particles: 0,
            axial_min: f64::INFINITY,
            axial_max: f64::NEG_INFINITY,
            radius_outer: 0.0,
        };
        axes.centre.len()
    ];
    for (xi, &b) in x.iter().zip(body) {
        let Some(e) = out.get_mut(b as usize) else {
            continue;
        };
        e.particles += 1;
        e.axial_min = e.axial_min.min(xi[ax]);
        e.axial_max = e.axial_max.max(xi[ax]);
        e.radius_outer = e.radius_outer.max(axes.lateral(b as usize, xi));
    }
    for e in &mut out {
        if e.particles == 0 {
            e.axial_min = 0.0;
            e.axial_max = 0.0;
        }
    }
    out
}

/// Measure every body (ids `0..axes.centre.len()`) of `solver`'s current state; `dx` is the
/// initial lattice spacing (the face band of [`BodyMeasure::face_radius_outer`]).
pub fn body_measures<const D: usize>(solver: &Solver<D>, axes: &BodyAxes, dx: f64) -> Vec<BodyMeasure> {
    let n_bodies = axes.centre.len();
    let st = &solver.state;
    let p = &st.particles;
    let ext = solver.plan().get("penalties").and_then(|pk| pk.external_force());
    let ax = D - 1;
    let mut out: Vec<BodyMeasure> = body_extents(&p.x, &p.body, axes)
        .into_iter()
        .enumerate()
        .map(|(b, e)| BodyMeasure {
            body: b as u32,
            particles: e.particles,
            axial_min: e.axial_min,
            axial_max: e.axial_max,
            radius_outer: e.radius_outer,
            ..Default::default()
        })
        .collect();
    let mut mass = vec![0.0; n_bodies];
    let mut momentum = vec![0.0; n_bodies];
    let mut vol = vec![0.0; n_bodies];
    let mut second = vec![0.0; n_bodies];
    for i in 0..p.len() {
        let b = p.body[i] as usize;
        let Some(m) = out.get_mut(b) else { continue };
        let r = axes.lateral(b, &p.x[i]);
        m.eps_p_max = m.eps_p_max.max(st.eps_p(i));
        if let Some(f) = ext {
            m.axial_force += f[i][ax];
        }
        mass[b] += p.m[i];
        momentum[b] += p.m[i] * p.v[i][ax];
        let v = p.m[i] / p.rho[i];
        vol[b] += v;
        second[b] += v * r * r;
    }
    let factor = if D == 2 && !axes.axisymmetric { 3.0 } else { 2.0 };
    for (b, m) in out.iter_mut().enumerate() {
        if m.particles == 0 {
            continue;
        }
        m.length = m.axial_max - m.axial_min;
        m.axial_velocity = momentum[b] / mass[b];
        if D > 1 && vol[b] > 0.0 {
            m.radius_equivalent = (factor * second[b] / vol[b]).sqrt();
        }
    }
    let axial_min: Vec<f64> = out.iter().map(|m| m.axial_min).collect();
    for (m, (outer, equivalent)) in out.iter_mut().zip(face_radii(p, axes, &axial_min, dx)) {
        m.face_radius_outer = outer;
        m.face_radius_equivalent = equivalent;
    }
    out
}

/// Radii of each body's face band, the particles of body `b` with the axial coordinate below
/// `axial_min[b] + band`: per body id `(largest lateral distance, second-moment radius)`, the
/// latter `sqrt(2 <r^2>)` in 3D and RZ and `sqrt(3 <x^2>)` in 2D with volume weights, as
/// [`BodyMeasure::radius_equivalent`] (`(0, 0)` for an empty band). [`body_measures`] uses
/// `band = dx`; a check may ask for another band (`taylor_anvil` reports `dx / 2` beside it).
pub fn face_radii<const D: usize>(
    p: &Particles<D>,
    axes: &BodyAxes,
    axial_min: &[f64],
    band: f64,
) -> Vec<(f64, f64)> {
    let ax = D - 1;
    let mut outer = vec![0.0f64; axial_min.len()];
    let mut vol = vec![0.0; axial_min.len()];
    let mut second = vec![0.0; axial_min.len()];
    for i in 0..p.len() {
        let b = p.body[i] as usize;
        if b >= axial_min.len() || p.x[i][ax] >= axial_min[b] + band {
            continue;
        }
        let r = axes.lateral(b, &p.x[i]);
        outer[b] = outer[b].max(r);
        let v = p.volume(i);
        vol[b] += v;
        second[b] += v * r * r;
    }
    let factor = if D == 2 && !axes.axisymmetric { 3.0 } else { 2.0 };
    (0..axial_min.len())
        .map(|b| {
            let eq = if D > 1 && vol[b] > 0.0 {
                (factor * second[b] / vol[b]).sqrt()
            } else {
                0.0
            };
            (outer[b], eq)
        })
        .collect()
}

/// The header of `bodies.csv`.
pub const BODIES_CSV_HEADER: &str = "t,body,particles,axial_min,axial_max,length,radius_outer,\
radius_equivalent,face_radius_outer,face_radius_equivalent,axial_velocity,axial_force,eps_p_max";

/// One `bodies.csv` row (time first, so a restart can keep the rows up to its time).
pub fn bodies_csv_row(t: f64, name: &str, m: &BodyMeasure) -> String {
    format!(
        "{t:e},{name},{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{:e}",
        m.particles,
        m.axial_min,
        m.axial_max,
        m.length,
        m.radius_outer,
        m.radius_equivalent,
        m.face_radius_outer,
        m.face_radius_equivalent,
        m.axial_velocity,
        m.axial_force,
        m.eps_p_max
    )
}

/// A probe: the material particle whose initial position is nearest a point of the scene.
#[derive(Clone, Debug, PartialEq)]
pub struct ProbeParticle {
    /// The probe's name (scene `[[probes]] name`).
    pub name: String,
    /// Particle id (`particles.id`, stable across re-sorts and restarts).
    pub id: u32,
    /// Distance from the requested point to that particle's initial position.
    pub offset: f64,
}

/// The particle of the initial particles `p` nearest to `point` (first `D` components; the
/// lowest id on a tie), or `None` if there are none.
pub fn nearest_particle<const D: usize>(
    p: &Particles<D>,
    name: &str,
    point: &[f64],
) -> Option<ProbeParticle> {
    let dist = |i: usize| {
        (0..D)
            .map(|k| (p.x[i][k] - point.get(k).copied().unwrap_or(0.0)).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    (0..p.len())
        .min_by(|&a, &b| dist(a).total_cmp(&dist(b)).then(p.id[a].cmp(&p.id[b])))
        .map(|i| ProbeParticle {
            name: name.to_owned(),
            id: p.id[i],
            offset: dist(i),
        })
}

/// The header of `probes.csv` in dimension `dim`.
pub fn probes_csv_header(dim: usize) -> String {
    let axes = ["x", "y", "z"];
    let mut h = String::from("t,probe,id");
    for a in &axes[..dim] {
        h.push_str(&format!(",{a}"));
    }
    for a in &axes[..dim] {
        h.push_str(&format!(",v{a}"));
    }
    h.push_str(",rho,pressure,internal_energy,eps_p,von_mises");
    h
}

/// The `probes.csv` rows of `probes` at the solver's current state (one per probe whose
/// particle exists).
pub fn probes_csv_rows<const D: usize>(solver: &Solver<D>, probes: &[ProbeParticle]) -> Vec<String> {
    let st = &solver.state;
    let p = &st.particles;
    let dev = st.deviatoric_stress();
    let pressure = solver.pressure();
    probes
        .iter()
        .filter_map(|pr| {
            let i = p.id.iter().position(|&id| id == pr.id)?;
            let mut row = format!("{:e},{},{}", st.t, pr.name, pr.id);
            for k in 0..D {
                row.push_str(&format!(",{:e}", p.x[i][k]));
            }
            for k in 0..D {
                row.push_str(&format!(",{:e}", p.v[i][k]));
            }
            let vm = dev.map_or(0.0, |s| (1.5 * s[i].component_mul(&s[i]).sum()).sqrt());
            row.push_str(&format!(
                ",{:e},{:e},{:e},{:e},{:e}",
                p.rho[i],
                pressure.get(i).copied().unwrap_or(0.0),
                st.u[i],
                st.eps_p(i),
                vm
            ));
            Some(row)
        })
        .collect()
}

/// The header of `profiles.csv` in dimension `dim`.
pub fn profiles_csv_header(dim: usize) -> String {
    let axes = ["x", "y", "z"];
    let mut h = String::from("t,profile,s");
    for a in &axes[..dim] {
        h.push_str(&format!(",{a}"));
    }
    h.push_str(",weight");
    for a in &axes[..dim] {
        h.push_str(&format!(",v{a}"));
    }
    h.push_str(",rho,pressure,internal_energy,eps_p,von_mises");
    h
}

/// The `profiles.csv` rows of the segment `from -> to` sampled at `points` points (ends
/// included) in the current state (METHOD.md §15.10). Each sample is the Shepard average
/// `f(x) = sum_j phi(|x - x_j| / h) f_j / sum_j phi(|x - x_j| / h)` over the particles within
/// `2h` (the M4 shape `phi`, isotropic, `h` the scene's initial smoothing length), so a sample
/// between bodies or outside the material has no value: its `weight` (the sum of `phi`) is 0
/// and the field cells are empty (never NaN). `s` is the distance from `from`.
pub fn profile_rows<const D: usize>(
    solver: &Solver<D>,
    name: &str,
    from: &[f64],
    to: &[f64],
    points: usize,
    h: f64,
) -> Vec<String> {
    use crate::kernel::{CubicSpline, KernelShape};
    let st = &solver.state;
    let p = &st.particles;
    let dev = st.deviatoric_stress();
    let pressure = solver.pressure();
    let a = Vect::<D>::from_fn(|k, _| from.get(k).copied().unwrap_or(0.0));
    let b = Vect::<D>::from_fn(|k, _| to.get(k).copied().unwrap_or(0.0));
    let len = (b - a).norm();
    let n = points.max(2);
    (0..n)
        .map(|k| {
            let x = a + (b - a) * (k as f64 / (n - 1) as f64);
            // Fields: v (D), rho, p, u, eps_p, von Mises.
            let mut acc = vec![0.0; D + 5];
            let mut wsum = 0.0;
            for i in 0..p.len() {
                let q = (p.x[i] - x).norm() / h;
                if q >= 2.0 {
                    continue;
                }
                let w = CubicSpline.phi(q);
                wsum += w;
                for c in 0..D {
                    acc[c] += w * p.v[i][c];
                }
                let vm = dev.map_or(0.0, |s| (1.5 * s[i].component_mul(&s[i]).sum()).sqrt());
                let vals = [
                    p.rho[i],
                    pressure.get(i).copied().unwrap_or(0.0),
                    st.u[i],
                    st.eps_p(i),
                    vm,
                ];
                for (c, v) in vals.iter().enumerate() {
                    acc[D + c] += w * v;
                }
            }
            let mut row = format!("{:e},{name},{:e}", st.t, len * k as f64 / (n - 1) as f64);
            for c in 0..D {
                row.push_str(&format!(",{:e}", x[c]));
            }
            row.push_str(&format!(",{wsum:e}"));
            for v in &acc {
                if wsum > 0.0 {
                    row.push_str(&format!(",{:e}", v / wsum));
                } else {
                    row.push(',');
                }
            }
            row
        })
        .collect()
}

#[cfg(test)]
mod tests;
