//! One row per case, read back from the run directories, and `study.csv`.

use super::reflection::SideReflection;
use super::run::{run_dir, Manifest};
use super::spec::StudyError;
use crate::figures::read_geometry;
use crate::output::atomic::write_bytes_atomic;
use crate::summary::Summary;
use std::path::{Path, PathBuf};

/// The reduced results of one case (NaN where not available).
#[derive(Debug, Clone, PartialEq)]
pub struct CaseRow {
    pub name: String,
    pub keulegan_carpenter: f64,
    pub submergence: f64,
    pub dx: f64,
    pub period: f64,
    pub periods: f64,
    pub analysis_periods: f64,
    /// `ok`, `failed: REASON` or `not run`.
    pub status: String,
    pub cd_rms: f64,
    pub cl_rms: f64,
    pub cl_mean: f64,
    /// Morison c_d and c_i of the in-line force.
    pub c_d: f64,
    pub c_i: f64,
    /// Elevation rms at the gauge nearest the body's mean x.
    pub eta_rms: f64,
    /// Standard errors of cd_rms, cl_rms, cl_mean and eta_rms.
    pub standard_errors: StandardErrors,
    pub cd_peak: f64,
    pub cl_peak: f64,
    pub eta_peak: f64,
    pub wall_seconds: f64,
    /// Every gauge: (name, x, elevation rms).
    pub gauges: Vec<(String, f64, f64)>,
    /// Name of the gauge `eta_rms` comes from.
    pub main_gauge: String,
    /// Mean position of the body (x, y), its diameter and the still-water level.
    pub body_center: [f64; 2],
    pub diameter: f64,
    pub water_depth: f64,
    /// The depth the lattice fills ([`crate::setup::liquid_depth`]).
    pub liquid_depth: f64,
    /// Kinematic viscosity, for the Stokes layer of the body's oscillation.
    pub nu: f64,
    /// The reflection on each side ([`super::reflection`]; empty without gauge pairs).
    pub reflection: Vec<SideReflection>,
    pub run_dir: PathBuf,
}

impl CaseRow {
    /// Whether the case finished.
    pub fn ok(&self) -> bool {
        self.status == "ok"
    }
}

/// Standard errors of the study quantities from their period-to-period scatter over the
/// analysis window (`analysis::standard_error_by_period`; NaN where not known).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StandardErrors {
    pub cd_rms: f64,
    pub cl_rms: f64,
    pub cl_mean: f64,
    pub eta_rms: f64,
}

impl StandardErrors {
    pub const UNKNOWN: StandardErrors = StandardErrors {
        cd_rms: f64::NAN,
        cl_rms: f64::NAN,
        cl_mean: f64::NAN,
        eta_rms: f64::NAN,
    };

    /// In the order of study.csv's `*_se` columns.
    pub fn columns(&self) -> [f64; 4] {
        [self.cd_rms, self.cl_rms, self.cl_mean, self.eta_rms]
    }
}

/// Read the row of `name` from its run directory; a case not (successfully) run gives a
/// row of NaNs with its status.
pub fn read_row(out: &Path, name: &str, kc: f64, h: f64) -> CaseRow {
    let dir = run_dir(out, name);
    let mut row = CaseRow {
        name: name.to_string(),
        keulegan_carpenter: kc,
        submergence: h,
        dx: f64::NAN,
        period: f64::NAN,
        periods: f64::NAN,
        analysis_periods: f64::NAN,
        status: "not run".into(),
        cd_rms: f64::NAN,
        cl_rms: f64::NAN,
        cl_mean: f64::NAN,
        c_d: f64::NAN,
        c_i: f64::NAN,
        eta_rms: f64::NAN,
        standard_errors: StandardErrors::UNKNOWN,
        cd_peak: f64::NAN,
        cl_peak: f64::NAN,
        eta_peak: f64::NAN,
        wall_seconds: f64::NAN,
        gauges: Vec::new(),
        main_gauge: String::new(),
        body_center: [f64::NAN; 2],
        diameter: f64::NAN,
        water_depth: f64::NAN,
        liquid_depth: f64::NAN,
        nu: f64::NAN,
        reflection: Vec::new(),
        run_dir: dir.clone(),
    };
    if let Ok(g) = read_geometry(&dir) {
        row.dx = g.dx;
        row.period = g.period;
        row.periods = g.periods;
        row.analysis_periods = g.analysis_periods;
        row.water_depth = g.water_depth;
        row.liquid_depth = g.liquid_depth;
        row.body_center = g.body_center;
        row.diameter = g.diameter;
        row.nu = g.nu;
    }
    if let Ok(reason) = std::fs::read_to_string(dir.join("failure.txt")) {
        row.status = format!("failed: {}", reason.trim());
    }
    if let Ok(s) = crate::summary::read(&dir.join("summary.json")) {
        fill_summary(&mut row, &s);
        row.status = "ok".into();
        row.reflection = super::reflection::read_case(&dir).unwrap_or_default();
    }
    row
}

