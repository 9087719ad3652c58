//! Impact metrics (METHOD.md §15.6; the paper's qualitative claims made quantitative). Each
//! has a precise definition here, repeated in the `impact` report.
//!
//! Conventions: the impact axis is the last coordinate (`y` in 2D, `z` in 3D), the projectile
//! moves towards `-axis`, and the lateral coordinates are measured from the symmetry axis
//! `lateral_centre`. `dx` is the initial lattice spacing.

use serde::Serialize;

use sph_core::linalg::Vect;
use sph_core::measure::{body_extents, BodyAxes};
use sph_core::neighbours::NeighbourList;

/// Which bodies play which role.
#[derive(Clone, Copy, Debug)]
pub struct ImpactGeometry<const D: usize> {
    /// Body id of the projectile (bar).
    pub bar: u32,
    /// Body id of the target (substrate), if any.
    pub substrate: Option<u32>,
    /// Lateral position of the symmetry axis (ignored components beyond `D - 1`).
    pub lateral_centre: [f64; 2],
    /// Initial top surface (along the impact axis) of the substrate, or of the wall.
    pub target_top: f64,
    /// Initial lattice spacing.
    pub dx: f64,
    /// Initial bar radius (half-width in 2D): the crater footprint.
    pub bar_radius: f64,
}

