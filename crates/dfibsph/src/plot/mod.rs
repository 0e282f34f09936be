//! PNG figures drawn by the program itself (no Python, no system fonts).
//!
//! A [`Figure`] is a set of [`LineSeries`] on one pair of axes, with grid and legend.
//! [`write_png`] draws one figure, [`write_grid_png`] lays several out in a grid (for
//! example spectra arranged by KC and H/D). Images are rendered into memory with
//! plotters' bitmap backend, encoded with the `png` crate and written atomically, so a
//! figure on disk is always complete.
//!
//! Text uses DejaVu Sans, embedded in the binary and registered with plotters on first
//! use, so rendering does not depend on fontconfig or installed fonts.

use std::fmt;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::ranged1d::ValueFormatter;
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{register_font, FontStyle};

use crate::output::atomic::write_atomic;

mod field;
pub use field::{write_field_grid_png, FieldPanel};

/// DejaVu Sans (Bitstream Vera licence), used for all text.
static FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
/// The family name every text style below refers to (plotters' `FontFamily::SansSerif`).
pub(crate) const FONT_FAMILY: &str = "sans-serif";

/// Smallest panel side in pixels (below it the axis labels no longer fit).
pub const MIN_PANEL_PX: u32 = 64;
/// Largest image side in pixels.
pub const MAX_SIDE_PX: u32 = 16_384;
/// Largest image area in pixels (the RGB buffer is 3 bytes per pixel).
pub const MAX_PIXELS: u64 = 64 << 20;
/// With `log_y` and no explicit `y_range`, the automatic range spans at most this many
/// decades below the largest value (spectra otherwise stretch down to rounding noise).
pub const LOG_AUTO_DECADES: f64 = 6.0;

/// Fixed colour cycle (the "tab10" palette), as RGB.
pub const PALETTE: [(u8, u8, u8); 10] = [
    (31, 119, 180),
    (255, 127, 14),
    (44, 160, 44),
    (214, 39, 40),
    (148, 103, 189),
    (140, 86, 75),
    (227, 119, 194),
    (127, 127, 127),
    (188, 189, 34),
    (23, 190, 207),
];

/// Colour of the series at `index` (cycles through [`PALETTE`]).
pub fn palette(index: usize) -> (u8, u8, u8) {
    PALETTE[index % PALETTE.len()]
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum SeriesStyle {
    /// Straight segments between consecutive points.
    #[default]
    Line,
    /// A filled circle at each point.
    Markers,
    /// Both.
    LineAndMarkers,
}

/// One data series; its colour is [`palette`] of its index in [`Figure::series`].
/// Points with a non-finite coordinate (or `y <= 0` on a log axis) are skipped and break
/// the line. An empty `label` keeps the series out of the legend.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct LineSeries {
    pub label: String,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub style: SeriesStyle,
}

/// A figure: one pair of axes. Ranges left `None` are fitted to the data (with a small
/// margin); `log_y` makes the y axis logarithmic. The legend (the series with a label)
/// is drawn between the title and the axes, never over the data.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Figure {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<LineSeries>,
    pub x_range: Option<(f64, f64)>,
    pub y_range: Option<(f64, f64)>,
    pub log_y: bool,
    /// Horizontal reference lines (e.g. 0), drawn in grey under the data; an automatic
    /// y range includes them.
    pub h_lines: Vec<f64>,
}

/// Why a figure could not be written. Every message names the file.
#[derive(Debug)]
pub enum PlotError {
    /// The figure has no series (or a grid has no panels).
    NoSeries { path: PathBuf },
    /// No series has a drawable point (all empty, NaN or non-positive on a log axis).
    NoData { path: PathBuf },
    /// A series' `x` and `y` differ in length.
    LengthMismatch { path: PathBuf, label: String },
    /// An explicit axis range is not finite and increasing (or not positive on a log axis).
    InvalidRange { path: PathBuf, axis: &'static str },
    /// Image or panel size out of bounds, or zero grid columns.
    BadSize {
        path: PathBuf,
        width: u32,
        height: u32,
    },
    /// The embedded font could not be registered.
    Font { path: PathBuf },
    /// Plotters failed while drawing.
    Draw { path: PathBuf, message: String },
    /// PNG encoding failed.
    Encode { path: PathBuf, message: String },
    /// Writing the file failed.
    Io { path: PathBuf, source: io::Error },
}

impl fmt::Display for PlotError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        use PlotError::*;
        match self {
            NoSeries { path } => write!(f, "{}: nothing to plot (no series)", path.display()),
            NoData { path } => write!(f, "{}: no finite data points to plot", path.display()),
            LengthMismatch { path, label } => write!(
                f,
                "{}: series \"{label}\" has x and y of different lengths",
                path.display()
            ),
            InvalidRange { path, axis } => {
                write!(f, "{}: invalid {axis} axis range", path.display())
            }
            BadSize {
                path,
                width,
                height,
            } => write!(
                f,
                "{}: unsupported image size {width}x{height} (panels at least {MIN_PANEL_PX} px, \
                 image at most {MAX_SIDE_PX} px a side and {MAX_PIXELS} px, columns >= 1)",
                path.display()
            ),
            Font { path } => write!(f, "{}: cannot load the embedded font", path.display()),
            Draw { path, message } => write!(f, "{}: drawing failed: {message}", path.display()),
            Encode { path, message } => {
                write!(f, "{}: PNG encoding failed: {message}", path.display())
            }
            Io { path, source } => write!(f, "{}: cannot write: {source}", path.display()),
        }
    }
}

impl std::error::Error for PlotError {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            PlotError::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}

