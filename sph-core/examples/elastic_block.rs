//! A free elastic steel block in plane strain, built from a scene written in code and run
//! through the public scene/run API (`Scene::from_toml_str`, `run::build_solver`,
//! `run::run_schedule`).
//!
//! The block starts stress-free with the velocity of its fundamental longitudinal mode along
//! `x`, `v_x = A sin(2 pi x / lambda)` with `lambda` twice the block width (the scene of
//! `cases/elastic-vibration-2d.toml`, smaller). The example prints the relative energy error
//! of the compatible kick-drift-kick scheme (`METHOD.md` §7.2: exact to round-off) and, as a
//! physical quantity, the time of the first minimum of the kinetic energy, beside the
//! quarter period `lambda / (4 c_L)` of the same mode in uniaxial strain. The two are not
//! expected to agree exactly: the free lateral faces let the block bulge sideways, and the
//! initial field is not an exact mode of the square, so other modes shift the minimum.
//!
//! Run with `cargo run --release -p sph-core --example elastic_block`.

use sph_core::material;
use sph_core::run;
use sph_core::scene::Scene;

/// Block half-width (m); 30 x 30 particles at `dx = 1 um`.
const HALF_WIDTH: f64 = 15e-6;
/// Velocity amplitude (m/s): strains of about `A / c_L ~ 1e-4`, elastic and linear.
const AMPLITUDE: f64 = 1.0;
/// End time (s): about two periods of the mode, about 300 steps at CFL 0.3.
const END: f64 = 14e-9;

fn scene_text() -> String {
    let lambda = 4.0 * HALF_WIDTH;
    format!(
        r#"
[scene]
name = "elastic-block-example"
dimension = 2
description = "Free elastic square block, fundamental longitudinal mode along x"

[discretisation]
dx = 1e-6
lattice = "square"
h_over_dx = 1.3
smoothing = "tensor"
correction = "fpm"

[time]
end = {END:e}
cfl = 0.3
output_times = [{END:e}]

[[materials]]
name = "steel"
preset = "paper-steel-elastic"

[[bodies]]
name = "block"
material = "steel"
velocity_field = {{ type = "sine", amplitude = {AMPLITUDE:e}, wavelength = {lambda:e}, direction = 0, component = 0 }}
shapes = [ {{ type = "box", min = [{lo:e}, {lo:e}], max = [{hi:e}, {hi:e}] }} ]
"#,
        lo = -HALF_WIDTH,
        hi = HALF_WIDTH,
    )
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scene = Scene::from_toml_str(&scene_text(), "elastic_block example")?;
    let (mut solver, _init) = run::build_solver::<2>(&scene, run::solver_config(&scene))?;
    let start = std::time::Instant::now();

    // Kinetic energy after every step, for its first minimum.
    let mut kinetic: Vec<(f64, f64)> = vec![(0.0, solver.diagnostics().kinetic)];
    let (diags, err) = run::run_schedule(
        &mut solver,
        &scene.output_schedule(),
        |_, _, _| {},
        |s| {
            let d = s.diagnostics();
            kinetic.push((d.t, d.kinetic));
        },
        || false,
    );
    match err {
        Some(run::Stopped::Failed(e)) => return Err(e.into()),
        Some(run::Stopped::Interrupted) => return Err("interrupted".into()),
        None => {}
    }
    let (first, last) = (&diags[0], &diags[diags.len() - 1]);

    // The runs start with zero internal energy, so the initial kinetic energy is the scale.
    let energy_err = (last.total - first.total).abs() / first.kinetic;
    // First local minimum of the kinetic energy (near a quarter period of the mode).
    let quarter = kinetic
        .windows(3)
        .find(|w| w[1].1 < w[0].1 && w[1].1 <= w[2].1)
        .map(|w| w[1].0);
    let steel = material::paper_steel_elastic();
    let c_l = steel.longitudinal_sound_speed(steel.rho0, 0.0);
    let quarter_uniaxial = 4.0 * HALF_WIDTH / (4.0 * c_l);

    println!(
        "elastic block: {} particles, {} steps to t = {:.3e} s in {:.2} s",
        solver.len(),
        last.step,
        last.t,
        start.elapsed().as_secs_f64()
    );
    println!("relative energy error |E(t) - E(0)| / E_kin(0) = {energy_err:.3e}");
    match quarter {
        Some(tq) => println!(
            "first kinetic-energy minimum at t = {tq:.4e} s; uniaxial-strain quarter period \
             lambda / (4 c_L) = {quarter_uniaxial:.4e} s (ratio {:.3})",
            tq / quarter_uniaxial
        ),
        None => println!("no kinetic-energy minimum before t = {:.3e} s", last.t),
    }
    Ok(())
}
