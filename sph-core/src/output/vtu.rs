//! The `.vtu` writer: the arrays of a frame (the table in [`super`]) as closures over the
//! written particles, laid out once for the header (with the appended offsets) and streamed.

use std::io::{self, Write};

use nalgebra::Matrix3;

use super::{pad3, FrameOptions, VtkFormat};
use crate::linalg;
use crate::material::von_mises_stress;
use crate::smoothing;
use crate::solver::Solver;

/// VTK data types written.
#[derive(Clone, Copy)]
enum Ty {
    F64,
    I32,
    I64,
    U32,
    U8,
}

impl Ty {
    fn name(self) -> &'static str {
        match self {
            Ty::F64 => "Float64",
            Ty::I32 => "Int32",
            Ty::I64 => "Int64",
            Ty::U32 => "UInt32",
            Ty::U8 => "UInt8",
        }
    }

    fn size(self) -> usize {
        match self {
            Ty::F64 | Ty::I64 => 8,
            Ty::I32 | Ty::U32 => 4,
            Ty::U8 => 1,
        }
    }
}

/// Writes tuple `j` of a float array into the buffer.
type FloatTuple<'a> = Box<dyn Fn(usize, &mut [f64]) + 'a>;

/// Tuple `j` of an array: floats into the buffer, or one integer.
enum Get<'a> {
    Float(FloatTuple<'a>),
    Int(Box<dyn Fn(usize) -> i64 + 'a>),
}

struct Array<'a> {
    name: &'static str,
    ty: Ty,
    comps: usize,
    tuples: usize,
    get: Get<'a>,
}

impl Array<'_> {
    fn bytes(&self) -> usize {
        self.tuples * self.comps * self.ty.size()
    }
}

fn float<'a>(
    name: &'static str,
    comps: usize,
    tuples: usize,
    f: impl Fn(usize, &mut [f64]) + 'a,
) -> Array<'a> {
    Array {
        name,
        ty: Ty::F64,
        comps,
        tuples,
        get: Get::Float(Box::new(f)),
    }
}

fn int<'a>(name: &'static str, ty: Ty, tuples: usize, f: impl Fn(usize) -> i64 + 'a) -> Array<'a> {
    Array {
        name,
        ty,
        comps: 1,
        tuples,
        get: Get::Int(Box::new(f)),
    }
}

fn put9(m: &Matrix3<f64>, o: &mut [f64]) {
    for r in 0..3 {
        for c in 0..3 {
            o[3 * r + c] = m[(r, c)];
        }
    }
}

/// The sections of a frame: field data, points, cells, point data.
struct Frame<'a> {
    field: Vec<Array<'a>>,
    points: Array<'a>,
    cells: Vec<Array<'a>>,
    point: Vec<Array<'a>>,
}

