//! SVG plots for the reports (plotters' SVG backend: text is `<text>`, no font needed).
//!
//! * [`loglog`] / [`linear`]: lines + markers per [`Series`], legend, axis labels; points that
//!   cannot be shown (non-finite, or non-positive on a log axis) are skipped and counted in a
//!   caption; empty input gives a plot saying "no data".
//! * [`scatter_particles`]: a particle snapshot with equal axis scales, coloured by category
//!   (body, material) or by a continuous value with a colour bar.
//! * [`side_by_side`] / [`panels`]: compose SVGs into one figure (e.g. scalar smoothing (I)
//!   beside tensor smoothing (II)).
//!
//! All functions return the SVG document as a `String`.

use plotters::coord::ranged1d::{AsRangedCoord, DefaultFormatting, KeyPointHint, Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::element::DashedPathElement;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use crate::format::fmt_num;

/// Default size of [`loglog`] and [`linear`] plots, in pixels.
pub const PLOT_SIZE: (u32, u32) = (800, 560);

/// A plot could not be drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The drawing backend failed.
    #[error("plot drawing failed: {0}")]
    Drawing(String),
}

impl<E: std::error::Error + Send + Sync> From<DrawingAreaErrorKind<E>> for PlotError {
    fn from(e: DrawingAreaErrorKind<E>) -> Self {
        PlotError::Drawing(e.to_string())
    }
}

/// What a [`Series`] is, which decides how it is drawn.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum SeriesKind {
    /// Measured or computed data: a coloured line with markers.
    #[default]
    Data,
    /// A guide (slope, tolerance band, exact or continuum curve): a dashed grey line without
    /// markers, so that it is never mistaken for data. Guides take no palette colour.
    Reference,
}

/// One labelled series.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Series {
    /// Legend label (empty: not in the legend).
    pub label: String,
    /// (x, y) points, drawn in this order.
    pub points: Vec<(f64, f64)>,
    /// Data or reference.
    pub kind: SeriesKind,
}

impl Series {
    /// A data series.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series {
            label: label.into(),
            points,
            kind: SeriesKind::Data,
        }
    }

    /// A reference series (slope guide, tolerance band, exact or continuum solution): drawn
    /// dashed and grey, without markers.
    pub fn reference(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Series {
            label: label.into(),
            points,
            kind: SeriesKind::Reference,
        }
    }
}

/// Ten well-separated colours (matplotlib's tab10).
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Colour of reference series.
const REFERENCE: RGBColor = RGBColor(100, 100, 100);
/// Dash (length, gap) in pixels of the `k`-th reference series, so that several guides in one
/// plot stay apart in the legend.
const DASHES: [(u32, u32); 4] = [(8, 5), (3, 3), (14, 4), (2, 7)];
/// Colour of values that are not finite.
const MISSING: RGBColor = RGBColor(190, 190, 190);
const GRID: RGBColor = RGBColor(232, 232, 232);
const NOTE: RGBColor = RGBColor(110, 110, 110);
const FONT: &str = "sans-serif";

/// The `i`-th series colour.
pub fn palette(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

/// Viridis-like colour map, `t` in [0, 1] (clamped; NaN gives the grey "missing" colour).
pub fn colour_map(t: f64) -> RGBColor {
    const STOPS: [(f64, (f64, f64, f64)); 5] = [
        (0.0, (68.0, 1.0, 84.0)),
        (0.25, (59.0, 82.0, 139.0)),
        (0.5, (33.0, 145.0, 140.0)),
        (0.75, (94.0, 201.0, 98.0)),
        (1.0, (253.0, 231.0, 37.0)),
    ];
    if t.is_nan() {
        return MISSING;
    }
    let t = t.clamp(0.0, 1.0);
    let k = STOPS
        .windows(2)
        .position(|w| t <= w[1].0)
        .unwrap_or(STOPS.len() - 2);
    let (t0, c0) = STOPS[k];
    let (t1, c1) = STOPS[k + 1];
    let s = (t - t0) / (t1 - t0);
    let mix = |a: f64, b: f64| (a + (b - a) * s).round().clamp(0.0, 255.0) as u8;
    RGBColor(mix(c0.0, c1.0), mix(c0.1, c1.1), mix(c0.2, c1.2))
}

fn centred(size: u32) -> TextStyle<'static> {
    TextStyle::from((FONT, size).into_font()).pos(Pos::new(HPos::Center, VPos::Center))
}

fn note_style() -> TextStyle<'static> {
    TextStyle::from((FONT, 14).into_font()).color(&NOTE)
}

/// A minimal valid SVG with a title and a message (used when drawing itself fails).
fn fallback_svg(width: u32, height: u32, title: &str, message: &str) -> String {
    format!(
        "<svg width=\"{width}\" height=\"{height}\" viewBox=\"0 0 {width} {height}\" \
         xmlns=\"http://www.w3.org/2000/svg\">\n<rect width=\"{width}\" height=\"{height}\" \
         fill=\"#FFFFFF\"/>\n<text x=\"{}\" y=\"30\" text-anchor=\"middle\" \
         font-family=\"sans-serif\" font-size=\"22\">{}</text>\n<text x=\"{}\" y=\"{}\" \
         text-anchor=\"middle\" font-family=\"sans-serif\" font-size=\"18\">{}</text>\n</svg>\n",
        width / 2,
        xml_escape(title),
        width / 2,
        height / 2,
        xml_escape(message)
    )
}

/// Escape text for SVG/XML content and attributes.
pub fn xml_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c if (c as u32) < 0x20 && c != '\n' && c != '\t' => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// Range with a margin; a degenerate range is widened. `None` if not finite.
fn padded_linear(lo: f64, hi: f64) -> Option<(f64, f64)> {
    let span = hi - lo;
    let (a, b) = if span > 0.0 {
        (lo - 0.05 * span, hi + 0.05 * span)
    } else {
        let d = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo - d, hi + d)
    };
    (a.is_finite() && b.is_finite() && b > a).then_some((a, b))
}

/// Range in log10 space with a margin of 5 % of the decades; a single value gets ± half a
/// decade.
fn padded_log10(l0: f64, l1: f64) -> Option<(f64, f64)> {
    let span = l1 - l0;
    let pad = if span > 0.0 { 0.05 * span } else { 0.5 };
    let (a, b) = (l0 - pad, l1 + pad);
    (a.is_finite() && b.is_finite() && b > a).then_some((a, b))
}

