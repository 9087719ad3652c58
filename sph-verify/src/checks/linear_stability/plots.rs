//! The SVG plots of the study.

use sph_core::linear_stability::*;

use super::study::{Study, ETAS};
use crate::check::Plot;
use crate::plot::{linear, PlotError, Series};
use crate::report::fmt_num;

/// A scatter plot (markers) with optional lines, linear axes.
fn scatter_plot(
    title: &str,
    x_label: &str,
    y_label: &str,
    lines: &[Series],
    markers: &[Series],
) -> Result<String, PlotError> {
    use plotters::prelude::*;
    let ok = |p: &&(f64, f64)| p.0.is_finite() && p.1.is_finite();
    let all: Vec<(f64, f64)> = lines
        .iter()
        .chain(markers)
        .flat_map(|s| s.points.iter().filter(ok).copied())
        .collect();
    if all.is_empty() {
        return linear(title, x_label, y_label, &[]);
    }
    let (mut x0, mut x1, mut y0, mut y1) =
        (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for (x, y) in &all {
        x0 = x0.min(*x);
        x1 = x1.max(*x);
        y0 = y0.min(*y);
        y1 = y1.max(*y);
    }
    let pad = |a: f64, b: f64| {
        let d = if b > a { 0.05 * (b - a) } else { 0.5 };
        (a - d, b + d)
    };
    let (x0, x1) = pad(x0, x1);
    let (y0, y1) = pad(y0, y1);
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, crate::plot::PLOT_SIZE).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(14)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        let fmt = |v: &f64| fmt_num(*v);
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .x_label_formatter(&fmt)
            .y_label_formatter(&fmt)
            .light_line_style(RGBColor(232, 232, 232))
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 16))
            .draw()?;
        for (i, s) in lines.iter().enumerate() {
            let c = crate::plot::palette(i);
            let pts: Vec<(f64, f64)> = s.points.iter().filter(ok).copied().collect();
            chart
                .draw_series(LineSeries::new(pts, c.stroke_width(2)))?
                .label(s.label.clone())
                .legend(move |(x, y)| PathElement::new(vec![(x - 10, y), (x + 10, y)], c.stroke_width(2)));
        }
        for (j, s) in markers.iter().enumerate() {
            let c = crate::plot::palette(lines.len() + j);
            chart
                .draw_series(s.points.iter().filter(ok).map(|&p| Circle::new(p, 3, c.filled())))?
                .label(s.label.clone())
                .legend(move |(x, y)| Circle::new((x, y), 4, c.filled()));
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .label_font(("sans-serif", 14))
            .draw()?;
        root.present()?;
    }
    Ok(buf)
}

/// The study's SVG plots: dispersion per h, omega against k, the 8x8 spectra, jittered
/// modes against the lattice curve and Brillouin-zone maps of the unstable regions.
pub(super) fn plots(st: &Study) -> Result<Vec<Plot>, PlotError> {
    let mut out = dispersion_plots(st)?;
    out.push(omega_plot(st)?);
    out.push(spectrum_plot(st)?);
    out.extend(jittered_plots(st)?);
    out.extend(bz_plots(st));
    Ok(out)
}

/// The dispersion ratio omega / (c k) along x, one plot per h.
fn dispersion_plots(st: &Study) -> Result<Vec<Plot>, PlotError> {
    let z = Prestress::Zero;
    let mut out = Vec::new();
    for eta in ETAS {
        let mut series = Vec::new();
        for v in Variant::ALL {
            let Some(b) = st.bloch(2, eta, v, z) else { continue };
            let (_, pts) = &b.curves[0];
            series.push(Series::new(
                format!("{} L", v.name()),
                pts.iter().map(|p| (p.0, p.1)).collect(),
            ));
            if v == Variant::FpmStabilised {
                series.push(Series::new(
                    format!("{} S", v.name()),
                    pts.iter().filter_map(|p| p.2.map(|s| (p.0, s))).collect(),
                ));
            }
            if v == Variant::Fpm {
                if let Some((name, pts)) = b.curves.get(1) {
                    series.push(Series::new(
                        format!("fpm L, {name}"),
                        pts.iter().map(|p| (p.0, p.1)).collect(),
                    ));
                }
            }
        }
        let svg = linear(
            &format!("2D, h = {eta} dx: omega / (c k) along x (L = S unless stabilised)"),
            "k dx",
            "omega / (c k)",
            &series,
        )?;
        out.push(Plot::new(format!("linear_stability_dispersion_h{eta}"), svg));
    }
    Ok(out)
}

/// omega against k along x for three variants, with the continuum.
fn omega_plot(st: &Study) -> Result<Plot, PlotError> {
    let z = Prestress::Zero;
    let mut series = Vec::new();
    let kmax = std::f64::consts::PI;
    series.push(Series::reference(
        "continuum L",
        vec![(0.0, 0.0), (kmax, c_l() * kmax)],
    ));
    series.push(Series::reference(
        "continuum S",
        vec![(0.0, 0.0), (kmax, c_s() * kmax)],
    ));
    for (eta, v) in [
        (1.2, Variant::Fpm),
        (1.5, Variant::Fpm),
        (1.2, Variant::FpmStabilised),
    ] {
        let Some(b) = st.bloch(2, eta, v, z) else { continue };
        let (_, pts) = &b.curves[0];
        let w = |r: f64, c: f64, k: f64| r * c * k;
        series.push(Series::new(
            format!("{} h={eta} L", v.name()),
            std::iter::once((0.0, 0.0))
                .chain(pts.iter().map(|p| (p.0, w(p.1, c_l(), p.0))))
                .collect(),
        ));
        series.push(Series::new(
            format!("{} h={eta} S", v.name()),
            std::iter::once((0.0, 0.0))
                .chain(pts.iter().filter_map(|p| p.2.map(|s| (p.0, w(s, c_s(), p.0)))))
                .collect(),
        ));
    }
    let svg = linear(
        "2D dispersion along x: omega (units c_S / dx) against k dx",
        "k dx",
        "omega dx / c_S",
        &series,
    )?;
    Ok(Plot::new("linear_stability_omega", svg))
}

