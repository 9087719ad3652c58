//! The Markdown sections of the `plate_impact_1d` report.

use std::fmt::Write as _;

use super::tables::{baseline_runs, opt_num, order, pct};
use super::{
    Case, EosCase, Exact, Outcome, Plan, Variant, CFL, ENERGY_TOL, ETA, HEADLINE, HEL_MIN_WIDTH_DX,
    PLATEAU_TOL, PLATE_THICKNESS, SPEED_TOL, T_FRACTIONS, VISCOSITY,
};
use crate::report::{fmt_num, fmt_seconds, md_table};

pub(super) fn intro_md(md: &mut String, plan: &Plan, cases: &[Case], elapsed: f64) {
    let _ = writeln!(
        md,
        "Symmetric impact of two steel plates in uniaxial strain (1D SPH) against the exact \
         elastic-plastic solution (derivation at the end of this report). **Headline case: the \
         paper's steel (linear EOS) at 800 m/s, at the finest resolution of the tier**; the \
         un-prefixed metrics are that case, the `v<V>_<eos>_` metrics each case at its finest \
         resolution. Study wall time {} ({} runs, {} at a time, each on one thread).\n",
        fmt_seconds(elapsed),
        plan.resolutions.iter().map(Vec::len).sum::<usize>() + plan.variants.len(),
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    md.push_str("## Setup\n\n");
    let res: Vec<String> = cases
        .iter()
        .zip(&plan.resolutions)
        .map(|(c, r)| format!("{}: {r:?}", c.key()))
        .collect();
    let variants = if plan.variants.is_empty() {
        "none at this tier".to_owned()
    } else {
        format!(
            "{} at N = {}: {}",
            HEADLINE.key(),
            plan.variant_n,
            plan.variants
                .iter()
                .map(Variant::name)
                .collect::<Vec<_>>()
                .join("; ")
        )
    };
    let rows = vec![
        vec![
            "dimension".to_owned(),
            "1: uniaxial strain; the deviatoric stress is 3x3, so s_yy = s_zz = -s_xx/2 are \
             tracked and von Mises yield is at |s_xx| = 2Y/3"
                .to_owned(),
        ],
        vec![
            "plates".to_owned(),
            format!(
                "two, Lp = {} mm each, touching at x = 0; left at +V/2, right at -V/2 \
                 (centre-of-mass frame), free rear surfaces",
                fmt_num(PLATE_THICKNESS * 1e3)
            ),
        ],
        vec![
            "impact speeds V".to_owned(),
            "200 and 800 m/s (piston speed V/2 = 100 and 400 m/s)".to_owned(),
        ],
        vec![
            "particles per plate N".to_owned(),
            format!("{} (dx = Lp/N, regular lattice)", res.join("; ")),
        ],
        vec![
            "smoothing".to_owned(),
            format!("constant scalar, h = {} dx", fmt_num(ETA)),
        ],
        vec![
            "correction".to_owned(),
            "fpm (consistency-restoring, paper eq. 7-11)".to_owned(),
        ],
        vec![
            "viscosity".to_owned(),
            format!(
                "bulk, q = rho (c_l c h |div v| + c_q h^2 (div v)^2) in compression (c the \
                 longitudinal sound speed), c_l = {}, c_q = {}",
                fmt_num(VISCOSITY.linear),
                fmt_num(VISCOSITY.quadratic)
            ),
        ],
        vec![
            "energy update".to_owned(),
            "compatible (kick-drift-kick, exact energy balance)".to_owned(),
        ],
        vec![
            "time step".to_owned(),
            format!("CFL {} on h_min / (c + |v|)", fmt_num(CFL)),
        ],
        vec![
            "measurement times".to_owned(),
            format!(
                "t1 = {} Lp/U_pre, t2 = {} Lp/U_pre (the precursor reaches the free rear \
                 surface at Lp/U_pre)",
                fmt_num(T_FRACTIONS[0]),
                fmt_num(T_FRACTIONS[1])
            ),
        ],
        vec!["method variants".to_owned(), variants],
    ];
    md.push_str(&md_table(&["item", "choice"], &rows));
    md.push('\n');
    let lin = EosCase::Linear.material();
    let mg = EosCase::MieGruneisen.material();
    let _ = writeln!(
        md,
        "Materials (the solver's `Material`; the exact solution's `PlateMaterial` is built from \
         the same struct, field by field, so both use the same numbers):\n\n\
         - `{}`: rho0 = {}, {:?}, {:?}\n- `{}`: rho0 = {}, {:?}, {:?} (METHOD.md §8.6 \
         Mie-Grueneisen steel with the yield raised from 0.34 GPa to 1.2 GPa: the exact \
         solution's perfectly plastic material at the paper's yield)\n",
        lin.name,
        fmt_num(lin.rho0),
        lin.eos,
        lin.strength,
        mg.name,
        fmt_num(mg.rho0),
        mg.eos,
        mg.strength
    );
    md.push_str(
        "Choices. `h = 1.3 dx` is the project's standard (METHOD.md §15.5); h = 1.1-1.5 dx changes \
         little (measured while setting up this check, quadratic viscosity only, N = 400, \
         800 m/s paper steel: HEL error 6.5-9 % against 8 % at 1.3 dx). With `fpm` in 1D every particle, the free \
         rear surfaces included, has a well-conditioned correction (`fallbacks` in \
         results.csv). **Viscosity**: the shocks need it (without it the profiles ring and the \
         plastic-wave speed does not converge, see the variants), but the linear term is a \
         diffusion with `nu = c_l c h`, and `c` here is the longitudinal speed (8.4 km/s for \
         the paper steel). The plastic shock of the paper steel is weak in the sense that \
         matters: with the linear EOS the bulk sound speed is constant, and the shock is only \
         about 2 % faster than the plastic sound speed ahead of it, so its viscous width \
         `~ nu / (U - c_ahead)` is tens of dx, wider than the HEL plateau at the coarse \
         resolutions. The usual `c_l = 0.5-1` spreads the plastic shock's foot over the whole \
         HEL plateau (variants table); `c_l = 0.1` lets the 800 m/s Mie-Grueneisen shock ring \
         (plastic-wave speed 1.3 % slow, final compression 1 % high at N = 800); `c_l = 0.2`, \
         `c_q = 1` is the compromise (`c_q` between 1 and 2 makes no measurable difference). \
         The viscosity is a particle stress, so the energy balance stays exact \
         (`energy_rel_err_max`). In 1D the tensor smoothing of eq. 18 is `h ∝ 1/rho` \
         (density-scaled smoothing); it is run as a variant.\n\n",
    );
    md.push_str("## Measurement\n\n");
    md.push_str(
        "On the right plate (the left one is its mirror image; `symmetry_rel_err_max` is the \
         largest difference of `P_x` between mirror particles, relative to the final stress):\n\n\
         - **stress** `P_x = -sigma_xx = p - s_xx` (the viscous pressure is left out: it \
         vanishes on the plateaus and the exact solution has none); **density**; **particle \
         velocity** in the frame of the undisturbed plate, `u = V/2 + v_x` (the exact \
         `particle_velocity`).\n\
         - **wave positions**: where `P_x` crosses the midpoint between the exact states ahead \
         and behind, linearly interpolated between particles: the precursor at `P_HEL/2` \
         (scanning inward from the rear surface), the plastic wave at `(P_HEL + P_final)/2` \
         (scanning outward from the middle of the final plateau, so that the ringing behind the \
         precursor is not taken for it); at t1 and t2.\n\
         - **wave speeds** `U = (x(t2) - x(t1))/(t2 - t1) + V/2`: relative to the undisturbed \
         plate, as the exact `U`; the difference of two times removes the start-up offset of \
         the numerical waves.\n\
         - **plateaus**: means at t2 over the middle half of each exact plateau: HEL \
         `[x_pl + w/4, x_pre - w/4]` with `w = x_pre - x_pl`; final `[x_pl/4, 3 x_pl/4]` \
         (away from the interface, where the start-up error stays).\n\
         - **errors** relative to the jump from rest: stress `(P - P_ex)/P_ex`, density \
         `(rho - rho_ex)/(rho_ex - rho0)` (the error of the compression: the density itself \
         changes by only 1-8 %), velocity `(u - u_ex)/u_ex`, speeds `(U - U_ex)/U_ex`. \
         The `plateau_*` metrics are the larger of the HEL and final-plateau errors.\n         - **odd-even velocity** (diagnostic, not judged): the largest \
         `|u_k - (u_(k-1) + u_(k+1))/2|` over the particles in `[0, 3 x_pl/4]` at t2, over \
         `V/2`: the amplitude of a particle-to-particle alternating velocity pattern (zero on \
         any linear profile). See the acceptance section.\n\n",
    );
}

pub(super) fn exact_md(md: &mut String, cases: &[Case], exacts: &[Exact]) {
    md.push_str("## Exact solution\n\n");
    let mut rows = Vec::new();
    for (c, e) in cases.iter().zip(exacts) {
        let (pre, pl) = (e.precursor(), e.plastic());
        let (h, f) = (&pre.behind, &pl.behind);
        rows.push(vec![
            c.key(),
            fmt_num(pre.speed),
            fmt_num(pl.speed),
            fmt_num(h.longitudinal_stress * 1e-9),
            fmt_num(h.density),
            fmt_num(h.particle_velocity),
            fmt_num(f.longitudinal_stress * 1e-9),
            fmt_num(f.density),
            fmt_num(f.particle_velocity),
            fmt_num(f.internal_energy),
            format!(
                "{} µm ({}% of Lp)",
                fmt_num(e.hel_width() * 1e6),
                fmt_num(100.0 * e.hel_width() / PLATE_THICKNESS)
            ),
        ]);
    }
    md.push_str(&md_table(
        &[
            "case",
            "U_pre (m/s)",
            "U_pl (m/s)",
            "P_HEL (GPa)",
            "rho_HEL",
            "u_HEL (m/s)",
            "P_final (GPa)",
            "rho_final",
            "u_final (m/s)",
            "e_final (J/kg)",
            "HEL plateau at t2",
        ],
        &rows,
    ));
    md.push_str("\nFull precision: [exact.csv](exact.csv).\n\n");
}

pub(super) fn finest_md(md: &mut String, cases: &[Case], exacts: &[Exact], finest: &[Option<&Outcome>]) {
    md.push_str("## Results at the finest resolution\n\n");
    let mut rows = Vec::new();
    for ((c, e), r) in cases.iter().zip(exacts).zip(finest) {
        let Some(r) = r else { continue };
        let (pre, pl) = (e.precursor(), e.plastic());
        let hel_note = if r.hel_judged() { "" } else { " ¹" };
        rows.push(vec![
            format!("{} (N = {})", c.key(), r.job.n),
            format!("{} ({})", opt_num(r.pre_speed), pct(r.err.precursor_speed)),
            format!("{} ({})", opt_num(r.pl_speed), pct(r.err.plastic_speed)),
            format!(
                "{} ({}){hel_note}",
                opt_num(r.hel.map(|p| p.stress * 1e-9)),
                pct(r.err.hel_stress)
            ),
            format!(
                "{} ({})",
                opt_num(r.fin.map(|p| p.stress * 1e-9)),
                pct(r.err.final_stress)
            ),
            format!(
                "{} ({}){hel_note}",
                opt_num(r.hel.map(|p| p.density)),
                pct(r.err.hel_density)
            ),
            format!(
                "{} ({})",
                opt_num(r.fin.map(|p| p.density)),
                pct(r.err.final_density)
            ),
            format!(
                "{} ({}){hel_note}",
                opt_num(r.hel.map(|p| p.velocity)),
                pct(r.err.hel_velocity)
            ),
            format!(
                "{} ({})",
                opt_num(r.fin.map(|p| p.velocity)),
                pct(r.err.final_velocity)
            ),
            format!(
                "{} (exact {})",
                opt_num(r.fin.map(|p| p.sxx * 1e-9)),
                fmt_num(pl.behind.deviatoric_stress_xx * 1e-9)
            ),
            format!("{} / {}", fmt_num(pre.speed), fmt_num(pl.speed)),
            fmt_num(r.hel_width_dx),
        ]);
    }
    md.push_str(&md_table(
        &[
            "case",
            "U_pre (m/s)",
            "U_pl (m/s)",
            "P_HEL (GPa)",
            "P_final (GPa)",
            "rho_HEL",
            "rho_final",
            "u_HEL (m/s)",
            "u_final (m/s)",
            "s_xx final (GPa)",
            "exact U_pre / U_pl",
            "HEL width (dx)",
        ],
        &rows,
    ));
    let _ = writeln!(
        md,
        "\nEach cell: SPH value (signed error relative to the jump from rest). ¹ HEL plateau \
         narrower than {} dx: reported, not judged. Full precision: [results.csv](results.csv).\n\n\
         **Final deviator.** The exact solution assumes monotone compression, so behind the \
         plastic shock `s_xx = -2Y/3 = -0.8 GPa`. A numerical shock that rings overshoots the \
         final compression and then re-expands, elastically, off the yield surface, leaving \
         `|s_xx|` below `2Y/3` and the density above the exact value at a lower `P_x`. With \
         the baseline viscosity this is visible at 800 m/s in the Mie-Grueneisen steel (the \
         strongest, most genuinely non-linear shock, which rings most), where it is the \
         largest final-plateau error and does not shrink with resolution (the overshoot is a \
         fixed fraction of the jump); without the linear viscosity term it appears in the \
         paper steel too (variants: `final_sxx_pa` in results.csv). More linear viscosity \
         removes it but smears the weak plastic shock of the paper steel over its HEL \
         plateau; `c_l = 0.2` keeps both within tolerance.\n",
        fmt_num(HEL_MIN_WIDTH_DX)
    );
}

pub(super) fn convergence_md(md: &mut String, cases: &[Case], runs: &[Outcome]) {
    md.push_str("## Convergence and cost\n\n");
    md.push_str(
        "Absolute relative errors against resolution, with the observed order \
         `p = ln(e_a/e_b)/ln(dx_a/dx_b)` from the previous resolution in brackets (meaningless \
         where the error changes sign or sits at the measurement's resolution), the wall time \
         of the run on one thread (set-up and stepping to t2) and the steps. Plateau columns \
         are the larger of the HEL and final-plateau errors; the HEL ones separately in the \
         last columns.\n\n",
    );
    for (ci, case) in cases.iter().enumerate() {
        let rs = baseline_runs(runs, ci);
        let _ = writeln!(md, "### {}\n", case.label());
        let mut rows = Vec::new();
        for (k, r) in rs.iter().enumerate() {
            let prev = if k > 0 { Some(rs[k - 1]) } else { None };
            let mut row = vec![
                r.job.n.to_string(),
                fmt_num(r.dx),
                r.steps.to_string(),
                fmt_seconds(r.wall_seconds),
            ];
            let with_order = |cur: Option<f64>, old: Option<f64>| -> String {
                match prev.and_then(|p| order(old, cur, p.dx, r.dx)) {
                    Some(o) => format!("{} [{}]", pct(cur), fmt_num(o)),
                    None => pct(cur),
                }
            };
            let cur = r.err.headline();
            for (j, (_, v)) in cur.iter().enumerate() {
                row.push(with_order(*v, prev.and_then(|p| p.err.headline()[j].1)));
            }
            row.push(with_order(
                r.err.hel_stress.map(f64::abs),
                prev.and_then(|p| p.err.hel_stress.map(f64::abs)),
            ));
            row.push(fmt_num(r.hel_width_dx));
            row.push(pct(Some(r.odd_even_velocity)));
            row.push(r.error.clone().unwrap_or_default());
            rows.push(row);
        }
        md.push_str(&md_table(
            &[
                "N",
                "dx (m)",
                "steps",
                "wall",
                "precursor speed",
                "plastic speed",
                "plateau stress",
                "plateau compression",
                "plateau velocity",
                "HEL stress",
                "HEL width (dx)",
                "odd-even u",
                "error",
            ],
            &rows,
        ));
        md.push('\n');
    }
}

pub(super) fn variants_md(md: &mut String, plan: &Plan, runs: &[Outcome], hi: usize) {
    let _ = writeln!(
        md,
        "## Method variants ({}, N = {})\n",
        HEADLINE.label(),
        plan.variant_n
    );
    let mut vr: Vec<&Outcome> = runs
        .iter()
        .filter(|r| r.job.ci == hi && r.job.n == plan.variant_n)
        .collect();
    vr.sort_by_key(|r| r.job.variant != Variant::BASELINE);
    let rows: Vec<Vec<String>> = vr
        .iter()
        .map(|r| {
            let e = &r.err;
            vec![
                r.job.variant.name(),
                pct(e.precursor_speed),
                pct(e.plastic_speed),
                pct(e.hel_stress),
                pct(e.final_stress),
                pct(e.hel_density),
                pct(e.final_density),
                pct(e.hel_velocity),
                pct(e.final_velocity),
                pct(Some(r.odd_even_velocity)),
                fmt_num(r.energy_err),
                fmt_seconds(r.wall_seconds),
                r.error.clone().unwrap_or_default(),
            ]
        })
        .collect();
    md.push_str(&md_table(
        &[
            "variant",
            "precursor speed",
            "plastic speed",
            "HEL stress",
            "final stress",
            "HEL compression",
            "final compression",
            "HEL velocity",
            "final velocity",
            "odd-even u",
            "energy error",
            "wall",
            "error",
        ],
        &rows,
    ));
    md.push_str(
        "\nSigned errors relative to the jump from rest. Profiles of the two waves: plot \
         `profile_zoom_variants_v800_linear`.\n\n",
    );
}

pub(super) fn acceptance_md(
    md: &mut String,
    pass: bool,
    failures: &[String],
    not_judged: &[String],
    energy_max: f64,
    momentum_max: f64,
    symmetry_max: f64,
) {
    md.push_str("## Acceptance\n\n");
    let _ = writeln!(
        md,
        "At the finest resolution of each case: both wave speeds within {}; the final plateau \
         (stress, compression, velocity) within {}; the HEL plateau within {} where it is at \
         least {} dx wide at t2; total energy conserved to {} of the initial kinetic energy; no \
         run may fail.\n\n\
         Why. A smeared front shifts the midpoint crossing by a fraction of its width, but by \
         nearly the same amount at t1 and t2 (the front is close to steady), so the speed \
         error is that shift's change over the 0.4 Lp = 0.4 N dx the wave runs: a particle \
         spacing gives `1/(0.4 N)`, 1.25 % at N = 200; 3 % leaves room for the coarsest tier. \
         The final plateau is hundreds of dx wide, and a few per cent is what the start-up and \
         the ringing of the plastic shock leave in its middle half. The HEL plateau is narrow: \
         `(U_pre - U_pl) t2` is only 5-14 % of the plate (exact table), so at N = 400 the \
         paper steel's is 20 dx (800 m/s) and 26 dx (200 m/s) wide. The fronts on either side \
         are not a few dx wide: the precursor is an almost linear elastic wave, spread by the \
         scheme's dispersion and viscosity over 10-20 dx, and the weak plastic shock has a \
         viscous foot of about 20-30 dx (see the zoomed profiles), so below about {} dx the \
         HEL window holds only shock structure. There the HEL plateau is reported (and in the \
         snapshot) but not judged; its error falls steeply once the plateau is wider \
         (convergence tables).\n",
        pct(Some(SPEED_TOL)),
        pct(Some(PLATEAU_TOL)),
        pct(Some(PLATEAU_TOL)),
        fmt_num(HEL_MIN_WIDTH_DX),
        fmt_num(ENERGY_TOL),
        fmt_num(HEL_MIN_WIDTH_DX)
    );
    if pass {
        md.push_str("**Result: PASS.**");
    } else {
        let _ = write!(md, "**Result: FAIL.** {}", failures.join("; "));
    }
    if !not_judged.is_empty() {
        let _ = write!(md, " HEL plateau not judged: {}.", not_judged.join(", "));
    }
    md.push_str("\n\n");
    let _ = writeln!(
        md,
        "Diagnostics over all runs: energy error {} (compatible update), momentum {}, largest \
         mirror-symmetry difference of `P_x` {} of the final stress.\n\n\
         **Odd-even velocity pattern (reported, not judged).** The impact (a velocity jump of \
         V between two neighbouring particles) excites a particle-to-particle alternating \
         velocity pattern that stays behind the plastic wave, as a slowly moving packet near \
         the interface (the thick band in the whole-plate profiles). It is the spurious \
         zero-energy mode of METHOD.md §10.1: the corrected gradient of an odd-even pattern on a \
         regular lattice vanishes, so neither the stress nor the viscosity (computed with the \
         same operator) sees or damps it. Its amplitude (column `odd-even u`, relative to \
         V/2) shrinks only slowly with resolution, and the conservative hourglass control \
         does not remove it (it gives the mode stiffness, not dissipation; variants table). \
         The plateau means average it out (it alternates particle by particle), so it does not \
         enter the judged errors.\n",
        fmt_num(energy_max),
        fmt_num(momentum_max),
        fmt_num(symmetry_max)
    );
}
