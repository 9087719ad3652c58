//! Geometric primitives for scene bodies and prescribed-particle regions (box, disk, sphere,
//! cylinder), and the lattices that fill them with particles.
//!
//! Everything here is dimension-agnostic (the dimension is a run-time `dim` in 1..=3): the
//! vectors of a [`Shape`] are slices of length `dim`, lattice points are `[f64; 3]` with the
//! components beyond `dim` zero. `scene` converts them to `Vect<D>` once the dimension is fixed.
//!
//! # How a body is filled (the lattice anchoring rule)
//!
//! The lattice of a body is anchored at the lower corner `lo` of the body's bounding box (the
//! union of its shapes' bounding boxes, [`union_bounding_box`]) and covers the box; a lattice
//! point becomes a particle if it lies *strictly* inside at least one of the body's shapes, by
//! more than [`BOUNDARY_TOLERANCE`]` * dx` (points on a shape's boundary are excluded, so the
//! result does not depend on round-off). Along each axis `k`:
//!
//! * **square** (`dim` = 1, 2, 3): points at the cell centres `lo_k + (i + 1/2) dx`, i.e. the
//!   centres of the cubes of side `dx` that tile the bounding box from its lower corner. A box
//!   whose sides are multiples of `dx` gets exactly `prod_k L_k / dx` particles, half a spacing
//!   from every face; its volume `prod L_k` is reproduced exactly by `N dx^D`.
//! * **hexagonal**, 2D: rows along `x`, stacked along `y` at spacing `dy = sqrt(3)/2 dx`. Row `j`
//!   sits at `y = lo_y + (j + 1/2) dy` (the centre of its strip of height `dy`); even rows have
//!   points at the cell centres `lo_x + (i + 1/2) dx`, odd rows are shifted by `dx/2`, to
//!   `lo_x + (i + 1) dx`. Every point has its six nearest neighbours at distance `dx`; the
//!   Voronoi cell (a regular hexagon) has area `sqrt(3)/2 dx^2`. In a box whose width is a
//!   multiple of `dx`, even rows have `L_x/dx` points and odd rows `L_x/dx - 1` (their end points
//!   would lie on the faces), so the particle set is mirror-symmetric about the box's mid-plane.
//! * **hexagonal**, 3D (face-centred cubic, close-packed): square layers of spacing `dx` in `x`
//!   and `y`, stacked along `z` at spacing `dz = dx / sqrt(2)`. Layer `j` sits at
//!   `z = lo_z + (j + 1/2) dz`; even layers at the cell centres in `x` and `y`, odd layers
//!   shifted by `dx/2` in both. This is the fcc lattice (cubic cell `sqrt(2) dx`) seen along a
//!   cube axis: twelve nearest neighbours at distance `dx`, volume `dx^3 / sqrt(2)` per point.
//!   (1D has no hexagonal lattice.)
//!
//! The stacking axis is always the last one (`y` in 2D, `z` in 3D). Points are produced with
//! `x` varying fastest, then `y`, then `z`: a deterministic order.
//!
//! A scene may instead anchor every body's lattice at one global `origin`
//! (`discretisation.lattice_origin`, [`fill_from`]): the same formulas with `lo` replaced by
//! `origin` and the integer `i` (`j`) running over every integer, negative ones too, so that
//! bodies on either side of a point share one lattice (square: `origin + (i + 1/2) dx`; the
//! hexagonal rows or layers with odd `j` are the shifted ones).

use serde::{Deserialize, Serialize};

/// Points closer than this fraction of `dx` to a shape's boundary count as outside (so that
/// points exactly on a face, e.g. the ends of the odd rows of a hexagonal lattice in a box, are
/// excluded whatever the round-off).
pub const BOUNDARY_TOLERANCE: f64 = 1e-9;

/// Largest number of lattice points a body's bounding box may hold (a guard against a `dx`
/// that is far too small for the geometry: the scene is rejected rather than exhausting memory).
pub const MAX_LATTICE_POINTS: f64 = 1e8;

/// A geometric primitive. Vectors have length `dim`.
#[derive(Clone, Debug, PartialEq)]
pub enum Shape {
    /// Axis-aligned box `min < x < max` (in 1D a segment, in 2D a rectangle).
    Box {
        /// Lower corner.
        min: Vec<f64>,
        /// Upper corner (`max_k > min_k` on every axis).
        max: Vec<f64>,
    },
    /// Disk `|x - centre| < radius` (2D only), with the hole `|x - centre| <= inner_radius`
    /// if `inner_radius > 0` (an annulus).
    Disk {
        /// Centre.
        centre: Vec<f64>,
        /// Radius (> 0).
        radius: f64,
        /// Radius of the hole (`0 <= inner_radius < radius`; 0 = none).
        inner_radius: f64,
    },
    /// Ball `|x - centre| < radius`: a sphere in 3D, a disk in 2D (not 1D: use a box), with
    /// the hole `|x - centre| <= inner_radius` if `inner_radius > 0` (a shell).
    Sphere {
        /// Centre.
        centre: Vec<f64>,
        /// Radius (> 0).
        radius: f64,
        /// Radius of the hole (`0 <= inner_radius < radius`; 0 = none).
        inner_radius: f64,
    },
    /// Finite circular cylinder (3D only): the points whose axial coordinate
    /// `t = (x - centre) . a` (with `a = axis / |axis|`) satisfies `|t| < length / 2` and whose
    /// distance from the axis is below `radius`. `centre` is the middle of the axis segment.
    Cylinder {
        /// Centre of the cylinder (midpoint of its axis segment).
        centre: Vec<f64>,
        /// Axis direction (any non-zero vector; normalised when used).
        axis: Vec<f64>,
        /// Radius (> 0).
        radius: f64,
        /// Length along the axis (> 0).
        length: f64,
    },
}