/// Register the embedded font with plotters, once per process.
fn ensure_font() -> bool {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    *REGISTERED.get_or_init(|| register_font(FONT_FAMILY, FontStyle::Normal, FONT_BYTES).is_ok())
}

/// Problems found in a figure before drawing (turned into [`PlotError`] with the path).
enum Invalid {
    NoSeries,
    NoData,
    LengthMismatch(String),
    Range(&'static str),
}

impl Invalid {
    fn at(self, path: &Path) -> PlotError {
        let path = path.to_path_buf();
        match self {
            Invalid::NoSeries => PlotError::NoSeries { path },
            Invalid::NoData => PlotError::NoData { path },
            Invalid::LengthMismatch(label) => PlotError::LengthMismatch { path, label },
            Invalid::Range(axis) => PlotError::InvalidRange { path, axis },
        }
    }
}

/// Axis ranges of a validated figure.
#[derive(Debug)]
struct Layout {
    x: (f64, f64),
    y: (f64, f64),
}

fn drawable(log_y: bool, x: f64, y: f64) -> bool {
    x.is_finite() && y.is_finite() && (!log_y || y > 0.0)
}

/// Widen a data range by a margin; a zero-width range gets a unit (or relative) width.
fn pad_linear(lo: f64, hi: f64) -> (f64, f64) {
    let w = hi - lo;
    if w > 0.0 {
        (lo - 0.03 * w, hi + 0.03 * w)
    } else {
        let h = if lo != 0.0 { 0.1 * lo.abs() } else { 0.5 };
        (lo - h, hi + h)
    }
}

fn pad_log(lo: f64, hi: f64) -> (f64, f64) {
    let lo = lo.max(hi * 10f64.powf(-LOG_AUTO_DECADES));
    let (l0, l1) = (lo.log10(), hi.log10());
    let m = if l1 > l0 { 0.03 * (l1 - l0) } else { 0.5 };
    (10f64.powf(l0 - m), 10f64.powf(l1 + m))
}

fn check_range(r: (f64, f64), log: bool, axis: &'static str) -> Result<(f64, f64), Invalid> {
    let ok = r.0.is_finite() && r.1.is_finite() && r.0 < r.1 && (!log || r.0 > 0.0);
    if ok {
        Ok(r)
    } else {
        Err(Invalid::Range(axis))
    }
}

/// Validate a figure and fit its axis ranges.
fn layout(fig: &Figure) -> Result<Layout, Invalid> {
    if fig.series.is_empty() {
        return Err(Invalid::NoSeries);
    }
    if let Some(s) = fig.series.iter().find(|s| s.x.len() != s.y.len()) {
        return Err(Invalid::LengthMismatch(s.label.clone()));
    }
    let points = || {
        fig.series
            .iter()
            .flat_map(|s| s.x.iter().copied().zip(s.y.iter().copied()))
            .filter(|&(x, y)| drawable(fig.log_y, x, y))
    };
    let bounds = |vals: &mut dyn Iterator<Item = f64>| {
        vals.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        })
    };
    let bx = bounds(&mut points().map(|p| p.0));
    if bx.0 > bx.1 {
        return Err(Invalid::NoData);
    }
    let x = match fig.x_range {
        Some(r) => check_range(r, false, "x")?,
        None => pad_linear(bx.0, bx.1),
    };
    // Fit y to the points inside the x range (all points if none is).
    let mut by = bounds(&mut points().filter(|p| (x.0..=x.1).contains(&p.0)).map(|p| p.1));
    if by.0 > by.1 {
        by = bounds(&mut points().map(|p| p.1));
    }
    for &v in &fig.h_lines {
        if drawable(fig.log_y, 0.0, v) {
            by = (by.0.min(v), by.1.max(v));
        }
    }
    let y = match fig.y_range {
        Some(r) => check_range(r, fig.log_y, "y")?,
        None if fig.log_y => pad_log(by.0, by.1),
        None => pad_linear(by.0, by.1),
    };
    Ok(Layout { x, y })
}

/// Tick label for a linear axis spanning `width`: plotters' own format, with a tick that
/// is zero up to rounding (as -1e-17 from summing steps) written as zero, not "-0.0".
pub(crate) fn linear_tick(v: f64, width: f64) -> String {
    let v = if v.abs() <= 1e-9 * width.abs() {
        0.0
    } else {
        v
    };
    <RangedCoordf64 as ValueFormatter<f64>>::format(&v)
}