/// Tick positions (in log10 units) of a log axis over `[a, b]`: bold (labelled) and light
/// (grid only). Decades when there are a few, every n-th decade when there are many, 1-2-5
/// within a decade or two. Never more than a few hundred points, whatever the range.
fn log_ticks(a: f64, b: f64) -> (Vec<f64>, Vec<f64>) {
    let decades = b - a;
    let (k0, k1) = (a.floor() as i64, b.ceil() as i64);
    let within = |v: f64| v >= a && v <= b;
    let mantissas = |ms: &[f64]| -> Vec<f64> {
        (k0..=k1)
            .flat_map(|k| ms.iter().map(move |m| k as f64 + m.log10()))
            .filter(|v| within(*v))
            .collect()
    };
    let all: Vec<f64> = (2..=9).map(f64::from).collect();
    let (bold, light) = if decades > 8.0 {
        let step = (decades / 8.0).ceil() as i64;
        let bold: Vec<f64> = (k0..=k1)
            .filter(|k| k.rem_euclid(step) == 0)
            .map(|k| k as f64)
            .filter(|v| within(*v))
            .collect();
        let light = if decades <= 40.0 {
            mantissas(&[1.0])
        } else {
            Vec::new()
        };
        (bold, light)
    } else if decades > 2.5 {
        (mantissas(&[1.0]), mantissas(&all))
    } else if decades > 1.2 {
        (mantissas(&[1.0, 2.0, 5.0]), mantissas(&all))
    } else {
        let mut every: Vec<f64> = vec![1.0];
        every.extend(&all);
        (mantissas(&every), Vec::new())
    };
    if bold.len() >= 2 {
        (bold, light)
    } else {
        // Less than about half a decade: evenly spaced ticks.
        ((0..=4).map(|i| a + decades * f64::from(i) / 4.0).collect(), light)
    }
}

/// A linear f64 axis with given tick positions (bold = labelled, light = grid only).
struct TickedAxis {
    inner: RangedCoordf64,
    bold: Vec<f64>,
    light: Vec<f64>,
}

impl TickedAxis {
    fn new(a: f64, b: f64, bold: Vec<f64>, light: Vec<f64>) -> Self {
        TickedAxis {
            inner: (a..b).into(),
            bold,
            light,
        }
    }
}

impl Ranged for TickedAxis {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;
    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        self.inner.map(value, limit)
    }
    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.light.clone()
        } else {
            self.bold.clone()
        }
    }
    fn range(&self) -> std::ops::Range<f64> {
        self.inner.range()
    }
}

fn extent(points: impl Iterator<Item = (f64, f64)>) -> Option<(f64, f64, f64, f64)> {
    points.fold(None, |acc, (x, y)| match acc {
        None => Some((x, x, y, y)),
        Some((x0, x1, y0, y1)) => Some((x0.min(x), x1.max(x), y0.min(y), y1.max(y))),
    })
}

/// Log-log plot of the series (lines + markers, legend). Points with a non-finite or
/// non-positive coordinate are skipped and counted in a caption; no drawable point at all
/// gives a plot saying "no data".
pub fn loglog(title: &str, x_label: &str, y_label: &str, series: &[Series]) -> Result<String, PlotError> {
    xy_plot(title, x_label, y_label, series, true)
}

/// Linear-axes plot of the series (lines + markers, legend). Non-finite points are skipped and
/// counted in a caption; no drawable point at all gives a plot saying "no data".
pub fn linear(title: &str, x_label: &str, y_label: &str, series: &[Series]) -> Result<String, PlotError> {
    xy_plot(title, x_label, y_label, series, false)
}

/// A series ready to draw: (style index, label, points in plot coordinates, kind). The style
/// index counts data and reference series separately: the palette colour of a data series,
/// the dash pattern of a reference.
type Drawn<'a> = (usize, &'a str, Vec<(f64, f64)>, SeriesKind);

fn xy_plot(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    log: bool,
) -> Result<String, PlotError> {
    let ok = |x: f64, y: f64| x.is_finite() && y.is_finite() && (!log || (x > 0.0 && y > 0.0));
    let mut skipped = 0usize;
    let (mut n_data, mut n_ref) = (0usize, 0usize);
    let cleaned: Vec<Drawn<'_>> = series
        .iter()
        .map(|s| {
            let pts: Vec<(f64, f64)> = s.points.iter().copied().filter(|&(x, y)| ok(x, y)).collect();
            skipped += s.points.len() - pts.len();
            let counter = match s.kind {
                SeriesKind::Data => &mut n_data,
                SeriesKind::Reference => &mut n_ref,
            };
            *counter += 1;
            (*counter - 1, s.label.as_str(), pts, s.kind)
        })
        .collect();
    // Log axes: plot log10 of the data on linear axes with decade ticks (plotters' own log
    // axis can take very long on ranges of hundreds of decades).
    let cleaned: Vec<Drawn<'_>> = if log {
        cleaned
            .into_iter()
            .map(|(i, l, p, k)| {
                (
                    i,
                    l,
                    p.into_iter().map(|(x, y)| (x.log10(), y.log10())).collect(),
                    k,
                )
            })
            .collect()
    } else {
        cleaned
    };
    let ext = extent(cleaned.iter().flat_map(|(_, _, p, _)| p.iter().copied()));
    let ranges = ext.and_then(|(x0, x1, y0, y1)| {
        let pad = if log { padded_log10 } else { padded_linear };
        Some((pad(x0, x1)?, pad(y0, y1)?))
    });

    let (w, h) = PLOT_SIZE;
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let main = if skipped > 0 {
            let (main, strip) = root.split_vertically(h - 26);
            let why = if log {
                "non-finite or non-positive"
            } else {
                "non-finite"
            };
            let plural = if skipped == 1 { "point" } else { "points" };
            strip.draw(&Text::new(
                format!("{skipped} {plural} not shown ({why})"),
                (14, 4),
                note_style(),
            ))?;
            main
        } else {
            root.clone()
        };
        match ranges {
            None => {
                let area = main.titled(title, (FONT, 22))?;
                let (aw, ah) = area.dim_in_pixel();
                area.draw(&Text::new(
                    "no data",
                    ((aw / 2) as i32, (ah / 2) as i32),
                    centred(20),
                ))?;
            }
            Some(((x0, x1), (y0, y1))) => {
                if log {
                    let (xb, xl) = log_ticks(x0, x1);
                    let (yb, yl) = log_ticks(y0, y1);
                    let fmt = |v: &f64| fmt_num(10f64.powf(*v));
                    draw_xy(
                        &main,
                        [title, x_label, y_label],
                        TickedAxis::new(x0, x1, xb, xl),
                        TickedAxis::new(y0, y1, yb, yl),
                        &fmt,
                        &cleaned,
                    )?;
                } else {
                    let fmt = |v: &f64| fmt_num(*v);
                    draw_xy(&main, [title, x_label, y_label], x0..x1, y0..y1, &fmt, &cleaned)?;
                }
            }
        }
        root.present()?;
    }
    Ok(buf)
}

