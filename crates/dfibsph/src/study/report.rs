//! `study.csv`, the figures and `report.md` of a study directory, regenerated from the
//! finished cases' outputs every time (so they never count a case twice).

use super::findings::{distinct, evaluate, Finding};
use super::reflection::{PooledReflection, Target, TARGET_KR};
use super::resolution::ResolutionRow;
use super::run::{read_manifest, Manifest};
use super::spec::StudyError;
use super::table::{fmt_num, fmt_seconds, read_rows, write_tables, CaseRow};
use crate::analysis::reflection::{BAND_MAX_F_OVER_F0, MIN_SPACING_FRACTION};
use crate::analysis::scatter::CorrelatedError;
use crate::analysis::waves::LinearWave;
use crate::figures::vorticity::{plot_vorticity, VorticityOptions};
use crate::figures::{
    plot_force_history, plot_gauge_history, plot_spectra_grid, plot_trend, read_geometry,
    run_spectrum, spectrum_axis_max, GridCell, RunGeometry, Signal,
};
use crate::output::atomic::write_bytes_atomic;
use crate::postprocess::PostError;
use std::path::{Path, PathBuf};

/// Phases (degrees) of the vorticity figures.
pub const VORTICITY_PHASES: [f64; 4] = [0.0, 90.0, 180.0, 270.0];

/// What [`write_outputs`] did.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Outputs {
    /// Every file written, in the order written.
    pub written: Vec<PathBuf>,
    /// Per-case figures kept because they are newer than their case's summary.json,
    /// and vorticity figures whose run no longer has its snapshots.
    pub kept: Vec<PathBuf>,
    /// Figures that could not be drawn (also listed in the report).
    pub warnings: Vec<String>,
}

/// Choices in the study figures.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct FigureOptions {
    /// The f/f0 axis of the spectra; None: up to the highest peak the report names for
    /// that signal ([`spectrum_axis_max`]), at least
    /// [`crate::figures::SPECTRUM_MAX_F`].
    pub spectrum_max_f: Option<f64>,
}

/// Regenerate `study.csv`, `failures.txt`, the figures and `report.md` in `out`.
/// Figures that cannot be drawn are reported (returned and listed in the report), not
/// fatal.
pub fn write_outputs(out: &Path) -> Result<Outputs, StudyError> {
    write_outputs_with(out, &FigureOptions::default())
}

/// [`write_outputs`] with the given figure options.
pub fn write_outputs_with(out: &Path, opts: &FigureOptions) -> Result<Outputs, StudyError> {
    let m = read_manifest(out)?;
    let rows = read_rows(out, &m);
    write_tables(out, &rows)?;
    let mut done = Outputs {
        written: vec![out.join("study.csv"), out.join("failures.txt")],
        ..Default::default()
    };
    let fig_dir = out.join("figures");
    std::fs::create_dir_all(fig_dir.join("cases")).map_err(|e| StudyError::io(&fig_dir, e))?;
    for r in rows.iter().filter(|r| r.ok()) {
        case_figures(out, r, &mut done);
    }
    study_figures(out, &m, &rows, opts, &mut done);
    let findings = evaluate(&rows);
    let geo = rows
        .iter()
        .find(|r| r.ok())
        .and_then(|r| read_geometry(&r.run_dir).ok());
    let resolution = super::resolution::read(out)?;
    let text = report_text(
        &m.name,
        &m.description,
        &rows,
        &findings,
        geo.as_ref(),
        &done.warnings,
        &resolution,
    );
    let path = out.join("report.md");
    write_bytes_atomic(&path, text.as_bytes()).map_err(|e| StudyError::io(&path, e))?;
    done.written.push(path);
    Ok(done)
}

/// Relative paths of a case's figures.
fn case_figure(name: &str, what: &str) -> String {
    format!("figures/cases/{name}-{what}.png")
}

/// Whether the vorticity figure `fig` exists and the run's snapshots do not (a study
/// directory kept without them), so that it cannot be redrawn and is kept as it is.
fn snapshots_gone(fig: &Path, run_dir: &Path) -> bool {
    fig.exists() && !run_dir.join("vtk").join("particles.pvd").exists()
}

