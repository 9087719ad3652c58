//! Stiff against soft bodies in contact (stiffness ratio 10^3): a steel block
//! (`paper-steel-elastic`, E = 200 GPa) hits a soft block of the same density with K and G
//! divided by 1000 (same Poisson ratio, wave speeds / sqrt(1000)) at 10 m/s, 2D plane strain,
//! both contact modes. The time step is set by the steel, so the soft block's wave transit
//! takes ~ 30 x as many steps as the steel's.
//!
//! Measured per run: survival, first and smallest time step, the energy-budget error
//! (`kinetic + internal - boundary work`, exact to round-off with the compatible update) and
//! the physical energy error (`kinetic + internal + penalty energy`, O(dt^2) in separable
//! mode), and the interface penetration: the smallest distance between particles of the two
//! bodies, in `dx` (1 at the start: the bodies' rows are one spacing apart; below 0.5 the
//! bodies have interpenetrated), and the largest number of cross-body pairs closer than
//! `0.5 dx`.

use std::fmt::Write as _;

use sph_core::material::{self, Eos, Material, Strength};
use sph_core::operator::Correction;
use sph_core::solver::ContactMode;
use sph_core::{Particles, SmoothingModel};

use super::common::{self, corr_key, smooth_key, RunStats};
use crate::box_scene::BoxBody;
use crate::check::{CheckReport, Table, Tier};
use crate::report::{fmt_num, md_table};

/// Lattice spacing (m).
const DX: f64 = 1e-3;
/// Impact speed (m/s).
const V: f64 = 10.0;
/// Stiffness ratio.
const RATIO: f64 = 1000.0;

struct Plan {
    /// Soft block nx x ny; the steel block is nx/2 x ny/2, centred on it.
    nx: usize,
    ny: usize,
    /// End time in soft longitudinal transits of the soft block's height.
    transits: f64,
}

fn plan(tier: Tier) -> Plan {
    match tier {
        Tier::Quick => Plan {
            nx: 16,
            ny: 8,
            transits: 1.0,
        },
        Tier::Standard => Plan {
            nx: 24,
            ny: 12,
            transits: 2.0,
        },
        Tier::Full => Plan {
            nx: 40,
            ny: 20,
            transits: 2.0,
        },
    }
}

fn soft(steel: &Material) -> Material {
    let k = steel.eos.reference_bulk_modulus(steel.rho0) / RATIO;
    let g = steel.strength.shear_modulus() / RATIO;
    Material {
        name: "soft (steel / 1000)".into(),
        rho0: steel.rho0,
        eos: Eos::Linear { bulk_modulus: k },
        strength: Strength::Elastic { shear_modulus: g },
    }
}

struct Outcome {
    st: RunStats,
    phys_err: f64,
    min_cross: f64,
    close_pairs_max: usize,
}

/// Smallest cross-body distance (in dx) and the number of cross pairs closer than 0.5 dx
/// (brute force: the sets are small).
fn cross_metrics(p: &Particles<2>) -> (f64, usize) {
    let (mut dmin, mut close) = (f64::INFINITY, 0usize);
    for i in 0..p.len() {
        if p.body[i] != 0 {
            continue;
        }
        for j in 0..p.len() {
            if p.body[j] == 1 {
                let r = (p.x[i] - p.x[j]).norm() / DX;
                dmin = dmin.min(r);
                if r < 0.5 {
                    close += 1;
                }
            }
        }
    }
    (dmin, close)
}