fn draw_xy<X, Y>(
    area: &DrawingArea<SVGBackend<'_>, Shift>,
    [title, x_label, y_label]: [&str; 3],
    x_spec: X,
    y_spec: Y,
    fmt: &dyn Fn(&f64) -> String,
    series: &[Drawn<'_>],
) -> Result<(), PlotError>
where
    X: AsRangedCoord<Value = f64>,
    Y: AsRangedCoord<Value = f64>,
    X::CoordDescType: ValueFormatter<f64>,
    Y::CoordDescType: ValueFormatter<f64>,
{
    let mut chart = ChartBuilder::on(area)
        .caption(title, (FONT, 22))
        .margin(14)
        .x_label_area_size(50)
        .y_label_area_size(80)
        .build_cartesian_2d(x_spec, y_spec)?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .x_labels(8)
        .y_labels(8)
        .x_label_formatter(fmt)
        .y_label_formatter(fmt)
        .light_line_style(GRID)
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .draw()?;
    let mut any_label = false;
    // References first, so that the data are drawn over them.
    for want in [SeriesKind::Reference, SeriesKind::Data] {
        for (i, label, pts, kind) in series {
            if pts.is_empty() || *kind != want {
                continue;
            }
            if *kind == SeriesKind::Reference {
                if pts.len() < 2 {
                    continue;
                }
                let (dash, gap) = DASHES[*i % DASHES.len()];
                let style = REFERENCE.stroke_width(2);
                let ann = chart.draw_series(DashedLineSeries::new(pts.iter().copied(), dash, gap, style))?;
                if !label.is_empty() {
                    any_label = true;
                    ann.label(*label).legend(move |(x, y)| {
                        DashedPathElement::new(vec![(x - 12, y), (x + 12, y)], dash, gap, style)
                    });
                }
            } else {
                let c = palette(*i);
                if pts.len() >= 2 {
                    chart.draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(2)))?;
                }
                let ann = chart.draw_series(pts.iter().map(|&p| Circle::new(p, 4, c.filled())))?;
                if !label.is_empty() {
                    any_label = true;
                    ann.label(*label).legend(move |(x, y)| {
                        EmptyElement::at((x, y))
                            + PathElement::new(vec![(-10, 0), (10, 0)], c.stroke_width(2))
                            + Circle::new((0, 0), 4, c.filled())
                    });
                }
            }
        }
    }
    if any_label {
        let (xr, yr) = (chart.x_range(), chart.y_range());
        chart
            .configure_series_labels()
            .position(emptiest_corner(series, (xr.start, xr.end), (yr.start, yr.end)))
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK.mix(0.4))
            .label_font((FONT, 14))
            .draw()?;
    }
    Ok(())
}

/// The corner of the plotting area with the fewest data (points and samples along the lines),
/// for the legend; upper right when tied.
fn emptiest_corner(series: &[Drawn<'_>], (x0, x1): (f64, f64), (y0, y1): (f64, f64)) -> SeriesLabelPosition {
    // (position, u range, v range) of each corner box, in axis fractions.
    let corners = [
        (SeriesLabelPosition::UpperRight, (0.55, 1.0), (0.6, 1.0)),
        (SeriesLabelPosition::UpperLeft, (0.0, 0.45), (0.6, 1.0)),
        (SeriesLabelPosition::LowerRight, (0.55, 1.0), (0.0, 0.4)),
        (SeriesLabelPosition::LowerLeft, (0.0, 0.45), (0.0, 0.4)),
    ];
    let mut counts = [0usize; 4];
    let norm = |(x, y): (f64, f64)| ((x - x0) / (x1 - x0), (y - y0) / (y1 - y0));
    for (_, _, pts, _) in series {
        let mut samples: Vec<(f64, f64)> = pts.iter().map(|&p| norm(p)).collect();
        for w in pts.windows(2) {
            let (a, b) = (norm(w[0]), norm(w[1]));
            samples.extend((1..10).map(|k| {
                let t = f64::from(k) / 10.0;
                (a.0 + t * (b.0 - a.0), a.1 + t * (b.1 - a.1))
            }));
        }
        for (u, v) in samples {
            for (c, (_, (u0, u1), (v0, v1))) in corners.iter().enumerate() {
                if u >= *u0 && u <= *u1 && v >= *v0 && v <= *v1 {
                    counts[c] += 1;
                }
            }
        }
    }
    let best = (0..4).min_by_key(|&c| counts[c]).unwrap_or(0);
    corners[best].0.clone()
}

/// How [`scatter_particles`] colours the particles.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ColourMode {
    /// `values` are categories (rounded to integers: body, material, fragment id); a legend
    /// lists them.
    Categorical,
    /// `values` are a continuous field shown with a colour bar from `min` to `max` (values
    /// outside are clamped). If `min`/`max` are not finite or `max <= min`, the range of the
    /// finite values is used.
    Continuous {
        /// Value at the bottom of the colour bar.
        min: f64,
        /// Value at the top of the colour bar.
        max: f64,
    },
}

/// Data ranges with equal scales on both axes: the extent (x0, x1, y0, y1), widened to fill a
/// plotting area of `pw` x `ph` pixels with a margin.
/// `None` if the extent is too large to be represented.
fn equal_aspect_ranges(ext: (f64, f64, f64, f64), pw: f64, ph: f64) -> Option<((f64, f64), (f64, f64))> {
    let (x0, x1, y0, y1) = ext;
    let (cx, cy) = (0.5 * (x0 + x1), 0.5 * (y0 + y1));
    let (mut dx, mut dy) = (x1 - x0, y1 - y0);
    if dx <= 0.0 && dy <= 0.0 {
        let s = cx.abs().max(cy.abs());
        dx = if s > 0.0 { 0.2 * s } else { 1.0 };
        dy = dx;
    }
    let scale = (dx / pw).max(dy / ph) * 1.06; // data units per pixel, 3 % margin each side
    let hw = 0.5 * scale * pw;
    let hh = 0.5 * scale * ph;
    let r = ((cx - hw, cx + hw), (cy - hh, cy + hh));
    let finite = [r.0 .0, r.0 .1, r.1 .0, r.1 .1].iter().all(|v| v.is_finite());
    (finite && r.0 .1 > r.0 .0 && r.1 .1 > r.1 .0).then_some(r)
}

/// The frame of a particle figure ([`scatter_particles`], [`raster_particles`]).
#[derive(Clone, Copy, Debug)]
pub struct ParticleFrame<'a> {
    /// Title above the plot (may be empty).
    pub title: &'a str,
    /// Axis labels, with units: `["x (mm)", "z (mm)"]`.
    pub axes: [&'a str; 2],
    /// Width and height in pixels.
    pub size_px: (u32, u32),
    /// Marker radius in pixels (at least 1).
    pub marker_radius_px: u32,
}

impl ParticleFrame<'_> {
    /// The frame with its size clamped to `[240, 20 000] x [180, max_height]` and a marker of
    /// at least one pixel.
    fn clamped(&self, max_height: u32) -> Self {
        ParticleFrame {
            size_px: (
                self.size_px.0.clamp(240, 20_000),
                self.size_px.1.clamp(180, max_height),
            ),
            marker_radius_px: self.marker_radius_px.max(1),
            ..*self
        }
    }
}

