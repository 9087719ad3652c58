//! Tension: where SPH's tensile instability shows up as clumping and numerical fracture.
//!
//! * **Bar**: a `paper-steel` bar (2D plane strain, `L x W`) pulled at both ends: the two end
//!   columns on each side move with a prescribed `±V_END` along the bar and the interior
//!   starts with the matching linear field `v_x = eps_dot (x - x_c)` (no start-up wave), until
//!   a nominal strain `STRAIN_END`. It yields (Y = 1.2 GPa at strain 0.6 %) and necks: a neck is
//!   physics, a break into pieces or clumps along the bar is not.
//! * **Rubber rings** (Gray, Monaghan & Swift 2001): inner radius 3 cm, outer 4 cm,
//!   E = 1e7 Pa, nu = 0.3975, rho = 1 (K = 1.63e7 Pa, c0 = sqrt(K / rho) = 4032 m/s), elastic,
//!   each ring moving at 0.059 c0 towards the other, with a gap of one spacing between them.
//!   Separable contact (each ring has its own operator; the rings can bounce apart as in the
//!   paper; continuum coupling would glue them). Run to `RING_T_END`, about the time at which
//!   the rings separate again (half an ovalisation period, ~ 160 us, after contact).
//!
//! Metrics, sampled every `1/SAMPLES` of the run and the worst kept: **clumping** = fraction of
//! neighbour pairs (same body) closer than 0.5 dx, and the smallest pair distance / dx;
//! **fracture** = connected components of the neighbour graph (`crate::impact_metrics`; intact:
//! 1 for the bar, 2 for the rings, which share no pairs in separable mode), particles in
//! fragments of fewer than 5, and interior particles (initially at least 90 % of the largest
//! neighbour count) with fewer than half their initial neighbours.

use std::fmt::Write as _;

use crate::impact_metrics::{impact_metrics, ImpactGeometry};
use sph_core::material;
use sph_core::operator::Correction;
use sph_core::run::build_solver;
use sph_core::solver::{ContactMode, Solver};
use sph_core::{smoothing, SmoothingModel, Vect};

use super::common::{self, corr_key, smooth_key, RunStats};
use crate::box_scene::BoxBody;
use crate::check::{CheckReport, Table, Tier};
use crate::plot::{self, ColourMode};
use crate::report::{fmt_num, md_table};

/// Bar end speed (m/s).
const V_END: f64 = 200.0;
/// Nominal strain at the end of the bar run.
const STRAIN_END: f64 = 0.4;
/// Bar lattice spacing (m).
const BAR_DX: f64 = 1e-4;
/// Ring geometry and material (Gray, Monaghan & Swift 2001).
const R_IN: f64 = 0.03;
const R_OUT: f64 = 0.04;
const RING_E: f64 = 1e7;
const RING_NU: f64 = 0.3975;
const RING_RHO: f64 = 1.0;
/// Ring speed in units of c0.
const RING_MACH: f64 = 0.059;
/// Samples of the metrics over a run.
const SAMPLES: u64 = 10;
/// Hourglass coefficient of the stabilised runs (as the impact check).
const HG: f64 = 0.1;

/// Which tension case.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Case {
    /// Bar in uniaxial tension.
    Bar,
    /// Colliding rubber rings.
    Rings,
}

impl Case {
    fn name(self) -> &'static str {
        match self {
            Case::Bar => "bar",
            Case::Rings => "rings",
        }
    }
    fn intact_fragments(self) -> usize {
        match self {
            Case::Bar => 1,
            Case::Rings => 2,
        }
    }
}

struct Plan {
    bar: (usize, usize),
    /// Particles across the ring's width (1 cm).
    ring_across: usize,
    ring_t_end: f64,
}

fn plan(tier: Tier) -> Plan {
    match tier {
        Tier::Quick => Plan {
            bar: (40, 6),
            ring_across: 3,
            ring_t_end: 200e-6,
        },
        Tier::Standard => Plan {
            bar: (60, 10),
            ring_across: 5,
            ring_t_end: 300e-6,
        },
        Tier::Full => Plan {
            bar: (100, 16),
            ring_across: 8,
            ring_t_end: 300e-6,
        },
    }
}

