//! Raw (serde) scene -> typed [`Scene`]: names resolved, defaults filled, shapes checked;
//! every error names the file, the field and the reason.

use std::num::NonZeroUsize;
use std::path::PathBuf;

use super::build::FillCache;
use super::raw::*;
use super::schema::*;
use super::{Scene, SceneError, AXES};
use crate::geometry::Shape;
use crate::material::{self, Material};
use crate::operator::OperatorConfig;
use crate::solver::SolverConfig;

pub(super) struct Ctx<'a> {
    pub(super) source: &'a str,
}

impl Ctx<'_> {
    fn err(&self, field: impl Into<String>, reason: impl Into<String>) -> SceneError {
        SceneError {
            file: self.source.to_string(),
            field: field.into(),
            reason: reason.into(),
        }
    }

    fn shape(&self, raw: RawShape, path: &str) -> Result<Shape, SceneError> {
        let given: [(&str, bool); 7] = [
            ("min", raw.min.is_some()),
            ("max", raw.max.is_some()),
            ("centre", raw.centre.is_some()),
            ("radius", raw.radius.is_some()),
            ("inner_radius", raw.inner_radius.is_some()),
            ("axis", raw.axis.is_some()),
            ("length", raw.length.is_some()),
        ];
        // The required fields, then the optional ones.
        let (name, takes, optional): (&str, &[&str], &[&str]) = match raw.kind {
            ShapeKind::Box => ("box", &["min", "max"], &[]),
            ShapeKind::Disk => ("disk", &["centre", "radius"], &["inner_radius"]),
            ShapeKind::Sphere => ("sphere", &["centre", "radius"], &["inner_radius"]),
            ShapeKind::Cylinder => ("cylinder", &["centre", "axis", "radius", "length"], &[]),
        };
        for (field, present) in given {
            if present && !takes.contains(&field) && !optional.contains(&field) {
                let all: Vec<String> = takes
                    .iter()
                    .map(|f| (*f).to_owned())
                    .chain(optional.iter().map(|f| format!("optionally {f}")))
                    .collect();
                return Err(self.err(
                    format!("{path}.{field}"),
                    format!("not a field of a {name} (a {name} takes {})", all.join(", ")),
                ));
            }
        }
        for field in takes {
            if !given.iter().any(|(f, p)| f == field && *p) {
                return Err(self.err(
                    format!("{path}.{field}"),
                    format!("missing field `{field}` (a {name} takes {})", takes.join(", ")),
                ));
            }
        }
        let v = |o: Option<Vec<f64>>| o.unwrap_or_default();
        let s = |o: Option<f64>| o.unwrap_or(f64::NAN);
        Ok(match raw.kind {
            ShapeKind::Box => Shape::Box {
                min: v(raw.min),
                max: v(raw.max),
            },
            ShapeKind::Disk => Shape::Disk {
                centre: v(raw.centre),
                radius: s(raw.radius),
                inner_radius: raw.inner_radius.unwrap_or(0.0),
            },
            ShapeKind::Sphere => Shape::Sphere {
                centre: v(raw.centre),
                radius: s(raw.radius),
                inner_radius: raw.inner_radius.unwrap_or(0.0),
            },
            ShapeKind::Cylinder => {
                let mut axis = v(raw.axis);
                let n = axis.iter().map(|c| c * c).sum::<f64>().sqrt();
                if n > 0.0 && n.is_finite() {
                    axis.iter_mut().for_each(|c| *c /= n);
                }
                Shape::Cylinder {
                    centre: v(raw.centre),
                    axis,
                    radius: s(raw.radius),
                    length: s(raw.length),
                }
            }
        })
    }

    pub(super) fn convert(&self, raw: RawFile) -> Result<Scene, SceneError> {
        let dimension = match raw.scene.dimension {
            d @ 1..=3 => d as usize,
            d => return Err(self.err("scene.dimension", format!("must be 1, 2 or 3, got {d}"))),
        };

        let mut periodic = [None; 3];
        if let Some(p) = raw.domain.and_then(|d| d.periodic) {
            for (k, iv) in [p.x, p.y, p.z].into_iter().enumerate() {
                if let Some(iv) = iv {
                    if iv.len() != 2 {
                        return Err(self.err(
                            format!("domain.periodic.{}", AXES[k]),
                            format!("must be an interval [lo, hi], got {} numbers", iv.len()),
                        ));
                    }
                    periodic[k] = Some((iv[0], iv[1]));
                }
            }
        }

        let d = raw.discretisation;
        let discretisation = Discretisation {
            dx: d.dx,
            lattice: d.lattice,
            lattice_origin: d.lattice_origin,
            h_over_dx: d.h_over_dx,
            smoothing: d.smoothing,
            limiter: d.limiter,
            correction: d.correction,
            rcond_threshold: d
                .rcond_threshold
                .unwrap_or(OperatorConfig::default().rcond_threshold),
            neighbour_skin: d.neighbour_skin.unwrap_or(SolverConfig::default().neighbour_skin),
        };

        let t = raw.time;
        if t.cfl.is_some() && t.dt.is_some() {
            return Err(self.err(
                "time.dt",
                "give either `dt` (a fixed time step) or `cfl` (the CFL condition), not both",
            ));
        }
        let mut output_times = t.output_times.unwrap_or_default();
        output_times.sort_by(f64::total_cmp);
        let time = TimeControl {
            end: t.end,
            cfl: t.cfl.unwrap_or(0.3),
            dt: t.dt,
            output_times,
            output_every: t.output_every,
            energy_update: t.energy_update.unwrap_or_default(),
            isolated: t.isolated.unwrap_or_default(),
            max_steps: t.max_steps,
            energy_growth_limit: t
                .energy_growth_limit
                .unwrap_or(SolverConfig::default().energy_growth_limit),
        };
        if time.max_steps == Some(0) {
            return Err(self.err("time.max_steps", "must be at least 1, got 0"));
        }
        let g = time.energy_growth_limit;
        if !(g.is_finite() && g > 1.0) {
            return Err(self.err(
                "time.energy_growth_limit",
                format!(
                    "must be a finite multiple > 1 of the initial energy scale, got {}",
                    super::validate::num(g)
                ),
            ));
        }

        let mut materials = Vec::with_capacity(raw.materials.len());
        for (i, m) in raw.materials.into_iter().enumerate() {
            let path = format!("materials[{i}]");
            let inline = [
                ("rho0", m.rho0.is_some()),
                ("eos", m.eos.is_some()),
                ("strength", m.strength.is_some()),
            ];
            let material = match (&m.preset, m.rho0, m.eos, m.strength) {
                (Some(p), None, None, None) => {
                    let Some(mut mat) = material::preset(p) else {
                        return Err(self.err(
                            format!("{path}.preset"),
                            format!(
                                "unknown preset `{p}` (presets: {})",
                                material::preset_names().join(", ")
                            ),
                        ));
                    };
                    mat.name = m.name.clone();
                    mat
                }
                (Some(_), ..) => {
                    let (f, _) = inline
                        .iter()
                        .find(|(_, g)| *g)
                        .copied()
                        .unwrap_or(("preset", true));
                    return Err(self.err(
                        format!("{path}.{f}"),
                        "give either `preset` or an inline definition (rho0, eos, strength), not both",
                    ));
                }
                (None, Some(rho0), Some(eos), Some(strength)) => Material {
                    name: m.name.clone(),
                    rho0,
                    eos,
                    strength,
                },
                (None, ..) => {
                    if inline.iter().all(|(_, g)| !g) {
                        return Err(self.err(
                            path,
                            format!(
                                "needs either `preset` (one of {}) or an inline definition \
                                 (rho0, eos, strength)",
                                material::preset_names().join(", ")
                            ),
                        ));
                    }
                    let (f, _) = inline
                        .iter()
                        .find(|(_, g)| !*g)
                        .copied()
                        .unwrap_or(("rho0", false));
                    return Err(self.err(
                        format!("{path}.{f}"),
                        format!(
                            "missing field `{f}`: an inline material needs rho0, eos and strength \
                             (or give `preset`)"
                        ),
                    ));
                }
            };
            if let Some(j) = materials.iter().position(|o: &SceneMaterial| o.name == m.name) {
                return Err(self.err(
                    format!("{path}.name"),
                    format!("`{}` is already the name of materials[{j}]", m.name),
                ));
            }
            materials.push(SceneMaterial {
                name: m.name,
                preset: m.preset,
                material,
            });
        }

        let mut bodies = Vec::with_capacity(raw.bodies.len());
        for (i, b) in raw.bodies.into_iter().enumerate() {
            let path = format!("bodies[{i}]");
            let Some(material) = materials.iter().position(|m| m.name == b.material) else {
                let names: Vec<_> = materials.iter().map(|m| format!("`{}`", m.name)).collect();
                return Err(self.err(
                    format!("{path}.material"),
                    format!(
                        "no material named `{}` (materials: {})",
                        b.material,
                        if names.is_empty() {
                            "none".to_string()
                        } else {
                            names.join(", ")
                        }
                    ),
                ));
            };
            let velocity_field = match b.velocity_field {
                None => None,
                Some(f) => {
                    let fpath = format!("{path}.velocity_field");
                    let axis = |name: &str, v: i64| {
                        usize::try_from(v).map_err(|_| {
                            self.err(
                                format!("{fpath}.{name}"),
                                format!("must be an axis index 0..{}, got {v}", dimension - 1),
                            )
                        })
                    };
                    // Each type takes its own keys: a missing one is named, a foreign one
                    // refused (it would be silently ignored otherwise).
                    let kind = match f.kind {
                        FieldKind::Sine => "sine",
                        FieldKind::Expression => "expression",
                    };
                    let need = |name: &str, v: Option<f64>| {
                        v.ok_or_else(|| {
                            self.err(
                                format!("{fpath}.{name}"),
                                format!("required with type = \"{kind}\""),
                            )
                        })
                    };
                    let refuse = |name: &str, present: bool| {
                        if present {
                            Err(self.err(
                                format!("{fpath}.{name}"),
                                format!("not a key of type = \"{kind}\""),
                            ))
                        } else {
                            Ok(())
                        }
                    };
                    Some(match f.kind {
                        FieldKind::Sine => {
                            refuse("expression", f.expression.is_some())?;
                            VelocityField::Sine(SineField {
                                amplitude: need("amplitude", f.amplitude)?,
                                wavelength: need("wavelength", f.wavelength)?,
                                direction: axis(
                                    "direction",
                                    f.direction.ok_or_else(|| {
                                        self.err(
                                            format!("{fpath}.direction"),
                                            "required with type = \"sine\"",
                                        )
                                    })?,
                                )?,
                                component: axis("component", f.component)?,
                            })
                        }
                        FieldKind::Expression => {
                            refuse("amplitude", f.amplitude.is_some())?;
                            refuse("wavelength", f.wavelength.is_some())?;
                            refuse("direction", f.direction.is_some())?;
                            VelocityField::Expression {
                                expression: f.expression.ok_or_else(|| {
                                    self.err(
                                        format!("{fpath}.expression"),
                                        "required with type = \"expression\"",
                                    )
                                })?,
                                component: axis("component", f.component)?,
                            }
                        }
                    })
                }
            };
            let mut shapes = Vec::with_capacity(b.shapes.len());
            for (j, s) in b.shapes.into_iter().enumerate() {
                shapes.push(self.shape(s, &format!("{path}.shapes[{j}]"))?);
            }
            if let Some(j) = bodies.iter().position(|o: &Body| o.name == b.name) {
                return Err(self.err(
                    format!("{path}.name"),
                    format!("`{}` is already the name of bodies[{j}]", b.name),
                ));
            }
            bodies.push(Body {
                name: b.name,
                material,
                velocity: b.velocity.unwrap_or_else(|| vec![0.0; dimension]),
                velocity_field,
                shapes,
                masses: match b.masses {
                    None | Some(RawMassRule::Nominal) => MassRule::Nominal,
                    Some(RawMassRule::Lattice) => MassRule::Lattice,
                },
            });
        }

        let mut groups = Vec::with_capacity(raw.groups.len());
        for (i, g) in raw.groups.into_iter().enumerate() {
            let path = format!("groups[{i}]");
            let Some(body) = bodies.iter().position(|b| b.name == g.body) else {
                let names: Vec<_> = bodies.iter().map(|b| format!("`{}`", b.name)).collect();
                return Err(self.err(
                    format!("{path}.body"),
                    format!(
                        "no body named `{}` (bodies: {})",
                        g.body,
                        if names.is_empty() {
                            "none".to_string()
                        } else {
                            names.join(", ")
                        }
                    ),
                ));
            };
            let kind = match (g.kind, g.velocity) {
                (GroupKindName::Fixed, None) => GroupKind::Fixed,
                (GroupKindName::Fixed, Some(_)) => {
                    return Err(self.err(
                        format!("{path}.velocity"),
                        "only with kind = \"velocity\" (a fixed group has zero velocity)",
                    ))
                }
                (GroupKindName::Velocity, Some(v)) => GroupKind::Velocity(v),
                (GroupKindName::Velocity, None) => {
                    return Err(self.err(format!("{path}.velocity"), "required with kind = \"velocity\""))
                }
            };
            groups.push(Group {
                body,
                region: self.shape(g.region, &format!("{path}.region"))?,
                kind,
            });
        }

        let mut walls = Vec::with_capacity(raw.walls.len());
        for (i, w) in raw.walls.into_iter().enumerate() {
            let mut normal = w.normal;
            let n = normal.iter().map(|c| c * c).sum::<f64>().sqrt();
            if n > 0.0 && n.is_finite() {
                normal.iter_mut().for_each(|c| *c /= n);
            }
            let sliding = match w.kind.as_deref() {
                None | Some("penalty") => false,
                Some("sliding") => true,
                Some(other) => {
                    return Err(self.err(
                        format!("walls[{i}].kind"),
                        format!("must be \"penalty\" or \"sliding\", got \"{other}\""),
                    ))
                }
            };
            walls.push(Wall {
                point: w.point,
                normal,
                sliding,
            });
        }

        let output = match raw.output {
            None => Output::default(),
            Some(o) => {
                let every = match o.vtk_every_particle {
                    None => Some(NonZeroUsize::MIN),
                    Some(k) => usize::try_from(k).ok().and_then(NonZeroUsize::new),
                };
                let Some(vtk_every_particle) = every else {
                    return Err(self.err(
                        "output.vtk_every_particle",
                        format!("{} is not an integer >= 1", o.vtk_every_particle.unwrap_or(0)),
                    ));
                };
                Output {
                    vtk: o.vtk.unwrap_or(false),
                    directory: o
                        .directory
                        .map_or_else(|| Output::default().directory, PathBuf::from),
                    vtk_format: o.vtk_format.unwrap_or_default(),
                    vtk_every_particle,
                    checkpoint_every: o.checkpoint_every,
                }
            }
        };

        Ok(Scene {
            name: raw.scene.name,
            dimension,
            geometry: raw.scene.geometry.unwrap_or_default(),
            description: raw.scene.description,
            domain: SceneDomain { periodic },
            discretisation,
            time,
            viscosity: raw.viscosity,
            contact: raw.contact.and_then(|c| c.mode).unwrap_or_default(),
            hourglass: raw.stabilisation.as_ref().and_then(|s| s.hourglass),
            hourglass_reset_strain: raw.stabilisation.as_ref().and_then(|s| s.reset_strain),
            materials,
            bodies,
            groups,
            walls,
            probes: raw
                .probes
                .into_iter()
                .map(|p| Probe {
                    name: p.name,
                    point: p.point,
                })
                .collect(),
            profiles: raw
                .profiles
                .into_iter()
                .map(|p| Profile {
                    name: p.name,
                    from: p.from,
                    to: p.to,
                    points: p.points.map_or(101, |n| n as usize),
                })
                .collect(),
            output,
            source: self.source.to_string(),
            fill_cache: FillCache::default(),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_scenes::*;
    use super::super::*;
    use crate::linalg::Vect;
    use crate::operator::Correction;
    use crate::solver::{IsolatedParticles, SolverConfig};

    #[test]
    fn base_scene_values_and_defaults() {
        let s = parse(BASE).unwrap();
        assert_eq!(s.dimension, 2);
        assert_eq!(s.time.cfl, 0.3);
        assert_eq!(s.time.energy_update, EnergyUpdate::Compatible);
        assert_eq!(s.contact, ContactMode::Continuum);
        assert_eq!(s.viscosity, None);
        assert_eq!(s.output, Output::default());
        assert_eq!(s.discretisation.rcond_threshold, 1e-4);
        assert_eq!(s.materials[0].preset.as_deref(), Some("paper-steel"));
        assert_eq!(s.materials[0].material.name, "steel");
        assert_eq!(s.bodies[0].velocity, vec![0.0, 0.0]);
        assert_eq!(s.walls[0].normal, vec![0.0, 1.0]);
        assert_eq!(s.smoothing_model(), SmoothingModel::Tensor);
        assert_eq!(s.operator_config().correction, Correction::Fpm);

        let st = s.build::<2>().unwrap();
        let p = &st.particles;
        // Substrate 20 x 4 cells, bar 4 x 8 cells (square lattice, unit spacing).
        assert_eq!(p.len(), 80 + 32);
        assert!(p.body[..80].iter().all(|&b| b == 0) && p.body[80..].iter().all(|&b| b == 1));
        assert!(p.material[..80].iter().all(|&m| m == 0) && p.material[80..].iter().all(|&m| m == 1));
        assert!((p.m[0] - 7870.0).abs() < 1e-9 && (p.m[80] - 1000.0).abs() < 1e-9);
        assert!((p.g[0][(0, 0)] - 1.0 / 1.3).abs() < 1e-15 && p.g[0][(0, 1)] == 0.0);
        assert_eq!(p.v[80], Vect::<2>::new(0.0, -1.0));
        assert_eq!(p.id, (0..p.len() as u32).collect::<Vec<_>>());
        // Fixed: the bottom row of the substrate (y = -3.5), 20 particles.
        let fixed: Vec<usize> = (0..p.len()).filter(|&i| st.prescribed[i].is_some()).collect();
        assert_eq!(fixed.len(), 20);
        assert!(fixed.iter().all(|&i| (p.x[i][1] + 3.5).abs() < 1e-12));
        assert_eq!(st.prescribed[fixed[0]], Some(Vect::<2>::zeros()));
        assert_eq!(st.body_names, vec!["substrate", "bar"]);
        assert!(st.domain.is_open());
        // Deterministic.
        let again = s.build::<2>().unwrap();
        assert_eq!(again.particles.x, p.x);
        // Wrong dimension.
        assert_eq!(s.build::<3>().unwrap_err().field, "scene.dimension");
    }

    /// `[stabilisation] hourglass` is off when absent (key or table), read as given, and
    /// reaches the solver configuration.
    #[test]
    fn stabilisation_hourglass_option() {
        assert_eq!(parse(BASE).unwrap().hourglass, None);
        assert_eq!(
            parse(&edit("[time]", "[stabilisation]\n[time]"))
                .unwrap()
                .hourglass,
            None
        );
        let s = parse(&edit("[time]", "[stabilisation]\nhourglass = 0.1\n[time]")).unwrap();
        assert_eq!(s.hourglass, Some(0.1));
        assert_eq!(crate::run::solver_config(&s).hourglass, Some(0.1));
        assert_eq!(crate::run::solver_config(&parse(BASE).unwrap()).hourglass, None);
        // A scene changed in code is re-checked.
        let mut bad = s.clone();
        bad.hourglass = Some(f64::NAN);
        assert_eq!(bad.validate().unwrap_err().field, "stabilisation.hourglass");
        // The reset strain renews the hourglass reference: positive, and only with it.
        let s = parse(&edit(
            "[time]",
            "[stabilisation]\nhourglass = 0.1\nreset_strain = 0.05\n[time]",
        ))
        .unwrap();
        assert_eq!(crate::run::solver_config(&s).hourglass_reset_strain, Some(0.05));
        for (text, reason) in [
            (
                "[stabilisation]\nreset_strain = 0.05\n[time]",
                "needs `hourglass`",
            ),
            (
                "[stabilisation]\nhourglass = 0.1\nreset_strain = 0.0\n[time]",
                "> 0",
            ),
        ] {
            let e = parse(&edit("[time]", text)).unwrap_err();
            assert_eq!(e.field, "stabilisation.reset_strain", "{e}");
            assert!(e.reason.contains(reason), "{e}");
        }
    }

    /// A wall is a penalty wall unless it says `kind = "sliding"`; another kind names the
    /// field.
    #[test]
    fn wall_kind_option() {
        assert!(!parse(BASE).unwrap().walls[0].sliding);
        let with = |k: &str| {
            parse(&edit(
                "normal = [0.0, 2.0]",
                &format!("normal = [0.0, 2.0]\nkind = {k}"),
            ))
        };
        assert!(with("\"sliding\"").unwrap().walls[0].sliding);
        assert!(!with("\"penalty\"").unwrap().walls[0].sliding);
        let e = with("\"sticky\"").unwrap_err();
        assert_eq!(e.field, "walls[0].kind", "{e}");
        assert!(e.reason.contains("sliding"), "{e}");
    }

    /// `[output] checkpoint_every` is off by default, read as given, and must be positive.
    #[test]
    fn output_checkpoint_every_option() {
        assert_eq!(parse(BASE).unwrap().output.checkpoint_every, None);
        let s = parse(&edit(
            "[[walls]]",
            "[output]\ncheckpoint_every = 2.5e-9\n[[walls]]",
        ))
        .unwrap();
        assert_eq!(s.output.checkpoint_every, Some(2.5e-9));
        for bad in ["0.0", "-1e-9"] {
            let e = parse(&edit(
                "[[walls]]",
                &format!("[output]\ncheckpoint_every = {bad}\n[[walls]]"),
            ))
            .unwrap_err();
            assert_eq!(e.field, "output.checkpoint_every", "{bad}");
        }
    }

    /// `neighbour_skin` and `isolated` default to the solver's defaults, are read as given
    /// and reach the solver configuration; a wrong `isolated` value names its field.
    #[test]
    fn neighbour_skin_and_isolated_options() {
        let base = parse(BASE).unwrap();
        let cfg = crate::run::solver_config(&base);
        assert_eq!(cfg.neighbour_skin, SolverConfig::default().neighbour_skin);
        assert_eq!(cfg.isolated, IsolatedParticles::Stop);
        let s = parse(&edit(
            "correction = \"fpm\"",
            "correction = \"fpm\"\nneighbour_skin = 0.0",
        ))
        .unwrap();
        assert_eq!(crate::run::solver_config(&s).neighbour_skin, 0.0);
        let s = parse(&edit("end = 1.0", "end = 1.0\nisolated = \"ballistic\"")).unwrap();
        assert_eq!(
            crate::run::solver_config(&s).isolated,
            IsolatedParticles::Ballistic
        );
        let e = parse(&edit("end = 1.0", "end = 1.0\nisolated = \"fly\"")).unwrap_err();
        assert!(e.field.contains("isolated"), "{e}");
    }

    /// `[output] vtk_format` and `vtk_every_particle`: defaults, values as given, and a wrong
    /// value named with its field.
    #[test]
    fn output_vtk_format_and_every_particle() {
        let with = |keys: &str| parse(&format!("{BASE}\n[output]\nvtk = true\n{keys}\n"));
        let s = with("").unwrap();
        assert_eq!(s.output.vtk_format, crate::output::VtkFormat::Binary);
        assert_eq!(s.output.vtk_every_particle.get(), 1);
        let s = with("vtk_format = \"ascii\"\nvtk_every_particle = 4").unwrap();
        assert_eq!(s.output.vtk_format, crate::output::VtkFormat::Ascii);
        assert_eq!(s.output.vtk_every_particle.get(), 4);
        let e = with("vtk_format = \"hdf5\"").unwrap_err();
        assert!(e.field.contains("output.vtk_format"), "{e}");
        for bad in ["0", "-2"] {
            let e = with(&format!("vtk_every_particle = {bad}")).unwrap_err();
            assert_eq!(e.field, "output.vtk_every_particle", "{e}");
            assert!(e.reason.contains(bad), "{e}");
        }
        let e = with("vtk_every_particle = 1.5").unwrap_err();
        assert!(e.field.contains("output.vtk_every_particle"), "{e}");
    }
}
