//! Part 4 of the `stability` check: bad inputs, parsed, built and run.
//!
//! Three deterministic generators: malformed scene texts aimed at the parser (truncations,
//! wrong types, unknown fields, negative density/dx/end, Poisson ratio out of range,
//! overlapping bodies); valid texts aimed at the build (isolated particles, walls, degenerate
//! smoothing); valid texts aimed at the run (absurd velocities, smoothing lengths, fixed time
//! steps, moduli and densities, every smoothing x correction, 1D to 3D). Every input goes as
//! far as it gets: `Scene::from_toml_str`, then `sph_core::run::build_solver`, then at most
//! [`RUN_STEPS`] `Solver::step`s, each under `catch_unwind`. An input counts in the stage
//! where its outcome was decided (`tried_parse` + `tried_build` + `tried_run` = `tried`). An
//! input is *hung* if it took longer than [`WALL_BOUND_S`]; every error must name a field or
//! the file (scene errors) or a step (run errors).

use std::panic::{self, AssertUnwindSafe};
use std::time::Instant;

use sph_core::run::{build_solver, solver_config, RunError};
use sph_core::scene::Scene;

/// Steps taken by an input that builds.
pub const RUN_STEPS: usize = 8;
/// Wall time (s) above which an input counts as hung (the cases hold at most a few hundred
/// particles and take milliseconds).
pub const WALL_BOUND_S: f64 = 5.0;

/// A small valid scene (100 particles), the seed of the generator.
const BASE: &str = r#"[scene]
name = "stability-base"
dimension = 2

[discretisation]
dx = 1e-6
lattice = "square"
h_over_dx = 1.3
smoothing = "tensor"
correction = "fpm"

[time]
end = 2e-9
cfl = 0.3
output_every = 1e-9

[[materials]]
name = "steel"
preset = "paper-steel-elastic"

[[bodies]]
name = "block"
material = "steel"
velocity = [0.0, 0.0]
shapes = [ { type = "box", min = [-5e-6, -5e-6], max = [5e-6, 5e-6] } ]
"#;

/// Inline material with a negative shear modulus: Poisson ratio above 0.5.
const BAD_NU: &str = r#"
[[materials]]
name = "bad"
rho0 = 7900.0
eos = { type = "linear", bulk_modulus = 160e9 }
strength = { type = "elastic", shear_modulus = -77e9 }
"#;

/// A second body over the first.
const OVERLAP: &str = r#"
[[bodies]]
name = "ghost"
material = "steel"
shapes = [ { type = "box", min = [-2e-6, -2e-6], max = [2e-6, 2e-6] } ]
"#;

/// The malformed texts (each aimed at the parser): (kind, text).
fn parse_inputs() -> Vec<(&'static str, String)> {
    let mut out = Vec::new();
    // Truncations at every ~20th byte (on char boundaries; the text is ASCII).
    let mut k = 7;
    while k < BASE.len() {
        out.push(("truncation", BASE[..k].to_owned()));
        k += 20;
    }
    // Wrong types / bad values for every `key = value` line, and unknown fields per table.
    let lines: Vec<&str> = BASE.lines().collect();
    let replacements = [
        "\"oops\"",
        "true",
        "[1.0, 2.0]",
        "-1.0",
        "0",
        "{ a = 1 }",
        "",
        "nan",
    ];
    for (li, line) in lines.iter().enumerate() {
        if let Some(eq) = line.find(" = ") {
            for r in replacements {
                let mut l2 = lines.clone();
                let new = format!("{} = {r}", &line[..eq]);
                l2[li] = &new;
                out.push(("wrong value", l2.join("\n")));
            }
        } else if line.starts_with('[') {
            let mut l2: Vec<String> = lines.iter().map(|s| s.to_string()).collect();
            l2.insert(li + 1, "bogus_field = 1".to_owned());
            out.push(("unknown field", l2.join("\n")));
        }
    }
    // Negative density (inline material), dx, end.
    out.push((
        "negative density",
        BASE.replace(
            "preset = \"paper-steel-elastic\"",
            "rho0 = -7900.0\neos = { type = \"linear\", bulk_modulus = 160e9 }\nstrength = { type = \"none\" }",
        ),
    ));
    out.push(("negative dx", BASE.replace("dx = 1e-6", "dx = -1e-6")));
    out.push(("negative end", BASE.replace("end = 2e-9", "end = -2e-9")));
    let bad_nu = format!("{BASE}{BAD_NU}").replace("material = \"steel\"", "material = \"bad\"");
    out.push(("nu out of range", bad_nu));
    let bad_k = format!("{BASE}{BAD_NU}")
        .replace("shear_modulus = -77e9", "shear_modulus = 77e9")
        .replace("bulk_modulus = 160e9", "bulk_modulus = -160e9")
        .replace("material = \"steel\"", "material = \"bad\"");
    out.push(("nu out of range", bad_k));
    out.push(("overlapping bodies", format!("{BASE}{OVERLAP}")));
    out
}