/// Tick label for a log axis: plain for moderate magnitudes, otherwise scientific.
fn log_tick(v: &f64) -> String {
    let a = v.abs();
    if a == 0.0 || (1e-3..1e4).contains(&a) {
        let s = format!("{v:.3}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        format!("{v:.0e}")
    }
}

/// Sizes scaled to the panel.
pub(crate) struct Sizes {
    pub(crate) title: f64,
    pub(crate) label: f64,
    pub(crate) desc: f64,
    pub(crate) line: u32,
    pub(crate) marker: i32,
}

pub(crate) fn sizes(w: u32, h: u32) -> Sizes {
    scaled_sizes(w, h, 1.0)
}

/// [`sizes`] with text and lines `scale` times larger (panels of a grid, seen smaller).
pub(crate) fn scaled_sizes(w: u32, h: u32, scale: f64) -> Sizes {
    let s = (f64::from(w.min(h)) / 500.0 * scale).clamp(0.5, 3.0);
    Sizes {
        title: (22.0 * s).max(10.0),
        label: (14.0 * s).max(9.0),
        desc: (16.0 * s).max(9.0),
        line: (2.0 * s).round().max(1.0) as u32,
        marker: (3.5 * s).round().max(2.0) as i32,
    }
}

/// One legend entry laid out: its series, its left edge (pixels) and its row.
struct LegendEntry {
    series: usize,
    x: i32,
    row: usize,
}

/// Legend entries in rows that fit `width` pixels (each row centred), and the row height.
fn legend_rows<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fig: &Figure,
    sz: &Sizes,
    width: u32,
) -> Result<(Vec<LegendEntry>, usize, i32), String> {
    let font = TextStyle::from((FONT_FAMILY, sz.label).into_font());
    let stub = (sz.label * 2.0) as i32;
    let gap = (sz.label * 0.5) as i32;
    let spacing = (sz.label * 1.8) as i32;
    let mut rows: Vec<Vec<(usize, i32)>> = vec![vec![]];
    let mut used = 0;
    let mut text_h = sz.label as i32;
    for (i, s) in fig.series.iter().enumerate() {
        if s.label.is_empty() {
            continue;
        }
        let (tw, th) = area
            .estimate_text_size(&s.label, &font)
            .map_err(|e| e.to_string())?;
        text_h = text_h.max(th as i32);
        let w = stub + gap + tw as i32;
        let row = rows.last_mut().expect("one row");
        if !row.is_empty() && used + spacing + w > width as i32 {
            rows.push(vec![(i, w)]);
            used = w;
        } else {
            used += if row.is_empty() { w } else { spacing + w };
            row.push((i, w));
        }
    }
    let mut entries = Vec::new();
    for (r, row) in rows.iter().enumerate() {
        let total: i32 = row.iter().map(|e| e.1).sum::<i32>() + spacing * (row.len() as i32 - 1);
        let mut x = (width as i32 - total) / 2;
        for &(i, w) in row {
            entries.push(LegendEntry {
                series: i,
                x,
                row: r,
            });
            x += w + spacing;
        }
    }
    let n = if entries.is_empty() { 0 } else { rows.len() };
    Ok((entries, n, (f64::from(text_h) * 1.5) as i32))
}

/// Draw the legend entries in `area` (one strip, above the axes).
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fig: &Figure,
    sz: &Sizes,
    entries: &[LegendEntry],
    row_h: i32,
) -> Result<(), String> {
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let font = TextStyle::from((FONT_FAMILY, sz.label).into_font())
        .pos(Pos::new(HPos::Left, VPos::Center));
    let stub = (sz.label * 2.0) as i32;
    let gap = (sz.label * 0.5) as i32;
    for e in entries {
        let s = &fig.series[e.series];
        let (r, g, b) = palette(e.series);
        let color = RGBColor(r, g, b);
        let y = row_h / 2 + e.row as i32 * row_h;
        if matches!(s.style, SeriesStyle::Line | SeriesStyle::LineAndMarkers) {
            area.draw(&PathElement::new(
                vec![(e.x, y), (e.x + stub, y)],
                color.stroke_width(sz.line),
            ))
            .map_err(err)?;
        }
        if matches!(s.style, SeriesStyle::Markers | SeriesStyle::LineAndMarkers) {
            area.draw(&Circle::new((e.x + stub / 2, y), sz.marker, color.filled()))
                .map_err(err)?;
        }
        area.draw(&Text::new(
            s.label.as_str(),
            (e.x + stub + gap, y),
            font.clone(),
        ))
        .map_err(err)?;
    }
    Ok(())
}

/// Draw one figure filling `area`, text at `scale` times the size for its pixels.
fn draw_figure<'a, DB: DrawingBackend + 'a>(
    area: &'a DrawingArea<DB, Shift>,
    fig: &Figure,
    lay: &Layout,
    scale: f64,
) -> Result<(), String> {
    let (w, h) = area.dim_in_pixel();
    let sz = scaled_sizes(w, h, scale);
    let (entries, rows, row_h) = legend_rows(area, fig, &sz, (f64::from(w) * 0.92) as u32)?;
    // title, then the legend strip, then the axes
    let mut rest = area.margin((sz.label * 0.6) as i32, 0, 0, 0);
    if !fig.title.is_empty() {
        rest = rest
            .titled(&fig.title, (FONT_FAMILY, sz.title))
            .map_err(|e| e.to_string())?;
    }
    if rows > 0 {
        let (strip, below) = rest.split_vertically(rows as i32 * row_h + (sz.label * 0.3) as i32);
        draw_legend(&strip, fig, &sz, &entries, row_h)?;
        rest = below;
    }
    let mut builder = ChartBuilder::on(&rest);
    builder
        .margin((sz.label * 0.8) as u32)
        .x_label_area_size((sz.label * 2.0 + sz.desc * 1.6) as u32)
        .y_label_area_size((sz.label * 4.0 + sz.desc * 1.6) as u32);
    let xr = lay.x.0..lay.x.1;
    let yr = lay.y.0..lay.y.1;
    if fig.log_y {
        let chart = builder
            .build_cartesian_2d(xr, yr.log_scale())
            .map_err(|e| e.to_string())?;
        fill_chart(chart, fig, lay, &sz, true)
    } else {
        let chart = builder
            .build_cartesian_2d(xr, yr)
            .map_err(|e| e.to_string())?;
        fill_chart(chart, fig, lay, &sz, false)
    }
}

/// Parameter interval `[t0, t1]` of the segment `p + t (q - p)`, `0 <= t <= 1`, inside
/// the rectangle `[x0, x1] x [y0, y1]` (Liang–Barsky), or `None` if it misses it.
fn clip_segment(p: (f64, f64), q: (f64, f64), r: [f64; 4]) -> Option<(f64, f64)> {
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let (mut t0, mut t1) = (0.0f64, 1.0f64);
    for (pk, qk) in [
        (-dx, p.0 - r[0]),
        (dx, r[1] - p.0),
        (-dy, p.1 - r[2]),
        (dy, r[3] - p.1),
    ] {
        if pk == 0.0 {
            if qk < 0.0 {
                return None;
            }
        } else {
            let t = qk / pk;
            if pk < 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
        }
    }
    (t0 <= t1).then_some((t0, t1))
}

