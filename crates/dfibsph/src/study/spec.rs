//! The study file and its expansion into one resolved case per grid point.
//!
//! A study names a base case file (relative to the study file), a grid of KC and H/D
//! values, and optional overrides merged into the base case. Each grid point becomes a
//! case TOML (base + overrides + the grid values + per-period sampling), which goes
//! through the ordinary case resolver, so bad input gives the same one-line errors.
//! The format is documented in `docs/study-format.md`.

use crate::case::{self, Case, CaseError};
use serde::Deserialize;
use std::path::{Path, PathBuf};
use toml::{Table, Value};

/// The study file as written.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct StudyInput {
    study: StudySection,
    grid: GridSection,
    overrides: Option<Table>,
    /// How to run the study on a Slurm cluster; read by the command line (`--slurm`).
    slurm: Option<Table>,
    layout: Option<Layout>,
    resolution: Option<ResolutionSection>,
}

/// Study directories of the same cases at other spacings, whose results the report
/// quotes at its top.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct ResolutionSection {
    studies: Vec<String>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct StudySection {
    name: Option<String>,
    description: Option<String>,
    base_case: String,
    samples_per_period: Option<f64>,
    snapshots_per_period: Option<f64>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
struct GridSection {
    keulegan_carpenter: Vec<f64>,
    submergence: Vec<f64>,
}

/// `[layout]`: the tank, damping layers and gauges sized per KC from the linear
/// wavelength L of the forcing frequency (docs/study-format.md, "`[layout]`").
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Layout {
    /// Width of each damping layer, in wavelengths: one for every KC, or one per
    /// `grid.keulegan_carpenter` value, in its order.
    pub damping_wavelengths: PerKc,
    /// The layers' relaxation rate at the wall, in units of the forcing's angular
    /// frequency (`tank.damping_rate = damping_rate x 2 pi / T`; one for every KC, or
    /// one per KC); None: the paper's factor per step.
    #[serde(default)]
    pub damping_rate: Option<PerKc>,
    /// From the body's mean x to the inner gauge of each side, in D (one for every KC,
    /// or one per KC).
    pub gauge_offset: PerKc,
    /// From the inner to the outer gauge of a side, in wavelengths (one, or one per KC).
    #[serde(default = "default_spacing")]
    pub gauge_spacing_wavelengths: PerKc,
    /// From the inner gauge to a third, middle gauge of each side, in wavelengths; None:
    /// two gauges a side. With it the reflection is separated by three gauges with the
    /// wavenumber fitted (`analysis::reflection`).
    #[serde(default)]
    pub middle_gauge_wavelengths: Option<f64>,
    /// A row of this many gauges a side, evenly spaced from the inner to the outer one
    /// (both included), instead of a middle gauge: the reflection is then separated by
    /// the least squares over all of them, with the wavenumber fitted.
    #[serde(default)]
    pub gauges_per_side: Option<usize>,
    /// Periods of the forcing that the liquid settles at rest before the body starts
    /// (`run.settle_time = settle_periods x T`; one, or one per KC; 0: none).
    #[serde(default)]
    pub settle_periods: Option<PerKc>,
    /// From the outer gauge to the inner edge of the damping layer, in D.
    #[serde(default)]
    pub clearance: f64,
    /// The tank is this many times the length the above need (at least 1); the extra
    /// length lies between the outer gauges and the layers.
    #[serde(default = "default_factor")]
    pub length_factor: f64,
}

/// A `[layout]` value given once for every KC or once per KC of the grid.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(
    untagged,
    expecting = "a number, or an array of numbers with one per grid.keulegan_carpenter value"
)]
pub enum PerKc {
    One(f64),
    Each(Vec<f64>),
}

impl PerKc {
    /// The value at the `i`-th KC of the grid.
    pub fn at(&self, i: usize) -> f64 {
        match self {
            PerKc::One(v) => *v,
            PerKc::Each(v) => v[i],
        }
    }

    /// Every value given.
    fn values(&self) -> &[f64] {
        match self {
            PerKc::One(v) => std::slice::from_ref(v),
            PerKc::Each(v) => v,
        }
    }
}