/// A valid scene template in `dim` dimensions, ~10 / 100 / 125 particles at dx = 1 um: the
/// seed of the build and run generators. `{extra}` goes into `[discretisation]`, `{time}` into
/// `[time]`, `{tables}` before the materials, `{material}` is the material's body.
fn template(
    dim: usize,
    h_over_dx: &str,
    smoothing: &str,
    correction: &str,
    time: &str,
    tables: &str,
    material: &str,
    speed: &str,
) -> String {
    let (lo, hi, v) = match dim {
        1 => ("[-5e-6]", "[5e-6]", format!("[{speed}]")),
        2 => ("[-5e-6, -5e-6]", "[5e-6, 5e-6]", format!("[0.0, {speed}]")),
        _ => (
            "[-2.5e-6, -2.5e-6, -2.5e-6]",
            "[2.5e-6, 2.5e-6, 2.5e-6]",
            format!("[0.0, 0.0, {speed}]"),
        ),
    };
    let limiter = if smoothing == "tensor-limited" {
        "limiter = { max_aspect_ratio = 4.0 }\n"
    } else {
        ""
    };
    format!(
        "[scene]\nname = \"hostile\"\ndimension = {dim}\n\n[discretisation]\ndx = 1e-6\n\
         lattice = \"square\"\nh_over_dx = {h_over_dx}\nsmoothing = \"{smoothing}\"\n{limiter}\
         correction = \"{correction}\"\n\n[time]\nend = 2e-9\n{time}\n\n{tables}\n\
         [[materials]]\nname = \"m\"\n{material}\n\n[[bodies]]\nname = \"block\"\n\
         material = \"m\"\nvelocity = {v}\nshapes = [ {{ type = \"box\", min = {lo}, max = {hi} }} ]\n"
    )
}

const STEEL: &str = "preset = \"paper-steel\"";