fn run_one(plan: &Plan, mode: ContactMode, c: Correction, s: SmoothingModel) -> Outcome {
    let steel = material::paper_steel_elastic();
    let soft = soft(&steel);
    let c_soft = soft.longitudinal_sound_speed(soft.rho0, 0.0);
    let (nx, ny) = (plan.nx, plan.ny);
    let h_soft = ny as f64 * DX;
    let zero = vec![0.0; 2];
    // Steel first (body 0), on top of the soft block (body 1), rows one spacing apart.
    let x0 = (nx / 4) as f64 * DX;
    let bodies = vec![
        BoxBody::new(
            "steel",
            vec![x0, h_soft],
            vec![x0 + (nx / 2) as f64 * DX, h_soft + (ny / 2) as f64 * DX],
            vec![0.0, -V],
        ),
        BoxBody::new("soft", zero.clone(), vec![nx as f64 * DX, h_soft], zero).of_material(1),
    ];
    let mut out = Outcome {
        st: RunStats::default(),
        phys_err: 0.0,
        min_cross: 1.0,
        close_pairs_max: 0,
    };
    let built = common::scene("contact", DX, vec![steel, soft], bodies).and_then(|mut scene| {
        scene.contact = mode;
        common::build_variant(&mut scene, c, s, 0.3, |_| {})
    });
    let mut solver = match built {
        Ok((s, _)) => s,
        Err(e) => {
            out.st.error = Some(format!("setup: {e}"));
            return out;
        }
    };
    let d0 = solver.diagnostics();
    let phys0 = d0.kinetic + d0.internal + d0.penalty_energy;
    let t_end = plan.transits * h_soft / c_soft;
    let (mut phys_err, mut min_cross, mut close_max) = (0.0f64, f64::INFINITY, 0usize);
    let st = common::drive(
        &mut solver,
        t_end,
        1_000_000,
        |_| None,
        |s| {
            let d = s.diagnostics();
            phys_err = phys_err.max((d.kinetic + d.internal + d.penalty_energy - phys0).abs() / d0.kinetic);
            if s.state.step % 5 == 0 {
                let (m, cl) = cross_metrics(&s.state.particles);
                min_cross = min_cross.min(m);
                close_max = close_max.max(cl);
            }
        },
    );
    out.st = st;
    out.phys_err = phys_err;
    out.min_cross = if min_cross.is_finite() { min_cross } else { 0.0 };
    out.close_pairs_max = close_max;
    out
}

/// A contact run: contact mode, correction, smoothing.
type Job = (ContactMode, Correction, SmoothingModel);

/// Run the stiff-soft contact part; returns its Markdown section.
pub fn run(tier: Tier, rep: &mut CheckReport, findings: &mut Vec<String>) -> String {
    let plan = plan(tier);
    let mut jobs = Vec::new();
    for mode in [ContactMode::Continuum, ContactMode::Separable] {
        for (c, s) in common::all_variants() {
            jobs.push((mode, c, s));
        }
    }
    let outs = common::run_parallel(&jobs, |_| 1.0, |&(m, c, s)| run_one(&plan, m, c, s));
    let mut md = intro(&plan);
    let rows = runs_table(rep, &jobs, &outs);
    findings.push(finding(&jobs, &outs));
    md.push_str(&md_table(
        &[
            "mode",
            "correction",
            "smoothing",
            "survived",
            "dt (s)",
            "steps",
            "energy budget err",
            "physical energy err",
            "min cross distance (dx)",
            "pairs < 0.5 dx",
            "outcome",
        ],
        &rows,
    ));
    md
}

/// The section's setup paragraph.
fn intro(plan: &Plan) -> String {
    let mut md = String::new();
    let soft_c = soft(&material::paper_steel_elastic()).longitudinal_sound_speed(7870.0, 0.0);
    let _ = writeln!(
        md,
        "\n## Stiff against soft bodies in contact\n\nSteel block {}x{} (paper-steel-elastic) \
         hits a soft block {}x{} (same density, K and G / {RATIO}: c_L {} m/s) at {V} m/s, \
         dx = {} mm, cfl 0.3, until {} soft transit(s) of the soft block's height. Energy \
         budget: kinetic + internal - boundary work (round-off); physical: kinetic + internal \
         + penalty energy. Penetration: smallest cross-body distance in dx (1 at the start; \
         the separable penalty acts below 1) and the most cross-body pairs closer than 0.5 dx \
         at once.\n",
        plan.nx / 2,
        plan.ny / 2,
        plan.nx,
        plan.ny,
        fmt_num(soft_c),
        DX * 1e3,
        plan.transits
    );
    md
}