/// A shape that is invalid for the dimension or degenerate. `field` is relative to the shape
/// (`type`, `min`, `max`, `centre`, `radius`, `axis`, `length`).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ShapeError {
    /// The offending field of the shape.
    pub field: &'static str,
    /// Why.
    pub reason: String,
}

fn shape_err(field: &'static str, reason: impl Into<String>) -> ShapeError {
    ShapeError {
        field,
        reason: reason.into(),
    }
}

fn check_vector(field: &'static str, v: &[f64], dim: usize) -> Result<(), ShapeError> {
    if v.len() != dim {
        return Err(shape_err(
            field,
            format!("has {} components, but the scene has dimension {dim}", v.len()),
        ));
    }
    if let Some(k) = v.iter().position(|c| !c.is_finite()) {
        return Err(shape_err(
            field,
            format!("component {k} is not finite ({})", v[k]),
        ));
    }
    Ok(())
}

fn check_positive(field: &'static str, v: f64) -> Result<(), ShapeError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(shape_err(field, format!("must be finite and > 0, got {v}")))
    }
}

/// `0 <= inner_radius < radius` (the field `inner_radius`).
fn check_inner_radius(inner_radius: f64, radius: f64) -> Result<(), ShapeError> {
    if inner_radius.is_finite() && inner_radius >= 0.0 && inner_radius < radius {
        Ok(())
    } else {
        Err(shape_err(
            "inner_radius",
            format!("must satisfy 0 <= inner_radius < radius = {radius}, got {inner_radius}"),
        ))
    }
}

fn norm(v: &[f64]) -> f64 {
    v.iter().map(|c| c * c).sum::<f64>().sqrt()
}

