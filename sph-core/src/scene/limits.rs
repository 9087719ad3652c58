//! Input limits: a scene must not exhaust memory, disk or time before the first step. The
//! scene file's size is capped ([`Scene::from_file`]); before the bodies are filled, the
//! particle count is estimated from the shapes and the memory of a run (particles x
//! [`bytes_per_particle`]) is compared with the memory available; the number of output times
//! and, with VTK frames on, their volume are capped. The formulas are stated in
//! `cases/README.md` ("Limits").

use super::validate::num;
use super::{Scene, SceneError};
use crate::geometry;

/// Largest scene file [`Scene::from_file`] reads (16 MiB; the example cases are a few kB).
pub const MAX_SCENE_FILE_BYTES: u64 = 16 * 1024 * 1024;

/// Largest number of output times (`output_times` plus the multiples of `output_every` up to
/// `end`): each stops the integrator on its time, so a tiny `output_every` would otherwise
/// make a run of countless tiny steps.
pub const MAX_OUTPUTS: f64 = 1e5;

/// Estimated size of one VTK frame per particle (bytes), for the larger of the two formats:
/// a binary frame holds 449 bytes a particle (56 Float64, 4 32-bit integers, the cell type);
/// an ASCII frame of a deformed 3D state measured 1045 bytes a particle; rounded up.
pub const VTK_BYTES_PER_PARTICLE: f64 = 1100.0;

/// Largest estimated volume of the VTK frames of one run (bytes, 100 GB). A fixed cap: the
/// output folder is chosen by the caller after validation, so its free space is not known
/// here.
pub const MAX_OUTPUT_BYTES: f64 = 1e11;

/// Memory assumed available when `/proc/meminfo` cannot be read (bytes, 8 GiB).
pub const FALLBACK_MEMORY_BYTES: f64 = 8.0 * 1024.0 * 1024.0 * 1024.0;

/// Expected number of neighbours of an interior particle, itself included: the lattice
/// points in the support ball of radius `2 h = 2 h_over_dx dx`, i.e. the ball's measure over
/// the volume per lattice point (`volume_per_point`, `dx^D` on the square lattice).
pub fn expected_neighbours(dim: usize, h_over_dx: f64, volume_per_point_over_dx_d: f64) -> f64 {
    let r = 2.0 * h_over_dx;
    let ball = match dim {
        1 => 2.0 * r,
        2 => std::f64::consts::PI * r * r,
        _ => 4.0 / 3.0 * std::f64::consts::PI * r.powi(3),
    };
    ball / volume_per_point_over_dx_d
}

/// Estimated bytes a run holds per particle (`cases/README.md`, "Limits"): with `D` the
/// dimension, `n` the expected neighbours ([`expected_neighbours`]) and `s` the neighbour
/// skin,
///
/// * particle arrays `P = 8 (2D + D^2 + 2) + 12` (x, v, G, m, rho; body, material, id), held
///   three times (the initial state kept by the caller, the solver's state, the last good
///   state);
/// * state fields `F = 8 + 72 + 16 + 8 (D + 1)` (u, deviatoric stress, plastic state,
///   prescribed velocity), twice (state and last good state);
/// * solver work arrays `W = 8 (10 D^2 + 4 D + 16)` (stress, three velocity gradients,
///   kernels, metrics, Verlet reference data as matrices; forces, half-step velocities,
///   displacements as vectors; volumes, pressures, radii, offsets as scalars);
/// * per neighbour pair `8 D + 28 + 4 (1 + s)^D` (gather index, transpose index and owner,
///   `V w`, `V g`, the assembly buffer, and the Verlet candidates of the enlarged support).
///
/// The sum `3 P + 2 F + W + n (8 D + 28 + 4 (1 + s)^D)`.
pub fn bytes_per_particle(dim: usize, neighbours: f64, skin: f64) -> f64 {
    let d = dim as f64;
    let p = 8.0 * (2.0 * d + d * d + 2.0) + 12.0;
    let f = 8.0 + 72.0 + 16.0 + 8.0 * (d + 1.0);
    let w = 8.0 * (10.0 * d * d + 4.0 * d + 16.0);
    let pair = 8.0 * d + 28.0 + 4.0 * (1.0 + skin).powi(dim as i32);
    3.0 * p + 2.0 * f + w + neighbours * pair
}

/// `MemAvailable` of a `/proc/meminfo` text, in bytes.
fn mem_available(meminfo: &str) -> Option<f64> {
    let line = meminfo.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let mut it = line["MemAvailable:".len()..].split_whitespace();
    let value: f64 = it.next()?.parse().ok()?;
    match it.next() {
        Some("kB") => Some(value * 1024.0),
        None => Some(value),
        Some(_) => None,
    }
}