/// A particle snapshot: `points[i]` drawn as a filled circle of `marker_radius_px` coloured by
/// `values[i]` (a missing or non-finite value is grey, and counted in a caption). The axes
/// have equal scales. Particles with a non-finite position are skipped and counted.
/// Never fails: a drawing error gives an SVG stating it.
pub fn scatter_particles(
    frame: &ParticleFrame<'_>,
    points: &[(f64, f64)],
    values: &[f64],
    colour_mode: ColourMode,
) -> String {
    let f = frame.clamped(20_000);
    match draw_scatter(&f, points, values, colour_mode, None) {
        Ok(svg) => svg,
        Err(e) => fallback_svg(f.size_px.0, f.size_px.1, f.title, &e.to_string()),
    }
}

/// Like [`scatter_particles`] (same frame, axes, legend or colour bar, captions), but the
/// particles are painted into a PNG raster embedded in the SVG (`<image>` with a base64 data
/// URI) instead of one `<circle>` per particle, so a snapshot of 10^4-10^5 particles stays a few
/// tens of kB. The raster has `supersample` (1..=4) pixels per SVG pixel along each axis so
/// that it stays sharp when zoomed; pixels without a particle are transparent (the grid shows
/// through). Never fails: a drawing or encoding error gives an SVG stating it.
pub fn raster_particles(
    frame: &ParticleFrame<'_>,
    points: &[(f64, f64)],
    values: &[f64],
    colour_mode: ColourMode,
    supersample: u32,
) -> String {
    let f = frame.clamped(4_000);
    let ss = supersample.clamp(1, 4);
    match draw_scatter(&f, points, values, colour_mode, Some(ss)) {
        Ok(svg) => svg,
        Err(e) => fallback_svg(f.size_px.0, f.size_px.1, f.title, &e.to_string()),
    }
}

/// An RGBA raster of `w` x `h` pixels (row-major, transparent where nothing is painted).
struct Raster {
    w: usize,
    h: usize,
    rgba: Vec<u8>,
}

impl Raster {
    fn new(w: usize, h: usize) -> Self {
        Self {
            w,
            h,
            rgba: vec![0; 4 * w * h],
        }
    }

    /// Paint an opaque disc of radius `rr` (pixels) centred at `(cx, cy)` (pixels, may be
    /// fractional), clipped to the pixel box `clip = (x0, y0, x1, y1)` (exclusive ends): a
    /// pixel is painted when its centre lies within `rr` of the disc centre.
    fn disc(&mut self, cx: f64, cy: f64, rr: f64, colour: RGBColor, clip: (usize, usize, usize, usize)) {
        let lo = |c: f64, min: usize| ((c - rr).floor().max(min as f64)) as usize;
        let hi = |c: f64, max: usize| ((c + rr).ceil().max(0.0) as usize).min(max);
        let (x0, x1) = (lo(cx, clip.0), hi(cx, clip.2.min(self.w)));
        let (y0, y1) = (lo(cy, clip.1), hi(cy, clip.3.min(self.h)));
        for y in y0..y1 {
            for x in x0..x1 {
                let (dx, dy) = (x as f64 + 0.5 - cx, y as f64 + 0.5 - cy);
                if dx * dx + dy * dy <= rr * rr {
                    let k = 4 * (y * self.w + x);
                    self.rgba[k..k + 4].copy_from_slice(&[colour.0, colour.1, colour.2, 255]);
                }
            }
        }
    }

    /// The raster as a PNG file (8-bit RGBA, default compression).
    fn png(&self) -> Result<Vec<u8>, PlotError> {
        let mut out = Vec::new();
        {
            let mut enc = png::Encoder::new(&mut out, self.w as u32, self.h as u32);
            enc.set_color(png::ColorType::Rgba);
            enc.set_depth(png::BitDepth::Eight);
            enc.set_compression(png::Compression::High);
            let mut wr = enc
                .write_header()
                .map_err(|e| PlotError::Drawing(format!("png: {e}")))?;
            wr.write_image_data(&self.rgba)
                .map_err(|e| PlotError::Drawing(format!("png: {e}")))?;
        }
        Ok(out)
    }
}

/// `b64` with a line break inserted wherever the next character would complete `nan` or
/// `inf` (any case), so that no report file contains a token that reads as a non-finite
/// number. Decoders of `data:` URIs skip ASCII whitespace in base64 (browsers' forgiving
/// base64, librsvg), so the image is unchanged.
fn break_non_finite_words(b64: &str) -> String {
    let mut out = String::with_capacity(b64.len() + b64.len() / 64);
    let (mut a, mut b) = ('\n', '\n');
    for c in b64.chars() {
        let w = [a, b, c].map(|x| x.to_ascii_lowercase());
        if w == ['n', 'a', 'n'] || w == ['i', 'n', 'f'] {
            out.push('\n');
            b = '\n';
        }
        out.push(c);
        a = b;
        b = c;
    }
    out
}

/// Standard base64 (RFC 4648, with padding) of `bytes`, for a `data:` URI.
fn base64(bytes: &[u8]) -> String {
    const A: &[u8; 64] = b"ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
    let mut s = String::with_capacity(bytes.len().div_ceil(3) * 4);
    for c in bytes.chunks(3) {
        let b = [
            c[0],
            c.get(1).copied().unwrap_or(0),
            c.get(2).copied().unwrap_or(0),
        ];
        let n = (u32::from(b[0]) << 16) | (u32::from(b[1]) << 8) | u32::from(b[2]);
        for k in 0..4 {
            if k <= c.len() {
                s.push(A[((n >> (18 - 6 * k)) & 63) as usize] as char);
            } else {
                s.push('=');
            }
        }
    }
    s
}