fn default_spacing() -> PerKc {
    PerKc::One(0.25)
}
fn default_factor() -> f64 {
    1.0
}

/// The gauges a `[layout]` places: one above the body's mean position and two or more
/// on each side, `(side, inner gauge, middle gauge, outer gauge)`, the inner one nearest
/// the body; the middle one only with `middle_gauge_wavelengths`; with
/// `gauges_per_side` those between the inner and the outer one are named by
/// [`row_gauge_name`].
pub const ABOVE_BODY_GAUGE: &str = "above_cylinder";
pub const REFLECTION_GAUGES: [(&str, &str, &str, &str); 2] = [
    ("left", "left_inner", "left_middle", "left_outer"),
    ("right", "right_inner", "right_middle", "right_outer"),
];

/// The `j`-th gauge (from 1, counted outwards) of a side's row between its inner and
/// outer gauge, e.g. `left_row_01`.
pub fn row_gauge_name(side: &str, j: usize) -> String {
    format!("{side}_row_{j:02}")
}

/// Whether `name` is one of a row's gauges between a side's inner and outer gauge
/// ([`row_gauge_name`]).
pub fn is_row_gauge(name: &str) -> bool {
    REFLECTION_GAUGES.iter().any(|(side, ..)| {
        name.strip_prefix(side)
            .and_then(|n| n.strip_prefix("_row_"))
            .is_some_and(|j| j.parse::<usize>().is_ok())
    })
}

/// Where a `[layout]` puts things for one case (lengths in D).
#[derive(Debug, Clone, PartialEq)]
pub struct TankPlan {
    /// The linear wavelength at the forcing frequency.
    pub wavelength: f64,
    pub length: f64,
    pub damping_length: f64,
    /// The body's mean x (the middle of the tank).
    pub body_x: f64,
    /// Distance of the inner gauge, of those between it and the outer one (a middle
    /// gauge, or a row's), and of the outer gauge from the body's mean x.
    pub inner: f64,
    pub between: Vec<f64>,
    pub outer: f64,
}

impl Layout {
    /// Every value of `[layout]` that may be given per KC, with its key.
    fn per_kc(&self) -> impl Iterator<Item = (&'static str, &PerKc)> {
        [
            (
                "layout.damping_wavelengths",
                Some(&self.damping_wavelengths),
            ),
            ("layout.gauge_offset", Some(&self.gauge_offset)),
            (
                "layout.gauge_spacing_wavelengths",
                Some(&self.gauge_spacing_wavelengths),
            ),
            ("layout.settle_periods", self.settle_periods.as_ref()),
            ("layout.damping_rate", self.damping_rate.as_ref()),
        ]
        .into_iter()
        .filter_map(|(key, v)| v.map(|v| (key, v)))
    }