/// The worst values of the tension metrics over a run.
#[derive(Clone, Debug, Default)]
struct Worst {
    clump_fraction: f64,
    min_spacing: f64,
    fragments: usize,
    debris: usize,
    interior_starved: usize,
    final_fragments: usize,
}

struct Outcome {
    st: RunStats,
    worst: Worst,
    particles: usize,
    /// Final positions (mm) and neighbour count over the initial count, for the figure.
    xy: Vec<(f64, f64)>,
    support: Vec<f64>,
}

/// Clumping and fracture metrics of one state; `n0` holds the initial neighbour count by id.
fn sample(s: &Solver<2>, dx: f64, n0: &[usize], interior: &[bool], w: &mut Worst) {
    let p = &s.state.particles;
    let nl = s.neighbours();
    let (mut close, mut pairs, mut starved) = (0usize, 0usize, 0usize);
    for i in 0..p.len() {
        for &j in nl.of(i) {
            let j = j as usize;
            if j != i && p.body[j] == p.body[i] {
                pairs += 1;
                if (p.x[j] - p.x[i]).norm() < 0.5 * dx {
                    close += 1;
                }
            }
        }
        let id = p.id[i] as usize;
        if interior[id] && 2 * nl.count(i) < n0[id] {
            starved += 1;
        }
    }
    let aspect: Vec<f64> = p.g.iter().map(smoothing::aspect_ratio).collect();
    let x0: Vec<Vect<2>> = vec![Vect::<2>::zeros(); p.len()];
    let geo = ImpactGeometry::<2> {
        bar: 0,
        substrate: None,
        lateral_centre: [0.0, 0.0],
        target_top: 0.0,
        dx,
        bar_radius: 0.0,
    };
    let m = impact_metrics(&p.x, &p.id, &p.body, &x0, s.pressure(), &aspect, nl, 1.0, &geo);
    w.clump_fraction = w.clump_fraction.max(close as f64 / pairs.max(1) as f64);
    w.min_spacing = w.min_spacing.min(m.min_spacing);
    w.fragments = w.fragments.max(m.fragments);
    w.debris = w.debris.max(m.debris_particles);
    w.interior_starved = w.interior_starved.max(starved);
    w.final_fragments = m.fragments;
}

/// The solver of a run, with its lattice spacing and end time, from its scene: the bar a box,
/// the rings two annuli (disks with `inner_radius`).
fn setup(
    plan: &Plan,
    case: Case,
    c: Correction,
    s: SmoothingModel,
    hg: Option<f64>,
) -> Result<(Solver<2>, f64, f64), String> {
    match case {
        Case::Bar => {
            let (nx, ny) = plan.bar;
            let l = nx as f64 * BAR_DX;
            let xc = 0.5 * l;
            let eps_dot = 2.0 * V_END / l;
            let zero = vec![0.0; 2];
            let bar = BoxBody::new("bar", zero.clone(), vec![l, ny as f64 * BAR_DX], zero);
            let mut scene = common::scene("tension-bar", BAR_DX, vec![material::paper_steel()], vec![bar])?;
            scene.hourglass = hg;
            let (solver, _) = common::build_variant(&mut scene, c, s, 0.3, |init| {
                common::set_velocity(init, 0, |x| Vect::<2>::new(eps_dot * (x[0] - xc), 0.0));
                // Two columns at each end pulled apart at +-V_END.
                init.prescribed = init
                    .particles
                    .x
                    .iter()
                    .map(|x| {
                        if x[0] < 2.0 * BAR_DX {
                            Some(Vect::<2>::new(-V_END, 0.0))
                        } else if x[0] > l - 2.0 * BAR_DX {
                            Some(Vect::<2>::new(V_END, 0.0))
                        } else {
                            None
                        }
                    })
                    .collect();
            })?;
            let t_end = STRAIN_END * l / (2.0 * V_END);
            Ok((solver, BAR_DX, t_end))
        }
        Case::Rings => {
            let mat = common::elastic_material("rubber-gms2001", RING_RHO, RING_E, RING_NU);
            let k = mat.eos.reference_bulk_modulus(RING_RHO);
            let v = RING_MACH * (k / RING_RHO).sqrt();
            let dx = (R_OUT - R_IN) / plan.ring_across as f64;
            let xc = R_OUT + dx;
            let rings = vec![
                BoxBody::annulus("left", vec![-xc, 0.0], R_IN, R_OUT, vec![v, 0.0]),
                BoxBody::annulus("right", vec![xc, 0.0], R_IN, R_OUT, vec![-v, 0.0]),
            ];
            let mut scene = common::scene("tension-rings", dx, vec![mat], rings)?;
            scene.discretisation.correction = c;
            scene.hourglass = hg;
            scene.contact = ContactMode::Separable;
            scene.validate().map_err(|e| e.to_string())?;
            let mut cfg = common::config(c, s, 0.3);
            cfg.contact = ContactMode::Separable;
            cfg.hourglass = hg;
            let (mut solver, _) = build_solver::<2>(&scene, cfg).map_err(|e| e.to_string())?;
            solver.discard_last_good();
            Ok((solver, dx, plan.ring_t_end))
        }
    }
}

