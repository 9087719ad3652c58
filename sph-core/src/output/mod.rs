//! Particle output for ParaView: VTK unstructured-grid files (`.vtu`, one vertex cell per
//! particle, every field as point data, the time and step as field data) and a `.pvd`
//! time-series index. Off by default; a scene asks for it with `[output] vtk = true`, and
//! chooses the encoding with `vtk_format` (binary by default, see [`VtkFormat`]) and a sparse
//! output with `vtk_every_particle`. Dumps go to the scene's output directory (git-ignored
//! `runs/` by default), never into `reports/`.
//!
//! The arrays of a frame (all Float64 unless said; tensors as 9 components, row-major):
//!
//! | name | components | what |
//! | --- | --- | --- |
//! | `TimeValue`, `CycleIndex` (field data) | 1 | time (s), step (Int64) |
//! | points | 3 | position, m (zero beyond the dimension) |
//! | `id`, `body`, `material` | 1 | UInt32, as stored |
//! | `density`, `mass`, `internal_energy` | 1 | kg/m^3, kg, J/kg |
//! | `pressure`, `viscous_pressure` | 1 | EOS pressure `p`, viscous pressure `q` (0 without viscosity), Pa |
//! | `stress` | 9 | Cauchy stress `-(p + q) I + s`, Pa |
//! | `deviatoric_stress` | 9 | `s` (zero without strength), Pa |
//! | `von_mises`, `eps_p` | 1 | von Mises stress (Pa), equivalent plastic strain |
//! | `temperature` | 1 | K; only when some material is plastic (the plastic state holds it) |
//! | `smoothing_tensor` | 9 | `G` (1/m) |
//! | `smoothing_lengths` | 3 | principal lengths of `G^-T`, ascending, m |
//! | `h_min`, `aspect_ratio` | 1 | shortest principal length (m), `sigma_max(G)/sigma_min(G)` |
//! | `neighbours` | 1 | Int32, gather-list size (self included) |
//! | `rcond` | 1 | reciprocal condition number of the correction |
//! | `velocity`, `force`, `displacement` | 3 | m/s, N, m (position minus initial position) |
//!
//! In 2D and 1D the tensors are the 3x3 the solver tracks: the deviatoric stress has its
//! out-of-plane components (plane strain: `s_zz = -(s_xx + s_yy)`), so `stress_zz = -(p + q)
//! + s_zz`; `G` has no out-of-plane part (zeros), and the missing principal lengths are 0.
//! Non-finite values are written as they are (binary: the exact bits; ASCII: `NaN`, `inf`).

#[cfg(test)]
mod tests;
mod vtu;

use std::collections::HashMap;
use std::fmt::Write as _;
use std::io;
use std::num::NonZeroUsize;
use std::path::Path;

use serde::Deserialize;

use crate::solver::{Solver, State};

/// Encoding of the `.vtu` arrays (`[output] vtk_format`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum VtkFormat {
    /// `"binary"` (default): one `<AppendedData encoding="raw">` block, little-endian, each
    /// array preceded by its size in bytes as a UInt64 (`header_type="UInt64"`). Raw rather
    /// than base64: a third smaller, and written without an encoding pass.
    #[default]
    Binary,
    /// `"ascii"`: every value as text, inline, in the shortest form that reads back exactly:
    /// readable, and larger once the fields are non-trivial (the 3D 800 m/s impact, 10 steps
    /// in: 1045 bytes a particle against 449 in binary; at t = 0, when most values are 0,
    /// 396).
    Ascii,
}

impl VtkFormat {
    /// The name used in scene files.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Binary => "binary",
            Self::Ascii => "ascii",
        }
    }
}

/// The initial position of every particle, by id: the reference of the `displacement` array.
/// The solver keeps no initial positions, and its re-sorts permute the storage, so the writer
/// looks particles up by id.
#[derive(Clone, Debug, Default)]
pub struct InitialPositions {
    x: HashMap<u32, [f64; 3]>,
}

impl InitialPositions {
    /// The positions of `state`'s particles (zero beyond the dimension).
    pub fn of<const D: usize>(state: &State<D>) -> Self {
        let p = &state.particles;
        let x =
            p.id.iter()
                .zip(&p.x)
                .map(|(&id, x)| (id, pad3(x.as_slice())))
                .collect();
        Self { x }
    }

    /// The initial position of particle `id` (`None` if it was not in the initial state).
    pub fn get(&self, id: u32) -> Option<[f64; 3]> {
        self.x.get(&id).copied()
    }
}

/// How a frame is written.
#[derive(Clone, Copy, Debug)]
pub struct FrameOptions<'a> {
    /// Encoding.
    pub format: VtkFormat,
    /// Write the particles whose id is a multiple of this (1 = all): the subset is the same in
    /// every frame, whatever order the re-sorts leave the particles in.
    pub every_particle: NonZeroUsize,
    /// The reference of `displacement`; without it (or for a particle it lacks) the
    /// displacement is NaN.
    pub initial: Option<&'a InitialPositions>,
}

impl Default for FrameOptions<'_> {
    fn default() -> Self {
        Self {
            format: VtkFormat::Binary,
            every_particle: NonZeroUsize::MIN,
            initial: None,
        }
    }
}

/// Write the current state of `solver` as a `.vtu` document to `w`. Streams: nothing larger
/// than a few kilobytes is held besides the state.
pub fn write_vtu<const D: usize, W: io::Write>(
    solver: &Solver<D>,
    opts: &FrameOptions<'_>,
    w: &mut W,
) -> io::Result<()> {
    vtu::write(solver, opts, w)
}

/// The current state of `solver` as a `.vtu` document.
pub fn vtu_bytes<const D: usize>(solver: &Solver<D>, opts: &FrameOptions<'_>) -> Vec<u8> {
    let mut out = Vec::new();
    // Writing into a Vec cannot fail.
    let _ = vtu::write(solver, opts, &mut out);
    out
}

/// Write the current state of `solver` to the file `path` (buffered).
pub fn write_vtu_file<const D: usize>(
    path: &Path,
    solver: &Solver<D>,
    opts: &FrameOptions<'_>,
) -> io::Result<()> {
    let mut w = io::BufWriter::with_capacity(1 << 20, std::fs::File::create(path)?);
    vtu::write(solver, opts, &mut w)?;
    io::Write::flush(&mut w)
}

/// Write the `.pvd` index of a series of `(time, file name)` dumps.
pub fn write_pvd(path: &Path, entries: &[(f64, String)]) -> io::Result<()> {
    let mut s = String::from(
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"0.1\">\n<Collection>\n",
    );
    for (t, f) in entries {
        let _ = writeln!(s, "<DataSet timestep=\"{t:e}\" part=\"0\" file=\"{f}\"/>");
    }
    s.push_str("</Collection>\n</VTKFile>\n");
    std::fs::write(path, s)
}

/// The first three entries of `v`, zero-padded.
fn pad3(v: &[f64]) -> [f64; 3] {
    let mut o = [0.0; 3];
    for (o, v) in o.iter_mut().zip(v) {
        *o = *v;
    }
    o
}