    /// Refuse values that cannot make a tank for a grid of `kc_count` KC values (one
    /// line naming the key).
    fn check(&self, kc_count: usize) -> Result<(), StudyError> {
        for (key, v) in self.per_kc() {
            if let PerKc::Each(v) = v {
                if v.len() != kc_count {
                    return Err(StudyError::invalid(
                        key,
                        format!(
                            "has {} values for the {kc_count} of grid.keulegan_carpenter: give one per KC, or one number for all",
                            v.len()
                        ),
                    ));
                }
            }
        }
        let given_middle = self
            .middle_gauge_wavelengths
            .map(|m| ("layout.middle_gauge_wavelengths", m));
        let positive = self
            .per_kc()
            .filter(|(key, _)| *key != "layout.settle_periods")
            .flat_map(|(key, v)| v.values().iter().map(move |&v| (key, v)));
        for (key, v) in positive.chain(given_middle) {
            if !(v.is_finite() && v > 0.0) {
                return Err(StudyError::invalid(
                    key,
                    format!("must be positive, got {v}"),
                ));
            }
        }
        let settle = self.settle_periods.iter().flat_map(|p| p.values());
        let non_negative = [("layout.clearance", self.clearance)]
            .into_iter()
            .chain(settle.map(|&v| ("layout.settle_periods", v)));
        for (key, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return Err(StudyError::invalid(key, format!("must be >= 0, got {v}")));
            }
        }
        if !(self.length_factor.is_finite() && self.length_factor >= 1.0) {
            return Err(StudyError::invalid(
                "layout.length_factor",
                format!("must be at least 1, got {}", self.length_factor),
            ));
        }
        for &spacing in self.gauge_spacing_wavelengths.values() {
            self.check_gauges(spacing)?;
        }
        Ok(())
    }

    /// Refuse gauges a side that cannot separate the waves at the forcing frequency
    /// when the outer one lies `spacing` wavelengths beyond the inner one.
    fn check_gauges(&self, spacing: f64) -> Result<(), StudyError> {
        use crate::analysis::reflection::{gauges_are_valid, spacing_is_valid};
        if let Some(n) = self.gauges_per_side {
            if self.middle_gauge_wavelengths.is_some() {
                return Err(StudyError::invalid(
                    "layout.gauges_per_side",
                    "places the gauges between the inner and the outer one: leave out middle_gauge_wavelengths",
                ));
            }
            if n < 3 {
                return Err(StudyError::invalid(
                    "layout.gauges_per_side",
                    format!("must be at least 3 (two a side is the layout without it), got {n}"),
                ));
            }
            if !gauges_are_valid(&row(0.0, spacing, n)) {
                return Err(StudyError::invalid(
                    "layout.gauges_per_side",
                    format!(
                        "{n} gauges over {spacing} wavelengths cannot separate the waves at the forcing frequency (every pair a whole number of half wavelengths apart, or nearly)"
                    ),
                ));
            }
        } else if let Some(m) = self.middle_gauge_wavelengths {
            if m >= spacing {
                return Err(StudyError::invalid(
                    "layout.middle_gauge_wavelengths",
                    format!(
                        "must lie between the inner and the outer gauge (below gauge_spacing_wavelengths = {spacing}), got {m}"
                    ),
                ));
            }
            if !gauges_are_valid(&[0.0, m, spacing]) {
                return Err(StudyError::invalid(
                    "layout.middle_gauge_wavelengths",
                    format!(
                        "gauges at 0, {m} and {spacing} wavelengths cannot separate the waves at the forcing frequency (every pair a whole number of half wavelengths apart, or nearly)"
                    ),
                ));
            }
        } else if !spacing_is_valid(spacing) {
            return Err(StudyError::invalid(
                "layout.gauge_spacing_wavelengths",
                format!(
                    "{spacing} lies within {} of a multiple of 1/2, where the two-gauge separation is singular",
                    crate::analysis::reflection::MIN_SPACING_FRACTION
                ),
            ));
        }
        Ok(())
    }

    /// The plan for the case at the `kc_index`-th KC of the grid, whose forcing has
    /// this `wavelength`.
    pub fn plan(&self, kc_index: usize, wavelength: f64) -> TankPlan {
        let damping_length = self.damping_wavelengths.at(kc_index) * wavelength;
        let inner = self.gauge_offset.at(kc_index);
        let outer = inner + self.gauge_spacing_wavelengths.at(kc_index) * wavelength;
        let between = match (self.gauges_per_side, self.middle_gauge_wavelengths) {
            (Some(n), _) => {
                let all = row(inner, outer, n);
                all[1..n - 1].to_vec()
            }
            (None, Some(m)) => vec![inner + m * wavelength],
            (None, None) => Vec::new(),
        };
        let half = outer + self.clearance + damping_length;
        let length = self.length_factor * 2.0 * half;
        TankPlan {
            wavelength,
            length,
            damping_length,
            body_x: 0.5 * length,
            inner,
            between,
            outer,
        }
    }

    /// Periods the liquid settles before the body starts, at the `kc_index`-th KC.
    fn settle_periods_at(&self, kc_index: usize) -> f64 {
        self.settle_periods.as_ref().map_or(0.0, |p| p.at(kc_index))
    }

    /// The case-file keys `[layout]` sets, each with why another input may not: the
    /// gauges, the tank's length and layers (and their rate where the layout gives it),
    /// and the settling time where it gives settle_periods.
    fn keys_it_sets(&self) -> Vec<(&'static str, &'static str)> {
        const SIZED: &str = "[layout] sizes the tank: leave it out";
        let mut keys = vec![("gauges", "[layout] places the gauges: leave them out")];
        if self.settle_periods.is_some() {
            keys.push((
                "run.settle_time",
                "layout.settle_periods sets it per KC: give one of the two",
            ));
        }
        keys.extend([("tank.length", SIZED), ("tank.damping_length", SIZED)]);
        if self.damping_rate.is_some() {
            keys.push(("tank.damping_rate", SIZED));
        }
        keys
    }
}