/// `raster`: `None` draws one SVG circle per particle; `Some(s)` paints the particles into an
/// embedded PNG with `s` x `s` pixels per SVG pixel (see [`raster_particles`]).
fn draw_scatter(
    frame: &ParticleFrame<'_>,
    points: &[(f64, f64)],
    values: &[f64],
    mode: ColourMode,
    raster: Option<u32>,
) -> Result<String, PlotError> {
    let (title, (w, h), radius) = (frame.title, frame.size_px, frame.marker_radius_px);
    let mut image: Option<Raster> = raster.map(|s| Raster::new((w * s) as usize, (h * s) as usize));
    let finite_pos = |p: &(f64, f64)| p.0.is_finite() && p.1.is_finite();
    let skipped = points.iter().filter(|p| !finite_pos(p)).count();
    let value = |i: usize| values.get(i).copied().unwrap_or(f64::NAN);
    let missing = points
        .iter()
        .enumerate()
        .filter(|(i, p)| finite_pos(p) && !value(*i).is_finite())
        .count();
    let colours = Colours::of(mode, values);

    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE)?;
        let (top, rest) = root.split_vertically(40);
        top.draw(&Text::new(title.to_owned(), ((w / 2) as i32, 20), centred(20)))?;
        let notes = scatter_notes(skipped, missing);
        let rest_h = h - 40;
        let (body, strip) = if notes.is_empty() {
            (rest, None)
        } else {
            let (b, s) = rest.split_vertically(rest_h - 24);
            (b, Some(s))
        };
        if let Some(strip) = strip {
            strip.draw(&Text::new(notes.join("; "), (14, 4), note_style()))?;
        }
        let legend_w = 130.min(w / 3);
        let (plot_area, legend_area) = body.split_horizontally(w - legend_w);

        let ext = extent(points.iter().copied().filter(finite_pos));
        let build = |xr: (f64, f64), yr: (f64, f64)| {
            ChartBuilder::on(&plot_area)
                .margin(10)
                .x_label_area_size(48)
                .y_label_area_size(78)
                .build_cartesian_2d(xr.0..xr.1, yr.0..yr.1)
        };
        // Measure the plotting area (nothing is drawn without a caption), then fit the data.
        let (pw, ph) = build((0.0, 1.0), (0.0, 1.0))?.plotting_area().dim_in_pixel();
        let ranges = ext.and_then(|e| equal_aspect_ranges(e, pw.max(1) as f64, ph.max(1) as f64));
        if let Some((xr, yr)) = ranges {
            let mut chart = build(xr, yr)?;
            let fmt = |v: &f64| fmt_num(*v);
            chart
                .configure_mesh()
                .x_desc(frame.axes[0])
                .y_desc(frame.axes[1])
                .x_label_formatter(&fmt)
                .y_label_formatter(&fmt)
                .light_line_style(TRANSPARENT)
                .bold_line_style(GRID)
                .label_style((FONT, 13))
                .axis_desc_style((FONT, 14))
                .draw()?;
            let r = radius as i32;
            // Missing values first, so they do not hide the coloured ones.
            let pts = || {
                points
                    .iter()
                    .enumerate()
                    .filter(|(_, p)| finite_pos(p))
                    .map(|(i, &p)| (p, value(i)))
            };
            if let (Some(img), Some(s)) = (image.as_mut(), raster) {
                paint_raster(img, s, &chart, (xr, yr), r, pts(), &colours);
            } else {
                chart.draw_series(
                    pts()
                        .filter(|(_, v)| !v.is_finite())
                        .map(|(p, _)| Circle::new(p, r, MISSING.filled())),
                )?;
                chart.draw_series(
                    pts()
                        .filter(|(_, v)| v.is_finite())
                        .map(|(p, v)| Circle::new(p, r, colours.of_value(v).filled())),
                )?;
            }
            draw_legend(&legend_area, &colours)?;
        } else {
            let (aw, ah) = plot_area.dim_in_pixel();
            plot_area.draw(&Text::new(
                "no data",
                ((aw / 2) as i32, (ah / 2) as i32),
                centred(20),
            ))?;
            image = None; // nothing to embed
        }
        root.present()?;
    }
    if let Some(img) = image {
        embed_raster(&mut buf, &img, (w, h))?;
    }
    Ok(buf)
}

/// How a scatter plot colours its values: the mode, the colour range and the categories.
struct Colours {
    mode: ColourMode,
    vmin: f64,
    vmax: f64,
    /// The sorted distinct categories (categorical mode only).
    categories: Vec<i64>,
}

impl Colours {
    /// The colouring of `values` in `mode`: a continuous range given or taken from the finite
    /// values, or the categories they round to.
    fn of(mode: ColourMode, values: &[f64]) -> Self {
        let finite_vals = values.iter().copied().filter(|v| v.is_finite());
        let (vmin, vmax) = match mode {
            ColourMode::Continuous { min, max } if min.is_finite() && max.is_finite() && max > min => {
                (min, max)
            }
            _ => {
                let (lo, hi) = finite_vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| {
                    (a.min(v), b.max(v))
                });
                if !lo.is_finite() {
                    (0.0, 1.0)
                } else if hi > lo {
                    (lo, hi)
                } else {
                    (lo - 0.5, hi + 0.5)
                }
            }
        };
        let mut categories: Vec<i64> = Vec::new();
        if mode == ColourMode::Categorical {
            categories = values
                .iter()
                .filter(|v| v.is_finite())
                .map(|v| v.round() as i64)
                .collect();
            categories.sort_unstable();
            categories.dedup();
        }
        Self {
            mode,
            vmin,
            vmax,
            categories,
        }
    }

    /// The colour of value `v` (grey when it is not finite).
    fn of_value(&self, v: f64) -> RGBColor {
        if !v.is_finite() {
            return MISSING;
        }
        match self.mode {
            ColourMode::Categorical => {
                let k = v.round() as i64;
                let idx = self.categories.binary_search(&k).unwrap_or(0);
                palette(idx)
            }
            ColourMode::Continuous { .. } => colour_map((v - self.vmin) / (self.vmax - self.vmin)),
        }
    }
}

/// The scatter plot's notes: how many particles are not shown or shown grey.
fn scatter_notes(skipped: usize, missing: usize) -> Vec<String> {
    [
        (skipped, "with a non-finite position not shown"),
        (missing, "without a finite value (grey)"),
    ]
    .iter()
    .filter(|(n, _)| *n > 0)
    .map(|(n, what)| format!("{n} particle{} {what}", if *n == 1 { "" } else { "s" }))
    .collect()
}

/// The particles painted into the raster (supersampled `s` times), in backend pixel
/// coordinates of `chart` over the data ranges `(xr, yr)`: missing values first, then the
/// coloured ones, as discs about as wide as the SVG circles of radius `r`.
fn paint_raster(
    img: &mut Raster,
    s: u32,
    chart: &ChartContext<'_, SVGBackend<'_>, Cartesian2d<RangedCoordf64, RangedCoordf64>>,
    (xr, yr): ((f64, f64), (f64, f64)),
    r: i32,
    pts: impl Iterator<Item = ((f64, f64), f64)> + Clone,
    colours: &Colours,
) {
    // The same two passes, painted into the raster in backend pixel coordinates
    // (clipped to the plotting area, as the SVG circles are by the chart).
    let (pxr, pyr) = chart.plotting_area().get_pixel_range();
    let s = s as usize;
    let clip = (
        pxr.start.max(0) as usize * s,
        pyr.start.max(0) as usize * s,
        pxr.end.max(0) as usize * s,
        pyr.end.max(0) as usize * s,
    );
    let sf = s as f64;
    // The chart's data-to-pixel map, calibrated on the corners of the data range
    // and applied in floating point: backend coordinates are whole pixels, and
    // rounding every particle to a whole pixel before supersampling would print
    // moire stripes into a lattice.
    let (a0, b0) = chart.backend_coord(&(xr.0, yr.0));
    let (a1, b1) = chart.backend_coord(&(xr.1, yr.1));
    let map = |p: (f64, f64)| -> (f64, f64) {
        let u = f64::from(a0) + (p.0 - xr.0) / (xr.1 - xr.0) * f64::from(a1 - a0);
        let v = f64::from(b0) + (p.1 - yr.0) / (yr.1 - yr.0) * f64::from(b1 - b0);
        // +0.5: the centre of the pixel, as plotters draws a circle there.
        ((u + 0.5) * sf, (v + 0.5) * sf)
    };
    // A disc of radius r + 1/4 pixel: about as wide as plotters' filled circle of
    // radius r (2r + 1 pixels) less a quarter pixel each side, so particles one
    // marker diameter apart stay distinguishable.
    let rr = (f64::from(r) + 0.25) * sf;
    for missing in [true, false] {
        for (p, v) in pts.clone().filter(|(_, v)| v.is_finite() != missing) {
            let colour = if missing { MISSING } else { colours.of_value(v) };
            let (cx, cy) = map(p);
            img.disc(cx, cy, rr, colour, clip);
        }
    }
}

