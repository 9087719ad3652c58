use super::*;
use crate::run::{build_solver, solver_config};
use crate::scene::Scene;

/// A 2D bar (x in [-2, 2] mm, y in [0, 8] mm, dx 0.5 mm) on a wall at y = 0, moving down.
const BAR: &str = r#"
[scene]
name = "bar"
dimension = 2
[discretisation]
dx = 0.5e-3
lattice = "square"
h_over_dx = 1.3
smoothing = "constant-scalar"
correction = "fpm"
[time]
end = 2e-6
output_times = [1e-6, 2e-6]
[[materials]]
name = "steel"
preset = "paper-steel"
[[bodies]]
name = "bar"
material = "steel"
velocity = [0.0, -50.0]
shapes = [ { type = "box", min = [-2e-3, 0.0], max = [2e-3, 8e-3] } ]
[[walls]]
point = [0.0, 0.0]
normal = [0.0, 1.0]
[[probes]]
name = "top"
point = [0.1e-3, 8e-3]
"#;

#[test]
fn extents_and_radii_of_a_lattice_bar() {
    let scene = Scene::from_toml_str(BAR, "bar.toml").unwrap();
    let (s, init) = build_solver::<2>(&scene, solver_config(&scene)).unwrap();
    let axes = BodyAxes::of(&init.particles, 1, scene.geometry);
    assert!(axes.centre[0][0].abs() < 1e-15, "centred bar: {:?}", axes.centre);
    let m = &body_measures(&s, &axes, 0.5e-3)[0];
    assert_eq!(m.particles, 8 * 16);
    // Particle centres: y from dx/2 to 8 mm - dx/2, x to 2 mm - dx/2.
    assert!((m.length - 7.5e-3).abs() < 1e-12, "{}", m.length);
    assert!((m.radius_outer - 1.75e-3).abs() < 1e-12);
    assert!((m.face_radius_outer - 1.75e-3).abs() < 1e-12);
    // The face band (one row here) has the same columns as the whole bar.
    assert!((m.face_radius_equivalent - m.radius_equivalent).abs() < 1e-12);
    // Slab half-width from the second moment: sqrt(3 <x^2>) over 8 columns at +-0.25..1.75 mm
    // is sqrt(3 * 1.3125e-6) = 1.984 mm, close to the true 2 mm (a midpoint rule).
    assert!(
        (m.radius_equivalent - (3.0f64 * 1.3125e-6).sqrt()).abs() < 1e-12,
        "{}",
        m.radius_equivalent
    );
    assert!((m.axial_velocity + 50.0).abs() < 1e-12);
    assert_eq!(m.axial_force, 0.0, "no penetration at t = 0");
    let row = bodies_csv_row(0.0, "bar", m);
    assert_eq!(row.split(',').count(), BODIES_CSV_HEADER.split(',').count());
}

#[test]
fn the_wall_force_pushes_the_bar_back_and_the_probe_follows_its_particle() {
    let scene = Scene::from_toml_str(BAR, "bar.toml").unwrap();
    let (mut s, init) = build_solver::<2>(&scene, solver_config(&scene)).unwrap();
    let axes = BodyAxes::of(&init.particles, 1, scene.geometry);
    let probe = nearest_particle(&init.particles, "top", &scene.probes[0].point).unwrap();
    assert!((probe.offset - (0.15e-3f64.powi(2) + 0.25e-3f64.powi(2)).sqrt()).abs() < 1e-12);
    s.advance_to(2e-6, |_| {}).unwrap();
    let m = &body_measures(&s, &axes, 0.5e-3)[0];
    assert!(m.axial_force > 0.0, "the wall pushes up: {}", m.axial_force);
    assert!(
        m.axial_velocity > -50.0,
        "the bar is decelerated: {}",
        m.axial_velocity
    );
    let rows = probes_csv_rows(&s, std::slice::from_ref(&probe));
    assert_eq!(rows.len(), 1);
    let cols: Vec<&str> = rows[0].split(',').collect();
    assert_eq!(cols.len(), probes_csv_header(2).split(',').count());
    assert_eq!(cols[1], "top");
    // The probe's particle (initially at y = 7.75 mm) has moved down with the bar.
    let y: f64 = cols[4].parse().unwrap();
    assert!(y < 7.75e-3, "the probe particle moved down: {y}");
}

