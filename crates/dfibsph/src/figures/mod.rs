//! Figures of finished runs and studies (PNG, drawn with [`crate::plot`]):
//! force histories, elevation histories, spectra in a KC x H/D grid (the paper's
//! Fig. 10), trends against H/D (Figs. 11-13), and vorticity fields
//! ([`vorticity`], Figs. 4-8).

pub mod vorticity;

use crate::analysis::{spectrum, window};
use crate::plot::{write_grid_png, write_png, Figure, LineSeries, SeriesStyle};
use crate::postprocess::{read_err, read_forces, series_err, PostError};
use std::path::Path;

/// Spectra are drawn up to at least this f/f0 (further to cover the highest named peak,
/// [`spectrum_axis_max`]).
pub const SPECTRUM_MAX_F: f64 = 5.0;

/// The f/f0 axis of spectra that must show peaks up to `highest` f/f0: at least
/// [`SPECTRUM_MAX_F`], else the next whole f/f0 at least one above the peak.
pub fn spectrum_axis_max(highest: f64) -> f64 {
    if highest.is_finite() {
        SPECTRUM_MAX_F.max((highest + 1.0).ceil())
    } else {
        SPECTRUM_MAX_F
    }
}

#[cfg(test)]
#[test]
fn the_spectrum_axis_covers_the_highest_peak() {
    assert_eq!(spectrum_axis_max(24.271911), 26.0);
    assert_eq!(spectrum_axis_max(3.2), SPECTRUM_MAX_F);
    assert_eq!(spectrum_axis_max(4.5), 6.0);
    assert_eq!(spectrum_axis_max(f64::NAN), SPECTRUM_MAX_F);
}

/// Size of one panel of a spectra grid (pixels).
pub const SPECTRUM_PANEL_PX: (u32, u32) = (640, 440);

/// What the figures need from a run's `case.resolved.toml`.
#[derive(Debug, Clone, PartialEq)]
pub struct RunGeometry {
    pub name: String,
    pub period: f64,
    pub dx: f64,
    pub h: f64,
    pub periods: f64,
    pub analysis_periods: f64,
    /// First body: mean position of its centre and its diameter.
    pub body_center: [f64; 2],
    pub diameter: f64,
    pub water_depth: f64,
    /// The depth of the liquid the lattice fills ([`crate::setup::liquid_depth`]): whole
    /// layers of dx below `water_depth`; NaN for liquid set by fluid blocks.
    pub liquid_depth: f64,
    /// Gravity (positive, downwards; 0 without), tank length and damping-layer width.
    pub gravity: f64,
    pub tank_length: f64,
    pub damping_length: f64,
    /// Tank height, and whether the tank is periodic in x and in y.
    pub tank_height: f64,
    pub periodic: [bool; 2],
    /// Whether the case has a free surface (`derived.free_surface`; gravity > 0 in files
    /// without it).
    pub free_surface: bool,
    /// Amplitude of the body's motion (`derived.amplitude`; 0 if absent).
    pub amplitude: f64,
    /// Interval of the VTU snapshots (`run.snapshot_every`; NaN if absent).
    pub snapshot_every: f64,
    /// Kinematic viscosity (`derived.nu`).
    pub nu: f64,
}

/// Read [`RunGeometry`] from `RUN/case.resolved.toml`.
pub fn read_geometry(run_dir: &Path) -> Result<RunGeometry, PostError> {
    let path = run_dir.join("case.resolved.toml");
    let case = crate::case::read_resolved(&path).map_err(|e| match e {
        crate::case::CaseError::Io { file, reason } => PostError::Io { path: file, reason },
        e => read_err(&path, e),
    })?;
    let body = case
        .bodies
        .first()
        .ok_or_else(|| read_err(&path, "no bodies"))?;
    let (d, t) = (&case.derived, &case.tank);
    Ok(RunGeometry {
        name: case.case.name.clone(),
        period: d.period,
        dx: case.numerics.dx,
        h: d.h,
        periods: case.run.periods,
        analysis_periods: case.run.analysis_periods,
        body_center: body.center,
        diameter: body.diameter,
        water_depth: t.water_depth,
        liquid_depth: crate::setup::liquid_depth(&case),
        gravity: -d.gravity[1],
        tank_length: t.length,
        damping_length: t.damping_length,
        tank_height: t.height,
        periodic: [t.periodic_x, t.periodic_y],
        free_surface: d.free_surface,
        amplitude: d.amplitude,
        snapshot_every: case.run.snapshot_every,
        nu: d.nu,
    })
}