fn fill_summary(row: &mut CaseRow, s: &Summary) {
    if let Some(b) = s.bodies.first() {
        row.cd_rms = b.cd_rms;
        row.cl_rms = b.cl_rms;
        row.cl_mean = b.cl_mean;
        row.cd_peak = b.cd_peak_f_over_f0.unwrap_or(f64::NAN);
        row.cl_peak = b.cl_peak_f_over_f0.unwrap_or(f64::NAN);
        row.c_d = b.morison.c_d;
        row.c_i = b.morison.c_i;
        row.standard_errors.cd_rms = b.cd_rms_standard_error;
        row.standard_errors.cl_rms = b.cl_rms_standard_error;
        row.standard_errors.cl_mean = b.cl_mean_standard_error;
    }
    row.wall_seconds = s.wall_seconds;
    row.gauges = s
        .gauges
        .iter()
        .map(|g| (g.name.clone(), g.x, g.eta_rms))
        .collect();
    // the gauge nearest the body's mean x is "the" elevation
    let cx = row.body_center[0];
    let nearest = s
        .gauges
        .iter()
        .min_by(|a, b| (a.x - cx).abs().total_cmp(&(b.x - cx).abs()));
    if let Some(g) = nearest {
        row.main_gauge = g.name.clone();
        row.eta_rms = g.eta_rms;
        row.standard_errors.eta_rms = g.eta_rms_standard_error;
        row.eta_peak = g.peak_f_over_f0.unwrap_or(f64::NAN);
    }
}

/// Rows of every case of the manifest, in grid order.
pub fn read_rows(out: &Path, m: &Manifest) -> Vec<CaseRow> {
    let mut rows = Vec::new();
    for &kc in &m.keulegan_carpenter {
        for &h in &m.submergence {
            let name = super::spec::case_name(kc, h);
            if m.cases.contains(&name) {
                rows.push(read_row(out, &name, kc, h));
            }
        }
    }
    rows
}

/// The header of `study.csv`.
pub const CSV_HEADER: &str = "case,kc,h_over_d,dx,periods,analysis_periods,status,cd_rms,cl_rms,cl_mean,c_d,c_i,eta_rms,cd_peak_f_over_f0,cl_peak_f_over_f0,eta_peak_f_over_f0,wall_seconds,kr_left_f0,kr_right_f0,kr_left_band,kr_right_band,cd_rms_se,cl_rms_se,cl_mean_se,eta_rms_se,kr_left_f0_se,kr_right_f0_se,liquid_depth,decay_left_f0,decay_right_f0,kr_left_f0_decaying,kr_right_f0_decaying,kr_left_f0_decaying_se,kr_right_f0_decaying_se,kr_left_f0_se_correlated,kr_right_f0_se_correlated,kr_left_f0_decaying_se_correlated,kr_right_f0_decaying_se_correlated,correlation_left_f0,correlation_right_f0,correlation_left_f0_decaying,correlation_right_f0_decaying";

/// `study.csv` as text: the header and one row per case.
pub fn csv_text(rows: &[CaseRow]) -> String {
    let mut s = String::from(CSV_HEADER);
    s.push('\n');
    for r in rows {
        let status = r.status.replace([',', '\n', '"'], ";");
        let nums = [
            r.cd_rms,
            r.cl_rms,
            r.cl_mean,
            r.c_d,
            r.c_i,
            r.eta_rms,
            r.cd_peak,
            r.cl_peak,
            r.eta_peak,
            r.wall_seconds,
        ];
        s.push_str(&format!(
            "{},{},{},{},{},{},{}",
            r.name,
            r.keulegan_carpenter,
            r.submergence,
            spacing_text(r.dx),
            fmt_num(r.periods),
            fmt_num(r.analysis_periods),
            status
        ));
        let side = |name: &str| r.reflection.iter().find(|x| x.side == name);
        let both = |f: fn(&SideReflection) -> f64| {
            ["left", "right"].map(|name| side(name).map_or(f64::NAN, f))
        };
        let kr = [both(|x| x.kr_forcing), both(|x| x.kr_band)];
        let kr_se = both(|x| x.kr_forcing_se);
        let decaying = [
            both(|x| x.decay),
            both(|x| x.kr_decaying),
            both(|x| x.kr_decaying_se),
        ];
        let correlated = [
            both(|x| x.kr_forcing_correlated.se),
            both(|x| x.kr_decaying_correlated.se),
            both(|x| x.kr_forcing_correlated.correlation),
            both(|x| x.kr_decaying_correlated.correlation),
        ];
        for v in nums
            .into_iter()
            .chain(kr.into_iter().flatten())
            .chain(r.standard_errors.columns())
            .chain(kr_se)
            .chain([r.liquid_depth])
            .chain(decaying.into_iter().flatten())
            .chain(correlated.into_iter().flatten())
        {
            s.push(',');
            s.push_str(&fmt_num(v));
        }
        s.push('\n');
    }
    s
}

/// The spacing as the case gives it (every digit), empty for a case not run.
fn spacing_text(dx: f64) -> String {
    if dx.is_finite() {
        dx.to_string()
    } else {
        String::new()
    }
}

/// Seconds for a table: whole seconds, empty when not recorded.
pub fn fmt_seconds(v: f64) -> String {
    if v.is_finite() {
        format!("{v:.0}")
    } else {
        String::new()
    }
}

/// A number for a table: at most 6 decimals, empty when not available.
pub fn fmt_num(v: f64) -> String {
    if !v.is_finite() {
        return String::new();
    }
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.to_string()
    }
}

/// Write `DIR/study.csv` and `DIR/failures.txt` (atomically).
pub fn write_tables(out: &Path, rows: &[CaseRow]) -> Result<(), StudyError> {
    let path = out.join("study.csv");
    write_bytes_atomic(&path, csv_text(rows).as_bytes()).map_err(|e| StudyError::io(&path, e))?;
    let failures: String = rows
        .iter()
        .filter(|r| r.status.starts_with("failed"))
        .map(|r| format!("{}: {}\n", r.name, r.status))
        .collect();
    let path = out.join("failures.txt");
    write_bytes_atomic(&path, failures.as_bytes()).map_err(|e| StudyError::io(&path, e))
}