/// Whether `t` holds the dotted `key` (`tank.length`: a table `tank` with `length`).
fn holds(t: &Table, key: &str) -> bool {
    match key.split_once('.') {
        None => t.contains_key(key),
        Some((head, rest)) => t
            .get(head)
            .and_then(Value::as_table)
            .is_some_and(|sub| holds(sub, rest)),
    }
}

/// `n` points evenly from `from` to `to`, both included.
fn row(from: f64, to: f64, n: usize) -> Vec<f64> {
    (0..n)
        .map(|j| from + (to - from) * j as f64 / (n - 1) as f64)
        .collect()
}

/// Why a study was refused or failed as a whole (one line each).
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// The study file itself (or its base case file) is unreadable or invalid.
    #[error("{0}")]
    Input(CaseError),
    /// One expanded case does not resolve.
    #[error("study case {case}: {source}")]
    Case {
        case: String,
        #[source]
        source: CaseError,
    },
    /// Reading or writing the study directory failed.
    #[error("{path}: {reason}")]
    Io { path: String, reason: String },
}

impl StudyError {
    /// Whether a file could not be read or written (the study file, its base case, the
    /// study directory): an I/O error, where every other refusal is bad input.
    pub fn is_io(&self) -> bool {
        match self {
            StudyError::Input(e) => e.is_io(),
            StudyError::Case { source, .. } => source.is_io(),
            StudyError::Io { .. } => true,
        }
    }

    fn invalid(key: &str, reason: impl Into<String>) -> Self {
        StudyError::Input(CaseError::invalid(key, reason))
    }

    /// An I/O error on `path`.
    pub fn io(path: &Path, e: impl std::fmt::Display) -> Self {
        StudyError::Io {
            path: path.display().to_string(),
            reason: e.to_string(),
        }
    }
}

/// One grid point: its name (`kc10-h0.5`), parameters, case text and resolved case.
#[derive(Debug, Clone)]
pub struct StudyCase {
    pub name: String,
    pub keulegan_carpenter: f64,
    pub submergence: f64,
    /// The expanded case file (what `DIR/cases/NAME.toml` holds).
    pub text: String,
    pub case: Case,
}

/// An expanded study.
#[derive(Debug, Clone)]
pub struct Study {
    pub name: String,
    pub description: String,
    pub keulegan_carpenter: Vec<f64>,
    pub submergence: Vec<f64>,
    /// Cases in grid order: KC outer, H/D inner.
    pub cases: Vec<StudyCase>,
    /// The `[slurm]` table as written (checked by whoever writes the job script).
    pub slurm: Option<Table>,
    /// `[resolution] studies`: study directories of the same cases at other spacings,
    /// relative to the study file's directory as written there.
    pub resolution: Vec<PathBuf>,
}

/// Default samples of forces and gauges per period.
pub const DEFAULT_SAMPLES_PER_PERIOD: f64 = 200.0;
/// Default VTU snapshots per period (over the last period).
pub const DEFAULT_SNAPSHOTS_PER_PERIOD: f64 = 4.0;

/// The name of the case at one grid point, e.g. `kc10-h0.5`.
pub fn case_name(kc: f64, submergence: f64) -> String {
    format!("kc{kc}-h{submergence}")
}