#[test]
fn a_profile_through_the_bar_reads_its_density_and_is_empty_outside() {
    let scene = Scene::from_toml_str(BAR, "bar.toml").unwrap();
    let (s, _) = build_solver::<2>(&scene, solver_config(&scene)).unwrap();
    // From the bar's axis at mid-height out to 4 mm (the bar ends at 2 mm; 2h = 1.3 mm more).
    let rows = profile_rows(&s, "mid", &[0.0, 4e-3], &[4e-3, 4e-3], 5, scene.h());
    assert_eq!(rows.len(), 5);
    let cells = |r: &str| r.split(',').map(str::to_owned).collect::<Vec<_>>();
    let header = profiles_csv_header(2);
    let rho_col = header.split(',').position(|h| h == "rho").unwrap();
    let first = cells(&rows[0]);
    assert_eq!(first.len(), header.split(',').count());
    let rho: f64 = first[rho_col].parse().unwrap();
    let rho0 = s.state.particles.rho[0];
    assert!(
        (rho - rho0).abs() < 1e-9 * rho0,
        "uniform density read back: {rho} vs {rho0}"
    );
    // s = 4 mm: more than 2h = 1.3 mm from the nearest particle (x = 1.75 mm): no value.
    let last = cells(&rows[4]);
    assert_eq!(last[2].parse::<f64>().unwrap(), 4e-3);
    assert_eq!(last[5].parse::<f64>().unwrap(), 0.0, "weight");
    assert!(last[rho_col].is_empty(), "empty, never NaN: {:?}", rows[4]);
}

/// The bar at rest with the velocity field `expr` (component 1) and no wall.
fn bar_with_field(expr: &str) -> crate::solver::Solver<2> {
    let text = BAR
        .replace(
            "velocity = [0.0, -50.0]",
            &format!("velocity_field = {{ type = \"expression\", component = 1, expression = \"{expr}\" }}"),
        )
        .replace("[[walls]]\npoint = [0.0, 0.0]\nnormal = [0.0, 1.0]\n", "");
    let scene = Scene::from_toml_str(&text, "bar.toml").unwrap();
    build_solver::<2>(&scene, solver_config(&scene)).unwrap().0
}

#[test]
fn velocity_noise_is_zero_for_a_linear_field_and_of_order_one_for_a_checkerboard() {
    let linear = velocity_noise_ratio(&bar_with_field("3 * x - 2 * y")).unwrap();
    assert!(
        linear < 1e-9,
        "a linear field is explained by the gradient: {linear}"
    );
    // One wavelength along the bar (16 particles): the residual is the curvature term,
    // second order in k h, so halving k divides it by about 4 (cosines: zero mean).
    let smooth = velocity_noise_ratio(&bar_with_field("cos(2 * PI * y / 8e-3)")).unwrap();
    let smoother = velocity_noise_ratio(&bar_with_field("cos(PI * y / 8e-3)")).unwrap();
    assert!(smooth < 0.2 && smoother < 0.35 * smooth, "{smooth} {smoother}");
    // The odd-even pattern +-1 on the lattice: the gradient does not see it.
    let odd = velocity_noise_ratio(&bar_with_field("sin(PI * x / 0.5e-3) * sin(PI * y / 0.5e-3)")).unwrap();
    assert!(odd > 0.5, "{odd}");
    eprintln!("noise ratios: linear {linear:.2e}, smooth {smooth:.3} / {smoother:.3}, odd-even {odd:.3}");
}