fn frame<'a, const D: usize>(solver: &'a Solver<D>, opts: &FrameOptions<'a>, sel: &'a [usize]) -> Frame<'a> {
    let st = &solver.state;
    let p = &st.particles;
    let n = sel.len();
    let t = st.t;
    let step = st.step;
    let field = vec![
        float("TimeValue", 1, 1, move |_, o| o[0] = t),
        int("CycleIndex", Ty::I64, 1, move |_| step as i64),
    ];
    let points = float("Points", 3, n, move |j, o| {
        o.copy_from_slice(&pad3(p.x[sel[j]].as_slice()))
    });
    // Vertex cells; 32-bit ids while they fit.
    let id_ty = if n < i32::MAX as usize { Ty::I32 } else { Ty::I64 };
    let cells = vec![
        int("connectivity", id_ty, n, |j| j as i64),
        int("offsets", id_ty, n, |j| j as i64 + 1),
        int("types", Ty::U8, n, |_| 1),
    ];
    let pressure = solver.pressure();
    let q = solver.viscous_pressure();
    let dev = st.deviatoric_stress();
    let plastic = st.plastic_state();
    let init = opts.initial;
    let pr = move |i: usize| pressure.get(i).copied().unwrap_or(f64::NAN);
    let qv = move |i: usize| q.map_or(0.0, |q| q[i]);
    let s3 = move |i: usize| dev.map_or_else(Matrix3::zeros, |s| s[i]);
    let mut point = vec![
        int("id", Ty::U32, n, |j| p.id[sel[j]] as i64),
        int("body", Ty::U32, n, |j| p.body[sel[j]] as i64),
        int("material", Ty::U32, n, |j| p.material[sel[j]] as i64),
        float("density", 1, n, |j, o| o[0] = p.rho[sel[j]]),
        float("mass", 1, n, |j, o| o[0] = p.m[sel[j]]),
        float("internal_energy", 1, n, |j, o| o[0] = st.u[sel[j]]),
        float("pressure", 1, n, move |j, o| o[0] = pr(sel[j])),
        float("viscous_pressure", 1, n, move |j, o| o[0] = qv(sel[j])),
        float("stress", 9, n, move |j, o| {
            let i = sel[j];
            put9(&(s3(i) - Matrix3::identity() * (pr(i) + qv(i))), o)
        }),
        float("deviatoric_stress", 9, n, move |j, o| put9(&s3(sel[j]), o)),
        float("von_mises", 1, n, move |j, o| {
            o[0] = von_mises_stress(&s3(sel[j]))
        }),
        float("eps_p", 1, n, move |j, o| {
            o[0] = plastic.map_or(0.0, |q| q[sel[j]].eps_p)
        }),
    ];
    if let Some(pl) = plastic {
        point.push(float("temperature", 1, n, move |j, o| {
            o[0] = pl[sel[j]].temperature
        }));
    }
    point.extend([
        float("smoothing_tensor", 9, n, |j, o| {
            put9(&linalg::embed3(&p.g[sel[j]]), o)
        }),
        float("smoothing_lengths", 3, n, |j, o| {
            o.copy_from_slice(&smoothing::principal_lengths(&p.g[sel[j]]))
        }),
        float("h_min", 1, n, |j, o| o[0] = smoothing::h_min(&p.g[sel[j]])),
        float("aspect_ratio", 1, n, |j, o| {
            o[0] = smoothing::aspect_ratio(&p.g[sel[j]])
        }),
        int("neighbours", Ty::I32, n, |j| {
            solver.neighbours().count(sel[j]) as i64
        }),
        float("rcond", 1, n, |j, o| {
            o[0] = solver.operator().rcond.get(sel[j]).copied().unwrap_or(f64::NAN)
        }),
        float("velocity", 3, n, |j, o| {
            o.copy_from_slice(&pad3(p.v[sel[j]].as_slice()))
        }),
        float("force", 3, n, |j, o| {
            let f = solver
                .forces()
                .get(sel[j])
                .map_or([f64::NAN; 3], |f| pad3(f.as_slice()));
            o.copy_from_slice(&f)
        }),
        float("displacement", 3, n, move |j, o| {
            let i = sel[j];
            let x = pad3(p.x[i].as_slice());
            let x0 = init.and_then(|x0| x0.get(p.id[i])).unwrap_or([f64::NAN; 3]);
            for k in 0..3 {
                o[k] = x[k] - x0[k];
            }
        }),
    ]);
    Frame {
        field,
        points,
        cells,
        point,
    }
}