/// Whether `text` is a study file rather than a case file: a TOML table with a `[grid]`
/// or a `[study]` table, which case files never have.
pub fn is_study_text(text: &str) -> bool {
    toml::from_str::<Table>(text)
        .map(|t| {
            t.get("grid")
                .or_else(|| t.get("study"))
                .is_some_and(Value::is_table)
        })
        .unwrap_or(false)
}

/// What the command line changes in every case of a study: `--dx` (the particle
/// spacing) and each `--set KEY=VALUE`, applied after the study's `[overrides]`.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct StudyFlags {
    pub dx: Option<f64>,
    pub set: Vec<Setting>,
}

impl StudyFlags {
    /// Only `--dx` (`None`: the study's own spacing).
    pub fn dx(dx: Option<f64>) -> Self {
        StudyFlags {
            dx,
            set: Vec::new(),
        }
    }
}

/// One `--set KEY=VALUE`: a case-file key (a dotted path such as `numerics.cfl`) and the
/// value every case of the study takes there.
#[derive(Debug, Clone, PartialEq)]
pub struct Setting {
    pub key: String,
    pub value: Value,
}

/// Keys the study sets per case itself, over any value a `--set` gave them.
const SET_PER_CASE: [&str; 6] = [
    "case.name",
    "case.description",
    "flow.keulegan_carpenter",
    "run.sample_every",
    "run.snapshot_every",
    "run.snapshot_start",
];

impl Setting {
    /// `KEY=VALUE` as typed: VALUE is read as a TOML value (`0.198`, `true`, `"text"`,
    /// `[1, 2]`), and as a plain string when it is not one (`vtk`).
    pub fn parse(arg: &str) -> Result<Setting, StudyError> {
        let Some((key, value)) = arg.split_once('=') else {
            return Err(StudyError::invalid(
                "--set",
                format!("{arg:?} has no '=': give KEY=VALUE, such as numerics.cfl=0.198"),
            ));
        };
        let key = key.trim();
        let bare = |part: &str| {
            !part.is_empty()
                && part
                    .chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        };
        if !key.split('.').all(bare) {
            return Err(StudyError::invalid(
                "--set",
                format!("{key:?} is not a key: give a dotted path of case-file keys, such as numerics.cfl"),
            ));
        }
        let value = value.trim();
        let value = toml::from_str::<Table>(&format!("v = {value}"))
            .ok()
            .and_then(|mut t| t.remove("v"))
            .unwrap_or_else(|| Value::String(value.to_string()));
        Ok(Setting {
            key: key.to_string(),
            value,
        })
    }

    /// The setting as a table to merge into the base case: `a.b = v` as `{a = {b = v}}`.
    fn table(&self) -> Table {
        let mut parts = self.key.rsplit('.');
        let last = parts.next().unwrap_or_default();
        let mut t = Table::from_iter([(last.to_string(), self.value.clone())]);
        for part in parts {
            t = Table::from_iter([(part.to_string(), Value::Table(t))]);
        }
        t
    }

    /// Whether this setting replaces `key` (the key itself or a table above it).
    fn covers(&self, key: &str) -> bool {
        key == self.key || key.starts_with(&format!("{}.", self.key))
    }

    /// Refuse a setting the study would overwrite or that another input gives.
    fn check(&self, layout: Option<&Layout>, dx: Option<f64>) -> Result<(), StudyError> {
        let refuse =
            |reason: &str| Err(StudyError::invalid(&format!("--set {}", self.key), reason));
        if let Some(k) = SET_PER_CASE.iter().find(|k| self.covers(k)) {
            return refuse(&format!("the study sets {k} per case"));
        }
        if dx.is_some() && self.covers("numerics.dx") {
            return refuse("--dx gives numerics.dx: give one of the two");
        }
        let keys = layout.map(Layout::keys_it_sets).unwrap_or_default();
        match keys.into_iter().find(|(k, _)| self.covers(k)) {
            Some((k, why)) if k == self.key => refuse(why),
            Some((k, why)) => refuse(&format!("{why} ({k})")),
            None => Ok(()),
        }
    }
}