/// A geometry metric of [`ImpactMetrics`]: name and accessor (m).
pub type GeometryMetric = (&'static str, fn(&ImpactMetrics) -> f64);

/// The geometry metrics whose convergence the impact checks judge (`impact`, `impact_rz`):
/// crater depth, bar length, mushroom width.
pub const GEOMETRY_METRICS: [GeometryMetric; 3] = [
    ("crater_depth", |m| m.crater_depth),
    ("bar_length", |m| m.bar_length),
    ("mushroom_width", |m| m.mushroom_width),
];

/// Metrics of one state.
#[derive(Clone, Debug, Default, Serialize)]
pub struct ImpactMetrics {
    /// Extent of the bar along the impact axis: `max z - min z` over bar particles.
    pub bar_length: f64,
    /// Largest lateral extent of the bar: twice the largest distance of a bar particle from
    /// the symmetry axis.
    pub mushroom_width: f64,
    /// Largest downward displacement of the substrate particles that started in its top layer
    /// (within one `dx` of the top surface) and within the footprint (lateral distance below
    /// the bar radius).
    pub crater_depth: f64,
    /// Fraction of particles more than half of whose neighbours (self excluded) belong to
    /// another body. A particle on a clean interface sees at most about a third of its
    /// neighbours across it, so this counts particles that have crossed into the other body:
    /// the interface band is built into the majority criterion.
    pub mixing_fraction: f64,
    /// Largest distance, in `dx`, from a mixed particle to the nearest non-mixed particle of
    /// its own body (how deep the mixed particles have gone).
    pub mixing_depth: f64,
    /// Connected components of the (symmetrised) neighbour graph.
    pub fragments: usize,
    /// Particles in fragments of fewer than 5 particles (spall debris / numerical fracture).
    pub debris_particles: usize,
    /// Particles with fewer than 40 % of the initial mean neighbour count.
    pub undersupported: usize,
    /// Fraction of neighbour pairs closer than `0.3 dx`.
    pub clustering_fraction: f64,
    /// Smallest pair distance, in `dx`.
    pub min_spacing: f64,
    /// Root mean square, in `dx`, over the particles of the distance from each particle's
    /// mirror image (about the symmetry axis, first lateral coordinate) to the nearest
    /// particle of the same body.
    pub symmetry_rms: f64,
    /// Largest such distance, in `dx`.
    pub symmetry_max: f64,
    /// `rms_i (p_i - mean_j p_j) / rms_i p_i` with the mean over `i`'s neighbours: the
    /// particle-scale noise of the pressure field.
    pub smoothness: f64,
    /// Largest kernel aspect ratio.
    pub aspect_max: f64,
}

/// Compute the metrics of a state. `x0_by_id` holds the initial positions by particle id;
/// `pressure` is per particle (current order); `initial_mean_neighbours` the mean count at
/// `t = 0`.
#[allow(clippy::too_many_arguments)]
pub fn impact_metrics<const D: usize>(
    x: &[Vect<D>],
    id: &[u32],
    body: &[u32],
    x0_by_id: &[Vect<D>],
    pressure: &[f64],
    aspect: &[f64],
    nl: &NeighbourList,
    initial_mean_neighbours: f64,
    geo: &ImpactGeometry<D>,
) -> ImpactMetrics {
    let n = x.len();
    let ax = D - 1;
    let lat = |p: &Vect<D>| -> f64 {
        let mut r2 = 0.0;
        for k in 0..ax {
            let d = p[k] - geo.lateral_centre[k];
            r2 += d * d;
        }
        r2.sqrt()
    };
    let mut m = ImpactMetrics {
        min_spacing: f64::INFINITY,
        ..Default::default()
    };
    // Shape of the bar: the extent a scene run writes to bodies.csv (sph_core::measure).
    let axes = BodyAxes {
        centre: vec![geo.lateral_centre; geo.bar as usize + 1],
        axisymmetric: false,
    };
    let bar = body_extents(x, body, &axes)[geo.bar as usize];
    m.bar_length = if bar.particles > 0 {
        bar.axial_max - bar.axial_min
    } else {
        0.0
    };
    m.mushroom_width = 2.0 * bar.radius_outer;
    // The crater.
    for i in 0..n {
        if Some(body[i]) == geo.substrate {
            let x0 = x0_by_id[id[i] as usize];
            if x0[ax] > geo.target_top - geo.dx && lat(&x0) < geo.bar_radius {
                m.crater_depth = m.crater_depth.max(x0[ax] - x[i][ax]);
            }
        }
    }
    // Mixing, clustering, smoothness, support.
    let mut mixed = vec![false; n];
    let mut close_pairs = 0usize;
    let mut pairs = 0usize;
    let (mut dev2, mut p2) = (0.0, 0.0);
    for i in 0..n {
        let js = nl.of(i);
        let mut other = 0usize;
        let mut cnt = 0usize;
        let mut psum = 0.0;
        for &j in js {
            let j = j as usize;
            psum += pressure[j];
            if j == i {
                continue;
            }
            cnt += 1;
            if body[j] != body[i] {
                other += 1;
            }
            let r = (x[j] - x[i]).norm() / geo.dx;
            m.min_spacing = m.min_spacing.min(r);
            pairs += 1;
            if r < 0.3 {
                close_pairs += 1;
            }
        }
        mixed[i] = cnt > 0 && 2 * other > cnt;
        let mean = psum / js.len().max(1) as f64;
        dev2 += (pressure[i] - mean).powi(2);
        p2 += pressure[i].powi(2);
        if (js.len() as f64) < 0.4 * initial_mean_neighbours {
            m.undersupported += 1;
        }
        m.aspect_max = m.aspect_max.max(aspect[i]);
    }
    let nmixed = mixed.iter().filter(|&&b| b).count();
    m.mixing_fraction = nmixed as f64 / n.max(1) as f64;
    m.clustering_fraction = close_pairs as f64 / pairs.max(1) as f64;
    if !m.min_spacing.is_finite() {
        m.min_spacing = 0.0;
    }
    m.smoothness = if p2 > 0.0 { (dev2 / p2).sqrt() } else { 0.0 };
    // Mixing depth: nearest non-mixed particle of the same body, by a grid search.
    if nmixed > 0 {
        let grid = PointGrid::new(x, geo.dx * 2.0);
        for i in (0..n).filter(|&i| mixed[i]) {
            let d = grid.nearest(x, &x[i], |j| !mixed[j] && body[j] == body[i]);
            m.mixing_depth = m.mixing_depth.max(d / geo.dx);
        }
    }
    // Fragments: union-find over the symmetrised neighbour graph.
    let mut parent: Vec<usize> = (0..n).collect();
    fn find(p: &mut [usize], mut a: usize) -> usize {
        while p[a] != a {
            p[a] = p[p[a]];
            a = p[a];
        }
        a
    }
    for i in 0..n {
        for &j in nl.of(i) {
            let (a, b) = (find(&mut parent, i), find(&mut parent, j as usize));
            if a != b {
                parent[a.max(b)] = a.min(b);
            }
        }
    }
    let mut size = vec![0usize; n];
    for i in 0..n {
        let r = find(&mut parent, i);
        size[r] += 1;
    }
    m.fragments = size.iter().filter(|&&s| s > 0).count();
    m.debris_particles = (0..n).filter(|&i| size[find(&mut parent, i)] < 5).count();
    // Symmetry about the axis (mirror the first lateral coordinate).
    if D >= 2 {
        let grid = PointGrid::new(x, geo.dx * 2.0);
        let mut s2 = 0.0;
        for i in 0..n {
            let mut mir = x[i];
            mir[0] = 2.0 * geo.lateral_centre[0] - mir[0];
            let d = grid.nearest(x, &mir, |j| body[j] == body[i]) / geo.dx;
            s2 += d * d;
            m.symmetry_max = m.symmetry_max.max(d);
        }
        m.symmetry_rms = (s2 / n.max(1) as f64).sqrt();
    }
    m
}

/// A uniform hash grid for nearest-point queries (metrics only; not a hot path).
struct PointGrid<const D: usize> {
    cell: f64,
    map: std::collections::HashMap<[i64; D], Vec<usize>>,
}

impl<const D: usize> PointGrid<D> {
    fn new(x: &[Vect<D>], cell: f64) -> Self {
        let mut map: std::collections::HashMap<[i64; D], Vec<usize>> = std::collections::HashMap::new();
        for (i, p) in x.iter().enumerate() {
            map.entry(Self::key(p, cell)).or_default().push(i);
        }
        Self { cell, map }
    }

    fn key(p: &Vect<D>, cell: f64) -> [i64; D] {
        let mut k = [0i64; D];
        for d in 0..D {
            k[d] = (p[d] / cell).floor() as i64;
        }
        k
    }

    /// Distance from `q` to the nearest point accepted by `ok` (searching outwards ring by
    /// ring; `f64::INFINITY` if none within 64 cells).
    fn nearest(&self, x: &[Vect<D>], q: &Vect<D>, ok: impl Fn(usize) -> bool) -> f64 {
        let c = Self::key(q, self.cell);
        let mut best = f64::INFINITY;
        for ring in 0..64i64 {
            // Once a point is found, one more ring guarantees the nearest.
            if best < (ring as f64 - 1.0) * self.cell {
                break;
            }
            let mut off = [-ring; D];
            loop {
                if off.iter().any(|o| o.abs() == ring) {
                    let mut k = c;
                    for d in 0..D {
                        k[d] += off[d];
                    }
                    if let Some(list) = self.map.get(&k) {
                        for &j in list {
                            if ok(j) {
                                best = best.min((x[j] - q).norm());
                            }
                        }
                    }
                }
                let mut d = 0;
                loop {
                    if d == D {
                        break;
                    }
                    off[d] += 1;
                    if off[d] <= ring {
                        break;
                    }
                    off[d] = -ring;
                    d += 1;
                }
                if d == D {
                    break;
                }
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use sph_core::domain::Domain;
    use sph_core::linalg::Mat;

    #[test]
    fn symmetric_unmixed_lattice_scores_zero() {
        let dx = 1.0;
        let mut x = Vec::new();
        let mut body = Vec::new();
        for i in 0..10 {
            for j in 0..12 {
                x.push(Vect::<2>::new(i as f64 + 0.5 - 5.0, j as f64 + 0.5));
                body.push(if j < 6 { 1 } else { 0 });
            }
        }
        let n = x.len();
        let g = vec![Mat::<2>::identity() / 1.3; n];
        let k = sph_core::kernel::CubicSpline;
        let metric: Vec<Mat<2>> = g
            .iter()
            .map(|g| sph_core::kernel::TensorKernel::new(&k, g).metric)
            .collect();
        let radius: Vec<f64> = g.iter().map(sph_core::smoothing::search_radius).collect();
        let nl = NeighbourList::build(&x, &metric, &radius, &Domain::open());
        let id: Vec<u32> = (0..n as u32).collect();
        let geo = ImpactGeometry {
            bar: 0,
            substrate: Some(1),
            lateral_centre: [0.0, 0.0],
            target_top: 6.0,
            dx,
            bar_radius: 5.0,
        };
        let p = vec![1.0; n];
        let aspect = vec![1.0; n];
        let mean = (0..n).map(|i| nl.count(i)).sum::<usize>() as f64 / n as f64;
        let m = impact_metrics(&x, &id, &body, &x, &p, &aspect, &nl, mean, &geo);
        assert_eq!(m.mixing_fraction, 0.0);
        assert_eq!(m.fragments, 1);
        assert!(m.symmetry_max < 1e-12);
        assert!((m.bar_length - 5.0).abs() < 1e-12);
        assert!((m.mushroom_width - 9.0).abs() < 1e-12);
        assert_eq!(m.crater_depth, 0.0);
        assert!((m.min_spacing - 1.0).abs() < 1e-12);
        assert_eq!(m.smoothness, 0.0);
        // Swap a particle deep in each body: both become mixed.
        let mut b2 = body.clone();
        b2.swap(2 * 12 + 2, 2 * 12 + 9);
        let m = impact_metrics(&x, &id, &b2, &x, &p, &aspect, &nl, mean, &geo);
        assert!((m.mixing_fraction - 2.0 / n as f64).abs() < 1e-12);
        assert!(m.mixing_depth >= 1.0);
    }
}