/// The visible pieces of a polyline, clipped to the axes' ranges (in axis space, i.e.
/// with `log10 y` on a log axis, so clipped ends stay on the drawn lines). Plotters
/// would otherwise pile points outside the range onto the frame.
fn clip_polyline(pts: &[(f64, f64)], lay: &Layout, log_y: bool) -> Vec<Vec<(f64, f64)>> {
    let fwd = |(x, y): (f64, f64)| (x, if log_y { y.log10() } else { y });
    let back = |(x, y): (f64, f64)| (x, if log_y { 10f64.powf(y) } else { y });
    let (ya, yb) = (fwd((0.0, lay.y.0)).1, fwd((0.0, lay.y.1)).1);
    let rect = [lay.x.0, lay.x.1, ya, yb];
    let mut out = vec![];
    let mut cur: Vec<(f64, f64)> = vec![];
    for w in pts.windows(2) {
        let (p, q) = (fwd(w[0]), fwd(w[1]));
        let Some((t0, t1)) = clip_segment(p, q, rect) else {
            if !cur.is_empty() {
                out.push(std::mem::take(&mut cur));
            }
            continue;
        };
        let at = |t: f64| back((p.0 + t * (q.0 - p.0), p.1 + t * (q.1 - p.1)));
        if t0 > 0.0 || cur.is_empty() {
            if !cur.is_empty() {
                out.push(std::mem::take(&mut cur));
            }
            cur.push(if t0 > 0.0 { at(t0) } else { w[0] });
        }
        cur.push(if t1 < 1.0 { at(t1) } else { w[1] });
        if t1 < 1.0 {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// Maximal runs of consecutive drawable points.
fn runs(s: &LineSeries, log_y: bool) -> Vec<Vec<(f64, f64)>> {
    let mut out = vec![];
    let mut cur = vec![];
    for (&x, &y) in s.x.iter().zip(&s.y) {
        if drawable(log_y, x, y) {
            cur.push((x, y));
        } else if !cur.is_empty() {
            out.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

fn fill_chart<'a, DB, YC>(
    mut chart: ChartContext<'a, DB, Cartesian2d<RangedCoordf64, YC>>,
    fig: &Figure,
    lay: &Layout,
    sz: &Sizes,
    log_y: bool,
) -> Result<(), String>
where
    DB: DrawingBackend + 'a,
    YC: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    {
        let mut mesh = chart.configure_mesh();
        mesh.x_desc(fig.x_label.as_str())
            .y_desc(fig.y_label.as_str())
            .label_style((FONT_FAMILY, sz.label))
            .axis_desc_style((FONT_FAMILY, sz.desc))
            .light_line_style(BLACK.mix(0.05))
            .bold_line_style(BLACK.mix(0.15));
        let x_tick = |v: &f64| linear_tick(*v, lay.x.1 - lay.x.0);
        let y_tick = |v: &f64| linear_tick(*v, lay.y.1 - lay.y.0);
        mesh.x_label_formatter(&x_tick);
        if log_y {
            mesh.y_label_formatter(&log_tick);
        } else {
            mesh.y_label_formatter(&y_tick);
        }
        mesh.draw().map_err(err)?;
    }

    for &v in &fig.h_lines {
        if !(lay.y.0..=lay.y.1).contains(&v) {
            continue;
        }
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(lay.x.0, v), (lay.x.1, v)],
                BLACK.mix(0.55).stroke_width(sz.line.div_ceil(2)),
            )))
            .map_err(err)?;
    }
    for (i, s) in fig.series.iter().enumerate() {
        let (r, g, b) = palette(i);
        let color = RGBColor(r, g, b);
        let line = color.stroke_width(sz.line);
        let dot = color.filled();
        let marker = sz.marker;
        let lines = matches!(s.style, SeriesStyle::Line | SeriesStyle::LineAndMarkers);
        let markers = matches!(s.style, SeriesStyle::Markers | SeriesStyle::LineAndMarkers);
        let runs = runs(s, log_y);
        if lines {
            for piece in runs.iter().flat_map(|r| clip_polyline(r, lay, log_y)) {
                chart
                    .draw_series(std::iter::once(PathElement::new(piece, line)))
                    .map_err(err)?;
            }
        }
        if markers {
            let inside = |&(x, y): &(f64, f64)| {
                (lay.x.0..=lay.x.1).contains(&x) && (lay.y.0..=lay.y.1).contains(&y)
            };
            let dots = runs.iter().flatten().filter(|p| inside(p));
            chart
                .draw_series(dots.map(|&p| Circle::new(p, marker, dot)))
                .map_err(err)?;
        }
    }
    Ok(())
}

/// Placeholder for a grid panel without data: its title and "no data".
fn draw_empty_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    fig: &Figure,
) -> Result<(), String> {
    let (w, h) = area.dim_in_pixel();
    let sz = scaled_sizes(w, h, GRID_TEXT_SCALE);
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let center = Pos::new(HPos::Center, VPos::Center);
    let title = TextStyle::from((FONT_FAMILY, sz.title).into_font()).pos(center);
    let note = TextStyle::from((FONT_FAMILY, sz.label).into_font())
        .pos(center)
        .color(&RGBColor(128, 128, 128));
    let (cx, cy) = ((w / 2) as i32, (h / 2) as i32);
    if !fig.title.is_empty() {
        area.draw(&Text::new(
            fig.title.as_str(),
            (cx, (sz.title * 1.2) as i32),
            title,
        ))
        .map_err(err)?;
    }
    area.draw(&Text::new("no data", (cx, cy), note))
        .map_err(err)
}

