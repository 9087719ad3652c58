//! Property tests that reach the solver: generated scenes (valid and invalid: every
//! dimension, lattice spacing, smoothing length, velocity, material, shape and time control)
//! and mutations of the case files in `cases/` are parsed, built and run a few steps. No input
//! may panic or run unbounded; every failure is an error naming a field, the file or a step.
//! The case counts are modest so that `cargo test` stays quick; the `stability` check of
//! `sph-verify` runs a larger deterministic set (`bad_inputs_tried`).

use std::panic::{self, AssertUnwindSafe};
use std::time::Instant;

use proptest::prelude::*;
use sph_core::run::{build_solver, solver_config, RunError};
use sph_core::scene::Scene;

/// Steps taken by a scene that builds.
const STEPS: usize = 4;
/// Scenes estimated above this many particles are parsed only (building and running them
/// would make a case slow, not more hostile).
const MAX_RUN_PARTICLES: f64 = 3000.0;
/// Wall time (s) one case may take: well above the milliseconds a case takes.
const WALL_BOUND_S: f64 = 20.0;

/// Why a case failed the property, if it did.
fn check(text: &str, source: &str) -> Result<(), String> {
    let t0 = Instant::now();
    let r = panic::catch_unwind(AssertUnwindSafe(|| parse_build_run(text, source)));
    let wall = t0.elapsed().as_secs_f64();
    let r = r.map_err(|_| format!("PANICKED on\n{text}"))?;
    if wall > WALL_BOUND_S {
        return Err(format!("took {wall:.1} s on\n{text}"));
    }
    r.map_err(|e| format!("{e}\non\n{text}"))
}

/// Ok if the scene was refused with a named error or ran its steps (to an end, or to a named
/// error); Err describes an unnamed error.
fn parse_build_run(text: &str, source: &str) -> Result<(), String> {
    let scene = match Scene::from_toml_str(text, source) {
        Err(e) => {
            return if e.file == source && (!e.field.is_empty() || e.to_string().starts_with(source)) {
                Ok(())
            } else {
                Err(format!("unnamed scene error: {e}"))
            }
        }
        Ok(s) => s,
    };
    if scene.estimated_particles().iter().sum::<f64>() > MAX_RUN_PARTICLES {
        return Ok(());
    }
    match scene.dimension {
        1 => run::<1>(&scene),
        2 => run::<2>(&scene),
        _ => run::<3>(&scene),
    }
}

fn named(e: &RunError, scene: &Scene) -> Result<(), String> {
    let ok = match e {
        RunError::Scene(se) => se.file == scene.source && !se.field.is_empty(),
        RunError::Simulation(_) => e.to_string().starts_with("step "),
    };
    if ok {
        Ok(())
    } else {
        Err(format!("unnamed error: {e}"))
    }
}

fn run<const D: usize>(scene: &Scene) -> Result<(), String> {
    let mut solver = match build_solver::<D>(scene, solver_config(scene)) {
        Err(e) => return named(&e, scene),
        Ok((s, _)) => s,
    };
    for _ in 0..STEPS {
        if solver.state.t >= scene.time.end {
            break;
        }
        if let Err(e) = solver.step() {
            return named(&RunError::Simulation(e), scene);
        }
    }
    Ok(())
}

/// A number spanning many decades, signed or not, with the special values now and then.
fn wild(lo: f64, hi: f64) -> impl Strategy<Value = String> {
    prop_oneof![
        8 => (lo.log10()..hi.log10()).prop_map(|e| format!("{:e}", 10f64.powf(e))),
        1 => prop::sample::select(vec!["0.0", "-1.0", "nan", "inf", "-inf", "1e308", "5e-324"])
            .prop_map(str::to_owned),
    ]
}

fn vector(dim: usize, c: &str) -> String {
    let mut v = vec!["0.0".to_owned(); dim];
    v[dim - 1] = c.to_owned();
    format!("[{}]", v.join(", "))
}