/// The memory available to a run (bytes) and where the number comes from: `MemAvailable` of
/// `/proc/meminfo`, or [`FALLBACK_MEMORY_BYTES`] where that cannot be read.
pub fn available_memory() -> (f64, &'static str) {
    match std::fs::read_to_string("/proc/meminfo")
        .ok()
        .as_deref()
        .and_then(mem_available)
    {
        Some(b) => (b, "MemAvailable in /proc/meminfo"),
        None => (
            FALLBACK_MEMORY_BYTES,
            "the fixed cap used where /proc/meminfo is unreadable",
        ),
    }
}

/// Bytes for messages: `1.3e11 bytes (134 GB)`.
fn bytes(b: f64) -> String {
    let (v, unit) = if b >= 1e9 {
        (b / 1e9, "GB")
    } else if b >= 1e6 {
        (b / 1e6, "MB")
    } else {
        (b / 1e3, "kB")
    };
    format!("{b:.2e} bytes ({v:.1} {unit})")
}

impl Scene {
    /// Estimated particle count of each body, without filling it: the lattice points of its
    /// bounding box, or the sum of its shapes' measures over the volume per lattice point if
    /// that is smaller (a union holds at most the sum). Assumes `check_fields`.
    pub fn estimated_particles(&self) -> Vec<f64> {
        let dim = self.dimension;
        let dx = self.discretisation.dx;
        let lattice = self.discretisation.lattice;
        let vol = self.volume_per_particle();
        self.bodies
            .iter()
            .map(|b| {
                let Some((lo, hi)) = geometry::union_bounding_box(&b.shapes, dim) else {
                    return 0.0;
                };
                let cover = lattice.points_to_cover(dim, dx, &lo, &hi);
                let measure: f64 = b.shapes.iter().map(|s| s.measure(dim)).sum::<f64>() / vol;
                cover.min(measure)
            })
            .collect()
    }

    /// The estimated memory of a run of this scene: (bytes per particle, total bytes for the
    /// estimated particle count).
    pub fn estimated_memory(&self) -> (f64, f64) {
        let d = &self.discretisation;
        let per_point = d.lattice.volume_per_point(self.dimension, 1.0);
        let n = expected_neighbours(self.dimension, d.h_over_dx, per_point);
        let per = bytes_per_particle(self.dimension, n, d.neighbour_skin);
        let count: f64 = self.estimated_particles().iter().sum();
        (per, per * count)
    }

    /// The limits checked before the bodies are filled: memory (against
    /// [`available_memory`]) and the volume of the VTK frames. Assumes `check_fields`.
    pub(super) fn check_limits(&self) -> Result<(), SceneError> {
        self.check_limits_with(available_memory())
    }