pub(crate) fn check_size(
    path: &Path,
    width: u32,
    height: u32,
    pw: u32,
    ph: u32,
) -> Result<(), PlotError> {
    let ok = pw >= MIN_PANEL_PX
        && ph >= MIN_PANEL_PX
        && width <= MAX_SIDE_PX
        && height <= MAX_SIDE_PX
        && u64::from(width) * u64::from(height) <= MAX_PIXELS;
    if ok {
        Ok(())
    } else {
        Err(PlotError::BadSize {
            path: path.to_path_buf(),
            width,
            height,
        })
    }
}

/// Render with `draw` into an in-memory RGB image, encode it as PNG and write it
/// atomically to `path`.
pub(crate) fn render<F>(path: &Path, width: u32, height: u32, draw: F) -> Result<(), PlotError>
where
    F: FnOnce(&DrawingArea<BitMapBackend<'_>, Shift>) -> Result<(), String>,
{
    if !ensure_font() {
        return Err(PlotError::Font {
            path: path.to_path_buf(),
        });
    }
    let draw_err = |message: String| PlotError::Draw {
        path: path.to_path_buf(),
        message,
    };
    let mut rgb = vec![0u8; width as usize * height as usize * 3];
    {
        let root = BitMapBackend::with_buffer(&mut rgb, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| draw_err(e.to_string()))?;
        draw(&root).map_err(draw_err)?;
        root.present().map_err(|e| draw_err(e.to_string()))?;
    }
    let bytes = encode_png(&rgb, width, height).map_err(|e| PlotError::Encode {
        path: path.to_path_buf(),
        message: e.to_string(),
    })?;
    write_atomic(path, |w| io::Write::write_all(w, &bytes)).map_err(|source| PlotError::Io {
        path: path.to_path_buf(),
        source,
    })
}

fn encode_png(rgb: &[u8], width: u32, height: u32) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, width, height);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        enc.set_compression(png::Compression::Fast);
        let mut writer = enc.write_header()?;
        writer.write_image_data(rgb)?;
        writer.finish()?;
    }
    Ok(out)
}

/// Draw `fig` as a `width` x `height` PNG at `path` (written atomically).
///
/// Errors (never panics) if the figure has no series, no drawable point, a series with
/// `x`/`y` of different lengths, an invalid explicit range, an out-of-bounds size
/// (sides from [`MIN_PANEL_PX`] to [`MAX_SIDE_PX`]), or if drawing or writing fails.
pub fn write_png(fig: &Figure, path: &Path, width: u32, height: u32) -> Result<(), PlotError> {
    check_size(path, width, height, width, height)?;
    let lay = layout(fig).map_err(|e| e.at(path))?;
    render(path, width, height, |root| {
        draw_figure(root, fig, &lay, 1.0)
    })
}

/// Text in the panels of a grid is this much larger than in a single figure of the
/// panel's size: a grid is looked at whole, each panel smaller than it is.
pub const GRID_TEXT_SCALE: f64 = 1.3;