impl Shape {
    /// The shape's `type` in scene files.
    pub fn kind(&self) -> &'static str {
        match self {
            Shape::Box { .. } => "box",
            Shape::Disk { .. } => "disk",
            Shape::Sphere { .. } => "sphere",
            Shape::Cylinder { .. } => "cylinder",
        }
    }

    /// Checks that the shape exists in dimension `dim`, that its vectors have `dim` finite
    /// components, and that it is not degenerate (`min < max`, positive radius and length,
    /// non-zero axis).
    pub fn check(&self, dim: usize) -> Result<(), ShapeError> {
        match self {
            Shape::Box { min, max } => {
                check_vector("min", min, dim)?;
                check_vector("max", max, dim)?;
                for k in 0..dim {
                    if max[k] <= min[k] || max[k].is_nan() || min[k].is_nan() {
                        return Err(shape_err(
                            "max",
                            format!("max[{k}] = {} must exceed min[{k}] = {}", max[k], min[k]),
                        ));
                    }
                }
                Ok(())
            }
            Shape::Disk {
                centre,
                radius,
                inner_radius,
            } => {
                if dim != 2 {
                    return Err(shape_err(
                        "type",
                        format!(
                            "a disk exists only in 2D (this scene is {dim}D: use {})",
                            if dim == 3 {
                                "a cylinder or a sphere"
                            } else {
                                "a box"
                            }
                        ),
                    ));
                }
                check_vector("centre", centre, dim)?;
                check_positive("radius", *radius)?;
                check_inner_radius(*inner_radius, *radius)
            }
            Shape::Sphere {
                centre,
                radius,
                inner_radius,
            } => {
                if dim == 1 {
                    return Err(shape_err(
                        "type",
                        "a sphere needs dimension 2 or 3 (in 1D use a box)",
                    ));
                }
                check_vector("centre", centre, dim)?;
                check_positive("radius", *radius)?;
                check_inner_radius(*inner_radius, *radius)
            }
            Shape::Cylinder {
                centre,
                axis,
                radius,
                length,
            } => {
                if dim != 3 {
                    return Err(shape_err(
                        "type",
                        format!(
                            "a cylinder exists only in 3D (this scene is {dim}D: use {})",
                            if dim == 2 {
                                "a box (plane strain) or a disk"
                            } else {
                                "a box"
                            }
                        ),
                    ));
                }
                check_vector("centre", centre, dim)?;
                check_vector("axis", axis, dim)?;
                let n = norm(axis);
                if !(n > 0.0 && n.is_finite()) {
                    return Err(shape_err(
                        "axis",
                        format!("must be a non-zero vector (it is normalised), got {axis:?}"),
                    ));
                }
                check_positive("radius", *radius)?;
                check_positive("length", *length)
            }
        }
    }

    /// True if `p` (at least `dim` components, the vectors' length) lies inside the shape by
    /// more than `tol`. Assumes [`Shape::check`] passed.
    pub fn contains(&self, p: &[f64], tol: f64) -> bool {
        match self {
            Shape::Box { min, max } => (0..min.len()).all(|k| p[k] > min[k] + tol && p[k] < max[k] - tol),
            Shape::Disk {
                centre,
                radius,
                inner_radius,
            }
            | Shape::Sphere {
                centre,
                radius,
                inner_radius,
            } => {
                let r2: f64 = (0..centre.len()).map(|k| (p[k] - centre[k]).powi(2)).sum();
                let r = r2.sqrt();
                // Without a hole the centre is inside (no inner test at all).
                r < radius - tol && (*inner_radius == 0.0 || r > inner_radius + tol)
            }
            Shape::Cylinder {
                centre,
                axis,
                radius,
                length,
            } => {
                let n = norm(axis);
                let mut t = 0.0;
                let mut d2 = 0.0;
                for k in 0..centre.len() {
                    t += (p[k] - centre[k]) * axis[k] / n;
                    d2 += (p[k] - centre[k]).powi(2);
                }
                let radial = (d2 - t * t).max(0.0).sqrt();
                t.abs() < 0.5 * length - tol && radial < radius - tol
            }
        }
    }

    /// Axis-aligned bounding box `(lo, hi)` (components beyond `dim` zero). Assumes
    /// [`Shape::check`] passed.
    pub fn bounding_box(&self) -> ([f64; 3], [f64; 3]) {
        let mut lo = [0.0; 3];
        let mut hi = [0.0; 3];
        match self {
            Shape::Box { min, max } => {
                lo[..min.len()].copy_from_slice(min);
                hi[..max.len()].copy_from_slice(max);
            }
            Shape::Disk { centre, radius, .. } | Shape::Sphere { centre, radius, .. } => {
                for k in 0..centre.len() {
                    lo[k] = centre[k] - radius;
                    hi[k] = centre[k] + radius;
                }
            }
            Shape::Cylinder {
                centre,
                axis,
                radius,
                length,
            } => {
                let n = norm(axis);
                for k in 0..centre.len() {
                    let a = axis[k] / n;
                    let e = 0.5 * length * a.abs() + radius * (1.0 - a * a).max(0.0).sqrt();
                    lo[k] = centre[k] - e;
                    hi[k] = centre[k] + e;
                }
            }
        }
        (lo, hi)
    }

    /// Length (1D), area (2D) or volume (3D) of the shape.
    pub fn measure(&self, dim: usize) -> f64 {
        use std::f64::consts::PI;
        match self {
            Shape::Box { min, max } => (0..dim).map(|k| max[k] - min[k]).product(),
            // The hole's term is exactly 0 without one.
            Shape::Disk {
                radius, inner_radius, ..
            } => PI * radius * radius - PI * inner_radius * inner_radius,
            Shape::Sphere {
                radius, inner_radius, ..
            } => match dim {
                2 => PI * radius * radius - PI * inner_radius * inner_radius,
                _ => 4.0 / 3.0 * PI * radius.powi(3) - 4.0 / 3.0 * PI * inner_radius.powi(3),
            },
            Shape::Cylinder { radius, length, .. } => PI * radius * radius * length,
        }
    }
}

impl Shape {
    /// Volume per radian of the solid of revolution about the axis `r = 0` that the shape
    /// sweeps in an RZ scene (the part at `r >= 0`): a box `[r0, r1] x [z0, z1]` gives
    /// `(r1^2 - r0^2) / 2 (z1 - z0)` (`r0` clipped at 0); a disk (or 2D sphere) centred on
    /// the axis `2 R^3 / 3` (a ball), one clear of the axis `pi R^2 r_c` (a torus, by
    /// Pappus). `None` where no closed form is used here (a disk cut by the axis off its
    /// centre).
    pub fn measure_rz(&self) -> Option<f64> {
        use std::f64::consts::PI;
        match self {
            Shape::Box { min, max } => {
                let (r0, r1) = (min[0].max(0.0), max[0].max(0.0));
                Some(0.5 * (r1 * r1 - r0 * r0) * (max[1] - min[1]))
            }
            Shape::Disk {
                centre,
                radius,
                inner_radius: ri,
            }
            | Shape::Sphere {
                centre,
                radius,
                inner_radius: ri,
            } => {
                if centre[0] == 0.0 {
                    // A ball, less the ball of the hole (a spherical shell).
                    Some(2.0 / 3.0 * radius.powi(3) - 2.0 / 3.0 * ri.powi(3))
                } else if centre[0] >= *radius {
                    // Pappus: the annulus' area times its centroid's radius.
                    Some((PI * radius * radius - PI * ri * ri) * centre[0])
                } else {
                    None
                }
            }
            Shape::Cylinder { .. } => None,
        }
    }
}

/// Bounding box of a union of shapes (components beyond `dim` zero). `None` if `shapes` is
/// empty.
pub fn union_bounding_box(shapes: &[Shape], dim: usize) -> Option<([f64; 3], [f64; 3])> {
    let mut it = shapes.iter().map(Shape::bounding_box);
    let (mut lo, mut hi) = it.next()?;
    for (l, h) in it {
        for k in 0..dim {
            lo[k] = lo[k].min(l[k]);
            hi[k] = hi[k].max(h[k]);
        }
    }
    Some((lo, hi))
}

