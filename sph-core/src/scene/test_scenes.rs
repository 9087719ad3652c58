//! Scenes shared by the tests of the scene modules.

use super::{Scene, SceneError};

pub(super) const CASES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../cases");

/// A small valid 2D scene: a bar on a substrate, fixed bottom row, a wall below.
pub(super) const BASE: &str = r#"
[scene]
name = "base"
dimension = 2
description = "test scene"

[discretisation]
dx = 1.0
lattice = "square"
h_over_dx = 1.3
smoothing = "tensor"
correction = "fpm"

[time]
end = 1.0
output_times = [0.5]

[[materials]]
name = "steel"
preset = "paper-steel"

[[materials]]
name = "soft"
rho0 = 1000.0
eos = { type = "linear", bulk_modulus = 1e9 }
strength = { type = "elastic", shear_modulus = 1e8 }

[[bodies]]
name = "substrate"
material = "steel"
shapes = [ { type = "box", min = [-10.0, -4.0], max = [10.0, 0.0] } ]

[[bodies]]
name = "bar"
material = "soft"
velocity = [0.0, -1.0]
shapes = [ { type = "box", min = [-2.0, 0.0], max = [2.0, 8.0] } ]

[[groups]]
body = "substrate"
region = { type = "box", min = [-10.0, -4.0], max = [10.0, -3.0] }
kind = "fixed"

[[walls]]
point = [0.0, -4.0]
normal = [0.0, 2.0]
"#;

pub(super) fn parse(text: &str) -> Result<Scene, SceneError> {
    Scene::from_toml_str(text, "test.toml")
}

/// Replace the first occurrence of `from` in BASE by `to` (panics if absent: a test typo).
pub(super) fn edit(from: &str, to: &str) -> String {
    assert!(BASE.contains(from), "BASE does not contain {from:?}");
    BASE.replacen(from, to, 1)
}

pub(super) fn build_any(scene: &Scene) -> Result<(usize, f64), SceneError> {
    fn go<const D: usize>(s: &Scene) -> Result<(usize, f64), SceneError> {
        let st = s.build::<D>()?;
        assert_eq!(st.prescribed.len(), st.particles.len());
        assert_eq!(st.body_names.len(), s.bodies.len());
        Ok((st.particles.len(), st.particles.m.iter().sum()))
    }
    match scene.dimension {
        1 => go::<1>(scene),
        2 => go::<2>(scene),
        _ => go::<3>(scene),
    }
}