/// Draw `panels` in a grid of `cols` columns (rows as needed, filled row by row), each
/// `panel_w` x `panel_h` pixels, as one PNG at `path` (written atomically).
///
/// A panel with no series or no drawable point is shown as its title and "no data" (a
/// missing case in a parameter sweep); it is an error only if no panel has data. Other
/// problems in any panel (length mismatch, invalid range) are errors as in [`write_png`].
/// Text is [`GRID_TEXT_SCALE`] times the size of a single figure's.
pub fn write_grid_png(
    panels: &[Figure],
    cols: usize,
    path: &Path,
    panel_w: u32,
    panel_h: u32,
) -> Result<(), PlotError> {
    if panels.is_empty() {
        return Err(PlotError::NoSeries {
            path: path.to_path_buf(),
        });
    }
    let cols = cols.min(panels.len());
    let rows = if cols == 0 {
        0
    } else {
        panels.len().div_ceil(cols)
    };
    let dim = |n: usize, px: u32| u32::try_from(n).ok().and_then(|n| n.checked_mul(px));
    let (width, height) = match (dim(cols, panel_w), dim(rows, panel_h)) {
        (Some(w), Some(h)) if cols > 0 => (w, h),
        _ => {
            return Err(PlotError::BadSize {
                path: path.to_path_buf(),
                width: panel_w,
                height: panel_h,
            })
        }
    };
    check_size(path, width, height, panel_w, panel_h)?;

    let mut layouts = Vec::with_capacity(panels.len());
    for fig in panels {
        match layout(fig) {
            Ok(l) => layouts.push(Some(l)),
            Err(Invalid::NoSeries | Invalid::NoData) => layouts.push(None),
            Err(e) => return Err(e.at(path)),
        }
    }
    if layouts.iter().all(Option::is_none) {
        return Err(PlotError::NoData {
            path: path.to_path_buf(),
        });
    }

    render(path, width, height, |root| {
        let areas = root.split_evenly((rows, cols));
        for ((fig, lay), area) in panels.iter().zip(&layouts).zip(&areas) {
            match lay {
                Some(lay) => draw_figure(area, fig, lay, GRID_TEXT_SCALE)?,
                None => draw_empty_panel(area, fig)?,
            }
        }
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;
    use std::fs;

    fn test_dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("dfibsph-plot-{}-{name}", std::process::id()));
        fs::create_dir_all(&d).unwrap();
        d
    }

    /// Decode a PNG file: (width, height, RGB bytes).
    fn decode(path: &Path) -> (u32, u32, Vec<u8>) {
        let bytes = fs::read(path).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "PNG signature");
        let mut reader = png::Decoder::new(io::Cursor::new(bytes))
            .read_info()
            .unwrap();
        let mut buf = vec![0; reader.output_buffer_size().unwrap()];
        let info = reader.next_frame(&mut buf).unwrap();
        assert_eq!(info.color_type, png::ColorType::Rgb);
        buf.truncate(info.buffer_size());
        (info.width, info.height, buf)
    }

    fn has_color(rgb: &[u8], c: (u8, u8, u8)) -> bool {
        rgb.chunks_exact(3).any(|p| (p[0], p[1], p[2]) == c)
    }

    fn two_series(style: SeriesStyle) -> Figure {
        let x: Vec<f64> = (0..200).map(|i| i as f64 * 0.05).collect();
        Figure {
            title: "Two series".into(),
            x_label: "t U/D".into(),
            y_label: "C_x".into(),
            series: vec![
                LineSeries {
                    label: "sin".into(),
                    x: x.clone(),
                    y: x.iter().map(|v| v.sin()).collect(),
                    style,
                },
                LineSeries {
                    label: "cos".into(),
                    y: x.iter().map(|v| 0.5 * v.cos()).collect(),
                    x,
                    style: SeriesStyle::Markers,
                },
            ],
            ..Default::default()
        }
    }

    #[test]
    fn figure_renders_to_png_of_requested_size() {
        let dir = test_dir("basic");
        for (i, style) in [SeriesStyle::Line, SeriesStyle::LineAndMarkers]
            .into_iter()
            .enumerate()
        {
            let path = dir.join(format!("fig{i}.png"));
            write_png(&two_series(style), &path, 640, 480).unwrap();
            let (w, h, rgb) = decode(&path);
            assert_eq!((w, h), (640, 480));
            let first = &rgb[..3];
            assert!(rgb.chunks_exact(3).any(|p| p != first), "flat image");
            // Both series' colours and dark axis/text pixels are present.
            assert!(has_color(&rgb, palette(0)), "series 0 not drawn");
            assert!(has_color(&rgb, palette(1)), "series 1 not drawn");
            assert!(rgb.chunks_exact(3).any(|p| p.iter().all(|&c| c < 60)));
        }
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn title_text_is_rendered() {
        // Same figure, different titles: the band holding the title must differ, which
        // only happens if glyphs are actually drawn with the embedded font.
        let dir = test_dir("title");
        let mut a = two_series(SeriesStyle::Line);
        let mut b = a.clone();
        a.title = "A".into();
        b.title = "Wholly different title".into();
        let (pa, pb) = (dir.join("a.png"), dir.join("b.png"));
        write_png(&a, &pa, 500, 400).unwrap();
        write_png(&b, &pb, 500, 400).unwrap();
        let (_, _, ra) = decode(&pa);
        let (_, _, rb) = decode(&pb);
        let band = 500 * 3 * 40;
        assert_ne!(ra[..band], rb[..band]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn log_axis_and_explicit_ranges() {
        let dir = test_dir("log");
        let f: Vec<f64> = (0..300).map(|i| i as f64 / 50.0).collect();
        let amp: Vec<f64> = f
            .iter()
            .map(|&x| 1e-17 + (-(x - 1.0) * (x - 1.0) * 20.0).exp())
            .collect();
        let fig = Figure {
            title: "spectrum".into(),
            x_label: "f/f0".into(),
            y_label: "amplitude".into(),
            series: vec![LineSeries {
                label: String::new(),
                x: f,
                y: amp,
                style: SeriesStyle::Line,
            }],
            x_range: Some((0.0, 4.0)),
            log_y: true,
            ..Default::default()
        };
        let path = dir.join("log.png");
        write_png(&fig, &path, 600, 400).unwrap();
        assert!(has_color(&decode(&path).2, palette(0)));

        let mut bad = fig.clone();
        bad.y_range = Some((0.0, 1.0)); // zero lower bound on a log axis
        let e = write_png(&bad, &path, 600, 400).unwrap_err();
        assert!(
            matches!(e, PlotError::InvalidRange { axis: "y", .. }),
            "{e}"
        );
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn bad_input_is_an_error_not_a_panic() {
        let dir = test_dir("bad");
        let path = dir.join("x.png");
        let e = write_png(&Figure::default(), &path, 400, 300).unwrap_err();
        assert!(matches!(e, PlotError::NoSeries { .. }));
        assert!(e.to_string().contains("x.png"), "{e}");

        let nan = Figure {
            series: vec![LineSeries {
                label: "nan".into(),
                x: vec![f64::NAN, 1.0, 2.0],
                y: vec![1.0, f64::NAN, f64::INFINITY],
                style: SeriesStyle::Line,
            }],
            ..Default::default()
        };
        let e = write_png(&nan, &path, 400, 300).unwrap_err();
        assert!(matches!(e, PlotError::NoData { .. }), "{e}");

        let mut mism = two_series(SeriesStyle::Line);
        mism.series[1].y.pop();
        let e = write_png(&mism, &path, 400, 300).unwrap_err();
        assert!(e.to_string().contains("\"cos\""), "{e}");

        let e = write_png(&two_series(SeriesStyle::Line), &path, 10, 300).unwrap_err();
        assert!(matches!(e, PlotError::BadSize { .. }));

        let missing = dir.join("no-such-dir").join("y.png");
        let e = write_png(&two_series(SeriesStyle::Line), &missing, 400, 300).unwrap_err();
        assert!(matches!(e, PlotError::Io { .. }) && e.to_string().contains("y.png"));
        assert!(!path.exists());
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn nan_gaps_split_a_series_into_runs() {
        let s = LineSeries {
            x: vec![0.0, 1.0, 2.0, 3.0, 4.0, f64::INFINITY, 6.0, 7.0],
            y: vec![1.0, 2.0, f64::NAN, 4.0, 5.0, 6.0, 7.0, 0.0],
            ..Default::default()
        };
        assert_eq!(
            runs(&s, false),
            vec![
                vec![(0.0, 1.0), (1.0, 2.0)],
                vec![(3.0, 4.0), (4.0, 5.0)],
                vec![(6.0, 7.0), (7.0, 0.0)],
            ]
        );
        // on a log axis a non-positive value breaks the line as well
        assert_eq!(
            runs(&s, true),
            vec![
                vec![(0.0, 1.0), (1.0, 2.0)],
                vec![(3.0, 4.0), (4.0, 5.0)],
                vec![(6.0, 7.0)],
            ]
        );
    }

    #[test]
    fn nan_gaps_break_the_drawn_line() {
        // A horizontal line over x in [0, 10] with NaN for 4 < x < 6: the series colour
        // appears on both sides of the gap and in no pixel column inside it.
        let dir = test_dir("gaps");
        let x: Vec<f64> = (0..=100).map(|i| i as f64 * 0.1).collect();
        let y: Vec<f64> = x
            .iter()
            .map(|&x| if x > 4.05 && x < 5.95 { f64::NAN } else { 1.0 })
            .collect();
        let fig = Figure {
            series: vec![LineSeries {
                x,
                y,
                ..Default::default()
            }],
            ..Default::default()
        };
        let path = dir.join("g.png");
        let (w, h) = (600u32, 300u32);
        write_png(&fig, &path, w, h).unwrap();
        let (_, _, rgb) = decode(&path);
        let column_has = |c: usize| {
            (0..h as usize).any(|r| {
                let i = (r * w as usize + c) * 3;
                (rgb[i], rgb[i + 1], rgb[i + 2]) == palette(0)
            })
        };
        let cols: Vec<usize> = (0..w as usize).filter(|&c| column_has(c)).collect();
        let (first, last) = (cols[0] as f64, *cols.last().unwrap() as f64);
        let px = |x: f64| first + (last - first) * x / 10.0;
        let (gap0, gap1) = (px(4.0), px(6.0));
        assert!(
            cols.iter().any(|&c| (c as f64) < gap0 - 5.0),
            "no line left of the gap"
        );
        assert!(
            cols.iter().any(|&c| (c as f64) > gap1 + 5.0),
            "no line right of the gap"
        );
        let inside: Vec<usize> = cols
            .iter()
            .copied()
            .filter(|&c| (c as f64) > gap0 + 3.0 && (c as f64) < gap1 - 3.0)
            .collect();
        assert!(
            inside.is_empty(),
            "line drawn across the gap at columns {inside:?}"
        );
        fs::remove_dir_all(&dir).unwrap();
    }

    /// A block of data filling the axes, with a labelled series: the legend is drawn
    /// outside the data (its colour stub above the block), and every pixel inside the
    /// block is the series' colour (a legend box inside would blank a corner of it).
    #[test]
    fn the_legend_never_covers_the_data() {
        let dir = test_dir("legend");
        let n = 150;
        let (x, y): (Vec<f64>, Vec<f64>) = (0..n * n)
            .map(|k| {
                (
                    (k % n) as f64 / (n - 1) as f64,
                    (k / n) as f64 / (n - 1) as f64,
                )
            })
            .unzip();
        let fig = Figure {
            series: vec![LineSeries {
                label: "a series with a long label".into(),
                x,
                y,
                style: SeriesStyle::Markers,
            }],
            ..Default::default()
        };
        let (w, h) = (500usize, 400usize);
        let path = dir.join("l.png");
        write_png(&fig, &path, w as u32, h as u32).unwrap();
        let (_, _, rgb) = decode(&path);
        let is = |r: usize, c: usize| {
            let i = (r * w + c) * 3;
            (rgb[i], rgb[i + 1], rgb[i + 2]) == palette(0)
        };
        // rows mostly of the series colour make the block
        let block: Vec<usize> = (0..h)
            .filter(|&r| (0..w).filter(|&c| is(r, c)).count() > w / 2)
            .collect();
        let (r0, r1) = (block[0], *block.last().unwrap());
        let cols: Vec<usize> = (0..w).filter(|&c| is((r0 + r1) / 2, c)).collect();
        let (c0, c1) = (cols[0], *cols.last().unwrap());
        assert!(
            r1 - r0 > h / 2 && c1 - c0 > w / 2,
            "{r0}..{r1} x {c0}..{c1}"
        );
        let m = 6;
        let holes = (r0 + m..r1 - m)
            .flat_map(|r| (c0 + m..c1 - m).map(move |c| (r, c)))
            .filter(|&(r, c)| !is(r, c))
            .count();
        assert_eq!(holes, 0, "pixels inside the data are not the data's");
        // the legend's stub, in the series colour, lies above the block
        assert!(
            (0..r0.saturating_sub(m)).any(|r| (0..w).any(|c| is(r, c))),
            "no legend above the data"
        );
        fs::remove_dir_all(&dir).unwrap();
    }

    /// A reference line at y = 0 brings 0 into an automatic range and is drawn across
    /// the axes in grey.
    #[test]
    fn a_zero_line_is_in_range_and_drawn() {
        let mut fig = Figure {
            series: vec![LineSeries {
                x: vec![0.5, 1.0, 2.0],
                y: vec![0.2, 0.1, 0.12],
                style: SeriesStyle::LineAndMarkers,
                ..Default::default()
            }],
            ..Default::default()
        };
        let lay = layout(&fig).ok().unwrap();
        assert!(lay.y.0 > 0.0, "{lay:?}");
        fig.h_lines = vec![0.0];
        let lay = layout(&fig).ok().unwrap();
        assert!(lay.y.0 < 0.0 && lay.y.1 > 0.2, "{lay:?}");
        let dir = test_dir("zero");
        let path = dir.join("z.png");
        let (w, h) = (600usize, 400usize);
        write_png(&fig, &path, w as u32, h as u32).unwrap();
        let (_, _, rgb) = decode(&path);
        let grey = |p: &[u8]| p[0] == p[1] && p[1] == p[2] && (90..140).contains(&p[0]);
        let longest = (0..h)
            .map(|r| {
                rgb[r * w * 3..(r + 1) * w * 3]
                    .chunks_exact(3)
                    .filter(|p| grey(p))
                    .count()
            })
            .max()
            .unwrap();
        assert!(longest > w / 2, "no grey line across the axes: {longest}");
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_tick_at_zero_up_to_rounding_reads_zero() {
        assert_eq!(linear_tick(-5.551115123125783e-17, 0.55), "0.0");
        assert_eq!(linear_tick(-0.0, 1.0), "0.0");
        assert_eq!(linear_tick(-0.05, 0.55), "-0.05");
        assert_eq!(linear_tick(2.5, 10.0), "2.5");
        // small values on a small axis are kept
        assert_eq!(linear_tick(1e-4, 1e-3), "0.0001");
    }

    #[test]
    fn automatic_y_range_fits_points_inside_x_range() {
        let mut fig = Figure {
            series: vec![LineSeries {
                x: vec![0.0, 1.0, 2.0, 3.0],
                y: vec![100.0, 1.0, 2.0, -50.0],
                ..Default::default()
            }],
            x_range: Some((0.5, 2.5)),
            ..Default::default()
        };
        let lay = layout(&fig).ok().unwrap();
        assert!(
            lay.y.0 > 0.9 && lay.y.0 < 1.0 && lay.y.1 > 2.0 && lay.y.1 < 2.1,
            "{lay:?}"
        );
        fig.x_range = None;
        let lay = layout(&fig).ok().unwrap();
        assert!(lay.y.0 < -50.0 && lay.y.1 > 100.0, "{lay:?}");
    }

    #[test]
    fn polylines_are_clipped_to_the_axes() {
        let lay = Layout {
            x: (0.0, 1.0),
            y: (0.0, 1.0),
        };
        // In, out through the right edge, back in through the top edge.
        let pts = [(0.5, 0.5), (1.5, 0.5), (1.5, 1.5), (0.5, 1.5), (0.5, 0.5)];
        let pieces = clip_polyline(&pts, &lay, false);
        assert_eq!(
            pieces,
            vec![vec![(0.5, 0.5), (1.0, 0.5)], vec![(0.5, 1.0), (0.5, 0.5)]]
        );
        // Entirely outside: nothing.
        assert!(clip_polyline(&[(2.0, 0.0), (3.0, 1.0)], &lay, false).is_empty());
        // Log axis: clipped in log space; log10 y goes -3 -> 1, crossing -2 at t = 1/4.
        let lay = Layout {
            x: (0.0, 1.0),
            y: (1e-2, 1e2),
        };
        let pieces = clip_polyline(&[(0.0, 1e-3), (1.0, 1e1)], &lay, true);
        assert_eq!(pieces.len(), 1);
        assert!((pieces[0][0].0 - 0.25).abs() < 1e-12 && (pieces[0][0].1 - 1e-2).abs() < 1e-14);
        assert_eq!(pieces[0][1], (1.0, 1e1));
    }

    #[test]
    fn grid_layout() {
        let dir = test_dir("grid");
        let panel = |k: f64| Figure {
            title: format!("KC = {k}"),
            x_label: "f/f0".into(),
            y_label: "A".into(),
            series: vec![LineSeries {
                label: "C_x".into(),
                x: (0..100).map(|i| i as f64 * 0.04).collect(),
                y: (0..100).map(|i| (i as f64 * 0.04 * k * PI).sin()).collect(),
                style: SeriesStyle::Line,
            }],
            ..Default::default()
        };
        let mut panels: Vec<Figure> = (1..=5).map(|k| panel(k as f64)).collect();
        panels.push(Figure {
            title: "missing case".into(),
            ..Default::default()
        });
        let path = dir.join("grid.png");
        write_grid_png(&panels, 3, &path, 300, 220).unwrap();
        let (w, h, rgb) = decode(&path);
        assert_eq!((w, h), (900, 440));
        // Every filled panel shows the series colour.
        for (r, c) in [(0, 0), (0, 1), (0, 2), (1, 0), (1, 1)] {
            let found = (0..220).any(|y| {
                (0..300).any(|x| {
                    let i = (((r * 220 + y) * 900) + c * 300 + x) * 3;
                    (rgb[i], rgb[i + 1], rgb[i + 2]) == palette(0)
                })
            });
            assert!(found, "panel ({r}, {c}) empty");
        }

        let empty = [Figure::default(), Figure::default()];
        assert!(matches!(
            write_grid_png(&empty, 2, &path, 300, 220),
            Err(PlotError::NoData { .. })
        ));
        assert!(matches!(
            write_grid_png(&panels, 0, &path, 300, 220),
            Err(PlotError::BadSize { .. })
        ));
        assert!(matches!(
            write_grid_png(&[], 2, &path, 300, 220),
            Err(PlotError::NoSeries { .. })
        ));
        fs::remove_dir_all(&dir).unwrap();
    }
}