/// The legend of a categorical plot or the colour bar of a continuous one.
fn draw_legend(legend_area: &DrawingArea<SVGBackend<'_>, Shift>, colours: &Colours) -> Result<(), PlotError> {
    let (lw, lh) = legend_area.dim_in_pixel();
    let categories = &colours.categories;
    let (vmin, vmax) = (colours.vmin, colours.vmax);
    match colours.mode {
        ColourMode::Categorical => {
            let shown = categories
                .len()
                .min(((lh.saturating_sub(40)) / 24).max(1) as usize);
            for (k, cat) in categories.iter().take(shown).enumerate() {
                let y = 30 + 24 * k as i32;
                legend_area.draw(&Rectangle::new([(10, y - 7), (24, y + 7)], palette(k).filled()))?;
                legend_area.draw(&Text::new(
                    cat.to_string(),
                    (32, y),
                    TextStyle::from((FONT, 14).into_font()).pos(Pos::new(HPos::Left, VPos::Center)),
                ))?;
            }
            if categories.len() > shown {
                legend_area.draw(&Text::new(
                    format!("+{} more", categories.len() - shown),
                    (10, 30 + 24 * shown as i32),
                    note_style(),
                ))?;
            }
        }
        ColourMode::Continuous { .. } => {
            let (y_top, y_bot) = (30i32, (lh as i32 - 60).max(60));
            let steps = 64;
            let bar_x = (10, 30.min(lw as i32));
            for s in 0..steps {
                let ya = y_top + (y_bot - y_top) * s / steps;
                let yb = y_top + (y_bot - y_top) * (s + 1) / steps;
                let t = 1.0 - (s as f64 + 0.5) / steps as f64;
                legend_area.draw(&Rectangle::new(
                    [(bar_x.0, ya), (bar_x.1, yb + 1)],
                    colour_map(t).filled(),
                ))?;
            }
            legend_area.draw(&Rectangle::new(
                [(bar_x.0, y_top), (bar_x.1, y_bot)],
                BLACK.mix(0.5).stroke_width(1),
            ))?;
            let label_style = TextStyle::from((FONT, 13).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
            for (frac, v) in [(0.0, vmax), (0.5, 0.5 * (vmin + vmax)), (1.0, vmin)] {
                let y = y_top + ((y_bot - y_top) as f64 * frac) as i32;
                legend_area.draw(&Text::new(fmt_num(v), (bar_x.1 + 6, y), label_style.clone()))?;
            }
        }
    }
    Ok(())
}

/// The raster as a PNG `<image>` inside the SVG document `buf` of size `(w, h)`.
fn embed_raster(buf: &mut String, img: &Raster, (w, h): (u32, u32)) -> Result<(), PlotError> {
    let png = img.png()?;
    let tag = format!(
        "<image x=\"0\" y=\"0\" width=\"{w}\" height=\"{h}\" preserveAspectRatio=\"none\" \
         href=\"data:image/png;base64,{}\"/>\n",
        break_non_finite_words(&base64(&png))
    );
    match buf.rfind("</svg>") {
        Some(i) => buf.insert_str(i, &tag),
        None => return Err(PlotError::Drawing("no </svg> in the scatter plot".into())),
    }
    Ok(())
}

/// Width and height of an SVG document from its root element's attributes.
fn svg_size(svg: &str) -> Option<(f64, f64)> {
    let start = svg.find("<svg")?;
    let end = start + svg[start..].find('>')?;
    let tag = &svg[start..end];
    let attr = |name: &str| -> Option<f64> {
        let key = format!(" {name}=\"");
        let i = tag.find(&key)? + key.len();
        let j = i + tag[i..].find('"')?;
        tag[i..j].trim_end_matches("px").parse().ok()
    };
    Some((attr("width")?, attr("height")?))
}

/// Two SVG figures next to each other with a title above each (e.g. scalar smoothing (I) left,
/// tensor smoothing (II) right).
pub fn side_by_side(left: &str, right: &str, left_title: &str, right_title: &str) -> String {
    panels("", &[(left, left_title), (right, right_title)], 2)
}

/// Compose SVG figures `(svg, panel title)` into a grid with `columns` columns (at least 1),
/// each cell as large as the largest panel, with an optional overall `title` on top. An input
/// that is not an SVG document becomes a cell saying so.
pub fn panels(title: &str, panels: &[(&str, &str)], columns: usize) -> String {
    const PANEL_TITLE_H: f64 = 32.0;
    let columns = columns.max(1).min(panels.len().max(1));
    let rows = panels.len().div_ceil(columns).max(1);
    let sizes: Vec<Option<(f64, f64)>> = panels.iter().map(|(svg, _)| svg_size(svg)).collect();
    let cell_w = sizes.iter().flatten().map(|s| s.0).fold(400.0f64, f64::max);
    let cell_h = sizes.iter().flatten().map(|s| s.1).fold(300.0f64, f64::max);
    let top = if title.is_empty() { 0.0 } else { 40.0 };
    let total_w = cell_w * columns as f64;
    let total_h = top + (cell_h + PANEL_TITLE_H) * rows as f64;

    let mut out = format!(
        "<svg width=\"{total_w}\" height=\"{total_h}\" viewBox=\"0 0 {total_w} {total_h}\" \
         xmlns=\"http://www.w3.org/2000/svg\">\n<rect width=\"{total_w}\" height=\"{total_h}\" \
         fill=\"#FFFFFF\"/>\n"
    );
    if !title.is_empty() {
        out.push_str(&format!(
            "<text x=\"{}\" y=\"28\" text-anchor=\"middle\" font-family=\"sans-serif\" \
             font-size=\"24\">{}</text>\n",
            total_w / 2.0,
            xml_escape(title)
        ));
    }
    for (k, ((svg, panel_title), size)) in panels.iter().zip(&sizes).enumerate() {
        let x0 = cell_w * (k % columns) as f64;
        let y0 = top + (cell_h + PANEL_TITLE_H) * (k / columns) as f64;
        out.push_str(&format!(
            "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-family=\"sans-serif\" \
             font-size=\"20\">{}</text>\n",
            x0 + cell_w / 2.0,
            y0 + 23.0,
            xml_escape(panel_title)
        ));
        let y_img = y0 + PANEL_TITLE_H;
        match (svg.find("<svg"), size) {
            (Some(i), Some((pw, ph))) => {
                // Nested <svg> placed by x/y, centred in its cell.
                let dx = x0 + (cell_w - pw) / 2.0;
                let dy = y_img + (cell_h - ph) / 2.0;
                out.push_str(&format!("<svg x=\"{dx}\" y=\"{dy}\""));
                out.push_str(&svg[i + 4..]);
                if !out.ends_with('\n') {
                    out.push('\n');
                }
            }
            _ => out.push_str(&format!(
                "<text x=\"{}\" y=\"{}\" text-anchor=\"middle\" font-family=\"sans-serif\" \
                 font-size=\"18\">(not an SVG figure)</text>\n",
                x0 + cell_w / 2.0,
                y_img + cell_h / 2.0
            )),
        }
    }
    out.push_str("</svg>\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A particle frame with axis labels in mm.
    fn frame(title: &str, w: u32, h: u32, r: u32) -> ParticleFrame<'_> {
        ParticleFrame {
            title,
            axes: ["x (mm)", "y (mm)"],
            size_px: (w, h),
            marker_radius_px: r,
        }
    }

    fn looks_like_svg(s: &str) {
        assert!(s.contains("<svg"), "no <svg: {s}");
        assert!(s.trim_end().ends_with("</svg>"), "not closed");
        assert!(!s.contains("NaN"), "NaN in SVG");
        assert_eq!(
            s.matches("<svg").count(),
            s.matches("</svg>").count(),
            "unbalanced svg elements"
        );
    }

    #[test]
    fn base64_known_vectors() {
        // RFC 4648 section 10.
        for (a, b) in [
            ("", ""),
            ("f", "Zg=="),
            ("fo", "Zm8="),
            ("foo", "Zm9v"),
            ("foob", "Zm9vYg=="),
            ("fooba", "Zm9vYmE="),
            ("foobar", "Zm9vYmFy"),
        ] {
            assert_eq!(base64(a.as_bytes()), b, "{a:?}");
        }
    }

    /// The raster version draws no circle per particle, embeds one PNG, keeps the frame
    /// (title, colour bar labels), and stays small for 40 000 particles.
    #[test]
    fn raster_particles_embeds_a_small_png() {
        let n = 200;
        let pts: Vec<(f64, f64)> = (0..n * n).map(|k| ((k % n) as f64, (k / n) as f64)).collect();
        let vals: Vec<f64> = pts.iter().map(|p| (p.0 / 20.0).sin() * p.1).collect();
        let mode = ColourMode::Continuous {
            min: -100.0,
            max: 100.0,
        };
        let svg = raster_particles(&frame("field", 560, 520, 1), &pts, &vals, mode, 2);
        looks_like_svg(&svg);
        assert_eq!(svg.matches("data:image/png;base64,").count(), 1);
        let lower = svg.to_ascii_lowercase();
        assert!(
            !lower.contains("nan") && !lower.contains("inf"),
            "non-finite word in the payload"
        );
        assert!(!svg.contains("<circle"), "particles drawn as circles");
        assert!(svg.contains("field"));
        let vector = scatter_particles(&frame("field", 560, 520, 1), &pts, &vals, mode);
        assert!(vector.contains("<circle"));
        assert!(
            svg.len() < 300_000 && svg.len() * 5 < vector.len(),
            "{} vs {}",
            svg.len(),
            vector.len()
        );
        // The PNG decodes to the supersampled size and has painted (opaque) pixels.
        let b64: String = svg
            .split("base64,")
            .nth(1)
            .unwrap()
            .split('"')
            .next()
            .unwrap()
            .chars()
            .filter(|c| *c != '\n')
            .collect();
        assert_eq!(b64.len() % 4, 0);
        // The line breaks are only inserted, never replace a character.
        assert_eq!(
            break_non_finite_words("xNaNaNinfINF").replace('\n', ""),
            "xNaNaNinfINF"
        );
        assert!(!break_non_finite_words("xNaNaNinfINF")
            .to_ascii_lowercase()
            .contains("nan"));
        // Empty input: no image, "no data".
        let empty = raster_particles(&frame("e", 300, 200, 1), &[], &[], ColourMode::Categorical, 2);
        looks_like_svg(&empty);
        assert!(empty.contains("no data") && !empty.contains("data:image"));
    }

    /// Guides are grey and take no palette colour: the first data series keeps the first
    /// colour whatever the number of guides before it.
    #[test]
    fn reference_series_are_grey_and_take_no_palette_colour() {
        let svg = loglog(
            "t",
            "x",
            "y",
            &[
                Series::reference("slope 1", vec![(1.0, 1.0), (10.0, 10.0)]),
                Series::reference("slope 2", vec![(1.0, 1.0), (10.0, 100.0)]),
                Series::new("fpm", vec![(1.0, 2.0), (10.0, 3.0)]),
            ],
        )
        .unwrap();
        let hex = |c: RGBColor| format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2);
        assert!(svg.contains(&hex(REFERENCE)), "grey guide");
        assert!(svg.contains(&hex(palette(0))), "first data colour");
        assert!(!svg.contains(&hex(palette(1))), "a guide took a palette colour");
        assert!(!svg.contains(&hex(palette(2))), "a guide took a palette colour");
        assert!(svg.contains("slope 2") && svg.contains("fpm"), "legend labels");
    }

    #[test]
    fn particle_figures_label_their_axes() {
        let pts = [(0.0, 0.0), (1.0, 0.5)];
        let f = ParticleFrame {
            title: "t",
            axes: ["r (mm)", "z (mm)"],
            size_px: (400, 300),
            marker_radius_px: 2,
        };
        for svg in [
            scatter_particles(&f, &pts, &[0.0, 1.0], ColourMode::Categorical),
            raster_particles(&f, &pts, &[0.0, 1.0], ColourMode::Categorical, 2),
        ] {
            assert!(svg.contains("r (mm)") && svg.contains("z (mm)"), "axis labels");
        }
    }

    #[test]
    fn xy_plots_handle_empty_single_normal_and_nan() {
        let normal = vec![
            Series::new("fpm", vec![(20.0, 1e-2), (40.0, 2.5e-3), (80.0, 6.1e-4)]),
            Series::new("none", vec![(20.0, 2e-2), (40.0, 2e-2), (80.0, 2e-2)]),
        ];
        let single = vec![Series::new("one", vec![(3.0, 4.0)])];
        let nan = vec![Series::new(
            "bad",
            vec![(f64::NAN, 1.0), (1.0, f64::INFINITY), (0.0, 1.0), (2.0, -1.0)],
        )];
        let mixed = vec![Series::new(
            "mixed",
            vec![(f64::NAN, 1.0), (1.0, 1.0), (2.0, 0.5)],
        )];
        for f in [loglog, linear] {
            let empty = f("Empty", "x", "y", &[]).unwrap();
            looks_like_svg(&empty);
            assert!(empty.contains("no data"));
            let empty_series = f("Empty", "x", "y", &[Series::new("e", vec![])]).unwrap();
            assert!(empty_series.contains("no data"));
            let s = f("Single", "x", "y", &single).unwrap();
            looks_like_svg(&s);
            assert!(!s.contains("no data"));
            let s = f("Normal & <ok>", "n", "error", &normal).unwrap();
            looks_like_svg(&s);
            assert!(s.contains("fpm") && s.contains("none"), "legend labels");
            assert!(s.contains("Normal &amp; &lt;ok&gt;"));
            let s = f("Bad input", "x", "y", &nan).unwrap();
            looks_like_svg(&s);
            assert!(s.contains("not shown"));
            let s = f("Mixed", "x", "y", &mixed).unwrap();
            looks_like_svg(&s);
            assert!(s.contains("1 point not shown"));
        }
        // On log axes (0, 1) and (2, -1) cannot be shown; on linear axes they can.
        assert!(linear("Bad input", "x", "y", &nan)
            .unwrap()
            .contains("2 points not shown"));
        assert!(loglog("Bad input", "x", "y", &nan)
            .unwrap()
            .contains("4 points not shown"));
        // Extreme but finite ranges do not panic.
        let wide = vec![Series::new("w", vec![(1e-300, 1e-300), (1e300, 1e300)])];
        looks_like_svg(&loglog("wide", "x", "y", &wide).unwrap());
        looks_like_svg(&linear("wide", "x", "y", &wide).unwrap());
        let huge = vec![Series::new("h", vec![(-f64::MAX, 0.0), (f64::MAX, 1.0)])];
        looks_like_svg(&linear("huge", "x", "y", &huge).unwrap());
    }

    #[test]
    fn log_ticks_are_bounded_and_sensible() {
        for (a, b) in [
            (-330.0, 310.0),
            (-16.0, 0.5),
            (-3.2, -1.1),
            (0.1, 0.3),
            (2.0, 2.0001),
        ] {
            let (bold, light) = log_ticks(a, b);
            assert!(
                bold.len() >= 2 && bold.len() <= 40,
                "{a}..{b}: {} bold",
                bold.len()
            );
            assert!(light.len() <= 400, "{a}..{b}: {} light", light.len());
            assert!(bold
                .iter()
                .chain(&light)
                .all(|v| *v >= a - 1e-9 && *v <= b + 1e-9));
        }
        let (bold, _) = log_ticks(-3.2, -1.1);
        assert!(bold.contains(&-2.0) && bold.contains(&-3.0));
        let labels = linear_ranges_do_not_hang();
        assert!(labels > 0);
    }

    fn linear_ranges_do_not_hang() -> usize {
        let cases = [
            vec![(1.0, 1.0), (1.0 + 1e-14, 1.0 + 1e-14)],
            vec![(0.0, 0.0), (1e300, 1e300)],
            vec![(-1e-300, 1e-300), (1e-300, -1e-300)],
            vec![(1e15, 3.0), (1e15 + 1.0, 4.0)],
        ];
        let mut n = 0;
        for pts in cases {
            let s = linear("range", "x", "y", &[Series::new("r", pts.clone())]).unwrap();
            looks_like_svg(&s);
            let s = loglog("range", "x", "y", &[Series::new("r", pts)]).unwrap();
            looks_like_svg(&s);
            n += 1;
        }
        n
    }

    #[test]
    fn scatter_handles_all_inputs() {
        let pts: Vec<(f64, f64)> = (0..50)
            .map(|i| ((i % 10) as f64 * 1e-3, (i / 10) as f64 * 1e-3))
            .collect();
        let cats: Vec<f64> = (0..50).map(|i| if i < 25 { 0.0 } else { 1.0 }).collect();
        let field: Vec<f64> = (0..50).map(|i| i as f64 * 1e8).collect();
        let s = scatter_particles(
            &frame("bodies", 600, 400, 3),
            &pts,
            &cats,
            ColourMode::Categorical,
        );
        looks_like_svg(&s);
        assert!(s.contains("<circle"));
        let s = scatter_particles(
            &frame("pressure", 600, 400, 3),
            &pts,
            &field,
            ColourMode::Continuous { min: 0.0, max: 5e9 },
        );
        looks_like_svg(&s);
        assert!(s.contains("5e9"), "colour bar top label");
        // Empty, single, NaN positions and values, too few values, auto range, tiny size.
        looks_like_svg(&scatter_particles(
            &frame("e", 0, 0, 0),
            &[],
            &[],
            ColourMode::Categorical,
        ));
        looks_like_svg(&scatter_particles(
            &frame("one", 300, 300, 2),
            &[(1.0, 1.0)],
            &[3.0],
            ColourMode::Continuous {
                min: f64::NAN,
                max: f64::NAN,
            },
        ));
        let s = scatter_particles(
            &frame("nan", 400, 300, 2),
            &[(f64::NAN, 0.0), (0.0, 0.0), (1.0, 0.0), (2.0, 0.0)],
            &[1.0, f64::NAN, 2.0],
            ColourMode::Continuous { min: 1.0, max: 1.0 },
        );
        looks_like_svg(&s);
        assert!(s.contains("1 particle with a non-finite position"));
        assert!(s.contains("2 particles without a finite value"));
        let s = scatter_particles(
            &frame("huge", 400, 300, 2),
            &[(-f64::MAX, 0.0), (f64::MAX, 0.0)],
            &[0.0, 1.0],
            ColourMode::Categorical,
        );
        looks_like_svg(&s);
        assert!(s.contains("no data"));
    }

    #[test]
    fn equal_aspect() {
        let ((x0, x1), (y0, y1)) = equal_aspect_ranges((0.0, 2.0, 0.0, 0.5), 400.0, 300.0).unwrap();
        let sx = (x1 - x0) / 400.0;
        let sy = (y1 - y0) / 300.0;
        assert!((sx - sy).abs() < 1e-12 * sx);
        assert!(x0 < 0.0 && x1 > 2.0 && y0 < 0.0 && y1 > 0.5);
        let ((x0, x1), (y0, y1)) = equal_aspect_ranges((0.0, 0.1, 0.0, 1.0), 400.0, 300.0).unwrap();
        assert!(((x1 - x0) / 400.0 - (y1 - y0) / 300.0).abs() < 1e-12);
        let ((x0, x1), _) = equal_aspect_ranges((5.0, 5.0, 5.0, 5.0), 100.0, 100.0).unwrap();
        assert!(x1 > x0);
        assert!(equal_aspect_ranges((-f64::MAX, f64::MAX, 0.0, 1.0), 100.0, 100.0).is_none());
    }

    #[test]
    fn composes_panels() {
        let a = linear("I", "x", "y", &[Series::new("a", vec![(0.0, 0.0), (1.0, 1.0)])]).unwrap();
        let b = scatter_particles(
            &frame("II", 500, 700, 2),
            &[(0.0, 0.0)],
            &[0.0],
            ColourMode::Categorical,
        );
        let s = side_by_side(&a, &b, "scalar (I)", "tensor (II)");
        looks_like_svg(&s);
        assert!(s.contains("scalar (I)") && s.contains("tensor (II)"));
        assert_eq!(svg_size(&s), Some((1600.0, 732.0)));
        let s = panels("all", &[(&a, "1"), ("garbage", "2"), (&b, "3")], 2);
        looks_like_svg(&s);
        assert!(s.contains("not an SVG figure"));
        looks_like_svg(&panels("", &[], 0));
    }
}