/// Valid texts aimed at the build and the run: (kind, text).
fn hostile_inputs() -> Vec<(&'static str, String)> {
    let mut out = Vec::new();
    let t = |dim, h: &str, time: &str, tables: &str, mat: &str, speed: &str| {
        template(dim, h, "tensor", "fpm", time, tables, mat, speed)
    };
    let cfl = "cfl = 0.3";
    for dim in 1..=3 {
        for speed in ["0.0", "1e3", "1e6", "1e10", "1e30", "-1e30", "1e300"] {
            out.push(("absurd velocity", t(dim, "1.3", cfl, "", STEEL, speed)));
        }
        for h in ["0.05", "0.3", "0.6", "0.9", "3.0", "8.0", "1e-300"] {
            out.push(("absurd smoothing length", t(dim, h, cfl, "", STEEL, "10.0")));
        }
        for dt in ["1e-300", "1e-20", "1e-12", "1e-9", "1e-6", "1.0", "1e300"] {
            out.push((
                "absurd fixed dt",
                t(dim, "1.3", &format!("dt = {dt}"), "", STEEL, "10.0"),
            ));
        }
        for c in ["1e-300", "1e-9", "1.0"] {
            out.push((
                "extreme cfl",
                t(dim, "1.3", &format!("cfl = {c}"), "", STEEL, "10.0"),
            ));
        }
        for (rho, k, g) in [
            ("1e-300", "160e9", "77e9"),
            ("1e300", "160e9", "77e9"),
            ("7900.0", "1e-300", "1e-300"),
            ("7900.0", "1e300", "1e300"),
            ("7900.0", "160e9", "1e-300"),
            ("1e-10", "1e20", "1e19"),
        ] {
            let mat = format!(
                "rho0 = {rho}\neos = {{ type = \"linear\", bulk_modulus = {k} }}\n\
                 strength = {{ type = \"elastic\", shear_modulus = {g} }}"
            );
            out.push(("absurd material", t(dim, "1.3", cfl, "", &mat, "100.0")));
        }
        for y in ["1e-300", "1.0", "1e300"] {
            let mat = format!(
                "rho0 = 7900.0\neos = {{ type = \"mie-gruneisen\", c0 = 4570.0, s = 1.49, gamma0 = 1.93 }}\n\
                 strength = {{ type = \"perfect-plastic\", shear_modulus = 77e9, yield_stress = {y} }}"
            );
            out.push(("absurd yield stress", t(dim, "1.3", cfl, "", &mat, "1e4")));
        }
        for &preset in sph_core::material::preset_names() {
            let mat = format!("preset = \"{preset}\"");
            out.push(("preset at 1e5 m/s", t(dim, "1.3", cfl, "", &mat, "1e5")));
        }
        for tables in [
            "[viscosity]\nlinear = 1e6\nquadratic = 1e6",
            "[viscosity]\nlinear = 0.0\nquadratic = 0.0",
            "[stabilisation]\nhourglass = 1e6",
            "[contact]\nmode = \"separable\"",
        ] {
            out.push(("extreme physics", t(dim, "1.3", cfl, tables, STEEL, "1e4")));
        }
        out.push((
            "isolated ballistic",
            t(dim, "0.3", "isolated = \"ballistic\"", "", STEEL, "1e4"),
        ));
        out.push((
            "explicit energy at 1e6 m/s",
            t(dim, "1.3", "energy_update = \"explicit\"", "", STEEL, "1e6"),
        ));
        // A wall just below the block, the block thrown at it.
        let wall = match dim {
            1 => "[[walls]]\npoint = [-5e-6]\nnormal = [1.0]",
            2 => "[[walls]]\npoint = [0.0, -5e-6]\nnormal = [0.0, 1.0]",
            _ => "[[walls]]\npoint = [0.0, 0.0, -2.5e-6]\nnormal = [0.0, 0.0, 1.0]",
        };
        let text = t(dim, "1.3", cfl, "", STEEL, "-1e6")
            .replace("[[materials]]", &format!("{wall}\n\n[[materials]]"));
        out.push(("wall hit at 1e6 m/s", text));
    }
    // Every smoothing x correction in 2D and 3D at a fast and an absurd speed.
    for dim in 2..=3 {
        for smoothing in ["constant-scalar", "density-scaled", "tensor", "tensor-limited"] {
            for correction in ["fpm", "gradient-only", "none"] {
                for speed in ["1e4", "1e30"] {
                    out.push((
                        "smoothing x correction",
                        template(dim, "1.3", smoothing, correction, cfl, "", STEEL, speed),
                    ));
                }
            }
        }
    }
    out
}

/// Where an input's outcome was decided.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// `Scene::from_toml_str` returned an error or panicked.
    Parse,
    /// `build_solver` returned an error or panicked.
    Build,
    /// The scene built; the outcome is that of the steps.
    Run,
}

impl Stage {
    fn name(self) -> &'static str {
        match self {
            Stage::Parse => "parse",
            Stage::Build => "build",
            Stage::Run => "run",
        }
    }
}

/// The tally of the bad inputs.
#[derive(Default)]
pub struct BadInputs {
    /// Inputs tried (`tried_parse + tried_build + tried_run`).
    pub tried: usize,
    /// Inputs decided at the parse.
    pub tried_parse: usize,
    /// Inputs decided at the build.
    pub tried_build: usize,
    /// Inputs that were run.
    pub tried_run: usize,
    /// Inputs that ended in an error (any stage).
    pub errors: usize,
    /// Inputs that parsed, built and took their steps without an error.
    pub accepted: usize,
    /// Inputs that panicked (any stage).
    pub panicked: usize,
    /// Inputs that took longer than [`WALL_BOUND_S`].
    pub hung: usize,
    /// Errors naming neither a field, the file nor a step.
    pub unnamed: usize,
    /// Per input: index, kind, stage, outcome, wall time (s).
    pub rows: Vec<(usize, &'static str, &'static str, String, f64)>,
}

