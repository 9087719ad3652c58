//! Frames read back by a minimal VTK reader (attributes found by string search in the XML
//! header, the appended raw block decoded through its UInt64 size headers) and checked
//! against the solver's state.

use std::collections::HashMap;
use std::num::NonZeroUsize;

use nalgebra::Matrix3;

use super::*;
use crate::linalg;
use crate::run::{build_solver, solver_config};
use crate::scene::Scene;
use crate::smoothing;

/// A small plane-strain impact: plastic steel bar on a steel plate, with viscosity (so every
/// optional array is present), 2 bodies.
const SCENE: &str = r#"
[scene]
name = "vtu-test"
dimension = 2

[discretisation]
dx = 1e-3
lattice = "square"
h_over_dx = 1.3
smoothing = "tensor"
correction = "fpm"

[time]
end = 1e-6

[viscosity]
linear = 0.5
quadratic = 1.0

[[materials]]
name = "steel"
preset = "paper-steel"

[[bodies]]
name = "bar"
material = "steel"
velocity = [0.0, -500.0]
shapes = [ { type = "box", min = [-3e-3, 0.0], max = [3e-3, 8e-3] } ]

[[bodies]]
name = "plate"
material = "steel"
shapes = [ { type = "box", min = [-8e-3, -4e-3], max = [8e-3, 0.0] } ]
"#;

/// One array as read back: its section, VTK type, components, tuples and values (integers
/// converted exactly to f64).
#[derive(Debug)]
struct Read {
    section: &'static str,
    ty: String,
    comps: usize,
    values: Vec<f64>,
}

fn attr(tag: &str, name: &str) -> Option<String> {
    let key = format!(" {name}=\"");
    let a = tag.find(&key)? + key.len();
    let b = a + tag[a..].find('"')?;
    Some(tag[a..b].to_string())
}

/// Parse a `.vtu` written by [`write_vtu`] (appended raw or ASCII); panics with a message on
/// anything malformed.
fn read_vtu(bytes: &[u8]) -> (String, HashMap<String, Read>) {
    let header_end = bytes
        .windows(13)
        .position(|w| w == b"<AppendedData")
        .unwrap_or(bytes.len());
    let head = std::str::from_utf8(&bytes[..header_end]).expect("the XML part is UTF-8");
    let appended = (header_end < bytes.len()).then(|| {
        let open = b"<AppendedData encoding=\"raw\">\n_";
        assert_eq!(&bytes[header_end..header_end + open.len()], open);
        header_end + open.len()
    });
    let mut out = HashMap::new();
    let mut pos = 0;
    while let Some(k) = head[pos..].find("<DataArray ") {
        let start = pos + k;
        let end = start + head[start..].find('>').expect("tag closed");
        let tag = &head[start..=end];
        let before = &head[..start];
        let section = [
            ("<FieldData>", "field"),
            ("<Points>", "points"),
            ("<Cells>", "cells"),
            ("<PointData>", "point"),
        ]
        .iter()
        .filter_map(|(s, n)| before.rfind(s).map(|p| (p, *n)))
        .max()
        .expect("a section")
        .1;
        let name = attr(tag, "Name").unwrap_or_else(|| "Points".into());
        let ty = attr(tag, "type").expect("type");
        let comps: usize = attr(tag, "NumberOfComponents")
            .expect("components")
            .parse()
            .unwrap();
        let size = match ty.as_str() {
            "Float64" | "Int64" => 8,
            "Int32" | "UInt32" => 4,
            "UInt8" => 1,
            t => panic!("unexpected type {t}"),
        };
        let values: Vec<f64> = match attr(tag, "format").as_deref() {
            Some("appended") => {
                let base = appended.expect("an appended block");
                let off: usize = attr(tag, "offset").expect("offset").parse().unwrap();
                let at = base + off;
                let len = u64::from_le_bytes(bytes[at..at + 8].try_into().unwrap()) as usize;
                assert_eq!(len % (size * comps), 0, "{name}: size header {len}");
                bytes[at + 8..at + 8 + len]
                    .chunks_exact(size)
                    .map(|c| match ty.as_str() {
                        "Float64" => f64::from_le_bytes(c.try_into().unwrap()),
                        "Int64" => i64::from_le_bytes(c.try_into().unwrap()) as f64,
                        "Int32" => i32::from_le_bytes(c.try_into().unwrap()) as f64,
                        "UInt32" => u32::from_le_bytes(c.try_into().unwrap()) as f64,
                        _ => c[0] as f64,
                    })
                    .collect()
            }
            Some("ascii") => {
                let close = end + head[end..].find("</DataArray>").expect("closed");
                head[end + 1..close]
                    .split_whitespace()
                    .map(|v| v.parse::<f64>().unwrap_or_else(|e| panic!("{name}: {v}: {e}")))
                    .collect()
            }
            f => panic!("{name}: format {f:?}"),
        };
        assert!(
            out.insert(
                name.clone(),
                Read {
                    section,
                    ty,
                    comps,
                    values
                }
            )
            .is_none(),
            "{name} twice"
        );
        pos = end;
    }
    (head.to_string(), out)
}