/// Whether `fig` exists and is newer than the run's summary.json.
fn up_to_date(fig: &Path, run_dir: &Path) -> bool {
    let modified = |p: &Path| std::fs::metadata(p).and_then(|m| m.modified()).ok();
    match (modified(fig), modified(&run_dir.join("summary.json"))) {
        (Some(f), Some(s)) => f >= s,
        _ => false,
    }
}

fn case_figures(out: &Path, r: &CaseRow, done: &mut Outputs) {
    type Draw = fn(&Path, &Path) -> Result<(), PostError>;
    let vorticity: Draw = |run, png| {
        let opts = VorticityOptions {
            phases_deg: VORTICITY_PHASES.to_vec(),
            window: None,
            out: png.to_path_buf(),
            skip_missing_phases: true,
        };
        plot_vorticity(run, &opts).map(|_| ())
    };
    let jobs: [(&str, Draw); 3] = [
        ("forces", plot_force_history),
        ("gauges", plot_gauge_history),
        ("vorticity", vorticity),
    ];
    for (what, draw) in jobs {
        let png = out.join(case_figure(&r.name, what));
        let kept_snapshot_figure = what == "vorticity" && snapshots_gone(&png, &r.run_dir);
        if up_to_date(&png, &r.run_dir) || kept_snapshot_figure {
            done.kept.push(png);
            continue;
        }
        match draw(&r.run_dir, &png) {
            Ok(()) => done.written.push(png),
            Err(e) => done.warnings.push(format!("{} {what} figure: {e}", r.name)),
        }
    }
}

/// A trend figure: file stem, title, y label, whether to draw y = 0, and the value of a
/// row.
type Trend = (
    &'static str,
    &'static str,
    &'static str,
    bool,
    fn(&CaseRow) -> f64,
);

/// The f/f0 axis of a spectra figure: the option if given, else one that covers the
/// highest peak (`peak` of the finished rows) the report names.
fn spectrum_max_f(rows: &[CaseRow], peak: fn(&CaseRow) -> f64, opts: &FigureOptions) -> f64 {
    let highest = rows
        .iter()
        .filter(|r| r.ok())
        .map(peak)
        .filter(|p| p.is_finite())
        .fold(f64::NAN, f64::max);
    opts.spectrum_max_f
        .unwrap_or_else(|| spectrum_axis_max(highest))
}

/// The points of one KC's trend line: every H/D of the grid, NaN where the case has not
/// finished, so that the line breaks there instead of bridging the missing case.
fn trend_points(
    rows: &[CaseRow],
    kc: f64,
    hs: &[f64],
    value: fn(&CaseRow) -> f64,
) -> (Vec<f64>, Vec<f64>) {
    hs.iter()
        .map(|&h| {
            let row = rows
                .iter()
                .find(|r| r.keulegan_carpenter == kc && r.submergence == h && r.ok());
            (h, row.map_or(f64::NAN, value))
        })
        .unzip()
}