enum Outcome {
    Accepted,
    Error(String, bool),
    Panicked,
}

/// Parse, build and run one input; the stage where the outcome was decided and the outcome.
fn one(text: &str, source: &str) -> (Stage, Outcome) {
    let scene = match panic::catch_unwind(AssertUnwindSafe(|| Scene::from_toml_str(text, source))) {
        Err(_) => return (Stage::Parse, Outcome::Panicked),
        Ok(Err(e)) => {
            let msg = e.to_string();
            let named = !e.field.is_empty() || (e.file == source && msg.contains(source));
            return (Stage::Parse, Outcome::Error(msg, named));
        }
        Ok(Ok(s)) => s,
    };
    let built = panic::catch_unwind(AssertUnwindSafe(|| match scene.dimension {
        1 => build_and_run::<1>(&scene),
        2 => build_and_run::<2>(&scene),
        _ => build_and_run::<3>(&scene),
    }));
    match built {
        Err(_) => (Stage::Run, Outcome::Panicked),
        Ok((stage, r)) => (stage, r),
    }
}

fn build_and_run<const D: usize>(scene: &Scene) -> (Stage, Outcome) {
    let mut solver = match panic::catch_unwind(AssertUnwindSafe(|| {
        build_solver::<D>(scene, solver_config(scene))
    })) {
        Err(_) => return (Stage::Build, Outcome::Panicked),
        Ok(Err(e)) => return (Stage::Build, run_error(&e, scene)),
        Ok(Ok((s, _))) => s,
    };
    for _ in 0..RUN_STEPS {
        if solver.state.t >= scene.time.end {
            break;
        }
        match panic::catch_unwind(AssertUnwindSafe(|| solver.step())) {
            Err(_) => return (Stage::Run, Outcome::Panicked),
            Ok(Err(e)) => return (Stage::Run, run_error(&RunError::Simulation(e), scene)),
            Ok(Ok(_)) => {}
        }
    }
    (Stage::Run, Outcome::Accepted)
}

/// A build or run error and whether it names something: a scene error its field or file, a
/// simulation error its step.
fn run_error(e: &RunError, scene: &Scene) -> Outcome {
    let msg = e.to_string();
    let named = match e {
        RunError::Scene(se) => !se.field.is_empty() || se.file == scene.source,
        RunError::Simulation(_) => msg.starts_with("step "),
    };
    Outcome::Error(msg, named)
}

/// Run every bad input (parse, build and run generators), one after the other.
pub fn run_bad_inputs() -> BadInputs {
    let mut inputs = parse_inputs();
    inputs.extend(hostile_inputs());
    let mut b = BadInputs::default();
    let hook = panic::take_hook();
    panic::set_hook(Box::new(|_| {}));
    for (k, (kind, text)) in inputs.into_iter().enumerate() {
        let source = format!("bad-input-{k}.toml");
        let t0 = Instant::now();
        let (stage, outcome) = one(&text, &source);
        let wall = t0.elapsed().as_secs_f64();
        b.tried += 1;
        match stage {
            Stage::Parse => b.tried_parse += 1,
            Stage::Build => b.tried_build += 1,
            Stage::Run => b.tried_run += 1,
        }
        if wall > WALL_BOUND_S {
            b.hung += 1;
        }
        let shown = match outcome {
            Outcome::Panicked => {
                b.panicked += 1;
                "PANICKED".to_owned()
            }
            Outcome::Accepted => {
                b.accepted += 1;
                "accepted".to_owned()
            }
            Outcome::Error(msg, named) => {
                b.errors += 1;
                if !named {
                    b.unnamed += 1;
                }
                msg
            }
        };
        b.rows.push((k, kind, stage.name(), shown, wall));
    }
    panic::set_hook(hook);
    b
}