fn run_one(plan: &Plan, case: Case, c: Correction, s: SmoothingModel, hg: Option<f64>) -> Outcome {
    let mut out = Outcome {
        st: RunStats::default(),
        worst: Worst {
            min_spacing: f64::INFINITY,
            ..Default::default()
        },
        particles: 0,
        xy: Vec::new(),
        support: Vec::new(),
    };
    let (mut solver, dx, t_end) = match setup(plan, case, c, s, hg) {
        Ok(x) => x,
        Err(e) => {
            out.st.error = Some(format!("setup: {e}"));
            return out;
        }
    };
    let np = solver.len();
    out.particles = np;
    let mut n0 = vec![0usize; np];
    {
        let p = &solver.state.particles;
        for i in 0..np {
            n0[p.id[i] as usize] = solver.neighbours().count(i);
        }
    }
    let nmax = n0.iter().copied().max().unwrap_or(0);
    let interior: Vec<bool> = n0.iter().map(|&k| 10 * k >= 9 * nmax).collect();
    let mut w = out.worst.clone();
    sample(&solver, dx, &n0, &interior, &mut w);
    let mut next = 1u64;
    let st = common::drive(
        &mut solver,
        t_end,
        500_000,
        |_| None,
        |sv| {
            if sv.state.t >= next as f64 * t_end / SAMPLES as f64 * (1.0 - 1e-9) {
                next += 1;
                sample(sv, dx, &n0, &interior, &mut w);
            }
        },
    );
    if !st.survived() {
        // The state at the failure, for the record (the guard has already named the cause).
        sample(&solver, dx, &n0, &interior, &mut w);
    }
    if !w.min_spacing.is_finite() {
        w.min_spacing = 0.0;
    }
    let p = &solver.state.particles;
    for i in 0..p.len() {
        out.xy.push((p.x[i][0] * 1e3, p.x[i][1] * 1e3));
        let k0 = n0[p.id[i] as usize].max(1);
        out.support.push(solver.neighbours().count(i) as f64 / k0 as f64);
    }
    out.st = st;
    out.worst = w;
    out
}

/// One run of the part: case, correction, smoothing, hourglass coefficient.
type Job = (Case, Correction, SmoothingModel, Option<f64>);

/// Every variant of both cases, with and without hourglass control.
fn jobs() -> Vec<Job> {
    let mut jobs = Vec::new();
    for case in [Case::Bar, Case::Rings] {
        for c in [Correction::Fpm, Correction::None] {
            for s in [SmoothingModel::ConstantScalar, SmoothingModel::Tensor] {
                for hg in [None, Some(HG)] {
                    jobs.push((case, c, s, hg));
                }
            }
        }
    }
    jobs
}