/// `gauges.csv`: gauge names, sample times, and one elevation series per gauge.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct GaugeSeries {
    pub names: Vec<String>,
    pub t: Vec<f64>,
    pub eta: Vec<Vec<f64>>,
}

/// Read `gauges.csv` (NaN where no surface was found), as the rows that wrote it
/// (`records`).
pub fn read_gauges(path: &Path) -> Result<GaugeSeries, PostError> {
    let (names, rows) = crate::records::read_gauge_file(path).map_err(series_err)?;
    let mut g = GaugeSeries {
        eta: vec![Vec::new(); names.len()],
        names,
        t: Vec::new(),
    };
    for row in rows {
        g.t.push(row[0]);
        for (series, v) in g.eta.iter_mut().zip(&row[1..]) {
            series.push(*v);
        }
    }
    Ok(g)
}

/// Samples within the analysis window, the last `periods` periods up to `t.last()`.
fn analysed(t: &[f64], y: &[f64], period: f64, periods: f64) -> (Vec<f64>, Vec<f64>) {
    let end = t.last().copied().unwrap_or(0.0);
    let r = window(t, end - periods * period, end);
    let (t, y) = (&t[r.clone()], &y[r]);
    t.iter()
        .zip(y)
        .filter(|(_, v)| v.is_finite())
        .map(|(a, b)| (*a, *b))
        .unzip()
}

fn line(label: &str, x: Vec<f64>, y: Vec<f64>) -> LineSeries {
    LineSeries {
        label: label.to_string(),
        x,
        y,
        style: SeriesStyle::Line,
    }
}

/// C_d and C_l against t/T over the analysed periods of the run in `run_dir`.
pub fn plot_force_history(run_dir: &Path, out: &Path) -> Result<(), PostError> {
    let geo = read_geometry(run_dir)?;
    let f = read_forces(&run_dir.join("forces.csv"), None)?;
    let (t, cd) = analysed(&f.t, &f.cd, geo.period, geo.analysis_periods);
    let (_, cl) = analysed(&f.t, &f.cl, geo.period, geo.analysis_periods);
    let x: Vec<f64> = t.iter().map(|t| t / geo.period).collect();
    let fig = Figure {
        title: format!("{}: force coefficients", geo.name),
        x_label: "t/T".into(),
        y_label: "C = F / (0.5 rho U^2 D)".into(),
        series: vec![
            line("C_d (in-line)", x.clone(), cd),
            line("C_l (transverse)", x, cl),
        ],
        ..Default::default()
    };
    write_png(&fig, out, 1100, 500)?;
    Ok(())
}

/// Elevation at every gauge against t/T over the whole run (the reflection check:
/// gauges beside the damping layers show what reaches the ends and comes back).
pub fn plot_gauge_history(run_dir: &Path, out: &Path) -> Result<(), PostError> {
    let geo = read_geometry(run_dir)?;
    let g = read_gauges(&run_dir.join("gauges.csv"))?;
    let x: Vec<f64> = g.t.iter().map(|t| t / geo.period).collect();
    let series = g
        .names
        .iter()
        .zip(&g.eta)
        .map(|(n, y)| line(n, x.clone(), y.clone()))
        .collect();
    let fig = Figure {
        title: format!("{}: free-surface elevation at the gauges", geo.name),
        x_label: "t/T".into(),
        y_label: "elevation / D".into(),
        series,
        ..Default::default()
    };
    write_png(&fig, out, 1100, 500)?;
    Ok(())
}