/// The sorted spectra of the 8x8 unstressed lattices.
fn spectrum_plot(st: &Study) -> Result<Plot, PlotError> {
    let z = Prestress::Zero;
    let mut series = Vec::new();
    for (eta, jit, v) in [
        (1.2, false, Variant::Fpm),
        (1.5, false, Variant::Fpm),
        (1.2, true, Variant::Fpm),
        (1.5, true, Variant::Fpm),
        (1.2, false, Variant::None),
        (1.5, false, Variant::FpmStabilised),
        (1.5, true, Variant::FpmStabilised),
    ] {
        let Some(c) = st.case(2, 8, eta, jit, v, z) else {
            continue;
        };
        series.push(Series::new(
            format!("{} h={eta} {}", v.name(), c.spec.lattice.set_name()),
            c.ratios
                .iter()
                .enumerate()
                .map(|(i, r)| ((i + 1) as f64, r.abs().max(1e-17)))
                .collect(),
        ));
    }
    let svg = crate::plot::loglog(
        "8x8 periodic lattice, unstressed: |lambda| / lambda_max (ascending; floored at 1e-17)",
        "mode number",
        "|lambda| / lambda_max",
        &series,
    )?;
    Ok(Plot::new("linear_stability_spectrum_8x8", svg))
}

/// The jittered lattice's modes against the regular lattice's curve, one plot per h.
fn jittered_plots(st: &Study) -> Result<Vec<Plot>, PlotError> {
    let z = Prestress::Zero;
    let mut out = Vec::new();
    for eta in ETAS {
        let n = st
            .cases
            .iter()
            .filter(|c| c.spec.dim == 2 && c.spec.lattice.jitter > 0.0 && !c.modes.is_empty())
            .map(|c| c.spec.lattice.n)
            .max();
        let Some(n) = n else { continue };
        let Some(c) = st.case(2, n, eta, true, Variant::Fpm, z) else {
            continue;
        };
        let mut lp = Vec::new();
        let mut sp = Vec::new();
        for mi in c.modes.iter().filter(|m| m.k > 0.0 && m.weight >= 0.5) {
            if mi.longitudinal > 0.5 {
                lp.push((mi.k, mi.omega / (c_l() * mi.k / DX)));
            } else {
                sp.push((mi.k, mi.omega / (c_s() * mi.k / DX)));
            }
        }
        let mut lines = Vec::new();
        if let Some(b) = st.bloch(2, eta, Variant::Fpm, z) {
            for (name, pts) in &b.curves {
                lines.push(Series::new(
                    format!("regular lattice, {name}"),
                    pts.iter().map(|p| (p.0, p.1)).collect(),
                ));
            }
        }
        let shown = lp.len() + sp.len();
        let markers = vec![
            Series::new("jittered, longitudinal", lp),
            Series::new("jittered, shear", sp),
        ];
        let svg = scatter_plot(
            &format!(
                "{n}x{n} jittered ±{JITTER}dx, h={eta}dx, fpm: {shown} of {} modes (share ≥ 0.5)",
                c.modes.len()
            ),
            "dominant |k| dx",
            "omega / (c |k|)",
            &lines,
            &markers,
        )?;
        out.push(Plot::new(format!("linear_stability_jittered_modes_h{eta}"), svg));
    }
    Ok(out)
}

/// Brillouin-zone maps of the unstable regions under tension and compression.
fn bz_plots(st: &Study) -> Vec<Plot> {
    let mut out = Vec::new();
    for (eta, p) in [(1.2, Prestress::Tension), (1.5, Prestress::Compression)] {
        let Some(b) = st.bloch(2, eta, Variant::Fpm, p) else {
            continue;
        };
        let mut pts = Vec::new();
        let mut vals = Vec::new();
        for &((kx, ky), v) in &b.map {
            for (sx, sy) in [(1.0, 1.0), (-1.0, 1.0), (1.0, -1.0), (-1.0, -1.0)] {
                if (sx < 0.0 && kx == 0.0) || (sy < 0.0 && ky == 0.0) {
                    continue;
                }
                pts.push((sx * kx, sy * ky));
                vals.push(v);
            }
        }
        // Colour range: twice the most negative value, so the unstable region stands out.
        let most_negative = b.map.iter().map(|x| x.1).fold(0.0, f64::min);
        let lim = if most_negative < 0.0 {
            -2.0 * most_negative
        } else {
            b.map.iter().map(|x| x.1).fold(0.0, f64::max).clamp(1e-12, 1e-2)
        };
        let title = format!(
            "fpm h={eta}dx {}: min omega^2/max, k dx in [-pi, pi]^2 (colours ±{})",
            p.name(),
            fmt_num(lim)
        );
        let frame = crate::plot::ParticleFrame {
            title: &title,
            axes: ["k_x dx", "k_y dx"],
            size_px: (760, 640),
            marker_radius_px: 4,
        };
        let svg = crate::plot::scatter_particles(
            &frame,
            &pts,
            &vals,
            crate::plot::ColourMode::Continuous { min: -lim, max: lim },
        );
        out.push(Plot::new(
            format!("linear_stability_bz_fpm_{}_h{eta}", p.name()),
            svg,
        ));
    }
    out
}