fn study_figures(
    out: &Path,
    m: &Manifest,
    rows: &[CaseRow],
    opts: &FigureOptions,
    done: &mut Outputs,
) {
    let (kcs, hs) = (&m.keulegan_carpenter, &m.submergence);
    let find = |k: f64, h: f64| {
        rows.iter()
            .find(|r| r.keulegan_carpenter == k && r.submergence == h && r.ok())
    };
    type Peak = fn(&CaseRow) -> f64;
    let spectra: [(Signal, &str, Peak); 3] = [
        (Signal::Drag, "spectra-cd", |r| r.cd_peak),
        (Signal::Lift, "spectra-cl", |r| r.cl_peak),
        (Signal::Elevation, "spectra-eta", |r| r.eta_peak),
    ];
    for (signal, file, peak) in spectra {
        let max_f = spectrum_max_f(rows, peak, opts);
        let mut cells = Vec::new();
        for &k in kcs {
            for &h in hs {
                let data = find(k, h)
                    .and_then(|r| run_spectrum(&r.run_dir, signal, &r.main_gauge, max_f).ok());
                cells.push(GridCell {
                    title: format!("KC = {k}, H/D = {h}"),
                    data,
                });
            }
        }
        let png = out.join(format!("figures/{file}.png"));
        match plot_spectra_grid(&cells, hs.len(), signal, max_f, &png) {
            Ok(()) => done.written.push(png),
            Err(e) => done.warnings.push(format!("{file}: {e}")),
        }
    }
    let trends: [Trend; 3] = [
        (
            "trend-cl-rms",
            "C_l rms against H/D (Fig. 11)",
            "C_l rms",
            false,
            |r| r.cl_rms,
        ),
        (
            "trend-cl-mean",
            "C_l mean against H/D (Fig. 12)",
            "C_l mean",
            true,
            |r| r.cl_mean,
        ),
        (
            "trend-eta-rms",
            "Elevation rms above the cylinder against H/D (Fig. 13)",
            "elevation rms / D",
            false,
            |r| r.eta_rms,
        ),
    ];
    for (file, title, label, zero, value) in trends {
        let lines: Vec<(f64, Vec<f64>, Vec<f64>)> = kcs
            .iter()
            .map(|&k| {
                let (x, y) = trend_points(rows, k, hs, value);
                (k, x, y)
            })
            .collect();
        let png = out.join(format!("figures/{file}.png"));
        match plot_trend(&lines, title, label, zero, &png) {
            Ok(()) => done.written.push(png),
            Err(e) => done.warnings.push(format!("{file}: {e}")),
        }
    }
}

fn table_row(cells: &[String]) -> String {
    format!("| {} |\n", cells.join(" | "))
}

/// A table's header row and the separator row under it.
fn table_head(head: &[&str]) -> String {
    table_row(&head.iter().map(|h| h.to_string()).collect::<Vec<_>>())
        + &table_row(&vec!["---".to_string(); head.len()])
}

/// `v ± se` (the standard error to two significant figures, v to its last digit), or
/// `v` alone where the error is not available.
pub(super) fn with_error(v: f64, se: f64) -> String {
    if !(v.is_finite() && se.is_finite() && se > 0.0) {
        return fmt_num(v);
    }
    let digits = (1 - se.log10().floor() as i32).clamp(0, 6) as usize;
    format!("{v:.digits$} ± {se:.digits$}")
}

/// The summed wall time of the finished cases, and how many of them recorded none (a
/// case run by an older version, or whose summary lacks it).
fn finished_wall_time(rows: &[CaseRow]) -> String {
    let walls: Vec<f64> = rows
        .iter()
        .filter(|r| r.ok())
        .map(|r| r.wall_seconds)
        .collect();
    let known: f64 = walls.iter().filter(|w| w.is_finite()).sum();
    match walls.iter().filter(|w| !w.is_finite()).count() {
        0 => format!("{known:.0} s"),
        m if m == walls.len() => "not recorded".into(),
        m => format!("{known:.0} s ({m} of them not recorded)"),
    }
}

fn results_table(rows: &[CaseRow]) -> String {
    let head = [
        "case",
        "KC",
        "H/D",
        "dx",
        "liquid depth",
        "periods",
        "status",
        "cd_rms",
        "cl_rms",
        "cl_mean",
        "c_d",
        "c_i",
        "eta_rms",
        "cd peak f/f0",
        "cl peak f/f0",
        "eta peak f/f0",
        "wall s",
    ];
    let mut s = table_head(&head);
    for r in rows {
        let mut c = vec![
            r.name.clone(),
            r.keulegan_carpenter.to_string(),
            r.submergence.to_string(),
            fmt_num(r.dx),
            fmt_num(r.liquid_depth),
            fmt_num(r.periods),
            r.status.replace('|', "/"),
        ];
        let se = &r.standard_errors;
        c.push(with_error(r.cd_rms, se.cd_rms));
        c.push(with_error(r.cl_rms, se.cl_rms));
        c.push(with_error(r.cl_mean, se.cl_mean));
        c.push(fmt_num(r.c_d));
        c.push(fmt_num(r.c_i));
        c.push(with_error(r.eta_rms, se.eta_rms));
        for v in [r.cd_peak, r.cl_peak, r.eta_peak] {
            c.push(fmt_num(v));
        }
        c.push(fmt_seconds(r.wall_seconds));
        s += &table_row(&c);
    }
    s
}

