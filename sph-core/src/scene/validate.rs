//! The rules of the schema that a typed [`Scene`] must satisfy, checked on load and again
//! after a scene is changed in code.

use super::limits::MAX_OUTPUTS;
use super::schema::*;
use super::{Scene, SceneError, AXES};
use crate::operator::Correction;
use crate::solver::Geometry;

/// The range of `discretisation.h_over_dx`: at 0.5 the support radius `2h` is one spacing
/// (fewer neighbours leave the corrected gradient undefined), at 5 a 3D particle already has
/// about 4000 neighbours (the scenes use 1.3: 30 to 60).
pub(super) const H_OVER_DX_MIN: f64 = 0.5;
/// See [`H_OVER_DX_MIN`].
pub(super) const H_OVER_DX_MAX: f64 = 5.0;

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

/// A probe or profile name: 1 to 64 letters, digits, `-` or `_`, not among `earlier`.
fn label<'a>(name: &str, mut earlier: impl Iterator<Item = &'a str>) -> Result<(), String> {
    let ok = !name.is_empty()
        && name.len() <= 64
        && name
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_');
    if !ok {
        return Err(format!("{name:?}: 1 to 64 letters, digits, '-' or '_'"));
    }
    if earlier.any(|q| q == name) {
        return Err(format!("{name:?} is used twice"));
    }
    Ok(())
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
pub(super) fn num(v: f64) -> String {
    if v == 0.0 || (1e-3..1e4).contains(&v.abs()) || !v.is_finite() {
        format!("{v}")
    } else {
        format!("{v:e}")
    }
}

pub(super) fn fmt_point(p: &[f64; 3], dim: usize) -> String {
    let parts: Vec<String> = p[..dim].iter().map(|&c| num(c)).collect();
    format!("({})", parts.join(", "))
}

impl Scene {
    /// Check every rule of the schema (the same checks as on load), including filling the
    /// bodies: non-empty, not overlapping, groups capturing particles, no particle behind a
    /// wall or outside a periodic interval.
    pub fn validate(&self) -> Result<(), SceneError> {
        self.check_fields()?;
        self.fill_and_keep()
    }

    pub(super) fn check_fields(&self) -> Result<(), SceneError> {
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
        if !(H_OVER_DX_MIN..=H_OVER_DX_MAX).contains(&d.h_over_dx) {
            return Err(e(
                "discretisation.h_over_dx",
                format!(
                    "must be in [{H_OVER_DX_MIN}, {H_OVER_DX_MAX}], got {}: below, the support \
                     (radius 2h) holds no neighbour at the lattice spacing; above, every \
                     particle has thousands of neighbours (about (4h/dx)^dim) and the search \
                     and the operator explode in time and memory",
                    num(d.h_over_dx)
                ),
            ));
        }
        if !d.lattice.supports(dim) {
            return Err(e(
                "discretisation.lattice",
                format!(
                    "\"{}\" needs dimension 2 or 3 (in 1D the only lattice is \"square\")",
                    d.lattice.name()
                ),
            ));
        }
        if let Some(o) = &d.lattice_origin {
            vector(o, dim).map_err(|r| e("discretisation.lattice_origin", r))?;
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
            // The minimum-image search is exact while every support radius is at most half
            // the period (METHOD.md §4); supports that grow are checked by the solver every
            // step (`FailureCause::SupportExceedsPeriod`). Hourglass control keeps its
            // reference pairs over a renewal interval while they stretch, with no such check:
            // it keeps the wider margin of 4 radii.
            let radii = if self.hourglass.is_some() { 4.0 } else { 2.0 };
            let min_len = radii * self.support_radius();
            if hi - lo < min_len {
                return Err(e(
                    &f,
                    format!(
                        "length {} is shorter than {radii} support radii ({radii} x 2h = {}): \
                         a neighbour could lie nearer through its other periodic image{}",
                        num(hi - lo),
                        num(min_len),
                        if self.hourglass.is_some() {
                            " (with hourglass control, whose reference pairs stretch)"
                        } else {
                            ""
                        }
                    ),
                ));
            }
        }

        if self.geometry == Geometry::Axisymmetric {
            if dim != 2 {
                return Err(e(
                    "scene.geometry",
                    format!("\"rz\" needs dimension = 2 (coordinates r, z), got {dim}"),
                ));
            }
            if self.domain.periodic[0].is_some() {
                return Err(e(
                    "domain.periodic.x",
                    "the radial axis of an \"rz\" scene cannot be periodic".into(),
                ));
            }
            if d.correction == Correction::None {
                return Err(e(
                    "discretisation.correction",
                    "\"none\" is not consistent at the axis of an \"rz\" scene (a one-sided \
                     neighbourhood); use \"fpm\" or \"gradient-only\""
                        .into(),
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
            // Each output time stops the integrator on it: too many make a run of countless
            // tiny steps (see `limits`).
            let count = (t.end / every).floor() + t.output_times.len() as f64;
            if count > MAX_OUTPUTS {
                return Err(e(
                    "time.output_every",
                    format!(
                        "{} would give {count:.0} output times up to end = {} (limit {MAX_OUTPUTS})",
                        num(every),
                        num(t.end)
                    ),
                ));
            }
        }
        if t.output_times.len() as f64 > MAX_OUTPUTS {
            return Err(e(
                "time.output_times",
                format!("{} output times (limit {MAX_OUTPUTS})", t.output_times.len()),
            ));
        }

        if let Some(v) = &self.viscosity {
            non_negative(v.linear).map_err(|r| e("viscosity.linear", r))?;
            non_negative(v.quadratic).map_err(|r| e("viscosity.quadratic", r))?;
        }
        if let Some(alpha) = self.hourglass {
            non_negative(alpha).map_err(|r| e("stabilisation.hourglass", r))?;
        }
        if let Some(strain) = self.hourglass_reset_strain {
            positive(strain).map_err(|r| e("stabilisation.reset_strain", r))?;
            if self.hourglass.is_none() {
                return Err(e(
                    "stabilisation.reset_strain",
                    "renews the hourglass reference: needs `hourglass`".into(),
                ));
            }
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
            if let Some(f) = &b.velocity_field {
                let fp = format!("{p}.velocity_field");
                if f.component() >= dim {
                    return Err(e(
                        &format!("{fp}.component"),
                        format!("must be an axis index 0..{}, got {}", dim - 1, f.component()),
                    ));
                }
                if let VelocityField::Expression { .. } = f {
                    f.compile(dim).map_err(|r| e(&format!("{fp}.expression"), r))?;
                }
            }
            if let Some(VelocityField::Sine(SineField {
                amplitude,
                wavelength,
                direction,
                component,
            })) = b.velocity_field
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

        for (i, pr) in self.probes.iter().enumerate() {
            let p = format!("probes[{i}]");
            let earlier = self.probes[..i].iter().map(|q| q.name.as_str());
            label(&pr.name, earlier).map_err(|r| e(&format!("{p}.name"), r))?;
            vector(&pr.point, dim).map_err(|r| e(&format!("{p}.point"), r))?;
        }

        for (i, pr) in self.profiles.iter().enumerate() {
            let p = format!("profiles[{i}]");
            let earlier = self.profiles[..i].iter().map(|q| q.name.as_str());
            label(&pr.name, earlier).map_err(|r| e(&format!("{p}.name"), r))?;
            vector(&pr.from, dim).map_err(|r| e(&format!("{p}.from"), r))?;
            vector(&pr.to, dim).map_err(|r| e(&format!("{p}.to"), r))?;
            if !(2..=10_000).contains(&pr.points) {
                return Err(e(
                    &format!("{p}.points"),
                    format!("must be 2 to 10000 sample points, got {}", pr.points),
                ));
            }
        }

        if self.output.directory.as_os_str().is_empty() {
            return Err(e("output.directory", "must not be empty".into()));
        }
        if let Some(every) = self.output.checkpoint_every {
            positive(every).map_err(|r| e("output.checkpoint_every", r))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_scenes::*;
    use crate::geometry::Shape;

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
            (
                "h_over_dx = 1.3",
                "h_over_dx = 0.1",
                "discretisation.h_over_dx",
                "no neighbour",
            ),
            (
                "h_over_dx = 1.3",
                "h_over_dx = 1000",
                "discretisation.h_over_dx",
                "explode",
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
                "type = \"disk\", centre = [0.0, 4.0], radius = 2.0, inner_radius = 2.0",
                "bodies[1].shapes[0].inner_radius",
                "0 <= inner_radius < radius",
            ),
            (
                "type = \"box\", min = [-2.0, 0.0], max = [2.0, 8.0]",
                "type = \"disk\", centre = [0.0, 4.0], radius = 2.0, inner_radius = -0.5",
                "bodies[1].shapes[0].inner_radius",
                "0 <= inner_radius < radius",
            ),
            (
                "type = \"box\", min = [-2.0, 0.0], max = [2.0, 8.0]",
                "type = \"box\", min = [-2.0, 0.0], max = [2.0, 8.0], inner_radius = 1.0",
                "bodies[1].shapes[0].inner_radius",
                "not a field of a box",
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
                "correction = \"fpm\"\nlattice_origin = [0.0]",
                "discretisation.lattice_origin",
                "has 1 components, but the scene has dimension 2",
            ),
            (
                "correction = \"fpm\"",
                "correction = \"fpm\"\nlattice_origin = [0.0, nan]",
                "discretisation.lattice_origin",
                "component 1 is not finite",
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
                "[domain]\nperiodic = { x = [-5.0, 0.0] }\n[time]",
                "domain.periodic.x",
                "2 support radii",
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
                "[[walls]]",
                "[[probes]]\nname = \"a b\"\npoint = [0.0, 1.0]\n[[walls]]",
                "probes[0].name",
                "letters",
            ),
            (
                "[[walls]]",
                "[[probes]]\nname = \"p\"\npoint = [0.0, 1.0]\n[[probes]]\nname = \"p\"\npoint = [1.0, 1.0]\n[[walls]]",
                "probes[1].name",
                "twice",
            ),
            (
                "[[walls]]",
                "[[probes]]\nname = \"p\"\npoint = [0.0]\n[[walls]]",
                "probes[0].point",
                "2",
            ),
            (
                "[[walls]]",
                "[[profiles]]\nname = \"l\"\nfrom = [0.0, 0.0]\nto = [1.0, 0.0]\npoints = 1\n[[walls]]",
                "profiles[0].points",
                "2 to 10000",
            ),
            (
                "[[walls]]",
                "[[profiles]]\nname = \"l\"\nfrom = [0.0, 0.0]\nto = [1.0, nan]\n[[walls]]",
                "profiles[0].to",
                "finite",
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

    /// A periodic length of exactly 2 support radii (`4h`) is accepted, one just shorter is
    /// rejected naming the axis (METHOD.md §4); with hourglass control the limit is 4 radii.
    #[test]
    fn periodic_length_of_two_support_radii_is_the_limit() {
        let strip_with = |len: &str, extra: &str| {
            format!(
                "{extra}[scene]\nname = \"strip\"\ndimension = 2\n\
                 [discretisation]\ndx = 1.0\nlattice = \"square\"\nh_over_dx = 1.5\n\
                 smoothing = \"constant-scalar\"\ncorrection = \"fpm\"\n\
                 [domain]\nperiodic = {{ x = [0.0, 12.0], y = [0.0, {len}] }}\n\
                 [time]\nend = 1.0\n\
                 [[materials]]\nname = \"m\"\npreset = \"paper-steel\"\n\
                 [[bodies]]\nname = \"b\"\nmaterial = \"m\"\n\
                 shapes = [ {{ type = \"box\", min = [0.0, 0.0], max = [8.0, 6.0] }} ]\n"
            )
        };
        let strip = |len: &str| strip_with(len, "");
        // h = 1.5: support radius 3, limit 6.
        let s = parse(&strip("6.0")).unwrap();
        assert_eq!(s.build::<2>().unwrap().particles.len(), 48);
        let e = parse(&strip("5.99")).unwrap_err();
        assert_eq!(e.field, "domain.periodic.y", "{e}");
        assert!(e.reason.contains("2 support radii"), "{e}");
        // Hourglass control's reference pairs stretch over a renewal interval: 4 radii, 12.
        let hg = "[stabilisation]\nhourglass = 0.1\n";
        let ok = parse(&strip_with("12.0", hg));
        assert!(ok.is_ok(), "{:?}", ok.err());
        let e = parse(&strip_with("11.99", hg)).unwrap_err();
        assert_eq!(e.field, "domain.periodic.y", "{e}");
        assert!(e.reason.contains("4 support radii"), "{e}");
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
}
