//! The plots of `plate_impact_1d`: profiles at `t2` against the exact solution, and errors
//! against resolution and run time.

use super::{Case, Exact, Outcome, PLATE_THICKNESS};
use crate::check::CheckError;
use crate::exact::State as ExactState;
use crate::plot::{linear, loglog, panels, Series};
use crate::report::fmt_num;

/// Most particles drawn per series in a whole-plate profile.
const MAX_PLOT_POINTS: usize = 500;

/// Stress, particle velocity and density against x at `t2`: SPH (right plate) against the
/// exact solution; `zoom` restricts x to the two waves. Series are labelled by `label`.
pub(super) fn profile_plot(
    exact: &Exact,
    runs: &[&Outcome],
    title: &str,
    zoom: bool,
    label: &dyn Fn(&Outcome) -> String,
) -> Result<String, CheckError> {
    let t = exact.times()[1];
    let (pre, pl) = (exact.precursor(), exact.plastic());
    let x_pre = pre.xi * t;
    let x_pl = pl.xi * t;
    let w = x_pre - x_pl;
    let x_rear = PLATE_THICKNESS - exact.sol.piston_velocity * t;
    let (lo, hi) = if zoom {
        (x_pl - 1.5 * w, x_pre + 1.5 * w)
    } else {
        (0.0, x_rear)
    };
    let (h, f, rest) = (&pre.behind, &pl.behind, &pre.ahead);
    type Getter = fn(&ExactState) -> f64;
    let quantities: [(&str, &str, Getter, f64); 3] = [
        (
            "stress",
            "longitudinal stress P_x (GPa)",
            |s| s.longitudinal_stress,
            1e-9,
        ),
        (
            "particle velocity",
            "particle velocity u (m/s, frame of the undisturbed plate)",
            |s| s.particle_velocity,
            1.0,
        ),
        ("density", "density (kg/m^3)", |s| s.density, 1.0),
    ];
    let mut figs = Vec::new();
    for (k, (what, ylabel, get, scale)) in quantities.iter().enumerate() {
        let corners = [
            (0.0, get(f)),
            (x_pl, get(f)),
            (x_pl, get(h)),
            (x_pre, get(h)),
            (x_pre, get(rest)),
            (x_rear, get(rest)),
        ];
        let mut exact_pts: Vec<(f64, f64)> = corners
            .iter()
            .map(|&(x, y)| (x.clamp(lo, hi) * 1e3, y * scale))
            .collect();
        exact_pts.dedup();
        let mut series = vec![Series::reference("exact", exact_pts)];
        for r in runs {
            let pr = &r.profile;
            let vals: &[f64] = match k {
                0 => &pr.stress,
                1 => &pr.u,
                _ => &pr.rho,
            };
            let inside: Vec<(f64, f64)> =
                pr.x.iter()
                    .zip(vals)
                    .filter(|(x, _)| **x >= lo && **x <= hi)
                    .map(|(x, v)| (x * 1e3, v * scale))
                    .collect();
            let stride = if zoom {
                1
            } else {
                inside.len().div_ceil(MAX_PLOT_POINTS).max(1)
            };
            let pts = inside.into_iter().step_by(stride).collect();
            series.push(Series::new(label(r), pts));
        }
        figs.push(linear(
            &format!("{what} at t2 = {} ns", fmt_num(t * 1e9)),
            "x (mm from the interface)",
            ylabel,
            &series,
        )?);
    }
    let refs: Vec<(&str, &str)> = figs.iter().map(|s| (s.as_str(), "")).collect();
    Ok(panels(title, &refs, 1))
}

pub(super) fn error_plots(case: &Case, runs: &[&Outcome]) -> Result<(String, String), CheckError> {
    let names = [
        "precursor speed",
        "plastic-wave speed",
        "plateau stress (max of HEL, final)",
        "plateau compression (max)",
        "plateau velocity (max)",
    ];
    let mut by_dx: Vec<Series> = names.iter().map(|n| Series::new(*n, vec![])).collect();
    let mut by_t: Vec<Series> = names.iter().map(|n| Series::new(*n, vec![])).collect();
    for r in runs {
        for (k, (_, v)) in r.err.headline().iter().enumerate() {
            if let Some(v) = v {
                by_dx[k].points.push((r.dx, *v));
                by_t[k].points.push((r.wall_seconds, *v));
            }
        }
    }
    // Slope-1 and slope-2 guides through the coarsest plateau-stress point.
    if let (Some(&(x0, y0)), Some(&(x1, _))) = (by_dx[2].points.first(), by_dx[2].points.last()) {
        for p in [1.0, 2.0] {
            by_dx.push(Series::reference(
                format!("slope {p}"),
                vec![(x0, y0), (x1, y0 * (x1 / x0).powf(p))],
            ));
        }
    }
    let a = loglog(
        &format!("{}: relative error against dx", case.key()),
        "dx (m)",
        "relative error",
        &by_dx,
    )?;
    let b = loglog(
        &format!("{}: relative error against run time", case.key()),
        "wall seconds per run (one thread)",
        "relative error",
        &by_t,
    )?;
    Ok((a, b))
}