/// The particle lattice (see the module documentation for the exact point positions).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Lattice {
    /// Square (2D) / cubic (3D) / uniform (1D) lattice of spacing `dx`.
    #[default]
    Square,
    /// 2D hexagonal, 3D face-centred cubic (close-packed); nearest-neighbour distance `dx`.
    Hexagonal,
}

impl Lattice {
    /// The name used in scene files.
    pub fn name(&self) -> &'static str {
        match self {
            Lattice::Square => "square",
            Lattice::Hexagonal => "hexagonal",
        }
    }

    /// True if the lattice exists in dimension `dim` (the hexagonal one needs 2 or 3).
    pub fn supports(&self, dim: usize) -> bool {
        match self {
            Lattice::Square => (1..=3).contains(&dim),
            Lattice::Hexagonal => dim == 2 || dim == 3,
        }
    }

    /// Volume per lattice point (the Voronoi cell): `dx^D` (square), `sqrt(3)/2 dx^2`
    /// (hexagonal 2D), `dx^3 / sqrt(2)` (fcc).
    pub fn volume_per_point(&self, dim: usize, dx: f64) -> f64 {
        dx.powi(dim as i32 - 1) * self.layer_spacing(dim, dx)
    }

    /// Distance between consecutive layers along the stacking (last) axis: `dx` (square),
    /// `sqrt(3)/2 dx` (hexagonal 2D), `dx / sqrt(2)` (fcc).
    pub fn layer_spacing(&self, dim: usize, dx: f64) -> f64 {
        match (self, dim) {
            (Lattice::Hexagonal, 2) => 0.5 * 3f64.sqrt() * dx,
            (Lattice::Hexagonal, 3) => dx / 2f64.sqrt(),
            _ => dx,
        }
    }

    /// Distance from a lattice point to the farthest corner of its Voronoi cell: `dx/sqrt(2)`
    /// (square 2D), `dx sqrt(3)/2` (cubic), `dx/2` (1D), `dx/sqrt(3)` (hexagonal 2D),
    /// `dx/sqrt(2)` (fcc). Every point of a region is within this distance of the lattice point
    /// whose cell holds it, which bounds the error of the filled volume (see [`fill`]).
    pub fn cell_circumradius(&self, dim: usize, dx: f64) -> f64 {
        match (self, dim) {
            (Lattice::Hexagonal, 2) => dx / 3f64.sqrt(),
            (Lattice::Hexagonal, _) => dx / 2f64.sqrt(),
            (Lattice::Square, d) => 0.5 * dx * (d as f64).sqrt(),
        }
    }

    /// Spacing of the lattice rows along each axis, the global index of the first row and
    /// the number of rows needed to cover `[lo, hi]` (as `f64`, to detect absurd counts
    /// before allocating). Anchored at `lo` (first row 0) unless `origin` is given: then rows
    /// sit at `origin + (k + 1/2) s` for integer `k`, the first one the last at or below `lo`.
    fn rows(
        &self,
        dim: usize,
        dx: f64,
        origin: Option<&[f64; 3]>,
        lo: &[f64; 3],
        hi: &[f64; 3],
    ) -> ([f64; 3], [i64; 3], [f64; 3]) {
        let mut s = [dx; 3];
        s[dim - 1] = self.layer_spacing(dim, dx);
        let mut first = [0i64; 3];
        let mut n = [1.0; 3];
        for k in 0..dim {
            match origin {
                None => n[k] = ((hi[k] - lo[k]) / s[k]).ceil().max(0.0) + 1.0,
                Some(o) => {
                    let a = ((lo[k] - o[k]) / s[k]).floor();
                    let b = ((hi[k] - o[k]) / s[k]).ceil();
                    // Absurd spans stay absurd in `n` (the caller rejects them before use).
                    first[k] = if a.abs() < 1e15 { a as i64 } else { 0 };
                    n[k] = (b - a).max(0.0) + 1.0;
                }
            }
        }
        (s, first, n)
    }

    /// Number of lattice points generated to cover the box `[lo, hi]` (an upper bound of the
    /// particles of a body with this bounding box).
    pub fn points_to_cover(&self, dim: usize, dx: f64, lo: &[f64; 3], hi: &[f64; 3]) -> f64 {
        self.points_to_cover_from(dim, dx, None, lo, hi)
    }

    /// [`Lattice::points_to_cover`] for a lattice anchored at `origin` (`None`: at `lo`), see
    /// [`Lattice::points_from`].
    pub fn points_to_cover_from(
        &self,
        dim: usize,
        dx: f64,
        origin: Option<&[f64; 3]>,
        lo: &[f64; 3],
        hi: &[f64; 3],
    ) -> f64 {
        let (_, _, n) = self.rows(dim, dx, origin, lo, hi);
        n[..dim].iter().product()
    }

    /// The lattice points anchored at `lo` that cover the box `[lo, hi]` and for which `keep`
    /// returns true, `x` fastest. The caller guards the count with
    /// [`Lattice::points_to_cover`].
    pub fn points(
        &self,
        dim: usize,
        dx: f64,
        lo: &[f64; 3],
        hi: &[f64; 3],
        keep: impl FnMut(&[f64; 3]) -> bool,
    ) -> Vec<[f64; 3]> {
        self.points_from(dim, dx, None, lo, hi, keep)
    }

    /// [`Lattice::points`] with the lattice anchored at `origin` instead of `lo` (`None`: at
    /// `lo`): along each axis the rows sit at `origin + (k + 1/2) s` for integer `k` (`s` the
    /// row spacing), and on a hexagonal lattice the rows (layers) with odd `k` along the
    /// stacking axis are the shifted ones. Lattices of bodies anchored at one origin are one
    /// lattice, however the bodies lie. The caller guards the count with
    /// [`Lattice::points_to_cover_from`].
    pub fn points_from(
        &self,
        dim: usize,
        dx: f64,
        origin: Option<&[f64; 3]>,
        lo: &[f64; 3],
        hi: &[f64; 3],
        mut keep: impl FnMut(&[f64; 3]) -> bool,
    ) -> Vec<[f64; 3]> {
        let (s, first, n) = self.rows(dim, dx, origin, lo, hi);
        let o = origin.unwrap_or(lo);
        let n = n.map(|c| c as usize);
        let stack = dim - 1;
        let mut out = Vec::new();
        let mut idx = [0i64; 3];
        for i2 in 0..n[2] {
            idx[2] = first[2] + i2 as i64;
            for i1 in 0..n[1] {
                idx[1] = first[1] + i1 as i64;
                for i0 in 0..n[0] {
                    idx[0] = first[0] + i0 as i64;
                    let shifted = *self == Lattice::Hexagonal && idx[stack].rem_euclid(2) == 1;
                    let mut p = [0.0; 3];
                    for k in 0..dim {
                        let shift = if shifted && k != stack { 0.5 } else { 0.0 };
                        p[k] = o[k] + (idx[k] as f64 + 0.5 + shift) * s[k];
                    }
                    if keep(&p) {
                        out.push(p);
                    }
                }
            }
        }
        out
    }
}