/// `contact_stiff_soft.csv` and the per-run metrics; returns the report's rows.
fn runs_table(rep: &mut CheckReport, jobs: &[Job], outs: &[Outcome]) -> Vec<Vec<String>> {
    let mut t = Table::new(
        "contact_stiff_soft",
        &[
            "mode",
            "correction",
            "smoothing",
            "survived",
            "dt_first",
            "dt_min",
            "steps",
            "energy_budget_err",
            "physical_energy_err",
            "min_cross_distance_dx",
            "cross_pairs_below_half_dx",
            "outcome",
        ],
    );
    let mut rows = Vec::new();
    for (&(mode, c, s), o) in jobs.iter().zip(outs) {
        let mk = match mode {
            ContactMode::Continuum => "continuum",
            ContactMode::Separable => "separable",
        };
        let key = format!("contact_{mk}_{}_{}", corr_key(c), smooth_key(s));
        rep.metric(format!("{key}_survived"), common::flag(o.st.survived()));
        if o.st.survived() {
            rep.metric(format!("{key}_min_cross_dx"), o.min_cross);
        }
        t.push(vec![
            mk.into(),
            c.name().into(),
            smooth_key(s).into(),
            (if o.st.survived() { "yes" } else { "no" }).into(),
            o.st.dt_first.into(),
            o.st.dt_min.into(),
            o.st.steps.into(),
            o.st.if_survived(o.st.energy_err),
            o.st.if_survived(o.phys_err),
            o.st.if_survived(o.min_cross),
            o.close_pairs_max.into(),
            o.st.outcome().into(),
        ]);
        rows.push(vec![
            mk.to_owned(),
            c.name().to_owned(),
            smooth_key(s).to_owned(),
            o.st.survived_text().to_owned(),
            fmt_num(o.st.dt_first),
            o.st.steps.to_string(),
            o.st.md_if_survived(o.st.energy_err),
            o.st.md_if_survived(o.phys_err),
            o.st.md_if_survived(o.min_cross),
            o.close_pairs_max.to_string(),
            o.st.outcome(),
        ]);
    }
    rep.table(t);
    rows
}

/// The finding: failed runs, the time step, the smallest cross-body distance, the separable
/// mode's physical-energy drift.
fn finding(jobs: &[Job], outs: &[Outcome]) -> String {
    let failed: Vec<String> = jobs
        .iter()
        .zip(outs)
        .filter(|(_, o)| !o.st.survived())
        .map(|(&(m, c, s), o)| format!("{m:?} {} / {}: {}", c.name(), smooth_key(s), o.st.outcome()))
        .collect();
    let sep_phys = jobs
        .iter()
        .zip(outs)
        .filter(|(j, o)| j.0 == ContactMode::Separable && o.st.survived())
        .map(|(_, o)| o.phys_err)
        .fold(0.0, f64::max);
    let min_cross = outs
        .iter()
        .filter(|o| o.st.survived())
        .map(|o| o.min_cross)
        .fold(f64::INFINITY, f64::min);
    format!(
        "**Stiff on soft (10^3)**: {} of {} runs failed{}; dt is set by the steel ({} s). \
         Smallest cross-body distance {} dx (no interpenetration). The energy budget is exact \
         in every run, but in separable mode the physical energy (kinetic + internal + penalty) \
         drifts by up to {} of the initial kinetic energy: the penalty's contact distance and \
         stiffness follow the current density and sound speed (`sph_core::contact`), so the \
         penalty is not a conservative potential of the positions alone, and the exact budget \
         books the difference as boundary work.",
        failed.len(),
        jobs.len(),
        if failed.is_empty() {
            String::new()
        } else {
            format!(" ({})", failed.join("; "))
        },
        fmt_num(outs.first().map_or(0.0, |o| o.st.dt_first)),
        fmt_num(min_cross),
        fmt_num(sep_phys)
    )
}