/// The section's opening paragraph: the cases and their parameters.
fn intro(plan: &Plan) -> String {
    let ring_k = RING_E / (3.0 * (1.0 - 2.0 * RING_NU));
    let c0 = (ring_k / RING_RHO).sqrt();
    let mut md = String::new();
    let _ = writeln!(
        md,
        "\n## Tension: bar and colliding rubber rings\n\nBar: paper-steel {}x{} (dx = {} mm), \
         end columns at ±{V_END} m/s, interior v_x = eps_dot (x - x_c), to nominal strain \
         {STRAIN_END}; continuum. Rings (Gray, Monaghan & Swift 2001): r = 3-4 cm, E = 1e7 Pa, \
         nu = {RING_NU}, rho = 1, K = {} Pa, c0 = {} m/s, each ring at {RING_MACH} c0 = {} m/s, \
         {} particles across the ring width, separable contact, to t = {} us. cfl 0.3. Worst \
         values over {SAMPLES} samples; intact = 1 fragment (bar), 2 (rings). \"hg\": hourglass \
         control alpha = {HG}.\n",
        plan.bar.0,
        plan.bar.1,
        BAR_DX * 1e3,
        fmt_num(ring_k),
        fmt_num(c0),
        fmt_num(RING_MACH * c0),
        plan.ring_across,
        plan.ring_t_end * 1e6
    );
    md
}

/// The runs' metrics and CSV table into `rep`; returns the rows of the Markdown table.
fn record(rep: &mut CheckReport, jobs: &[Job], outs: &[Outcome]) -> Vec<Vec<String>> {
    let mut t = Table::new(
        "tension",
        &[
            "case",
            "correction",
            "smoothing",
            "hourglass",
            "particles",
            "survived",
            "steps",
            "t_reached",
            "energy_budget_err",
            "clump_fraction_max",
            "min_spacing_dx",
            "fragments_max",
            "fragments_final",
            "debris_particles_max",
            "interior_starved_max",
            "aspect_max",
            "outcome",
        ],
    );
    let mut rows = Vec::new();
    for (&(case, c, s, hg), o) in jobs.iter().zip(outs) {
        let suffix = if hg.is_some() { "_hg" } else { "" };
        let key = format!("{}_{{}}_{}_{}{suffix}", case.name(), corr_key(c), smooth_key(s));
        let w = &o.worst;
        rep.metric(key.replace("{}", "survived"), common::flag(o.st.survived()));
        rep.metric(key.replace("{}", "fragments"), w.fragments as f64);
        rep.metric(key.replace("{}", "clump_fraction"), w.clump_fraction);
        rep.metric(key.replace("{}", "min_spacing_dx"), w.min_spacing);
        let hg_text = if hg.is_some() { "0.1" } else { "off" };
        t.push(vec![
            case.name().into(),
            c.name().into(),
            smooth_key(s).into(),
            hg_text.into(),
            o.particles.into(),
            (if o.st.survived() { "yes" } else { "no" }).into(),
            o.st.steps.into(),
            o.st.t.into(),
            o.st.if_survived(o.st.energy_err),
            w.clump_fraction.into(),
            w.min_spacing.into(),
            w.fragments.into(),
            w.final_fragments.into(),
            w.debris.into(),
            w.interior_starved.into(),
            o.st.aspect_max.into(),
            o.st.outcome().into(),
        ]);
        let frag = if w.fragments > case.intact_fragments() {
            format!("**{}**", w.fragments)
        } else {
            w.fragments.to_string()
        };
        rows.push(vec![
            case.name().to_owned(),
            c.name().to_owned(),
            smooth_key(s).to_owned(),
            hg_text.to_owned(),
            o.st.survived_text().to_owned(),
            fmt_num(w.clump_fraction),
            fmt_num(w.min_spacing),
            frag,
            w.debris.to_string(),
            w.interior_starved.to_string(),
            o.st.md_if_survived(o.st.energy_err),
            o.st.outcome(),
        ]);
    }
    rep.table(t);
    rows
}