/// A solver a few steps into the impact (past a Morton re-sort, so that storage order and id
/// differ), with the initial positions kept at t = 0.
fn solver_after_steps() -> (Solver<2>, InitialPositions) {
    let scene = Scene::from_toml_str(SCENE, "vtu-test.toml").unwrap();
    let mut cfg = solver_config(&scene);
    cfg.resort_every = 5;
    let (mut solver, _) = build_solver::<2>(&scene, cfg).unwrap();
    let initial = InitialPositions::of(&solver.state);
    for _ in 0..12 {
        solver.step().unwrap();
    }
    (solver, initial)
}

/// The expected arrays: name, section, type, components.
const ARRAYS: [(&str, &str, &str, usize); 28] = [
    ("TimeValue", "field", "Float64", 1),
    ("CycleIndex", "field", "Int64", 1),
    ("Points", "points", "Float64", 3),
    ("connectivity", "cells", "Int32", 1),
    ("offsets", "cells", "Int32", 1),
    ("types", "cells", "UInt8", 1),
    ("id", "point", "UInt32", 1),
    ("body", "point", "UInt32", 1),
    ("material", "point", "UInt32", 1),
    ("density", "point", "Float64", 1),
    ("mass", "point", "Float64", 1),
    ("internal_energy", "point", "Float64", 1),
    ("pressure", "point", "Float64", 1),
    ("viscous_pressure", "point", "Float64", 1),
    ("stress", "point", "Float64", 9),
    ("deviatoric_stress", "point", "Float64", 9),
    ("von_mises", "point", "Float64", 1),
    ("eps_p", "point", "Float64", 1),
    ("temperature", "point", "Float64", 1),
    ("smoothing_tensor", "point", "Float64", 9),
    ("smoothing_lengths", "point", "Float64", 3),
    ("h_min", "point", "Float64", 1),
    ("aspect_ratio", "point", "Float64", 1),
    ("neighbours", "point", "Int32", 1),
    ("rcond", "point", "Float64", 1),
    ("velocity", "point", "Float64", 3),
    ("force", "point", "Float64", 3),
    ("displacement", "point", "Float64", 3),
];