/// Read a study file and expand it with the command line's changes (`--dx`, `--set`).
pub fn load(path: &Path, flags: &StudyFlags) -> Result<Study, StudyError> {
    let text = case::read_text(path).map_err(StudyError::Input)?;
    let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
    parse(&text, &path.display().to_string(), &dir, flags)
}

/// Parse and expand study text; `file` names it in messages, `dir` is where the base
/// case path is relative to.
pub fn parse(text: &str, file: &str, dir: &Path, flags: &StudyFlags) -> Result<Study, StudyError> {
    let dx = flags.dx;
    let input: StudyInput =
        toml::from_str(text).map_err(|e| StudyError::Input(case::syntax_error(&e, text, file)))?;
    let s = &input.study;
    let per_period = |key: &str, v: Option<f64>, default: f64| -> Result<f64, StudyError> {
        match v.unwrap_or(default) {
            v if v.is_finite() && v >= 1.0 => Ok(v),
            v => Err(StudyError::invalid(
                key,
                format!("must be at least 1, got {v}"),
            )),
        }
    };
    let samples = per_period(
        "study.samples_per_period",
        s.samples_per_period,
        DEFAULT_SAMPLES_PER_PERIOD,
    )?;
    let snapshots = per_period(
        "study.snapshots_per_period",
        s.snapshots_per_period,
        DEFAULT_SNAPSHOTS_PER_PERIOD,
    )?;
    if let Some(d) = dx {
        if !(d.is_finite() && d > 0.0) {
            return Err(StudyError::invalid(
                "--dx",
                format!("must be positive, got {d}"),
            ));
        }
    }
    check_grid("grid.keulegan_carpenter", &input.grid.keulegan_carpenter)?;
    check_grid("grid.submergence", &input.grid.submergence)?;
    let base = read_base(&dir.join(&s.base_case))?;
    let mut base = base;
    if let Some(o) = &input.overrides {
        merge(&mut base, o);
    }
    if let Some(l) = &input.layout {
        l.check(input.grid.keulegan_carpenter.len())?;
        if let Some(o) = &input.overrides {
            if let Some((key, why)) = l.keys_it_sets().into_iter().find(|(k, _)| holds(o, k)) {
                return Err(StudyError::invalid(&format!("overrides.{key}"), why));
            }
        }
    }
    for setting in &flags.set {
        setting.check(input.layout.as_ref(), dx)?;
        merge(&mut base, &setting.table());
    }
    let name = s.name.clone().unwrap_or_else(|| "study".into());
    let mut cases = Vec::new();
    for (kc_index, &kc) in input.grid.keulegan_carpenter.iter().enumerate() {
        for &h in &input.grid.submergence {
            let point = Point {
                study: &name,
                kc,
                kc_index,
                submergence: h,
                dx,
                samples,
                snapshots,
                layout: input.layout.as_ref(),
            };
            cases.push(expand(&base, &point)?);
        }
    }
    Ok(Study {
        name,
        description: s.description.clone().unwrap_or_default(),
        keulegan_carpenter: input.grid.keulegan_carpenter,
        submergence: input.grid.submergence,
        cases,
        slurm: input.slurm,
        resolution: resolution_dirs(input.resolution.as_ref(), dir)?,
    })
}

/// The `[resolution]` directories, relative to `dir`: at least one, none empty or
/// listed twice. Whether they hold studies is for the report to say.
fn resolution_dirs(r: Option<&ResolutionSection>, dir: &Path) -> Result<Vec<PathBuf>, StudyError> {
    let Some(r) = r else {
        return Ok(Vec::new());
    };
    let key = "resolution.studies";
    if r.studies.is_empty() {
        return Err(StudyError::invalid(
            key,
            "must list at least one study directory",
        ));
    }
    for (k, d) in r.studies.iter().enumerate() {
        if d.trim().is_empty() {
            return Err(StudyError::invalid(key, "an entry is empty"));
        }
        if r.studies[..k].contains(d) {
            return Err(StudyError::invalid(key, format!("{d} is listed twice")));
        }
    }
    Ok(r.studies.iter().map(|d| dir.join(d)).collect())
}