    fn check_limits_with(&self, (available, source): (f64, &str)) -> Result<(), SceneError> {
        let count: f64 = self.estimated_particles().iter().sum();
        let (per, total) = self.estimated_memory();
        // A NaN estimate is refused too.
        if total.is_nan() || total > available {
            return Err(self.err(
                "discretisation.dx",
                format!(
                    "at dx = {} the bodies would hold about {count:.3e} particles, needing an \
                     estimated {} ({per:.0} bytes per particle, cases/README.md \"Limits\"), \
                     more than the {} available ({source})",
                    num(self.discretisation.dx),
                    bytes(total),
                    bytes(available)
                ),
            ));
        }
        if self.output.vtk {
            // One frame at t = 0 and one per output time.
            let frames = (self.output_schedule().len() + 1) as f64;
            let frame = count * VTK_BYTES_PER_PARTICLE;
            if (frames * frame).is_nan() || frames * frame > MAX_OUTPUT_BYTES {
                return Err(self.err(
                    "output.vtk",
                    format!(
                        "{frames} VTK frames of about {} each ({count:.3e} particles x \
                         {VTK_BYTES_PER_PARTICLE} bytes) would write {}, more than the cap of {}",
                        bytes(frame),
                        bytes(frames * frame),
                        bytes(MAX_OUTPUT_BYTES)
                    ),
                ));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_scenes::*;
    use super::*;
    use std::time::Instant;

    #[test]
    fn meminfo_is_read_in_bytes() {
        let text = "MemTotal:       24683536 kB\nMemFree: 355884 kB\nMemAvailable:   23373040 kB\n";
        assert_eq!(mem_available(text), Some(23373040.0 * 1024.0));
        assert_eq!(mem_available("MemTotal: 1 kB\n"), None);
        assert_eq!(mem_available("MemAvailable: lots kB\n"), None);
        let (b, _) = available_memory();
        assert!(b > 0.0 && b.is_finite());
    }

    /// The formula of `cases/README.md` for the 2D square lattice at `h_over_dx = 1.3`, skin
    /// 0.15: 21.2 neighbours, 3 x 92 + 2 x 120 + 8 x 64 + 21.2 x (44 + 4 x 1.3225) bytes.
    #[test]
    fn bytes_per_particle_follows_the_documented_formula() {
        let n = expected_neighbours(2, 1.3, 1.0);
        assert!((n - std::f64::consts::PI * 2.6 * 2.6).abs() < 1e-12);
        let b = bytes_per_particle(2, n, 0.15);
        let expect = 3.0 * 92.0 + 2.0 * 120.0 + 8.0 * 64.0 + n * (44.0 + 4.0 * 1.15f64.powi(2));
        assert!((b - expect).abs() < 1e-9, "{b} vs {expect}");
        // 3D holds more per particle than 2D (more neighbours, larger tensors).
        assert!(bytes_per_particle(3, expected_neighbours(3, 1.3, 1.0), 0.15) > 2.0 * b);
    }

    /// A 40 um square block at dx = 5e-9: 8000 x 8000 = 6.4e7 particles, under the lattice
    /// cap of 1e8, about 2.1 kB each, 1.3e11 bytes. Refused at validation with both numbers,
    /// before any particle is allocated (so the test is fast and small).
    #[test]
    fn memory_estimate_refuses_a_huge_lattice_before_filling() {
        let text = |dx: &str| {
            format!(
                r#"
[scene]
name = "huge"
dimension = 2
[discretisation]
dx = {dx}
lattice = "square"
h_over_dx = 1.3
smoothing = "tensor"
correction = "fpm"
[time]
end = 1e-8
[[materials]]
name = "steel"
preset = "paper-steel"
[[bodies]]
name = "block"
material = "steel"
shapes = [ {{ type = "box", min = [0.0, 0.0], max = [40e-6, 40e-6] }} ]
"#
            )
        };
        let t = Instant::now();
        let e = parse(&text("5e-9")).unwrap_err();
        assert!(t.elapsed().as_secs_f64() < 1.0, "took {:?}", t.elapsed());
        assert_eq!(e.field, "discretisation.dx", "{e}");
        assert!(e.reason.contains("6.400e7 particles"), "{e}");
        assert!(e.reason.contains("available"), "{e}");
        // The same refusal with a stated amount of memory, so that the numbers are checked
        // whatever this machine has.
        let mut s = parse(&text("5e-6")).unwrap();
        s.discretisation.dx = 5e-9;
        let (per, total) = s.estimated_memory();
        assert!((2000.0..2300.0).contains(&per), "{per}");
        let count: f64 = s.estimated_particles().iter().sum();
        assert!((count - 6.4e7).abs() < 1.0, "{count}");
        assert!((total - per * count).abs() < 1e-6 * total);
        let e = s.check_limits_with((total * 0.99, "test")).unwrap_err();
        assert!(e.reason.contains(&format!("{total:.2e} bytes")), "{e}");
        assert!(e.reason.contains(&format!("{:.2e} bytes", total * 0.99)), "{e}");
        s.check_limits_with((total * 1.01, "test")).unwrap();
    }

    /// With VTK on, frames x frame size is capped; the error names both.
    #[test]
    fn vtk_volume_is_capped() {
        let mut s = parse(BASE).unwrap();
        s.output.vtk = true;
        s.check_limits().unwrap();
        // 112 particles at dx = 1, 1.12e6 at dx = 0.01: frames of 1.23e9 bytes; 10 000
        // outputs and the frame at t = 0 make 1.2e13 bytes.
        s.discretisation.dx = 0.01;
        s.time.output_every = Some(1e-4);
        let e = s.check_limits_with((1e15, "test")).unwrap_err();
        assert_eq!(e.field, "output.vtk", "{e}");
        assert!(e.reason.contains("10001 VTK frames"), "{e}");
        assert!(e.reason.contains("1.23e9 bytes"), "{e}");
        s.output.vtk = false;
        s.check_limits_with((1e15, "test")).unwrap();
    }

    /// `output_every = 1.1e-14` up to 1e-8 s: 909 090 output times. Refused at validation
    /// (the run used to stop on each of them, a hang in practice).
    #[test]
    fn output_count_is_capped() {
        let t = Instant::now();
        let text =
            edit("end = 1.0", "end = 1e-8\noutput_every = 1.1e-14").replace("output_times = [0.5]", "");
        let e = parse(&text).unwrap_err();
        assert!(t.elapsed().as_secs_f64() < 1.0);
        assert_eq!(e.field, "time.output_every", "{e}");
        assert!(e.reason.contains("909090"), "{e}");
        assert!(e.reason.contains("100000"), "{e}");
    }
}
