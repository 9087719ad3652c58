use super::*;
use crate::run::{build_solver, solver_config};
use crate::scene::Scene;

/// A steel bar hitting a plate at 800 m/s (plane strain, tensor smoothing, perfect
/// plasticity, bulk viscosity); `extra` adds tables, `contact` is the contact mode.
fn impact(contact: &str, extra: &str) -> String {
    format!(
        r#"
[scene]
name = "restart"
dimension = 2
[discretisation]
dx = 4e-6
lattice = "square"
h_over_dx = 1.3
smoothing = "tensor"
correction = "fpm"
[time]
end = 6e-9
cfl = 0.3
[viscosity]
linear = 0.5
quadratic = 1.0
[contact]
mode = "{contact}"
[[materials]]
name = "steel"
preset = "paper-steel"
[[bodies]]
name = "bar"
material = "steel"
velocity = [0.0, -800.0]
shapes = [ {{ type = "box", min = [-12e-6, 0.0], max = [12e-6, 40e-6] }} ]
[[bodies]]
name = "plate"
material = "steel"
velocity = [0.0, 0.0]
shapes = [ {{ type = "box", min = [-32e-6, -16e-6], max = [32e-6, 0.0] }} ]
{extra}
"#
    )
}

/// The bar alone onto a rigid wall at its bottom face.
fn on_wall() -> String {
    impact("continuum", "")
        .replace(
            "shapes = [ { type = \"box\", min = [-32e-6, -16e-6], max = [32e-6, 0.0] } ]",
            "shapes = [ { type = \"box\", min = [100e-6, 100e-6], max = [108e-6, 108e-6] } ]",
        )
        .replace("min = [-12e-6, 0.0]", "min = [-12e-6, 2e-6]")
        + "[[walls]]\npoint = [0.0, 0.0]\nnormal = [0.0, 1.0]\n"
}

/// The wall case in RZ (the bar a solid cylinder from the axis).
fn rz_on_wall() -> String {
    on_wall()
        .replace("dimension = 2\n", "dimension = 2\ngeometry = \"rz\"\n")
        .replace("min = [-12e-6, 2e-6]", "min = [0.0, 2e-6]")
}

fn solver(text: &str) -> Solver<2> {
    let scene = Scene::from_toml_str(text, "restart.toml").unwrap();
    let mut config = solver_config(&scene);
    // Re-sorts before and after the checkpoint.
    config.resort_every = 7;
    build_solver::<2>(&scene, config).unwrap().0
}

fn bits(s: &Solver<2>) -> Vec<u64> {
    s.state_bits().unwrap()
}

/// The uninterrupted run to the end; the same run checkpointed at `at` steps, encoded,
/// decoded and restored into a fresh solver, run to the end.
fn run_and_restart(text: &str, at: u64) -> (Solver<2>, Solver<2>) {
    let scene = Scene::from_toml_str(text, "restart.toml").unwrap();
    let end = scene.time.end;
    let hash = scene_hash(text);
    let mut a = solver(text);
    let mut saved = None;
    while !a.reached(end) {
        a.step_towards(end).unwrap();
        if a.state.step == at {
            let mut c = a.checkpoint().unwrap();
            c.scene_hash = hash;
            saved = Some(c.to_bytes().unwrap());
        }
    }
    assert!(
        a.state.step > at + 10,
        "{} steps: too few after the checkpoint",
        a.state.step
    );
    let c = Checkpoint::<2>::from_bytes(&saved.unwrap(), Some(hash)).unwrap();
    assert_eq!(c.step(), at);
    let mut b = solver(text);
    b.restore(&c).unwrap();
    b.advance_to(end, |_| {}).unwrap();
    (a, b)
}

/// A run restored from a checkpoint is bit-identical to the uninterrupted one, with 1 and 2
/// threads, for a plastic tensor impact with viscosity, one with hourglass control and
/// separable contact, and one onto a rigid wall, in plane strain and in RZ (and in RZ with
/// the face held on a sliding wall).
#[test]
fn restart_is_bit_identical_to_the_uninterrupted_run() {
    let cases = [
        ("plastic tensor + viscosity", impact("continuum", "")),
        (
            "hourglass + separable contact",
            impact("separable", "[stabilisation]\nhourglass = 0.1\n"),
        ),
        ("rigid wall", on_wall()),
        ("rz rigid wall", rz_on_wall()),
        // The held face's field is restored with the rest of the state.
        (
            "rz sliding face",
            rz_on_wall().replace("min = [0.0, 2e-6]", "min = [0.0, 0.0]") + "kind = \"sliding\"\n",
        ),
        // A pressure that depends on u: the end-of-step forces saw the internal energy
        // between the two halves of the energy update (`Solver::u_forces`).
        (
            "mie-gruneisen",
            impact("continuum", "").replace("preset = \"paper-steel\"", "preset = \"steel-mie-gruneisen\""),
        ),
    ];
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| {
            for (what, text) in &cases {
                let (a, b) = run_and_restart(text, 9);
                assert_eq!(bits(&a), bits(&b), "{what}, {threads} thread(s)");
                let d = a.diagnostics();
                assert!(d.eps_p_max > 0.0, "{what}: the run is plastic");
                if what.contains("sliding") {
                    use crate::solver::packages::sliding::{is_held, Face, SLIDING_FACE};
                    let held = |s: &Solver<2>| {
                        let f = s.state.fields.values::<Face<2>>(SLIDING_FACE).unwrap();
                        f.iter().filter(|f| is_held(f)).count()
                    };
                    // Some are caught after the checkpoint, so the restored run catches too.
                    let mut c = solver(text);
                    while c.state.step < 9 {
                        c.step().unwrap();
                    }
                    assert!(
                        held(&c) < held(&a),
                        "{what}: {} held at 9, {} at the end",
                        held(&c),
                        held(&a)
                    );
                }
                if what.starts_with("hourglass") {
                    assert!(d.hourglass_energy > 0.0, "{what}: hourglass control acts");
                }
                if what.contains("contact") || what.contains("wall") {
                    assert!(
                        d.penalty_energy > 0.0 || a.state.boundary_work != 0.0,
                        "{what}: penalties act"
                    );
                }
            }
        });
    }
}