/// Grid values: at least one, positive, finite, no repeats.
fn check_grid(key: &str, v: &[f64]) -> Result<(), StudyError> {
    if v.is_empty() {
        return Err(StudyError::invalid(key, "must list at least one value"));
    }
    for (k, &x) in v.iter().enumerate() {
        if !(x.is_finite() && x > 0.0) {
            return Err(StudyError::invalid(
                key,
                format!("must be positive, got {x}"),
            ));
        }
        if v[..k].contains(&x) {
            return Err(StudyError::invalid(key, format!("{x} is listed twice")));
        }
    }
    Ok(())
}

fn read_base(path: &Path) -> Result<Table, StudyError> {
    let file = path.display().to_string();
    let text = case::read_text(path).map_err(|e| match e {
        CaseError::Io { file, reason } => StudyError::Input(CaseError::Io {
            file,
            reason: format!("study.base_case: {reason}"),
        }),
        e => StudyError::Input(e),
    })?;
    toml::from_str(&text).map_err(|e| StudyError::Input(case::syntax_error(&e, &text, &file)))
}

/// Merge `over` into `base`: tables key by key (recursively), anything else replaced.
pub fn merge(base: &mut Table, over: &Table) {
    for (k, v) in over {
        match (base.get_mut(k), v) {
            (Some(Value::Table(b)), Value::Table(o)) => merge(b, o),
            _ => {
                base.insert(k.clone(), v.clone());
            }
        }
    }
}

/// The values one grid point sets.
struct Point<'a> {
    study: &'a str,
    kc: f64,
    /// Where `kc` stands in `grid.keulegan_carpenter`.
    kc_index: usize,
    submergence: f64,
    dx: Option<f64>,
    samples: f64,
    snapshots: f64,
    layout: Option<&'a Layout>,
}

/// The table at `key` in `t`, created if absent; an error if `key` holds a non-table.
fn section<'t>(t: &'t mut Table, key: &str) -> Result<&'t mut Table, StudyError> {
    let v = t
        .entry(key.to_string())
        .or_insert_with(|| Value::Table(Table::new()));
    v.as_table_mut()
        .ok_or_else(|| StudyError::invalid(key, "must be a table in the base case"))
}

/// Build and resolve the case of one grid point.
fn expand(base: &Table, p: &Point) -> Result<StudyCase, StudyError> {
    let name = case_name(p.kc, p.submergence);
    let mut t = base.clone();
    let info = section(&mut t, "case")?;
    info.insert("name".into(), Value::String(name.clone()));
    info.insert(
        "description".into(),
        Value::String(format!(
            "{}: KC = {}, H/D = {}",
            p.study, p.kc, p.submergence
        )),
    );
    section(&mut t, "flow")?.insert("keulegan_carpenter".into(), Value::Float(p.kc));
    if let Some(dx) = p.dx {
        section(&mut t, "numerics")?.insert("dx".into(), Value::Float(dx));
    }
    let diameter = set_submergence(&mut t, p.submergence)?;
    let period = p.kc * diameter;
    let run = section(&mut t, "run")?;
    run.remove("snapshot_start");
    run.insert("sample_every".into(), Value::Float(period / p.samples));
    run.insert("snapshot_every".into(), Value::Float(period / p.snapshots));
    let settle = p.layout.map_or(0.0, |l| l.settle_periods_at(p.kc_index));
    if settle > 0.0 {
        run.insert("settle_time".into(), Value::Float(settle * period));
    }
    let to_case = |t: &Table| -> Result<(String, Case), StudyError> {
        let text =
            toml::to_string(t).map_err(|e| StudyError::invalid("overrides", e.to_string()))?;
        let case = case::parse_generated(&text).map_err(|source| StudyError::Case {
            case: name.clone(),
            source,
        })?;
        Ok((text, case))
    };
    let (mut text, mut case) = to_case(&t)?;
    if let Some(layout) = p.layout {
        apply_layout(&mut t, layout, &case, p)?;
        (text, case) = to_case(&t)?;
    }
    Ok(StudyCase {
        name,
        keulegan_carpenter: p.kc,
        submergence: p.submergence,
        text,
        case,
    })
}