/// Fill the union of `shapes` with the lattice of spacing `dx`, anchored at the union's
/// bounding box (module documentation): the points strictly inside at least one shape, in
/// lattice order. Errors (with the count) if the bounding box needs more than
/// [`MAX_LATTICE_POINTS`] lattice points. Shapes must have passed [`Shape::check`] and `dx`
/// must be finite and positive.
///
/// Discretisation bound: with `N` points and cell volume `v`, `|N v - V|` is at most the volume
/// of the shell of half-width `d = ` [`Lattice::cell_circumradius`] around the region's boundary
/// (a cell lies wholly inside or outside the region unless its point is within `d` of the
/// boundary), e.g. `4 pi R d` for a disk of radius `R`.
pub fn fill(lattice: Lattice, dim: usize, dx: f64, shapes: &[Shape]) -> Result<Vec<[f64; 3]>, String> {
    fill_from(lattice, dim, dx, None, shapes)
}

/// [`fill`] with the lattice anchored at `origin` (`None`: at the union's bounding box; see
/// [`Lattice::points_from`]): the `scene` key `discretisation.lattice_origin`.
pub fn fill_from(
    lattice: Lattice,
    dim: usize,
    dx: f64,
    origin: Option<&[f64; 3]>,
    shapes: &[Shape],
) -> Result<Vec<[f64; 3]>, String> {
    let Some((lo, hi)) = union_bounding_box(shapes, dim) else {
        return Ok(Vec::new());
    };
    guard_count(lattice.points_to_cover_from(dim, dx, origin, &lo, &hi), dx)?;
    let tol = BOUNDARY_TOLERANCE * dx;
    Ok(lattice.points_from(dim, dx, origin, &lo, &hi, |p| {
        shapes.iter().any(|s| s.contains(p, tol))
    }))
}

/// Rejects a bounding box that needs more than [`MAX_LATTICE_POINTS`] lattice points.
fn guard_count(count: f64, dx: f64) -> Result<(), String> {
    if count.is_nan() || count > MAX_LATTICE_POINTS {
        return Err(format!(
            "the bounding box would need {count:.3e} lattice points of spacing dx = {dx:e} \
             (limit {MAX_LATTICE_POINTS:e}): dx is far too small for the geometry"
        ));
    }
    Ok(())
}