fn findings_table(findings: &[Finding]) -> String {
    let mut s = table_head(&["#", "the paper", "this run", "evidence"]);
    for f in findings {
        s += &table_row(&[
            f.number.to_string(),
            f.paper.replace('|', "\\|"),
            format!("**{}**", f.verdict.text()),
            f.evidence.replace('|', "\\|"),
        ]);
    }
    s
}

/// The measured reflection coefficients: one row per case and side.
fn measured_reflection(rows: &[CaseRow]) -> String {
    let with: Vec<&CaseRow> = rows
        .iter()
        .filter(|r| r.ok() && !r.reflection.is_empty())
        .collect();
    if with.is_empty() {
        return "No finished case has a gauge pair on each side (a study's `[layout]` places \
                them): the reflection is not measured.\n\n"
            .into();
    }
    let mut s = format!(
        "K_r = H_r / H_i: the elevation at a side's gauges, split per frequency component \
         of the analysis window into a wave travelling away from the cylinder (incident) \
         and one travelling towards it (reflected). With two gauges a side, by the method \
         of Goda & Suzuki (1976) with the linear dispersion relation's wavenumber; with \
         three or more (a middle gauge, or a row of them), by the least squares of Mansard & Funke (1980) with the wavenumber fitted \
         per component. A component counts where its system is as well conditioned as two \
         gauges at least {MIN_SPACING_FRACTION} wavelengths from every multiple of half a \
         wavelength apart. \"at f0\": the forcing frequency; \"at 2 f0\": its second \
         harmonic, where lift and elevation peak in some cases (empty where that \
         component does not count; \"bound\" where, with three gauges or more, it fits waves \
         travelling with the forcing wave, at twice its wavenumber, at least as well as \
         free waves: the forcing wave's own harmonic, whose height is then shown and \
         which has no reflection coefficient); \
         \"band\": energy-weighted, sqrt(sum H_r^2 / sum H_i^2) over the valid \
         components up to {BAND_MAX_F_OVER_F0} f0 that are not bound. **Target: K_r <= {} %** on each side. \
         With three gauges or more, K_r at f0 carries its standard error (`± se`) from the \
         gauges' scatter about the fitted waves, taken as independent from gauge to gauge \
         (to first order in the fit, the fitted k's own uncertainty included, and with the decay fitted the decay's). \
         With four gauges or more, \"decaying\" fits the two waves at f0 with a decay rate \
         in space as well, I e^-(a+ik)x + R e^(a+ik)x (x from the inner gauge; \"decay a\" per \
         unit length), and gives K_r at the inner gauge with its standard error: a wave \
         that loses energy as it travels, with nothing reflected, reads K_r = 0 there and \
         a reflection from waves of constant amplitude (0.041 for a = 0.008 over 12 \
         gauges spanning 35.6 at a wavelength of 71.3). Along a row of six gauges or more \
         the scatter is also read as correlated from gauge to gauge (an AR(1) sequence, \
         correlation rho between neighbours, read from the fit's residuals and no lower \
         than 0), which widens the error: \"judged K_r's se, scatter correlated (rho)\" \
         gives that error of the K_r the verdict judges, with rho. The verdict judges the \
         decaying K_r where it was fitted, else the constant-amplitude one, with that \
         error: \"yes\" where K_r + 2 se is within \
         the target, \"no\" where K_r - 2 se exceeds it, \"within 2 se\" where the gauges \
         cannot tell; with two or three gauges, which leave too little scatter to measure, K_r alone decides. \
         \"not resolved\": a wave at f0 reflected at the layer's inner edge cannot be back \
         at the gauges (return time at the group speed, from t = 0) before the window \
         ends, or the window holds no whole period. \
         \"k / k_lin\" at f0, over linear theory's: with three gauges or more the fitted \
         wavenumber; with two, the one the phase lag from the inner to the outer gauge \
         implies, while the method takes the linear one, so a wave train off it by a \
         fraction d reads as K_r of about |sin(d k s / 2)| with nothing reflected (0.08 \
         for d = 0.1 at s = L/4).\n\n",
        fmt_num(100.0 * TARGET_KR)
    );
    s += &table_head(&[
        "case",
        "side",
        "gauges x",
        "s / L at f0",
        "H_i at f0",
        "K_r at f0",
        "decay a at f0",
        "K_r at f0, decaying",
        "judged K_r's se, scatter correlated (rho)",
        "H_i at 2 f0",
        "K_r at 2 f0",
        "K_r band",
        "k / k_lin",
        "return time / T",
        "window",
        "K_r <= 5 %",
    ]);
    for r in &with {
        for x in &r.reflection {
            let verdict = target_words(x.against_target()).to_string();
            s += &table_row(&[
                r.name.clone(),
                x.side.clone(),
                gauges_x(&x.gauges_x),
                fmt_num(x.spacing_over_wavelength),
                fmt_num(x.incident_height),
                with_error(x.kr_forcing, x.kr_forcing_se),
                fmt_num(x.decay),
                with_error(x.kr_decaying, x.kr_decaying_se),
                x.judged()
                    .map_or(String::new(), |(_, e)| correlated_error(e)),
                fmt_num(x.incident_height_second),
                if x.second_bound {
                    "bound".to_string()
                } else {
                    fmt_num(x.kr_second)
                },
                fmt_num(x.kr_band),
                fmt_num(x.k_over_linear),
                fmt_num(x.return_time / r.period),
                format!(
                    "last {} T, to t = {} T",
                    x.window_periods,
                    fmt_num(x.window_end / r.period)
                ),
                verdict,
            ]);
        }
    }
    s + "\n" + &pooled_reflection(&with)
}