fn check_against_state(
    solver: &Solver<2>,
    initial: &InitialPositions,
    arrays: &HashMap<String, Read>,
    nan_at: usize,
) {
    let st = &solver.state;
    let p = &st.particles;
    let n = p.len();
    for (name, section, ty, comps) in ARRAYS {
        let a = arrays.get(name).unwrap_or_else(|| panic!("{name} missing"));
        assert_eq!(
            (a.section, a.ty.as_str(), a.comps),
            (section, ty, comps),
            "{name}"
        );
        let tuples = if section == "field" { 1 } else { n };
        assert_eq!(a.values.len(), tuples * comps, "{name}");
    }
    assert_eq!(
        arrays.len(),
        ARRAYS.len(),
        "{:?}",
        arrays.keys().collect::<Vec<_>>()
    );
    let v = |name: &str, i: usize, c: usize| arrays[name].values[i * arrays[name].comps + c];
    assert_eq!(v("TimeValue", 0, 0), st.t);
    assert_eq!(v("CycleIndex", 0, 0), st.step as f64);
    assert!(st.t > 0.0 && st.step == 12);
    let dev = st.deviatoric_stress().unwrap();
    let plastic = st.plastic_state().unwrap();
    let q = solver.viscous_pressure().unwrap();
    assert!(q.iter().any(|&q| q > 0.0), "the impact compresses some particles");
    let mut moved = 0;
    for i in 0..n {
        assert_eq!(v("connectivity", i, 0), i as f64);
        assert_eq!(v("offsets", i, 0), (i + 1) as f64);
        assert_eq!(v("types", i, 0), 1.0);
        assert_eq!(v("id", i, 0), p.id[i] as f64);
        assert_eq!(v("body", i, 0), p.body[i] as f64);
        assert_eq!(v("material", i, 0), p.material[i] as f64);
        for k in 0..2 {
            assert_eq!(v("Points", i, k), p.x[i][k]);
            assert_eq!(v("velocity", i, k), p.v[i][k]);
        }
        assert_eq!(v("Points", i, 2), 0.0);
        assert_eq!(v("density", i, 0), p.rho[i]);
        assert_eq!(v("pressure", i, 0), solver.pressure()[i]);
        assert_eq!(v("viscous_pressure", i, 0), q[i]);
        assert_eq!(v("eps_p", i, 0), plastic[i].eps_p);
        assert_eq!(v("temperature", i, 0), plastic[i].temperature);
        // The Cauchy stress: its in-plane block is the one the forces used, the out-of-plane
        // diagonal is -(p + q) + s_zz.
        let sigma = Matrix3::from_fn(|r, c| v("stress", i, 3 * r + c));
        let s_in = solver.stress(i);
        for r in 0..2 {
            for c in 0..2 {
                let scale = s_in.norm().max(1.0);
                assert!(
                    (sigma[(r, c)] - s_in[(r, c)]).abs() <= 1e-12 * scale,
                    "{i} {r}{c}"
                );
            }
        }
        assert_eq!(sigma[(2, 2)], dev[i][(2, 2)] - (solver.pressure()[i] + q[i]));
        assert_eq!(sigma[(0, 2)], dev[i][(0, 2)]);
        for r in 0..3 {
            for c in 0..3 {
                assert_eq!(v("deviatoric_stress", i, 3 * r + c), dev[i][(r, c)]);
                assert_eq!(
                    v("smoothing_tensor", i, 3 * r + c),
                    linalg::embed3(&p.g[i])[(r, c)]
                );
            }
        }
        let l = smoothing::principal_lengths(&p.g[i]);
        for k in 0..3 {
            assert_eq!(v("smoothing_lengths", i, k), l[k]);
        }
        assert_eq!(v("h_min", i, 0), l[0]);
        assert_eq!(v("neighbours", i, 0), solver.neighbours().count(i) as f64);
        let x0 = initial.get(p.id[i]).unwrap();
        for k in 0..2 {
            assert_eq!(v("displacement", i, k), p.x[i][k] - x0[k]);
        }
        if v("displacement", i, 1) != 0.0 {
            moved += 1;
        }
        if i == nan_at {
            assert!(v("internal_energy", i, 0).is_nan(), "NaN written through");
        } else {
            assert_eq!(v("internal_energy", i, 0), st.u[i]);
        }
    }
    assert!(moved > n / 4, "the bar moved ({moved} of {n})");
    // The re-sort reordered the storage, so the displacement used the id lookup.
    assert!((0..n).any(|i| p.id[i] as usize != i));
}

/// Regression guard of the binary frame: every array's name, section, type and component
/// count, and its values equal to the solver's state, a NaN written through as NaN.
#[test]
fn binary_frame_reads_back_every_array() {
    let (mut solver, initial) = solver_after_steps();
    let nan_at = 7;
    solver.state.u[nan_at] = f64::NAN;
    let opts = FrameOptions {
        initial: Some(&initial),
        ..FrameOptions::default()
    };
    let bytes = vtu_bytes(&solver, &opts);
    let (head, arrays) = read_vtu(&bytes);
    assert!(head.contains("byte_order=\"LittleEndian\" header_type=\"UInt64\""));
    assert!(!head.contains("format=\"ascii\""));
    check_against_state(&solver, &initial, &arrays, nan_at);
    // The appended block holds exactly the declared arrays, nothing after the last one.
    let base = bytes.windows(2).position(|w| w == b"\n_").unwrap() + 2;
    let sizes: usize = arrays
        .values()
        .map(|a| {
            8 + a.values.len()
                * if a.ty == "UInt8" {
                    1
                } else if a.ty.ends_with("32") {
                    4
                } else {
                    8
                }
        })
        .sum();
    assert_eq!(&bytes[base + sizes..], b"\n</AppendedData>\n</VTKFile>\n");
    // Streaming to a file writes the same bytes.
    let path = std::env::temp_dir().join(format!("sph-vtu-test-{}.vtu", std::process::id()));
    write_vtu_file(&path, &solver, &opts).unwrap();
    let on_disk = std::fs::read(&path).unwrap();
    let _ = std::fs::remove_file(&path);
    assert!(on_disk == bytes);
}