/// A generated scene: one body of at most 6^D lattice cells (a box, or a ball / disk /
/// cylinder in 2D and 3D), with everything else drawn over wide ranges.
fn scene_text() -> impl Strategy<Value = String> {
    let disc = (
        1usize..=3,
        wild(1e-8, 1e-3),
        wild(0.05, 20.0),
        prop::sample::select(vec![
            "constant-scalar",
            "density-scaled",
            "tensor",
            "tensor-limited",
        ]),
        prop::sample::select(vec!["fpm", "gradient-only", "none"]),
        1usize..=6,
        0usize..4,
    );
    let time = (
        wild(1e-12, 1e-5),
        prop_oneof![
            wild(1e-3, 1.5).prop_map(|c| format!("cfl = {c}")),
            wild(1e-16, 1e-3).prop_map(|d| format!("dt = {d}")),
        ],
        prop::option::of(wild(1e-14, 1e-6)),
        prop::bool::ANY,
    );
    let matter = (
        prop_oneof![
            prop::sample::select(sph_core::material::preset_names().to_vec())
                .prop_map(|p| format!("preset = \"{p}\"")),
            (wild(1e-3, 1e6), wild(1e-3, 1e13), wild(1e-3, 1e12)).prop_map(|(r, k, g)| format!(
                "rho0 = {r}\neos = {{ type = \"linear\", bulk_modulus = {k} }}\n\
                     strength = {{ type = \"elastic\", shear_modulus = {g} }}"
            )),
        ],
        prop_oneof![wild(1e-3, 1e31), wild(1e-3, 1e31).prop_map(|v| format!("-{v}"))],
        prop::option::of(prop::sample::select(vec![
            "[viscosity]\nlinear = 0.5\nquadratic = 1.0",
            "[stabilisation]\nhourglass = 0.1",
            "[contact]\nmode = \"separable\"",
        ])),
    );
    (disc, time, matter).prop_map(
        |(
            (dim, dx, h, smoothing, correction, n, shape),
            (end, step, every, ballistic),
            (mat, speed, table),
        )| {
            // The body's extent from the drawn dx when it is a usable number, else 1 um.
            let dxv: f64 = dx
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite() && *v > 0.0)
                .unwrap_or(1e-6);
            let l = n as f64 * dxv;
            let shape = match (dim, shape) {
                (2, 1) => format!(
                    "{{ type = \"disk\", centre = [0.0, 0.0], radius = {:e} }}",
                    0.5 * l
                ),
                (2 | 3, 2) => format!(
                    "{{ type = \"sphere\", centre = {}, radius = {:e} }}",
                    vector(dim, "0.0"),
                    0.5 * l
                ),
                (3, 3) => format!(
                    "{{ type = \"cylinder\", centre = [0.0, 0.0, 0.0], axis = [1.0, 1.0, 0.0], \
                     radius = {:e}, length = {l:e} }}",
                    0.5 * l
                ),
                _ => {
                    let hi = vec![format!("{l:e}"); dim].join(", ");
                    format!("{{ type = \"box\", min = {}, max = [{hi}] }}", vector(dim, "0.0"))
                }
            };
            let limiter = if smoothing == "tensor-limited" {
                "limiter = { max_aspect_ratio = 4.0 }\n"
            } else {
                ""
            };
            let every = every.map(|e| format!("output_every = {e}\n")).unwrap_or_default();
            let isolated = if ballistic {
                "isolated = \"ballistic\"\n"
            } else {
                ""
            };
            format!(
                "[scene]\nname = \"fuzz\"\ndimension = {dim}\n\n[discretisation]\ndx = {dx}\n\
                 lattice = \"square\"\nh_over_dx = {h}\nsmoothing = \"{smoothing}\"\n{limiter}\
                 correction = \"{correction}\"\n\n[time]\nend = {end}\n{step}\n{every}{isolated}\n\
                 {}\n\n[[materials]]\nname = \"m\"\n{mat}\n\n[[bodies]]\nname = \"b\"\n\
                 material = \"m\"\nvelocity = {}\nshapes = [ {shape} ]\n",
                table.unwrap_or(""),
                vector(dim, &speed)
            )
        },
    )
}

/// The case files small enough to run (1D and 2D; the 3D cases hold up to 402 000
/// particles and are only parsed by `every_case_parses_validates_and_builds`).
fn small_cases() -> Vec<(String, String)> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../cases");
    let mut out: Vec<(String, String)> = std::fs::read_dir(dir)
        .expect("cases/")
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .filter(|p| !p.to_string_lossy().contains("3d"))
        .map(|p| (p.display().to_string(), std::fs::read_to_string(&p).unwrap()))
        .collect();
    out.sort();
    assert!(out.len() >= 3, "the 1D and 2D cases");
    out
}

/// A case file with the value of one `key = value` line replaced.
fn mutated_case() -> impl Strategy<Value = (String, String)> {
    let cases = small_cases();
    let n = cases.len();
    (
        0..n,
        any::<prop::sample::Index>(),
        prop_oneof![
            wild(1e-12, 1e12),
            wild(1e-12, 1e12).prop_map(|v| format!("-{v}")),
            prop::sample::select(vec![
                "\"oops\"",
                "true",
                "[1.0, 2.0]",
                "[]",
                "{ a = 1 }",
                "",
                "[nan, inf]"
            ])
            .prop_map(str::to_owned),
        ],
    )
        .prop_map(move |(c, line, value)| {
            let (name, text) = &cases[c];
            let lines: Vec<&str> = text.lines().collect();
            let keyed: Vec<usize> = (0..lines.len()).filter(|&i| lines[i].contains(" = ")).collect();
            let i = keyed[line.index(keyed.len())];
            let key = &lines[i][..lines[i].find(" = ").unwrap()];
            let mut out: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
            out[i] = format!("{key} = {value}");
            (name.clone(), out.join("\n"))
        })
}

fn quiet<T>(f: impl FnOnce() -> T) -> T {
    let hook = panic::take_hook();
    panic::set_hook(Box::new(|_| {}));
    let r = f();
    panic::set_hook(hook);
    r
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    /// Generated scenes, valid and invalid, parsed, built and stepped.
    #[test]
    fn generated_scenes_never_panic_and_name_every_failure(text in scene_text()) {
        let r = quiet(|| check(&text, "fuzz.toml"));
        prop_assert!(r.is_ok(), "{}", r.unwrap_err());
    }

    /// The case files with one value replaced, parsed, built and stepped (when small).
    #[test]
    fn mutated_cases_never_panic_and_name_every_failure((name, text) in mutated_case()) {
        let r = quiet(|| check(&text, &name));
        prop_assert!(r.is_ok(), "{}", r.unwrap_err());
    }
}