/// The verdict column's words for `t`.
fn target_words(t: Target) -> &'static str {
    match t {
        Target::NotResolved => "not resolved",
        Target::Met => "yes",
        Target::Missed => "**no**",
        Target::WithinError => "within 2 se",
    }
}

/// Each KC's K_r at f0 pooled over the resolved sides of its finished cases
/// ([`PooledReflection`]); empty where no KC has a side with an error.
fn pooled_reflection(with: &[&CaseRow]) -> String {
    let pooled: Vec<(f64, usize, PooledReflection)> = distinct(with, |r| r.keulegan_carpenter)
        .into_iter()
        .filter_map(|kc| {
            let of_kc = with.iter().filter(|r| r.keulegan_carpenter == kc);
            let cases = of_kc.clone().count();
            PooledReflection::of_sides(of_kc.flat_map(|r| &r.reflection)).map(|p| (kc, cases, p))
        })
        .collect();
    if pooled.is_empty() {
        return String::new();
    }
    let mut s = String::from(
        "Pooled per KC: a damping layer's reflection depends on the layer and the wave's \
         frequency, not on the body's submergence, and a tank's two layers are mirror \
         images, so every side of every case of one KC measures the same K_r at f0. Its \
         best estimate is the mean of the judged K_r of the resolved sides weighted by \
         1 / se^2, with the error 1 / sqrt(sum of the weights); chi^2 / dof of the sides \
         about it says whether they agree within their errors, and where it exceeds 1 the \
         error is scaled by its square root (the Birge ratio). The verdict judges the \
         pooled K_r with the scaled error.\n\n",
    );
    s += &table_head(&[
        "KC",
        "cases",
        "sides",
        "pooled K_r at f0",
        "chi^2 / dof",
        "scaled se",
        "K_r <= 5 %",
    ]);
    for (kc, cases, p) in pooled {
        s += &table_row(&[
            fmt_num(kc),
            cases.to_string(),
            p.sides.to_string(),
            with_error(p.kr, p.se),
            format!("{:.2}", p.chi2_per_dof),
            format!("{:.3}", p.se_scaled),
            target_words(p.against_target()).to_string(),
        ]);
    }
    s + "\n"
}