/// [`fill`] in the meridional half-plane of an axisymmetric scene (`dim = 2`, axis 0 is
/// `r`): the bounding box is clipped at `r = 0`, so a body reaching the axis is anchored on it
/// (square lattice: the first column at `r = dx/2`), and only points at `r > 0` are kept. A
/// disk centred on the axis becomes a sphere, a box from `r = 0` a solid cylinder. With
/// `origin` the lattice is anchored there instead ([`fill_from`]).
pub fn fill_half_plane(
    lattice: Lattice,
    dx: f64,
    origin: Option<&[f64; 3]>,
    shapes: &[Shape],
) -> Result<Vec<[f64; 3]>, String> {
    let Some((mut lo, hi)) = union_bounding_box(shapes, 2) else {
        return Ok(Vec::new());
    };
    if hi[0] <= 0.0 {
        return Ok(Vec::new());
    }
    lo[0] = lo[0].max(0.0);
    guard_count(lattice.points_to_cover_from(2, dx, origin, &lo, &hi), dx)?;
    let tol = BOUNDARY_TOLERANCE * dx;
    Ok(lattice.points_from(2, dx, origin, &lo, &hi, |p| {
        p[0] > tol && shapes.iter().any(|s| s.contains(p, tol))
    }))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    fn min_distance(pts: &[[f64; 3]]) -> f64 {
        let mut best = f64::INFINITY;
        for i in 0..pts.len() {
            for j in 0..i {
                let d: f64 = (0..3)
                    .map(|k| (pts[i][k] - pts[j][k]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                best = best.min(d);
            }
        }
        best
    }

    fn neighbours_at(pts: &[[f64; 3]], i: usize, r: f64) -> usize {
        (0..pts.len())
            .filter(|&j| {
                let d: f64 = (0..3)
                    .map(|k| (pts[i][k] - pts[j][k]).powi(2))
                    .sum::<f64>()
                    .sqrt();
                j != i && (d - r).abs() < 1e-9 * r
            })
            .count()
    }

    #[test]
    fn square_box_count_and_volume_exact() {
        // Sides that are multiples of dx: N = prod L_k/dx exactly, N dx^D = volume exactly
        // (up to round-off), points half a spacing inside every face.
        let dx = 2e-6;
        for (dim, lo, hi, expected) in [
            (1, vec![-1e-4], vec![1e-4], 100usize),
            (2, vec![-38e-6, 0.0], vec![38e-6, 190e-6], 38 * 95),
            (3, vec![0.0, 0.0, 0.0], vec![10e-6, 20e-6, 30e-6], 5 * 10 * 15),
        ] {
            let shape = Shape::Box {
                min: lo.clone(),
                max: hi.clone(),
            };
            shape.check(dim).unwrap();
            let pts = fill(Lattice::Square, dim, dx, std::slice::from_ref(&shape)).unwrap();
            assert_eq!(pts.len(), expected, "dim {dim}");
            let v = pts.len() as f64 * Lattice::Square.volume_per_point(dim, dx);
            assert!((v - shape.measure(dim)).abs() <= 1e-12 * shape.measure(dim));
            for k in 0..dim {
                let pmin = pts.iter().map(|p| p[k]).fold(f64::INFINITY, f64::min);
                let pmax = pts.iter().map(|p| p[k]).fold(f64::NEG_INFINITY, f64::max);
                assert!((pmin - (lo[k] + 0.5 * dx)).abs() < 1e-12 * dx.max(lo[k].abs()));
                assert!((pmax - (hi[k] - 0.5 * dx)).abs() < 1e-9 * dx);
            }
        }
    }

    /// A global origin reproduces `origin + (k + 1/2) dx` exactly on both sides of it (a box
    /// below the origin gets `-((i + 1/2) dx)`, the mirror image of one above), equals the
    /// default anchoring for a box whose lower corner is the origin, and keeps the hexagonal
    /// parity global: two boxes stacked at the origin form one lattice.
    #[test]
    fn global_origin_anchors_every_body_on_one_lattice() {
        let dx = 0.1;
        let above = Shape::Box {
            min: vec![0.0, 0.0],
            max: vec![6.0 * dx, 4.0 * dx],
        };
        let below = Shape::Box {
            min: vec![-3.0 * dx, -5.0 * dx],
            max: vec![3.0 * dx, 0.0],
        };
        let o = [0.0; 3];
        let a = fill_from(Lattice::Square, 2, dx, Some(&o), std::slice::from_ref(&above)).unwrap();
        assert_eq!(
            a,
            fill(Lattice::Square, 2, dx, std::slice::from_ref(&above)).unwrap()
        );
        let b = fill_from(Lattice::Square, 2, dx, Some(&o), std::slice::from_ref(&below)).unwrap();
        assert_eq!(b.len(), 6 * 5);
        for p in &b {
            let i = (-p[1] / dx - 0.5).round();
            assert_eq!(p[1].to_bits(), (-((i + 0.5) * dx)).to_bits(), "{p:?}");
            let k = (p[0] / dx - 0.5).round();
            assert_eq!(p[0].to_bits(), (0.0 + (k + 0.5) * dx).to_bits(), "{p:?}");
        }
        // Hexagonal: the union of the two fills is the fill of their union.
        let whole = Shape::Box {
            min: vec![-3.0 * dx, -5.0 * dx],
            max: vec![3.0 * dx, 4.0 * dx],
        };
        let top = Shape::Box {
            min: vec![-3.0 * dx, 0.0],
            max: vec![3.0 * dx, 4.0 * dx],
        };
        let hex =
            |s: &Shape| fill_from(Lattice::Hexagonal, 2, dx, Some(&o), std::slice::from_ref(s)).unwrap();
        let mut parts = hex(&below);
        parts.extend(hex(&top));
        let mut all = hex(&whole);
        let key = |p: &[f64; 3]| (p[1].to_bits(), p[0].to_bits());
        parts.sort_by_key(key);
        all.sort_by_key(key);
        assert_eq!(parts, all);
        assert!((min_distance(&all) - dx).abs() < 1e-12);
    }

    #[test]
    fn square_box_non_multiple_rounds_each_side() {
        // L/dx = 10.3 -> 10 points, 10.7 -> 11: N_k = round(L_k/dx), |N dx - L| <= dx/2 per axis.
        let dx = 1.0;
        let shape = Shape::Box {
            min: vec![0.0, 0.0],
            max: vec![10.3, 10.7],
        };
        let pts = fill(Lattice::Square, 2, dx, &[shape]).unwrap();
        assert_eq!(pts.len(), 10 * 11);
    }

    #[test]
    fn disk_and_sphere_volume_within_shell_bound() {
        // |N v - V| <= shell volume of half-width d = cell circumradius (rigorous; see `fill`).
        let dx = 1.0;
        for lattice in [Lattice::Square, Lattice::Hexagonal] {
            for (r, c) in [(10.0, [0.0, 0.0]), (10.3, [0.17, -0.4]), (25.5, [3.0, 1.0])] {
                let shape = Shape::Disk {
                    centre: c.to_vec(),
                    radius: r,
                    inner_radius: 0.0,
                };
                let pts = fill(lattice, 2, dx, std::slice::from_ref(&shape)).unwrap();
                let d = lattice.cell_circumradius(2, dx);
                let err = (pts.len() as f64 * lattice.volume_per_point(2, dx) - PI * r * r).abs();
                assert!(
                    err <= 4.0 * PI * r * d,
                    "{lattice:?} r {r}: err {err} bound {}",
                    4.0 * PI * r * d
                );
                // And in practice far below it (fluctuating boundary error): a few cells.
                assert!(
                    err <= 0.1 * 4.0 * PI * r * d + 2.0,
                    "{lattice:?} r {r}: err {err}"
                );
                assert!(pts.iter().all(|p| shape.contains(p, 0.0)));
            }
            let r = 6.2;
            let shape = Shape::Sphere {
                centre: vec![0.1, 0.0, -0.2],
                radius: r,
                inner_radius: 0.0,
            };
            let pts = fill(lattice, 3, dx, std::slice::from_ref(&shape)).unwrap();
            let d = lattice.cell_circumradius(3, dx);
            let bound = 4.0 / 3.0 * PI * ((r + d).powi(3) - (r - d).powi(3));
            let err = (pts.len() as f64 * lattice.volume_per_point(3, dx) - shape.measure(3)).abs();
            assert!(err <= bound, "{lattice:?} sphere: err {err} bound {bound}");
        }
    }

    /// An annulus fills the disk's points outside its hole; its measure (and in RZ, by
    /// Pappus, its volume per radian) is the disk's less the hole's; `inner_radius` outside
    /// `[0, radius)` is rejected naming the field.
    #[test]
    fn annulus_fill_volume_and_check() {
        let dx = 1.0;
        let (ro, ri) = (12.0, 7.5);
        let disk = |inner_radius: f64| Shape::Disk {
            centre: vec![20.0, 0.0],
            radius: ro,
            inner_radius,
        };
        let ring = disk(ri);
        ring.check(2).unwrap();
        let whole = fill(Lattice::Square, 2, dx, &[disk(0.0)]).unwrap();
        let pts = fill(Lattice::Square, 2, dx, std::slice::from_ref(&ring)).unwrap();
        let hole: Vec<_> = whole
            .iter()
            .filter(|p| ((p[0] - 20.0).powi(2) + p[1].powi(2)).sqrt() <= ri + 1e-9 * dx)
            .collect();
        assert_eq!(pts.len() + hole.len(), whole.len());
        let exact = PI * (ro * ro - ri * ri);
        assert!((ring.measure(2) - exact).abs() < 1e-12 * exact);
        let err = (pts.len() as f64 - exact).abs();
        let d = Lattice::Square.cell_circumradius(2, dx);
        assert!(err <= 2.0 * PI * (ro + ri) * d, "err {err}");
        assert!((ring.measure_rz().unwrap() - exact * 20.0).abs() < 1e-12 * exact * 20.0);
        let shell = Shape::Sphere {
            centre: vec![0.0; 3],
            radius: ro,
            inner_radius: ri,
        };
        let v = 4.0 / 3.0 * PI * (ro.powi(3) - ri.powi(3));
        assert!((shell.measure(3) - v).abs() < 1e-12 * v);
        for bad in [-1.0, ro, 13.0, f64::NAN] {
            let e = disk(bad).check(2).unwrap_err();
            assert_eq!(e.field, "inner_radius", "{bad}: {e:?}");
        }
    }

    #[test]
    fn hexagonal_2d_nearest_neighbour_distance_is_dx() {
        let dx = 1.5e-6;
        let shape = Shape::Box {
            min: vec![0.0, 0.0],
            max: vec![12.0 * dx, 12.0 * dx],
        };
        let pts = fill(Lattice::Hexagonal, 2, dx, &[shape]).unwrap();
        assert!((min_distance(&pts) - dx).abs() < 1e-12 * dx);
        // An interior point has exactly six neighbours at distance dx.
        let centre = pts
            .iter()
            .enumerate()
            .min_by(|a, b| {
                let da = (a.1[0] - 6.0 * dx).hypot(a.1[1] - 6.0 * dx);
                let db = (b.1[0] - 6.0 * dx).hypot(b.1[1] - 6.0 * dx);
                da.total_cmp(&db)
            })
            .unwrap()
            .0;
        assert_eq!(neighbours_at(&pts, centre, dx), 6);
        // Rows sqrt(3)/2 dx apart, odd rows shifted by dx/2: even rows 12 points, odd 11.
        let rows = (12.0 / (0.5 * 3f64.sqrt())).ceil() as usize; // 14 rows fit in 12 dx
        assert_eq!(pts.len(), rows.div_ceil(2) * 12 + rows / 2 * 11);
        // Mirror-symmetric about x = 6 dx.
        for p in &pts {
            let m = [12.0 * dx - p[0], p[1], 0.0];
            assert!(pts
                .iter()
                .any(|q| (q[0] - m[0]).abs() < 1e-9 * dx && (q[1] - m[1]).abs() < 1e-9 * dx));
        }
    }

    #[test]
    fn fcc_nearest_neighbour_distance_is_dx() {
        let dx = 1.0;
        let shape = Shape::Box {
            min: vec![0.0; 3],
            max: vec![6.0, 6.0, 6.0],
        };
        let pts = fill(Lattice::Hexagonal, 3, dx, &[shape]).unwrap();
        assert!((min_distance(&pts) - dx).abs() < 1e-12);
        let centre = pts
            .iter()
            .enumerate()
            .min_by(|a, b| {
                let da: f64 = (0..3).map(|k| (a.1[k] - 3.0).powi(2)).sum();
                let db: f64 = (0..3).map(|k| (b.1[k] - 3.0).powi(2)).sum();
                da.total_cmp(&db)
            })
            .unwrap()
            .0;
        assert_eq!(neighbours_at(&pts, centre, dx), 12);
        assert!((Lattice::Hexagonal.volume_per_point(3, dx) - 1.0 / 2f64.sqrt()).abs() < 1e-15);
        assert!((Lattice::Hexagonal.volume_per_point(2, dx) - 0.5 * 3f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn cylinder_bounding_box_and_volume() {
        let axis = [1.0, 1.0, 0.0];
        let shape = Shape::Cylinder {
            centre: vec![0.0; 3],
            axis: axis.to_vec(),
            radius: 5.0,
            length: 20.0,
        };
        shape.check(3).unwrap();
        let (lo, hi) = shape.bounding_box();
        let e = 10.0 / 2f64.sqrt() + 5.0 / 2f64.sqrt();
        assert!((hi[0] - e).abs() < 1e-12 && (lo[1] + e).abs() < 1e-12 && (hi[2] - 5.0).abs() < 1e-12);
        let pts = fill(Lattice::Square, 3, 0.5, std::slice::from_ref(&shape)).unwrap();
        let v = pts.len() as f64 * 0.125;
        let exact = shape.measure(3);
        assert!((v - exact).abs() < 0.03 * exact, "{v} vs {exact}");
    }

    #[test]
    fn checks_reject_degenerate_and_wrong_dimension() {
        let bad = [
            (
                Shape::Box {
                    min: vec![0.0, 1.0],
                    max: vec![1.0, 1.0],
                },
                2,
                "max",
            ),
            (
                Shape::Box {
                    min: vec![0.0],
                    max: vec![1.0, 1.0],
                },
                2,
                "min",
            ),
            (
                Shape::Disk {
                    centre: vec![0.0, 0.0],
                    radius: 0.0,
                    inner_radius: 0.0,
                },
                2,
                "radius",
            ),
            (
                Shape::Disk {
                    centre: vec![0.0, 0.0, 0.0],
                    radius: 1.0,
                    inner_radius: 0.0,
                },
                3,
                "type",
            ),
            (
                Shape::Sphere {
                    centre: vec![0.0],
                    radius: 1.0,
                    inner_radius: 0.0,
                },
                1,
                "type",
            ),
            (
                Shape::Sphere {
                    centre: vec![f64::NAN, 0.0],
                    radius: 1.0,
                    inner_radius: 0.0,
                },
                2,
                "centre",
            ),
            (
                Shape::Cylinder {
                    centre: vec![0.0; 3],
                    axis: vec![0.0; 3],
                    radius: 1.0,
                    length: 1.0,
                },
                3,
                "axis",
            ),
            (
                Shape::Cylinder {
                    centre: vec![0.0; 3],
                    axis: vec![0.0, 0.0, 1.0],
                    radius: 1.0,
                    length: -1.0,
                },
                3,
                "length",
            ),
            (
                Shape::Cylinder {
                    centre: vec![0.0; 2],
                    axis: vec![0.0, 1.0],
                    radius: 1.0,
                    length: 1.0,
                },
                2,
                "type",
            ),
        ];
        for (shape, dim, field) in bad {
            assert_eq!(shape.check(dim).unwrap_err().field, field, "{shape:?}");
        }
    }

    #[test]
    fn absurd_point_count_is_an_error_not_an_allocation() {
        let shape = Shape::Box {
            min: vec![0.0; 3],
            max: vec![1.0; 3],
        };
        assert!(fill(Lattice::Square, 3, 1e-9, &[shape]).is_err());
    }
}