/// The linear wavelength at the forcing frequency of a resolved case with a free surface.
pub fn forcing_wavelength(case: &Case) -> Option<f64> {
    let d = &case.derived;
    let g = -d.gravity[1];
    if !d.free_surface || g <= 0.0 {
        return None;
    }
    crate::analysis::waves::LinearWave::of_period(d.period, g, case.tank.water_depth)
        .map(|w| w.wavelength)
}

/// Size the tank, the damping layers, the body's x and the gauges of `t` by `layout`,
/// from the wavelength of the case it resolved to without them.
fn apply_layout(t: &mut Table, layout: &Layout, case: &Case, p: &Point) -> Result<(), StudyError> {
    let wavelength = forcing_wavelength(case).ok_or_else(|| {
        StudyError::invalid("layout", "needs a case with gravity and a free surface")
    })?;
    let kc = p.kc;
    let plan = layout.plan(p.kc_index, wavelength);
    let reach = case.derived.amplitude + 0.5 * case.derived.reference_length;
    if plan.inner <= reach {
        return Err(StudyError::invalid(
            "layout.gauge_offset",
            format!(
                "must exceed the body's reach (amplitude + radius = {reach:.3} at KC = {kc}), got {}",
                plan.inner
            ),
        ));
    }
    let tank = section(t, "tank")?;
    tank.insert("length".into(), Value::Float(plan.length));
    tank.insert("damping_length".into(), Value::Float(plan.damping_length));
    if let Some(r) = layout.damping_rate.as_ref().map(|r| r.at(p.kc_index)) {
        let omega = std::f64::consts::TAU / case.derived.period;
        tank.insert("damping_rate".into(), Value::Float(r * omega));
    }
    let body = first_body(t)?;
    body.insert("center_x".into(), Value::Float(plan.body_x));
    let gauge = |name: &str, x: f64| {
        let mut g = Table::new();
        g.insert("name".into(), Value::String(name.into()));
        g.insert("x".into(), Value::Float(x));
        Value::Table(g)
    };
    // above the body, then the left side's and the right side's in x order
    let mut gauges = vec![gauge(ABOVE_BODY_GAUGE, plan.body_x)];
    for (sign, (side, inner, middle, outer)) in [-1.0, 1.0].into_iter().zip(REFLECTION_GAUGES) {
        let between = plan.between.iter().enumerate().map(|(j, &d)| {
            let name = match layout.gauges_per_side {
                Some(_) => row_gauge_name(side, j + 1),
                None => middle.to_string(),
            };
            (name, d)
        });
        let mut named: Vec<(String, f64)> = std::iter::once((inner.to_string(), plan.inner))
            .chain(between)
            .chain(std::iter::once((outer.to_string(), plan.outer)))
            .collect();
        if sign < 0.0 {
            named.reverse();
        }
        gauges.extend(named.iter().map(|(n, d)| gauge(n, plan.body_x + sign * d)));
    }
    t.insert("gauges".into(), Value::Array(gauges));
    Ok(())
}

/// The base case's first body, `bodies[0]`.
fn first_body(t: &mut Table) -> Result<&mut Table, StudyError> {
    t.get_mut("bodies")
        .and_then(Value::as_array_mut)
        .and_then(|b| b.first_mut())
        .and_then(Value::as_table_mut)
        .ok_or_else(|| StudyError::invalid("bodies", "the base case must have a body"))
}

/// Set `bodies[0].submergence`; returns the body's diameter (for the period).
fn set_submergence(t: &mut Table, h: f64) -> Result<f64, StudyError> {
    let body = first_body(t)?;
    if body.contains_key("center") {
        return Err(StudyError::invalid(
            "bodies[0].center",
            "the study sets the submergence: give center_x in the base case instead",
        ));
    }
    body.insert("submergence".into(), Value::Float(h));
    let d = body
        .get("diameter")
        .and_then(|v| v.as_float().or_else(|| v.as_integer().map(|i| i as f64)));
    d.ok_or_else(|| StudyError::invalid("bodies[0].diameter", "is required"))
}