/// A correlated error and the correlation read, "0.022 (0.28)"; the error alone where
/// the correlation was not read, empty where there is no error.
fn correlated_error(e: CorrelatedError) -> String {
    match (e.se.is_finite(), e.correlation.is_finite()) {
        (false, _) => String::new(),
        (true, false) => format!("{:.3}", e.se),
        (true, true) => format!("{:.3} ({:.2})", e.se, e.correlation),
    }
}

/// The x of a side's gauges, from the one nearest the body: each of up to three, a
/// row's as its count and its ends.
fn gauges_x(x: &[f64]) -> String {
    match x {
        [first, .., last] if x.len() > 3 => {
            format!("{} from {} to {}", x.len(), fmt_num(*first), fmt_num(*last))
        }
        _ => x.iter().map(|&v| fmt_num(v)).collect::<Vec<_>>().join(", "),
    }
}

fn reflection_section(rows: &[CaseRow], geo: Option<&RunGeometry>) -> String {
    if !geo.is_some_and(|g| g.gravity > 0.0) {
        return "No finished free-surface case: no reflection estimate.\n".into();
    }
    let mut s = String::from(
        "Linear waves at the harmonics of the forcing, in each KC's tank (the first finished \
         case of that KC): a wave leaving the body at t = 0 comes back from the nearer end \
         wall, `wall` D away, after 2 wall / c_g; the analysis starts at \
         t0 = (periods - analysis periods) T.\n\n",
    );
    s += &table_head(&[
        "KC",
        "harmonic",
        "wavelength / D",
        "c_g",
        "wall / D",
        "return time / T",
        "t0 / T",
        "damping width / wavelength",
    ]);
    let mut kcs: Vec<&CaseRow> = rows.iter().filter(|r| r.ok()).collect();
    kcs.dedup_by(|a, b| a.keulegan_carpenter == b.keulegan_carpenter);
    for r in kcs {
        let Some(g) = read_geometry(&r.run_dir).ok().filter(|g| g.gravity > 0.0) else {
            continue;
        };
        let wall = g.body_center[0].min(g.tank_length - g.body_center[0]);
        for n in [1.0, 2.0, 3.0] {
            let Some(w) = LinearWave::of_period(r.period / n, g.gravity, g.water_depth) else {
                continue;
            };
            let (lambda, cg) = (w.wavelength, w.group_speed);
            s += &table_row(&[
                r.keulegan_carpenter.to_string(),
                format!("{n} f0"),
                fmt_num(lambda),
                fmt_num(cg),
                fmt_num(wall),
                fmt_num(2.0 * wall / cg / r.period),
                fmt_num(r.periods - r.analysis_periods),
                fmt_num(g.damping_length / lambda),
            ]);
        }
    }
    s += "\nWhere the return time is shorter than t0, reflected waves are in the analysed \
          window unless the damping layers absorb them; the check is then the elevation at \
          the gauges beside the damping layers (rms below, histories in the gauges figures) \
          and a run with a longer tank or wider layers giving the same coefficients \
          (the gauges of a row between its inner and outer one are left out here; \
          gauges.csv has them).\n\n";
    s += &table_head(&["case", "gauge", "x", "elevation rms"]);
    for r in rows.iter().filter(|r| r.ok()) {
        let listed = r
            .gauges
            .iter()
            .filter(|(name, ..)| !crate::study::spec::is_row_gauge(name));
        for (name, x, rms) in listed {
            s += &table_row(&[r.name.clone(), name.clone(), fmt_num(*x), fmt_num(*rms)]);
        }
    }
    s
}