/// Write `solver`'s state as a `.vtu` document.
pub(super) fn write<const D: usize, W: Write>(
    solver: &Solver<D>,
    opts: &FrameOptions<'_>,
    w: &mut W,
) -> io::Result<()> {
    let ids = &solver.state.particles.id;
    let k = opts.every_particle.get();
    let sel: Vec<usize> = (0..ids.len())
        .filter(|&i| (ids[i] as usize).is_multiple_of(k))
        .collect();
    let f = frame(solver, opts, &sel);
    let binary = opts.format == VtkFormat::Binary;
    let n = sel.len();
    // Offset of the next appended array, in the order they are declared.
    let mut offset = 0usize;
    let mut decl = |w: &mut W, a: &Array<'_>, tuples_attr: bool| -> io::Result<()> {
        write!(
            w,
            "<DataArray type=\"{}\" Name=\"{}\" NumberOfComponents=\"{}\"",
            a.ty.name(),
            a.name,
            a.comps
        )?;
        if tuples_attr {
            write!(w, " NumberOfTuples=\"{}\"", a.tuples)?;
        }
        if binary {
            writeln!(w, " format=\"appended\" offset=\"{offset}\"/>")?;
            offset += 8 + a.bytes();
            Ok(())
        } else {
            writeln!(w, " format=\"ascii\">")?;
            ascii(w, a)?;
            writeln!(w, "</DataArray>")
        }
    };
    let header_type = if binary { " header_type=\"UInt64\"" } else { "" };
    write!(
        w,
        "<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\"{header_type}>\n<UnstructuredGrid>\n<FieldData>\n"
    )?;
    for a in &f.field {
        decl(w, a, true)?;
    }
    write!(
        w,
        "</FieldData>\n<Piece NumberOfPoints=\"{n}\" NumberOfCells=\"{n}\">\n<Points>\n"
    )?;
    decl(w, &f.points, false)?;
    w.write_all(b"</Points>\n<Cells>\n")?;
    for a in &f.cells {
        decl(w, a, false)?;
    }
    w.write_all(b"</Cells>\n<PointData>\n")?;
    for a in &f.point {
        decl(w, a, false)?;
    }
    w.write_all(b"</PointData>\n</Piece>\n</UnstructuredGrid>\n")?;
    if binary {
        w.write_all(b"<AppendedData encoding=\"raw\">\n_")?;
        let all = f.field.iter().chain([&f.points]).chain(&f.cells).chain(&f.point);
        for a in all {
            raw(w, a)?;
        }
        w.write_all(b"\n</AppendedData>\n")?;
    }
    w.write_all(b"</VTKFile>\n")
}

/// The values of `a` as text, one tuple a line; floats in Rust's shortest round-trip form.
fn ascii<W: Write>(w: &mut W, a: &Array<'_>) -> io::Result<()> {
    use std::fmt::Write as _;
    let mut s = String::with_capacity(1 << 16);
    let mut buf = [0.0; 9];
    for j in 0..a.tuples {
        match &a.get {
            Get::Float(g) => {
                g(j, &mut buf[..a.comps]);
                for (c, v) in buf[..a.comps].iter().enumerate() {
                    let sep = if c > 0 { " " } else { "" };
                    let _ = write!(s, "{sep}{v:e}");
                }
            }
            Get::Int(g) => {
                let _ = write!(s, "{}", g(j));
            }
        }
        s.push('\n');
        if s.len() >= (1 << 16) - 256 {
            w.write_all(s.as_bytes())?;
            s.clear();
        }
    }
    w.write_all(s.as_bytes())
}

/// `a` as a UInt64 byte count followed by its little-endian values.
fn raw<W: Write>(w: &mut W, a: &Array<'_>) -> io::Result<()> {
    w.write_all(&(a.bytes() as u64).to_le_bytes())?;
    let mut chunk: Vec<u8> = Vec::with_capacity(1 << 16);
    let mut buf = [0.0; 9];
    for j in 0..a.tuples {
        match &a.get {
            Get::Float(g) => {
                g(j, &mut buf[..a.comps]);
                for v in &buf[..a.comps] {
                    chunk.extend_from_slice(&v.to_le_bytes());
                }
            }
            Get::Int(g) => {
                let v = g(j);
                match a.ty {
                    Ty::I32 => chunk.extend_from_slice(&(v as i32).to_le_bytes()),
                    Ty::U32 => chunk.extend_from_slice(&(v as u32).to_le_bytes()),
                    Ty::U8 => chunk.push(v as u8),
                    Ty::I64 | Ty::F64 => chunk.extend_from_slice(&v.to_le_bytes()),
                }
            }
        }
        if chunk.len() >= (1 << 16) - 72 {
            w.write_all(&chunk)?;
            chunk.clear();
        }
    }
    w.write_all(&chunk)
}
