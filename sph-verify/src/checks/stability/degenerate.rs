//! Part 3 of `stability`: degenerate neighbourhoods (a lone particle next to a block, a
//! collinear row, a two-particle fragment). The operator is built on the point set (fallbacks
//! counted) and a few solver steps are taken.
//!
//! The point sets are no lattice: each run's scene is a row of as many lattice particles
//! (their mass, density, smoothing and ids), whose positions [`build_solver_with`] then
//! moves onto the set.

use std::fmt::Write as _;

use sph_core::material;
use sph_core::operator::{build_from_tensors, Correction, OperatorConfig};
use sph_core::run::build_solver_with;
use sph_core::{Domain, Mat, SmoothingModel, Vect};

use super::{common, DX, ETA, V0};
use crate::box_scene::BoxBody;
use crate::check::{CheckReport, Table};
use crate::report::md_table;

/// One run: a point set with one correction.
struct DegenerateRow {
    case: &'static str,
    correction: Correction,
    particles: usize,
    op_fallbacks: usize,
    solver_fallbacks: u64,
    steps: u64,
    error: Option<String>,
}

impl DegenerateRow {
    fn ok(&self) -> bool {
        match &self.error {
            // Continued: the fallbacks are counted (zero is legitimate for `none`, which has no
            // correction to fall back from, and for a neighbourhood that stays well-posed).
            None => true,
            Some(e) => e.contains("step ") && e.contains("t = ") && e.contains("particle"),
        }
    }
}

/// The point sets, by name.
fn degenerate_sets() -> Vec<(&'static str, Vec<Vect<2>>)> {
    let mut lone = Vec::new();
    for j in 0..5 {
        for i in 0..5 {
            lone.push(Vect::<2>::new(i as f64 * DX, j as f64 * DX));
        }
    }
    // Just inside the support of the right column only.
    lone.push(Vect::<2>::new(4.0 * DX + 2.2 * DX, 2.0 * DX));
    let row: Vec<Vect<2>> = (0..8).map(|i| Vect::<2>::new(i as f64 * DX, 0.0)).collect();
    let pair = vec![Vect::<2>::new(0.0, 0.0), Vect::<2>::new(DX, 0.0)];
    vec![
        ("lone particle next to a block", lone),
        ("collinear row", row),
        ("two-particle fragment", pair),
    ]
}

/// The solver on the point set `x` (correction `c`, tensor smoothing, cfl 0.3): a scene of
/// one row of `x.len()` particles of `paper_steel_elastic`, moved onto `x`, with the velocity
/// `V0 (sin 0.7 k, cos 1.3 k)` of particle `k`.
fn solver_on(x: &[Vect<2>], c: Correction) -> Result<sph_core::solver::Solver<2>, String> {
    let row = BoxBody::new(
        "points",
        vec![0.0, 0.0],
        vec![x.len() as f64 * DX, DX],
        vec![0.0; 2],
    );
    let mut scene = common::scene("degenerate", DX, vec![material::paper_steel_elastic()], vec![row])?;
    scene.discretisation.correction = c;
    scene.validate().map_err(|e| e.to_string())?;
    let cfg = common::config(c, SmoothingModel::Tensor, 0.3);
    let (solver, _) = build_solver_with::<2>(&scene, cfg, |init| {
        let p = &mut init.particles;
        assert_eq!(p.len(), x.len(), "one lattice particle per point");
        for (k, xi) in x.iter().enumerate() {
            p.x[k] = *xi;
            p.v[k] = Vect::<2>::new(V0 * (k as f64 * 0.7).sin(), V0 * (k as f64 * 1.3).cos());
        }
    })
    .map_err(|e| e.to_string())?;
    Ok(solver)
}

/// The operator's fallbacks on `x` and up to `steps` solver steps.
fn degenerate_one(case: &'static str, x: &[Vect<2>], c: Correction, steps: usize) -> DegenerateRow {
    let np = x.len();
    let h = ETA * DX;
    let vol = vec![DX * DX; np];
    let g = vec![Mat::<2>::identity() / h; np];
    let opcfg = OperatorConfig {
        correction: c,
        ..Default::default()
    };
    let op = build_from_tensors(x, &vol, &g, &Domain::open(), opcfg);
    let mut row = DegenerateRow {
        case,
        correction: c,
        particles: np,
        op_fallbacks: op.fallbacks.total(),
        solver_fallbacks: 0,
        steps: 0,
        error: None,
    };
    let mut solver = match solver_on(x, c) {
        Ok(s) => s,
        Err(e) => {
            row.error = Some(e);
            return row;
        }
    };
    for _ in 0..steps {
        if let Err(e) = solver.step() {
            row.error = Some(e.to_string());
            break;
        }
    }
    row.steps = solver.state.step;
    row.solver_fallbacks = solver.fallbacks_total;
    row
}

/// Run the part (`steps` solver steps per run): its metrics and table into `rep`; returns its
/// Markdown section and whether every case was handled.
pub fn run(steps: usize, rep: &mut CheckReport) -> (String, bool) {
    let mut deg = Vec::new();
    for (case, x) in degenerate_sets() {
        for c in Correction::ALL {
            deg.push(degenerate_one(case, &x, c, steps));
        }
    }
    let deg_fallbacks: usize = deg.iter().map(|d| d.op_fallbacks).sum();
    let deg_ok = deg.iter().all(DegenerateRow::ok);
    rep.metric("degenerate_fallbacks_counted", deg_fallbacks as f64);
    rep.metric(
        "degenerate_cases_failed",
        deg.iter().filter(|d| !d.ok()).count() as f64,
    );
    let mut md = String::new();
    let _ = writeln!(
        md,
        "\n## Degenerate neighbourhoods\n\nOperator built with `build_from_tensors` \
         (scalar `G = I/h`), then up to {steps} solver steps (tensor smoothing, cfl 0.3).\n",
    );
    let rows: Vec<Vec<String>> = deg
        .iter()
        .map(|d| {
            vec![
                d.case.to_owned(),
                d.correction.name().to_owned(),
                d.particles.to_string(),
                d.op_fallbacks.to_string(),
                d.solver_fallbacks.to_string(),
                d.steps.to_string(),
                d.error.clone().unwrap_or_else(|| "continued".into()),
                if d.ok() { "yes" } else { "**no**" }.to_owned(),
            ]
        })
        .collect();
    md.push_str(&md_table(
        &[
            "case",
            "correction",
            "particles",
            "operator fallbacks",
            "solver fallback particle-steps",
            "steps",
            "outcome",
            "ok",
        ],
        &rows,
    ));
    let mut t = Table::new(
        "degenerate",
        &[
            "case",
            "correction",
            "particles",
            "op_fallbacks",
            "solver_fallbacks",
            "steps",
            "error",
        ],
    );
    for d in &deg {
        t.push(vec![
            d.case.into(),
            d.correction.name().into(),
            d.particles.into(),
            d.op_fallbacks.into(),
            d.solver_fallbacks.into(),
            d.steps.into(),
            d.error.clone().unwrap_or_default().into(),
        ]);
    }
    rep.table(t);
    (md, deg_ok)
}