/// A checkpoint from another scene, dimension, version or particle count is refused with an
/// error naming what differs; a truncated or corrupted file is an error, not a panic.
#[test]
fn checkpoint_of_another_run_or_a_damaged_file_is_refused() {
    let text = impact("continuum", "");
    let mut s = solver(&text);
    for _ in 0..3 {
        s.step().unwrap();
    }
    let mut c = s.checkpoint().unwrap();
    c.scene_hash = scene_hash(&text);
    let bytes = c.to_bytes().unwrap();
    assert!(Checkpoint::<2>::from_bytes(&bytes, Some(scene_hash(&text))).is_ok());

    let other = text.replace("-800.0", "-700.0");
    let e = Checkpoint::<2>::from_bytes(&bytes, Some(scene_hash(&other))).unwrap_err();
    assert!(
        matches!(
            e,
            CheckpointError::Mismatch {
                what: "scene hash",
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("another run"), "{e}");

    let e = Checkpoint::<3>::from_bytes(&bytes, None).unwrap_err();
    assert!(
        matches!(
            e,
            CheckpointError::Mismatch {
                what: "dimension",
                ..
            }
        ),
        "{e}"
    );

    let mut v2 = bytes.clone();
    v2[8] = 99;
    let e = Checkpoint::<2>::from_bytes(&v2, None).unwrap_err();
    assert_eq!(
        e,
        CheckpointError::Version {
            found: 99,
            expected: FORMAT_VERSION
        }
    );

    // A solver of another particle count refuses it and is left unchanged.
    let small = text.replace("max = [32e-6, 0.0]", "max = [24e-6, 0.0]");
    let mut t = solver(&small);
    let before = bits(&t);
    let e = t.restore(&c).unwrap_err();
    assert!(
        matches!(
            e,
            CheckpointError::Mismatch {
                what: "particle count",
                ..
            }
        ),
        "{e}"
    );
    assert_eq!(bits(&t), before);
    // Another plan (viscosity off).
    let mut t = solver(&text.replace("[viscosity]\nlinear = 0.5\nquadratic = 1.0\n", ""));
    let e = t.restore(&c).unwrap_err();
    assert!(
        matches!(
            e,
            CheckpointError::Mismatch {
                what: "plan of packages",
                ..
            }
        ),
        "{e}"
    );

    // Every truncation and a flipped bit anywhere are errors.
    for cut in [0, 4, 8, 12, 27, 28, 29, bytes.len() / 2, bytes.len() - 1] {
        let e = Checkpoint::<2>::from_bytes(&bytes[..cut], None).unwrap_err();
        assert!(matches!(e, CheckpointError::Corrupt(_)), "cut at {cut}: {e}");
    }
    for at in [0, 13, 21, 30, bytes.len() / 3, bytes.len() - 1] {
        let mut bad = bytes.clone();
        bad[at] ^= 0x10;
        assert!(
            Checkpoint::<2>::from_bytes(&bad, None).is_err(),
            "bit flipped at {at}"
        );
    }
    let dir = std::env::temp_dir().join(format!("sph-ckpt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("checkpoint.bin");
    c.write(&path).unwrap();
    assert_eq!(std::fs::read(&path).unwrap(), bytes);
    let back = Checkpoint::<2>::read(&path, Some(scene_hash(&text))).unwrap();
    assert_eq!(back.step(), 3);
    let e = Checkpoint::<2>::read(&dir.join("missing.bin"), None).unwrap_err();
    assert!(e.to_string().contains("missing.bin"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}

/// The energy-growth guard's scale comes from the initial state of the run: a restored
/// solver takes the checkpoint's, not the one of the state it was built from, so a restarted
/// run judges growth as the uninterrupted one does.
#[test]
fn restore_keeps_the_energy_growth_scale_of_the_checkpointed_run() {
    let text = impact("continuum", "");
    let mut a = solver(&text);
    for _ in 0..3 {
        a.step().unwrap();
    }
    let c = Checkpoint::<2>::from_bytes(&a.checkpoint().unwrap().to_bytes().unwrap(), None).unwrap();
    let mut b = solver(&text.replace("-800.0", "-80.0"));
    assert_ne!(b.energy_scale0.to_bits(), a.energy_scale0.to_bits());
    b.restore(&c).unwrap();
    assert_eq!(b.energy_scale0.to_bits(), a.energy_scale0.to_bits());
}
