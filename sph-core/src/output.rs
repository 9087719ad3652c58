//! Particle output for ParaView: VTK unstructured-grid files (`.vtu`, ASCII, one vertex cell
//! per particle, every field as point data) and a `.pvd` time-series index. Off by default;
//! a scene asks for it with `[output] vtk = true`. Dumps go to the scene's output directory
//! (git-ignored `runs/` by default), never into `reports/`.

use std::fmt::Write as _;
use std::io;
use std::path::Path;

use crate::linalg::Vect;
use crate::material::von_mises_stress;
use crate::smoothing;
use crate::solver::Solver;

/// Render the current state of `solver` as a `.vtu` document.
pub fn vtu_string<const D: usize>(solver: &Solver<D>) -> String {
    let st = &solver.state;
    let p = &st.particles;
    let n = p.len();
    let mut s = String::with_capacity(n * 200 + 1024);
    let pad = |v: &Vect<D>| -> [f64; 3] {
        let mut o = [0.0; 3];
        for k in 0..D {
            o[k] = v[k];
        }
        o
    };
    s.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"0.1\" byte_order=\"LittleEndian\">\n<UnstructuredGrid>\n");
    let _ = writeln!(s, "<Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">");
    s.push_str("<Points><DataArray type=\"Float64\" NumberOfComponents=\"3\" format=\"ascii\">\n");
    for x in &p.x {
        let q = pad(x);
        let _ = writeln!(s, "{:e} {:e} {:e}", q[0], q[1], q[2]);
    }
    s.push_str(
        "</DataArray></Points>\n<Cells>\n<DataArray type=\"Int64\" Name=\"connectivity\" format=\"ascii\">\n",
    );
    for i in 0..n {
        let _ = write!(s, "{i} ");
    }
    s.push_str("\n</DataArray>\n<DataArray type=\"Int64\" Name=\"offsets\" format=\"ascii\">\n");
    for i in 0..n {
        let _ = write!(s, "{} ", i + 1);
    }
    s.push_str("\n</DataArray>\n<DataArray type=\"UInt8\" Name=\"types\" format=\"ascii\">\n");
    for _ in 0..n {
        s.push_str("1 ");
    }
    s.push_str("\n</DataArray>\n</Cells>\n<PointData>\n");
    let scalar = |s: &mut String, name: &str, vals: &mut dyn Iterator<Item = f64>| {
        let _ = writeln!(s, "<DataArray type=\"Float64\" Name=\"{name}\" format=\"ascii\">");
        for v in vals {
            let _ = write!(s, "{:e} ", if v.is_finite() { v } else { 0.0 });
        }
        s.push_str("\n</DataArray>\n");
    };
    scalar(&mut s, "id", &mut p.id.iter().map(|&v| v as f64));
    scalar(&mut s, "body", &mut p.body.iter().map(|&v| v as f64));
    scalar(&mut s, "material", &mut p.material.iter().map(|&v| v as f64));
    scalar(&mut s, "density", &mut p.rho.iter().cloned());
    scalar(&mut s, "mass", &mut p.m.iter().cloned());
    scalar(&mut s, "internal_energy", &mut st.u.iter().cloned());
    scalar(&mut s, "pressure", &mut solver.pressure().iter().cloned());
    let q = solver.viscous_pressure();
    scalar(
        &mut s,
        "viscous_pressure",
        &mut (0..n).map(|i| q.map_or(0.0, |q| q[i])),
    );
    scalar(
        &mut s,
        "von_mises",
        &mut (0..n).map(|i| st.deviatoric_stress().map_or(0.0, |s| von_mises_stress(&s[i]))),
    );
    scalar(
        &mut s,
        "eps_p",
        &mut (0..n).map(|i| st.plastic_state().map_or(0.0, |q| q[i].eps_p)),
    );
    scalar(
        &mut s,
        "temperature",
        &mut (0..n).map(|i| st.plastic_state().map_or(0.0, |q| q[i].temperature)),
    );
    scalar(&mut s, "h_min", &mut p.g.iter().map(smoothing::h_min));
    scalar(
        &mut s,
        "aspect_ratio",
        &mut p.g.iter().map(smoothing::aspect_ratio),
    );
    scalar(
        &mut s,
        "neighbours",
        &mut (0..n).map(|i| solver.neighbours().count(i) as f64),
    );
    scalar(&mut s, "rcond", &mut solver.operator().rcond.iter().cloned());
    for (name, field) in [("velocity", &p.v[..]), ("force", solver.forces())] {
        let _ = writeln!(
            s,
            "<DataArray type=\"Float64\" Name=\"{name}\" NumberOfComponents=\"3\" format=\"ascii\">"
        );
        for v in field.iter() {
            let q = pad(v);
            let _ = writeln!(s, "{:e} {:e} {:e}", q[0], q[1], q[2]);
        }
        s.push_str("</DataArray>\n");
    }
    s.push_str("</PointData>\n</Piece>\n</UnstructuredGrid>\n</VTKFile>\n");
    s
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