fn figures_section(rows: &[CaseRow]) -> String {
    let mut s = String::from(
        "Spectra (rows KC, columns H/D, Fig. 10 layout): \
         [C_d](figures/spectra-cd.png), [C_l](figures/spectra-cl.png), \
         [elevation](figures/spectra-eta.png).\n\n\
         Trends: [C_l rms](figures/trend-cl-rms.png) (Fig. 11), \
         [C_l mean](figures/trend-cl-mean.png) (Fig. 12), \
         [elevation rms](figures/trend-eta-rms.png) (Fig. 13).\n\n\
         ![C_l rms](figures/trend-cl-rms.png)\n\n![spectra of C_l](figures/spectra-cl.png)\n\n",
    );
    s += &table_head(&[
        "case",
        "forces",
        "gauges",
        "vorticity (phases 0, 90, 180, 270)",
    ]);
    for r in rows.iter().filter(|r| r.ok()) {
        let link = |w: &str| format!("[{w}]({})", case_figure(&r.name, w));
        s += &table_row(&[
            r.name.clone(),
            link("forces"),
            link("gauges"),
            link("vorticity"),
        ]);
    }
    s
}

/// The whole report as Markdown.
pub fn report_text(
    name: &str,
    description: &str,
    rows: &[CaseRow],
    findings: &[Finding],
    geo: Option<&RunGeometry>,
    warnings: &[String],
    resolution: &[ResolutionRow],
) -> String {
    let done = rows.iter().filter(|r| r.ok()).count();
    let failed = rows
        .iter()
        .filter(|r| r.status.starts_with("failed"))
        .count();
    let wall = finished_wall_time(rows);
    let distinct = |f: fn(&CaseRow) -> f64| {
        let mut v: Vec<String> = rows
            .iter()
            .filter(|r| r.ok())
            .map(|r| fmt_num(f(r)))
            .collect();
        v.sort();
        v.dedup();
        v.join(", ")
    };
    let mut s = format!("# {name}\n\n{description}\n\n");
    s += &format!(
        "- resolution dx = {} D; run length {} periods; analysis window: the last {} periods\n\
         - cases: {} ({done} finished, {failed} failed, {} not run); wall time of the finished cases {}\n\
         - generated by `dfibsph study` / `dfibsph plot study` from the run directories\n\n",
        distinct(|r| r.dx),
        distinct(|r| r.periods),
        distinct(|r| r.analysis_periods),
        rows.len(),
        rows.len() - done - failed,
        wall
    );
    let quoted = super::resolution::section(rows, resolution);
    if !quoted.is_empty() {
        s += &quoted;
        s += "\n";
    }
    s += "## Results\n\nElevation: the gauge nearest the mean cylinder position. Peaks: \
          largest spectral amplitude over the analysis window at f/f0 >= 0.25 and, with \
          a free surface, below two thirds of the water column's quarter-wave sound \
          frequency c0/(4 L), where the weakly compressible liquid rings (`dfibsph check` \
          prints both). `± se`: the \
          standard error of the value from its scatter over the window's whole periods \
          (the standard deviation of the per-period values over the square root of their \
          number); a difference between two runs smaller than about twice the two errors \
          combined cannot be told from that scatter. It takes the periods as independent: \
          where a value wanders over several periods it understates the uncertainty. \
          Liquid depth: the depth the particle lattice fills, whole layers of dx below the \
          case's still-water depth (equal to it only where dx divides it), so the \
          cylinder's submergence and the elevation's still level move with it.\n\n";
    s += &results_table(rows);
    s += "\n## The paper's findings (Sec. 3.2, items 1-11)\n\n";
    s += &findings_table(findings);
    s += "\n## Figures\n\n";
    s += &figures_section(rows);
    s += "\n## Reflection\n\n";
    s += &measured_reflection(rows);
    s += "### Return times of linear waves\n\n";
    s += &reflection_section(rows, geo);
    if !warnings.is_empty() {
        s += "\n## Figures not drawn\n\n";
        for w in warnings {
            s += &format!("- {w}\n");
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A row of case "a" with no values and the given status.
    fn blank_row(kc: f64, h: f64, status: &str) -> CaseRow {
        let mut r = crate::study::table::read_row(Path::new("/nonexistent"), "a", kc, h);
        r.status = status.into();
        r
    }

    #[test]
    fn row_gauges_are_told_from_the_others_by_name() {
        use crate::study::spec::{is_row_gauge, row_gauge_name};
        assert!(is_row_gauge(&row_gauge_name("left", 1)));
        assert!(is_row_gauge(&row_gauge_name("right", 10)));
        for name in [
            "left_inner",
            "right_outer",
            "left_middle",
            "above_cylinder",
            "left_012",
            "left_row_x",
        ] {
            assert!(!is_row_gauge(name), "{name}");
        }
    }

    #[test]
    fn a_sides_gauges_are_listed_up_to_three_and_a_row_by_its_ends() {
        assert_eq!(gauges_x(&[22.5, 21.25]), "22.5, 21.25");
        assert_eq!(gauges_x(&[7.0, 8.0, 9.5]), "7, 8, 9.5");
        let row: Vec<f64> = (0..12).map(|j| 12.0 + 3.0 * j as f64).collect();
        assert_eq!(gauges_x(&row), "12 from 12 to 45");
    }

    #[test]
    fn spectra_cover_the_highest_peak_the_report_names() {
        let row = |status: &str, cl_peak: f64| CaseRow {
            cl_peak,
            ..blank_row(3.0, 1.0, status)
        };
        let rows = vec![
            row("ok", 2.2),
            row("ok", 24.271911),
            row("ok", f64::NAN),
            row("failed: unstable", 60.0),
        ];
        assert!(rows[1].ok() && !rows[3].ok());
        let cl = |r: &CaseRow| r.cl_peak;
        let f = spectrum_max_f(&rows, cl, &FigureOptions::default());
        assert_eq!(f, 26.0);
        // low peaks keep the axis at 5 f0; an explicit axis wins
        assert_eq!(
            spectrum_max_f(&rows[..1], cl, &FigureOptions::default()),
            5.0
        );
        let opts = FigureOptions {
            spectrum_max_f: Some(12.0),
        };
        assert_eq!(spectrum_max_f(&rows, cl, &opts), 12.0);
    }

    /// A case not run, or a finished case without a recorded wall time, leaves its
    /// cells empty: no "NaN" in the report.
    #[test]
    fn cases_without_values_write_no_nan() {
        let row = |status: &str, wall_seconds: f64| CaseRow {
            wall_seconds,
            ..blank_row(3.0, 1.0, status)
        };
        let rows = vec![
            row("ok", 120.4),
            row("ok", f64::NAN),
            row("not run", f64::NAN),
        ];
        assert_eq!(finished_wall_time(&rows[..1]), "120 s");
        assert_eq!(finished_wall_time(&rows), "120 s (1 of them not recorded)");
        assert_eq!(finished_wall_time(&rows[1..]), "not recorded");
        let table = results_table(&rows);
        assert!(!table.contains("NaN"), "{table}");
        let csv = crate::study::table::csv_text(&rows);
        assert!(!csv.contains("NaN"), "{csv}");
        assert!(
            csv.lines().nth(3).unwrap().starts_with("a,3,1,,,,not run,"),
            "{csv}"
        );
    }

    #[test]
    fn a_trend_line_breaks_at_a_case_that_did_not_finish() {
        let row = |h: f64, status: &str, cl_mean: f64| CaseRow {
            cl_mean,
            ..blank_row(7.0, h, status)
        };
        let rows = vec![
            row(0.5, "ok", -1.5),
            row(1.0, "failed: unstable", -2.4),
            row(2.0, "ok", -2.0),
        ];
        let (x, y) = trend_points(&rows, 7.0, &[0.5, 1.0, 2.0], |r| r.cl_mean);
        assert_eq!(x, vec![0.5, 1.0, 2.0]);
        assert_eq!((y[0], y[2]), (-1.5, -2.0));
        assert!(y[1].is_nan(), "{y:?}");
        let (_, y) = trend_points(&rows, 3.0, &[0.5], |r| r.cl_mean);
        assert!(y[0].is_nan());
    }
}