/// The ASCII frame holds the same arrays with the same values (shortest round-trip text),
/// NaN included.
#[test]
fn ascii_frame_reads_back_like_binary() {
    let (mut solver, initial) = solver_after_steps();
    let nan_at = 3;
    solver.state.u[nan_at] = f64::NAN;
    let opts = FrameOptions {
        format: VtkFormat::Ascii,
        initial: Some(&initial),
        ..FrameOptions::default()
    };
    let bytes = vtu_bytes(&solver, &opts);
    let (head, arrays) = read_vtu(&bytes);
    assert!(!head.contains("appended") && !head.contains("header_type"));
    check_against_state(&solver, &initial, &arrays, nan_at);
    let binary = vtu_bytes(
        &solver,
        &FrameOptions {
            format: VtkFormat::Binary,
            ..opts
        },
    );
    assert!(
        bytes.len() > binary.len(),
        "ascii {} binary {}",
        bytes.len(),
        binary.len()
    );
}

/// Without initial positions the displacement is NaN, not 0; a sparse output writes the
/// particles whose id is a multiple of k, with their own values.
#[test]
fn displacement_without_reference_and_sparse_output() {
    let (solver, _) = solver_after_steps();
    let p = &solver.state.particles;
    let (_, all) = read_vtu(&vtu_bytes(&solver, &FrameOptions::default()));
    assert!(all["displacement"].values.iter().all(|d| d.is_nan()));
    let k = 3;
    let opts = FrameOptions {
        every_particle: NonZeroUsize::new(k).unwrap(),
        ..FrameOptions::default()
    };
    let (head, sparse) = read_vtu(&vtu_bytes(&solver, &opts));
    let kept: Vec<usize> = (0..p.len())
        .filter(|&i| (p.id[i] as usize).is_multiple_of(k))
        .collect();
    assert!(head.contains(&format!("NumberOfPoints=\"{}\"", kept.len())));
    assert_eq!(
        sparse["id"].values,
        kept.iter().map(|&i| p.id[i] as f64).collect::<Vec<_>>()
    );
    for (j, &i) in kept.iter().enumerate() {
        assert_eq!(sparse["density"].values[j], p.rho[i]);
        assert_eq!(sparse["offsets"].values[j], (j + 1) as f64);
        for c in 0..9 {
            assert_eq!(
                sparse["stress"].values[9 * j + c],
                all["stress"].values[9 * i + c]
            );
        }
    }
}

/// The frame size of the 3D impact (`cases/cylinder-impact-800-3d-tensor.toml`, 53 200
/// particles) at t = 0 and after 10 steps, ASCII against binary (run by hand: `cargo test
/// --release -p sph-core frame_size_3d -- --ignored --nocapture`; writes the frames under the
/// system's temporary folder and removes them). The binary frame is 449 bytes a particle
/// (56 Float64 values, 4 32-bit integers and a UInt8 cell type) plus the header.
#[test]
#[ignore = "a measurement: builds and steps the 3D impact"]
fn frame_size_3d_tensor_case() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../cases/cylinder-impact-800-3d-tensor.toml"
    );
    let scene = Scene::from_file(std::path::Path::new(path)).unwrap();
    let (mut solver, _) = build_solver::<3>(&scene, solver_config(&scene)).unwrap();
    let initial = InitialPositions::of(&solver.state);
    let n = solver.len();
    for steps in [0, 10] {
        while solver.state.step < steps {
            solver.step().unwrap();
        }
        for format in [VtkFormat::Ascii, VtkFormat::Binary] {
            let file = std::env::temp_dir().join(format!("sph-frame-3d-{}.vtu", format.name()));
            let opts = FrameOptions {
                format,
                initial: Some(&initial),
                ..FrameOptions::default()
            };
            let t = std::time::Instant::now();
            write_vtu_file(&file, &solver, &opts).unwrap();
            let bytes = std::fs::metadata(&file).unwrap().len() as usize;
            let _ = std::fs::remove_file(&file);
            println!(
                "step {steps}, {}: {n} particles, {bytes} bytes, {:.1} bytes/particle, written in {:.2} s",
                format.name(),
                bytes as f64 / n as f64,
                t.elapsed().as_secs_f64()
            );
            if format == VtkFormat::Binary {
                assert!(bytes >= 449 * n && bytes < 449 * n + 8192, "{bytes}");
            }
        }
    }
}