/// Which signal a spectrum is of.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Signal {
    Drag,
    Lift,
    /// Elevation at the named gauge.
    Elevation,
}

impl Signal {
    /// Axis label.
    pub fn label(self) -> &'static str {
        match self {
            Signal::Drag => "C_d amplitude",
            Signal::Lift => "C_l amplitude",
            Signal::Elevation => "elevation amplitude / D",
        }
    }
}

/// Amplitude spectrum (f/f0, amplitude up to `max_f` f/f0) of one signal of a run over
/// its analysed periods; `gauge` names the elevation gauge.
pub fn run_spectrum(
    run_dir: &Path,
    signal: Signal,
    gauge: &str,
    max_f: f64,
) -> Result<(Vec<f64>, Vec<f64>), PostError> {
    let geo = read_geometry(run_dir)?;
    let (t, y) = match signal {
        Signal::Drag | Signal::Lift => {
            let f = read_forces(&run_dir.join("forces.csv"), None)?;
            let y = if signal == Signal::Drag { f.cd } else { f.cl };
            (f.t, y)
        }
        Signal::Elevation => {
            let path = run_dir.join("gauges.csv");
            let g = read_gauges(&path)?;
            let k = g
                .names
                .iter()
                .position(|n| n == gauge)
                .ok_or_else(|| read_err(&path, format!("no gauge {gauge:?}")))?;
            (g.t, g.eta[k].clone())
        }
    };
    let (t, y) = analysed(&t, &y, geo.period, geo.analysis_periods);
    let s = spectrum(&t, &y, 1.0 / geo.period);
    Ok(s.f_over_f0
        .iter()
        .zip(&s.amplitude)
        .filter(|(f, _)| **f <= max_f)
        .map(|(f, a)| (*f, *a))
        .unzip())
}

/// A panel of a KC x H/D grid: its title and its data, or None for a missing case.
pub struct GridCell {
    pub title: String,
    pub data: Option<(Vec<f64>, Vec<f64>)>,
}

/// Spectra of one signal arranged in `cols` columns (H/D) by rows (KC), f/f0 from 0 to
/// `max_f`; each spectral value is marked (their spacing is f0 over the analysed periods).
pub fn plot_spectra_grid(
    cells: &[GridCell],
    cols: usize,
    signal: Signal,
    max_f: f64,
    out: &Path,
) -> Result<(), PostError> {
    let panels: Vec<Figure> = cells
        .iter()
        .map(|c| Figure {
            title: c.title.clone(),
            x_label: "f/f0".into(),
            y_label: signal.label().into(),
            series: c
                .data
                .iter()
                .map(|(f, a)| LineSeries {
                    style: SeriesStyle::LineAndMarkers,
                    ..line("", f.clone(), a.clone())
                })
                .collect(),
            x_range: Some((0.0, max_f)),
            // amplitudes from 0
            h_lines: vec![0.0],
            ..Default::default()
        })
        .collect();
    let (w, h) = SPECTRUM_PANEL_PX;
    write_grid_png(&panels, cols, out, w, h)?;
    Ok(())
}

/// One quantity against H/D, one line per KC: `lines` are (KC, H/D values, values);
/// `zero_line` draws y = 0 (and brings it into the range), for a quantity with a sign.
pub fn plot_trend(
    lines: &[(f64, Vec<f64>, Vec<f64>)],
    title: &str,
    y_label: &str,
    zero_line: bool,
    out: &Path,
) -> Result<(), PostError> {
    let series = lines
        .iter()
        .map(|(kc, h, v)| LineSeries {
            label: format!("KC = {kc}"),
            x: h.clone(),
            y: v.clone(),
            style: SeriesStyle::LineAndMarkers,
        })
        .collect();
    let fig = Figure {
        title: title.to_string(),
        x_label: "H/D".into(),
        y_label: y_label.to_string(),
        series,
        h_lines: if zero_line { vec![0.0] } else { vec![] },
        ..Default::default()
    };
    write_png(&fig, out, 900, 600)?;
    Ok(())
}