/// The finding of one case: the variants that broke or stopped, without and with hourglass
/// control, and the smallest pair distances.
fn finding(case: Case, jobs: &[Job], outs: &[Outcome]) -> String {
    let describe = |with_hg: bool| -> Vec<String> {
        jobs.iter()
            .zip(outs)
            .filter(|(j, o)| {
                j.0 == case
                    && j.3.is_some() == with_hg
                    && (!o.st.survived() || o.worst.fragments > case.intact_fragments())
            })
            .map(|(&(_, c, s, _), o)| {
                let what = if o.st.survived() {
                    format!("{} fragments", o.worst.fragments)
                } else {
                    format!("stopped: {}", o.st.outcome())
                };
                format!("{} / {} ({what})", c.name(), smooth_key(s))
            })
            .collect()
    };
    let clump = |with_hg: bool| -> f64 {
        jobs.iter()
            .zip(outs)
            .filter(|(j, _)| j.0 == case && j.3.is_some() == with_hg)
            .map(|(_, o)| o.worst.min_spacing)
            .fold(f64::INFINITY, f64::min)
    };
    let (a, b) = (describe(false), describe(true));
    let list = |v: &[String]| {
        if v.is_empty() {
            "none".to_owned()
        } else {
            v.join("; ")
        }
    };
    format!(
        "**Tension, {}**: broken or stopped without hourglass control: {}; with it \
         (alpha {HG}): {}. Smallest pair distance {} dx without, {} dx with.",
        case.name(),
        list(&a),
        list(&b),
        fmt_num(clump(false)),
        fmt_num(clump(true))
    )
}

/// The figures: the final particles of every variant, coloured by the neighbour count over
/// the initial count (fracture and starved particles show as dark); their links into `md`.
fn figures(rep: &mut CheckReport, md: &mut String, jobs: &[Job], outs: &[Outcome]) {
    for case in [Case::Bar, Case::Rings] {
        let mut svgs = Vec::new();
        for (&(cs, c, s, hg), o) in jobs.iter().zip(outs) {
            if cs != case {
                continue;
            }
            let title = format!(
                "{} / {}{}{}",
                c.name(),
                smooth_key(s),
                if hg.is_some() { " + hg" } else { "" },
                if o.st.survived() { "" } else { " (failed)" }
            );
            let (w, h) = if case == Case::Bar { (560, 260) } else { (560, 380) };
            let frame = plot::ParticleFrame {
                title: "",
                axes: ["x (mm)", "y (mm)"],
                size_px: (w, h),
                marker_radius_px: 2,
            };
            let svg = plot::raster_particles(
                &frame,
                &o.xy,
                &o.support,
                ColourMode::Continuous { min: 0.0, max: 1.2 },
                2,
            );
            svgs.push((svg, title));
        }
        let refs: Vec<(&str, &str)> = svgs.iter().map(|(a, b)| (a.as_str(), b.as_str())).collect();
        let name = format!("{}_final", case.name());
        rep.plot(
            &name,
            plot::panels(&format!("{}: final particles (mm)", case.name()), &refs, 2),
        );
        let _ = writeln!(md, "\n![{name}]({name}.svg)\n");
    }
}

/// Run the tension part; returns its Markdown section.
pub fn run(tier: Tier, rep: &mut CheckReport, findings: &mut Vec<String>) -> String {
    let plan = plan(tier);
    let jobs = jobs();
    let outs = common::run_parallel(
        &jobs,
        |j| if j.0 == Case::Rings { 2.0 } else { 1.0 },
        |&(case, c, s, hg)| run_one(&plan, case, c, s, hg),
    );
    let mut md = intro(&plan);
    let rows = record(rep, &jobs, &outs);
    for case in [Case::Bar, Case::Rings] {
        findings.push(finding(case, &jobs, &outs));
    }
    figures(rep, &mut md, &jobs, &outs);
    md.push_str(&md_table(
        &[
            "case",
            "correction",
            "smoothing",
            "hourglass",
            "survived",
            "pairs < 0.5 dx",
            "min spacing (dx)",
            "fragments (worst)",
            "debris",
            "starved interior",
            "energy err",
            "outcome",
        ],
        &rows,
    ));
    md
}
