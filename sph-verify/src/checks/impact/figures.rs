//! Particle figures of the report: Fig. 2/3-style panels of two runs (body and equivalent
//! plastic strain), rasterised particles with axis labels in um.

use super::*;

/// A marker radius (px) of about 0.45 dx on a `w` x `h` figure of the speed's window.
pub(super) fn marker_radius(speed: u32, dx_um: f64, w: u32, h: u32) -> u32 {
    let ((x0, x1), (y0, y1)) = window(speed);
    let scale = (f64::from(w) * 0.8 / ((x1 - x0) * 1e6)).min(f64::from(h) * 0.8 / ((y1 - y0) * 1e6));
    (0.45 * dx_um * scale).round().max(1.0) as u32
}

/// Supersampling of the particle rasters (pixels per SVG pixel along each axis).
const RASTER_SUPERSAMPLE: u32 = 2;

impl Snapshot {
    /// Axis labels of its figures: the first and the last coordinate, in um.
    pub(super) fn axes(&self) -> [&'static str; 2] {
        if self.dim == 3 {
            ["x (um)", "z (um)"]
        } else {
            ["x (um)", "y (um)"]
        }
    }
}

/// [`particles_fig`] without supersampling, for the four-panel hourglass figure: its pressure
/// panels are particle-scale noise, which compresses poorly (about 330 kB supersampled, about a
/// quarter of that without); one pixel per SVG pixel still resolves the 2.6 px particle
/// spacing at dx = 2 um.
pub(super) fn particles_fig_coarse(
    title: &str,
    snap: &Snapshot,
    values: &[f64],
    mode: ColourMode,
    radius: u32,
) -> String {
    let frame = ParticleFrame {
        title,
        axes: snap.axes(),
        size_px: (560, 520),
        marker_radius_px: radius,
    };
    plot::raster_particles(&frame, &snap.xy, values, mode, 1)
}

/// A particle figure of `snap` coloured by `values`: particles painted into a PNG embedded in
/// the SVG (a vector circle per particle made the 800 m/s figures 3 MB).
pub(super) fn particles_fig(
    title: &str,
    snap: &Snapshot,
    values: &[f64],
    mode: ColourMode,
    size_px: (u32, u32),
    radius: u32,
) -> String {
    let frame = ParticleFrame {
        title,
        axes: snap.axes(),
        size_px,
        marker_radius_px: radius,
    };
    plot::raster_particles(&frame, &snap.xy, values, mode, RASTER_SUPERSAMPLE)
}

/// Fig. 2/3-style panels of two runs at the speed's figure time: body (top) and equivalent
/// plastic strain (bottom), `a` left, `b` right, with a shared strain colour scale. A run that
/// failed before the figure time shows its last good state, titled with its time and the
/// failure; a run without even that (a setup error) gets a panel saying so. `None` if neither
/// has a snapshot.
pub(super) fn pair_figure(
    title: &str,
    s: &Speed,
    dx_um: f64,
    (ra, rb): (Option<&Outcome>, Option<&Outcome>),
    (na, nb): (&str, &str),
) -> Option<String> {
    fn snap(r: Option<&Outcome>) -> Option<&Snapshot> {
        r.and_then(|r| r.snapshot.as_ref())
    }
    if snap(ra).is_none() && snap(rb).is_none() {
        return None;
    }
    let eps_hi = [snap(ra), snap(rb)]
        .iter()
        .flatten()
        .flat_map(|x| x.eps_p.iter().copied())
        .fold(0.0f64, f64::max)
        .max(1e-6);
    let (fw, fh) = (560u32, 520u32);
    let rad = marker_radius(s.v, dx_um, fw, fh);
    let empty = Snapshot::default();
    let panel = |r: Option<&Outcome>, what: &str, body: bool| -> String {
        let x = snap(r).unwrap_or(&empty);
        let ti = match (snap(r), r.and_then(|r| r.error.as_ref())) {
            (Some(x), Some(e)) if x.last_good => format!(
                "last good state, t = {} us (failed at {}: {}), {what}",
                fmt_num(x.t * 1e6),
                e.time
                    .map_or_else(|| "setup".to_owned(), |t| format!("{} us", fmt_num(t * 1e6))),
                e.cause
            ),
            (Some(_), _) => format!("{} m/s, t = {} us, {what}", s.v, fmt_num(s.fig_t * 1e6)),
            (None, Some(e)) => format!("run failed before t = {} us: {}", fmt_num(s.fig_t * 1e6), e.cause),
            (None, None) => "no run".to_owned(),
        };
        if body {
            particles_fig(&ti, x, &x.body, ColourMode::Categorical, (fw, fh), rad)
        } else {
            let mode = ColourMode::Continuous {
                min: 0.0,
                max: eps_hi,
            };
            particles_fig(&ti, x, &x.eps_p, mode, (fw, fh), rad)
        }
    };
    let (pa, pb) = (panel(ra, "body", true), panel(rb, "body", true));
    let (ea, eb) = (
        panel(ra, "eq. plastic strain", false),
        panel(rb, "eq. plastic strain", false),
    );
    let t = |n: &str, w: &str| format!("{n}, {w}");
    Some(plot::panels(
        title,
        &[
            (&pa, &t(na, "body (0 = bar, 1 = substrate)")),
            (&pb, &t(nb, "body (0 = bar, 1 = substrate)")),
            (&ea, &t(na, "eq. plastic strain")),
            (&eb, &t(nb, "eq. plastic strain")),
        ],
        2,
    ))
}
