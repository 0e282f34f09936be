//! The paper's eleven findings (Sec. 3.2; `cases/validation/REFERENCES.md`), each checked
//! against the study's rows where the numbers allow it.

use super::table::{fmt_num, CaseRow};

/// How far (in f/f0) a spectral peak may lie from the harmonic it is counted as.
pub const PEAK_TOLERANCE: f64 = 0.25;
/// |C_l mean| "about constant": (max - min) / mean at most this.
pub const CONSTANT_SPREAD: f64 = 0.25;
/// "Almost linear": R^2 of the least-squares line at least this.
pub const LINEAR_R2: f64 = 0.9;
/// A spectral peak is resolved only over an analysis window of at least this many
/// periods (bins f0/4 apart or closer, so f0 and 2 f0 are four bins apart).
pub const MIN_SPECTRAL_PERIODS: f64 = 4.0;
/// Vortex shedding is resolved only where the Stokes layer of the body's oscillation,
/// sqrt(2 nu / omega), where its vorticity forms and separates, spans at least this
/// many particle spacings. At KC = 3 the resolution study still sees the lift move at
/// 1.5 spacings (dx = 0.0667 D: C_l mean +0.049 from 0.1 D); the paper's dx = 0.04 D
/// gives 2.4.
pub const MIN_STOKES_LAYER_SPACINGS: f64 = 2.0;

/// The verdict on one finding.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Verdict {
    Holds,
    Partly,
    DoesNotHold,
    /// The runs cannot decide it: a spectral finding with an analysis window shorter
    /// than [`MIN_SPECTRAL_PERIODS`], a trend with a point of its line not finished, or
    /// a trend that no pair breaks by more than the period-to-period scatter while some
    /// pair lies within it ([`SCATTER_SIGMAS`]), a count of checks whose verdict the
    /// checks within the scatter could tip, or vortex shedding where the Stokes layer
    /// spans fewer than [`MIN_STOKES_LAYER_SPACINGS`] particle spacings.
    NotResolved,
    /// No finished case bears on it.
    NoData,
    /// Must be judged from the figures.
    FromFigures,
}

impl Verdict {
    pub fn text(self) -> &'static str {
        match self {
            Verdict::Holds => "holds",
            Verdict::Partly => "partly",
            Verdict::DoesNotHold => "does not hold",
            Verdict::NotResolved => "not resolved",
            Verdict::NoData => "no data",
            Verdict::FromFigures => "judge from the figures",
        }
    }

    /// From a count of checks passed out of a total.
    fn of(passed: usize, total: usize) -> Self {
        match (passed, total) {
            (_, 0) => Verdict::NoData,
            (p, t) if p == t => Verdict::Holds,
            (0, _) => Verdict::DoesNotHold,
            _ => Verdict::Partly,
        }
    }
}

/// One finding: the paper's statement, the verdict and the numbers behind it.
#[derive(Debug, Clone)]
pub struct Finding {
    pub number: usize,
    pub paper: &'static str,
    pub verdict: Verdict,
    pub evidence: String,
}

/// The paper's statements, items 1-11.
pub const STATEMENTS: [&str; 11] = [
    "In-line force spectrum peaks at f0 in every case.",
    "KC = 3: transverse force and surface elevation peak at f0 for H/D = 1 to 2.",
    "KC = 3, H/D = 0.5: they peak at 2 f0.",
    "KC = 7 and 10: transverse force and elevation fundamental at 2 f0 for every H/D.",
    "At each KC, C_l rms grows as H/D falls (most at KC = 3 between H/D = 1 and 2).",
    "At each H/D, C_l rms grows as KC falls.",
    "C_l mean is negative in every case.",
    "|C_l mean| falls as H/D grows up to H/D = 1, and is about constant beyond.",
    "Elevation rms (gauge above the mean cylinder position) falls almost linearly with H/D.",
    "Elevation rms is generally lower at KC = 7 than at KC = 3 or 10.",
    "No vortex shedding at KC = 3 for H/D >= 1; a transverse vortex street at H/D = 0.5 and 0.75.",
];

/// The check of one finding on the finished rows: verdict and evidence.
type Check = fn(&[&CaseRow]) -> (Verdict, String);

/// What a finding needs of the runs to be decided.
#[derive(Clone, Copy)]
enum Needs {
    /// Spectral peaks of the finished cases this selects: an analysis window of at
    /// least [`MIN_SPECTRAL_PERIODS`].
    Spectral(fn(&CaseRow) -> bool),
    /// Trends along lines of constant key: every case of each line finished.
    Lines(fn(&CaseRow) -> f64, &'static str),
    /// The vortices of the finished cases this selects: a Stokes layer of at least
    /// [`MIN_STOKES_LAYER_SPACINGS`] particle spacings.
    StokesLayer(fn(&CaseRow) -> bool),
    Nothing,
}

/// What each finding needs, items 1-11.
fn needs() -> [Needs; 11] {
    use Needs::*;
    [
        Spectral(|_| true),
        Spectral(|r| r.keulegan_carpenter == 3.0 && (1.0..=2.0).contains(&r.submergence)),
        Spectral(|r| r.keulegan_carpenter == 3.0 && r.submergence == 0.5),
        Spectral(|r| [7.0, 10.0].contains(&r.keulegan_carpenter)),
        Lines(kc, "KC"),
        Lines(hd, "H/D"),
        Nothing,
        Lines(kc, "KC"),
        Lines(kc, "KC"),
        Lines(hd, "H/D"),
        StokesLayer(|r| r.keulegan_carpenter == 3.0),
    ]
}

/// The Stokes layer of the body's oscillation, sqrt(2 nu / omega), over the particle
/// spacing (NaN where the row does not know them).
pub fn stokes_layer_spacings(r: &CaseRow) -> f64 {
    let omega = 2.0 * std::f64::consts::PI / r.period;
    (2.0 * r.nu / omega).sqrt() / r.dx
}

/// Why the runs cannot decide a finding (None if they can): every row of the study
/// (finished or not) is in `rows`.
fn unresolved(rows: &[CaseRow], needs: Needs) -> Option<String> {
    match needs {
        Needs::Nothing => None,
        Needs::Spectral(select) => {
            let short: Vec<String> = rows
                .iter()
                .filter(|r| r.ok() && select(r))
                .filter(|r| {
                    r.analysis_periods.is_nan() || r.analysis_periods < MIN_SPECTRAL_PERIODS
                })
                .map(|r| format!("{} ({} periods)", r.name, fmt_num(r.analysis_periods)))
                .collect();
            (!short.is_empty()).then(|| {
                format!(
                    "a spectral peak needs an analysis window of at least \
                     {MIN_SPECTRAL_PERIODS} periods: {}",
                    short.join(", ")
                )
            })
        }
        Needs::Lines(key, name) => {
            let open: Vec<String> = rows
                .iter()
                .filter(|r| !r.ok())
                .map(|r| format!("{name} = {}: {} {}", key(r), r.name, r.status))
                .collect();
            (!open.is_empty()).then(|| {
                format!(
                    "a trend needs every case of its line finished: {}",
                    open.join("; ")
                )
            })
        }
        Needs::StokesLayer(select) => {
            let coarse: Vec<String> = rows
                .iter()
                .filter(|r| r.ok() && select(r))
                .filter_map(|r| {
                    let n = stokes_layer_spacings(r);
                    (n.is_nan() || n < MIN_STOKES_LAYER_SPACINGS).then(|| {
                        let thickness = n * r.dx / r.diameter;
                        format!(
                            "{} (sqrt(2 nu / omega) = {thickness:.3} D, {n:.2} dx)",
                            r.name
                        )
                    })
                })
                .collect();
            (!coarse.is_empty()).then(|| {
                format!(
                    "vortex shedding needs the Stokes layer, where the vorticity forms and \
                     separates, to span at least {MIN_STOKES_LAYER_SPACINGS} particle \
                     spacings: {}",
                    coarse.join(", ")
                )
            })
        }
    }
}

/// Evaluate all eleven findings on the rows (finished or not). A finding the runs
/// cannot decide ([`Verdict::NotResolved`]) keeps the evidence of the finished cases,
/// with the reason.
pub fn evaluate(rows: &[CaseRow]) -> Vec<Finding> {
    let ok: Vec<&CaseRow> = rows.iter().filter(|r| r.ok()).collect();
    let checks: [Check; 11] = [f1, f2, f3, f4, f5, f6, f7, f8, f9, f10, f11];
    checks
        .iter()
        .zip(needs())
        .enumerate()
        .map(|(k, (f, need))| {
            let (mut verdict, mut evidence) = f(&ok);
            if let Some(why) = unresolved(rows, need) {
                if !ok.is_empty() {
                    verdict = Verdict::NotResolved;
                    evidence = format!("not resolved: {why}. Finished cases: {evidence}");
                }
            }
            Finding {
                number: k + 1,
                paper: STATEMENTS[k],
                verdict,
                evidence,
            }
        })
        .collect()
}

fn near(v: f64, target: f64) -> bool {
    (v - target).abs() <= PEAK_TOLERANCE
}

/// Rows with KC = `kc` (any if None) and H/D passing `h`.
fn select<'a>(rows: &[&'a CaseRow], kc: &[f64], h: impl Fn(f64) -> bool) -> Vec<&'a CaseRow> {
    rows.iter()
        .copied()
        .filter(|r| kc.is_empty() || kc.contains(&r.keulegan_carpenter))
        .filter(|r| h(r.submergence))
        .collect()
}

/// Peaks of cl and elevation (or cd alone) at `target` x f0 in each row.
fn peaks_at(rows: &[&CaseRow], target: f64, with_cd_only: bool) -> (Verdict, String) {
    let mut passed = 0;
    let mut parts = Vec::new();
    for r in rows {
        let good = if with_cd_only {
            near(r.cd_peak, target)
        } else {
            near(r.cl_peak, target) && near(r.eta_peak, target)
        };
        passed += usize::from(good);
        let vals = if with_cd_only {
            format!("cd {}", fmt_num(r.cd_peak))
        } else {
            format!("cl {}, eta {}", fmt_num(r.cl_peak), fmt_num(r.eta_peak))
        };
        if !good || !with_cd_only {
            parts.push(format!("{}: {vals}", r.name));
        }
    }
    let head = format!(
        "{passed} of {} cases peak within {PEAK_TOLERANCE} of {target} f0",
        rows.len()
    );
    let tail = if parts.is_empty() {
        String::new()
    } else if with_cd_only {
        format!("; not: {}", parts.join("; "))
    } else {
        format!(" (peak f/f0: {})", parts.join("; "))
    };
    (Verdict::of(passed, rows.len()), head + &tail)
}

fn f1(rows: &[&CaseRow]) -> (Verdict, String) {
    peaks_at(rows, 1.0, true)
}

fn f2(rows: &[&CaseRow]) -> (Verdict, String) {
    peaks_at(
        &select(rows, &[3.0], |h| (1.0..=2.0).contains(&h)),
        1.0,
        false,
    )
}

fn f3(rows: &[&CaseRow]) -> (Verdict, String) {
    peaks_at(&select(rows, &[3.0], |h| h == 0.5), 2.0, false)
}

fn f4(rows: &[&CaseRow]) -> (Verdict, String) {
    peaks_at(&select(rows, &[7.0, 10.0], |_| true), 2.0, false)
}

/// Distinct sorted values of `key` over `rows`.
pub(super) fn distinct(rows: &[&CaseRow], key: fn(&CaseRow) -> f64) -> Vec<f64> {
    let mut v: Vec<f64> = rows.iter().map(|r| key(r)).collect();
    v.sort_by(f64::total_cmp);
    v.dedup();
    v
}

/// A value of a row with its standard error from the period-to-period scatter (NaN
/// where not known).
type Measured = fn(&CaseRow) -> (f64, f64);

/// A pair's values differ by no more than this many combined standard errors: the
/// analysis window cannot tell them apart.
pub const SCATTER_SIGMAS: f64 = 2.0;

/// The neighbouring pairs of the lines of a trend.
#[derive(Debug, Default)]
struct Trend {
    /// Pairs told apart from their scatter, and how many of them follow the trend.
    passed: usize,
    total: usize,
    /// Those that break it.
    breaks: Vec<String>,
    /// Pairs whose difference lies within [`SCATTER_SIGMAS`] combined standard errors,
    /// whichever way it goes.
    within_scatter: Vec<String>,
}

impl Trend {
    /// The verdict on the pairs told apart from their scatter, with `passed` of `total`
    /// further checks; "not resolved" when no such pair breaks the trend but some pair
    /// lies within the scatter.
    fn verdict(&self, passed: usize, total: usize) -> Verdict {
        if self.breaks.is_empty() && !self.within_scatter.is_empty() {
            Verdict::NotResolved
        } else {
            Verdict::of(self.passed + passed, self.total + total)
        }
    }

    fn summary(&self, what: &str) -> String {
        let mut s = format!(
            "{what} in {} of {} neighbouring pairs",
            self.passed, self.total
        );
        if !self.breaks.is_empty() {
            s += &format!("; not: {}", self.breaks.join("; "));
        }
        if !self.within_scatter.is_empty() {
            s += &format!(
                "; within {SCATTER_SIGMAS} standard errors of their scatter (not resolved): {}",
                self.within_scatter.join("; ")
            );
        }
        s
    }
}

/// Along each line of constant `group`, with `along` increasing, count neighbouring
/// pairs where `value` falls; pairs within the scatter are set apart, the breaks listed.
fn falls_along(
    rows: &[&CaseRow],
    group: fn(&CaseRow) -> f64,
    along: fn(&CaseRow) -> f64,
    value: Measured,
    names: (&str, &str),
) -> Trend {
    let mut trend = Trend::default();
    for g in distinct(rows, group) {
        let mut line: Vec<&&CaseRow> = rows.iter().filter(|r| group(r) == g).collect();
        line.sort_by(|a, b| along(a).total_cmp(&along(b)));
        for w in line.windows(2) {
            let ((a, se_a), (b, se_b)) = (value(w[0]), value(w[1]));
            let pair = format!(
                "{} = {g}: {} {} -> {}: {} -> {}",
                names.0,
                names.1,
                along(w[0]),
                along(w[1]),
                fmt_num(a),
                fmt_num(b)
            );
            // NaN errors (not known) compare false: the pair counts as told apart
            if within_scatter(a, se_a, b, se_b) {
                trend.within_scatter.push(pair);
                continue;
            }
            trend.total += 1;
            if b < a {
                trend.passed += 1;
            } else {
                trend.breaks.push(pair);
            }
        }
    }
    trend
}

/// C_l rms and |C_l mean| with their standard errors.
fn cl_rms(r: &CaseRow) -> (f64, f64) {
    (r.cl_rms, r.standard_errors.cl_rms)
}
fn cl_mean_abs(r: &CaseRow) -> (f64, f64) {
    (r.cl_mean.abs(), r.standard_errors.cl_mean)
}

fn kc(r: &CaseRow) -> f64 {
    r.keulegan_carpenter
}
fn hd(r: &CaseRow) -> f64 {
    r.submergence
}

fn f5(rows: &[&CaseRow]) -> (Verdict, String) {
    let trend = falls_along(rows, kc, hd, cl_rms, ("KC", "H/D"));
    let mut s = trend.summary("C_l rms falls as H/D grows");
    // the drop from H/D = 1 to 2 at each KC
    let drops: Vec<String> = distinct(rows, kc)
        .into_iter()
        .filter_map(|k| {
            let at = |h: f64| {
                rows.iter()
                    .find(|r| r.keulegan_carpenter == k && r.submergence == h)
                    .map(|r| r.cl_rms)
            };
            Some(format!("KC = {k}: {}", fmt_num(at(1.0)? - at(2.0)?)))
        })
        .collect();
    if !drops.is_empty() {
        s += &format!(". Drop of C_l rms from H/D = 1 to 2: {}", drops.join(", "));
    }
    (trend.verdict(0, 0), s)
}

fn f6(rows: &[&CaseRow]) -> (Verdict, String) {
    let trend = falls_along(rows, hd, kc, cl_rms, ("H/D", "KC"));
    (
        trend.verdict(0, 0),
        trend.summary("C_l rms falls as KC grows"),
    )
}

fn f7(rows: &[&CaseRow]) -> (Verdict, String) {
    let not: Vec<String> = rows
        .iter()
        .filter(|r| r.cl_mean.is_nan() || r.cl_mean >= 0.0)
        .map(|r| format!("{}: {}", r.name, fmt_num(r.cl_mean)))
        .collect();
    let p = rows.len() - not.len();
    let mut s = format!("C_l mean < 0 in {p} of {} cases", rows.len());
    if !not.is_empty() {
        s += &format!("; not: {}", not.join("; "));
    }
    (Verdict::of(p, rows.len()), s)
}

fn f8(rows: &[&CaseRow]) -> (Verdict, String) {
    let low = select(rows, &[], |h| h <= 1.0);
    let trend = falls_along(&low, kc, hd, cl_mean_abs, ("KC", "H/D"));
    let mut s = trend.summary("up to H/D = 1, |C_l mean| falls");
    let (mut flat, mut groups) = (0, 0);
    let mut spreads = Vec::new();
    for k in distinct(rows, kc) {
        let v: Vec<f64> = select(rows, &[k], |h| h >= 1.0)
            .iter()
            .map(|r| r.cl_mean.abs())
            .collect();
        if v.len() < 2 {
            continue;
        }
        let (lo, hi) = v
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
        let mean = v.iter().sum::<f64>() / v.len() as f64;
        let spread = (hi - lo) / mean;
        groups += 1;
        flat += usize::from(spread <= CONSTANT_SPREAD);
        spreads.push(format!("KC = {k}: {}", fmt_num(spread)));
    }
    if groups > 0 {
        s += &format!(
            ". For H/D >= 1, (max - min)/mean of |C_l mean| (about constant if <= {CONSTANT_SPREAD}): {}",
            spreads.join(", ")
        );
    }
    (trend.verdict(flat, groups), s)
}

/// The mean of x and S_xx, the sum of (x_i - mean x)^2.
fn mean_and_sxx(x: &[f64]) -> (f64, f64) {
    let mx = x.iter().sum::<f64>() / x.len() as f64;
    (mx, x.iter().map(|a| (a - mx) * (a - mx)).sum())
}

/// Least-squares line y = a + b x: (slope b, R^2).
pub fn linear_fit(x: &[f64], y: &[f64]) -> (f64, f64) {
    let (mx, sxx) = mean_and_sxx(x);
    let my = y.iter().sum::<f64>() / y.len() as f64;
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| (a - mx) * (b - my)).sum();
    let syy: f64 = y.iter().map(|b| (b - my) * (b - my)).sum();
    let slope = sxy / sxx;
    let r2 = if syy > 0.0 {
        sxy * sxy / (sxx * syy)
    } else {
        1.0
    };
    (slope, r2)
}

/// The standard error of the least-squares slope of y on x, from the standard errors
/// of the y values (independent): sqrt(sum ((x_i - mean x) / S_xx)^2 se_i^2).
pub fn slope_standard_error(x: &[f64], se: &[f64]) -> f64 {
    let (mx, sxx) = mean_and_sxx(x);
    x.iter()
        .zip(se)
        .map(|(a, e)| ((a - mx) / sxx * e).powi(2))
        .sum::<f64>()
        .sqrt()
}

/// Whether a and b, with standard errors se_a and se_b, differ by no more than
/// [`SCATTER_SIGMAS`] combined standard errors (false where an error is not known).
fn within_scatter(a: f64, se_a: f64, b: f64, se_b: f64) -> bool {
    (b - a).abs() <= SCATTER_SIGMAS * se_a.hypot(se_b)
}

/// How the checks of a finding came out: passed, failed, and undecided (within the
/// period-to-period scatter).
#[derive(Debug, Default)]
struct Tally {
    passed: usize,
    failed: usize,
    undecided: usize,
}

impl Tally {
    fn total(&self) -> usize {
        self.passed + self.failed + self.undecided
    }

    /// The verdict `rule` gives from (passed, total), where it is the same whichever way
    /// the undecided checks go; else "not resolved".
    fn verdict(&self, rule: fn(usize, usize) -> Verdict) -> Verdict {
        let total = self.total();
        let best = rule(self.passed + self.undecided, total);
        if best == rule(self.passed, total) {
            best
        } else {
            Verdict::NotResolved
        }
    }
}

fn f9(rows: &[&CaseRow]) -> (Verdict, String) {
    let mut tally = Tally::default();
    let mut parts = Vec::new();
    for k in distinct(rows, kc) {
        let line: Vec<&CaseRow> = select(rows, &[k], |_| true)
            .into_iter()
            .filter(|r| r.eta_rms.is_finite())
            .collect();
        if line.len() < 3 {
            continue;
        }
        let x: Vec<f64> = line.iter().map(|r| r.submergence).collect();
        let y: Vec<f64> = line.iter().map(|r| r.eta_rms).collect();
        let se: Vec<f64> = line.iter().map(|r| r.standard_errors.eta_rms).collect();
        let (slope, r2) = linear_fit(&x, &y);
        let slope_se = slope_standard_error(&x, &se);
        let mut part = format!(
            "KC = {k}: slope {} ± {}, R² {}",
            fmt_num(slope),
            fmt_num(slope_se),
            fmt_num(r2)
        );
        if within_scatter(slope, slope_se, 0.0, 0.0) {
            tally.undecided += 1;
            part += &format!(" (slope within {SCATTER_SIGMAS} standard errors of 0: not resolved)");
        } else if slope < 0.0 && r2 >= LINEAR_R2 {
            tally.passed += 1;
        } else {
            tally.failed += 1;
        }
        parts.push(part);
    }
    let s = format!(
        "falling and linear (slope < 0, R² >= {LINEAR_R2}) at {} of {} KC values: {}",
        tally.passed,
        tally.total(),
        parts.join("; ")
    );
    (tally.verdict(Verdict::of), s)
}

/// "Generally": at least 3/4 of the checks.
fn generally(passed: usize, total: usize) -> Verdict {
    match (passed, total) {
        (_, 0) => Verdict::NoData,
        (p, t) if 4 * p >= 3 * t => Verdict::Holds,
        (0, _) => Verdict::DoesNotHold,
        _ => Verdict::Partly,
    }
}

fn f10(rows: &[&CaseRow]) -> (Verdict, String) {
    let mut tally = Tally::default();
    let mut parts = Vec::new();
    for h in distinct(rows, hd) {
        let at = |k: f64| {
            rows.iter()
                .find(|r| r.keulegan_carpenter == k && r.submergence == h)
                .map(|r| (r.eta_rms, r.standard_errors.eta_rms))
        };
        let (Some(a), Some(b), Some(c)) = (at(3.0), at(7.0), at(10.0)) else {
            continue;
        };
        // KC = 7 against KC = 3 and against KC = 10: lower, higher, or within the scatter
        let lower = [a, c].map(|o| (!within_scatter(b.0, b.1, o.0, o.1)).then_some(b.0 < o.0));
        let mut part = format!(
            "H/D = {h}: {} / {} / {}",
            fmt_num(a.0),
            fmt_num(b.0),
            fmt_num(c.0)
        );
        if lower.contains(&Some(false)) {
            tally.failed += 1;
        } else if lower.contains(&None) {
            tally.undecided += 1;
            part += &format!(" (within {SCATTER_SIGMAS} standard errors: not resolved)");
        } else {
            tally.passed += 1;
        }
        parts.push(part);
    }
    let s = format!(
        "lowest at KC = 7 at {} of {} H/D values (\"generally\": at least 3/4); eta rms at KC = 3 / 7 / 10: {}",
        tally.passed,
        tally.total(),
        parts.join("; ")
    );
    (tally.verdict(generally), s)
}

fn f11(rows: &[&CaseRow]) -> (Verdict, String) {
    let kc3 = select(rows, &[3.0], |_| true);
    if kc3.is_empty() {
        return (Verdict::NoData, "no KC = 3 case finished".into());
    }
    let parts: Vec<String> = kc3
        .iter()
        .map(|r| {
            format!(
                "H/D = {}: C_l peak {} f0, C_l rms {}",
                r.submergence,
                fmt_num(r.cl_peak),
                fmt_num(r.cl_rms)
            )
        })
        .collect();
    let s = format!(
        "the vorticity at four phases is in figures/cases/NAME-vorticity.png; spectral \
         evidence at KC = 3 (the paper pairs no shedding, H/D >= 1, with a \
         transverse-force peak at f0, item 2, and the vortex street at H/D = 0.5 with \
         2 f0, item 3): {}",
        parts.join("; ")
    );
    (Verdict::FromFigures, s)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::Path;

    /// A finished row with `periods` analysed and the given C_l peak, C_l rms.
    fn row(kc: f64, h: f64, periods: f64, cl_peak: f64, cl_rms: f64) -> CaseRow {
        let name = crate::study::spec::case_name(kc, h);
        let mut r = crate::study::table::read_row(Path::new("/nonexistent"), &name, kc, h);
        r.status = "ok".into();
        r.analysis_periods = periods;
        r.cd_peak = 1.0;
        r.cl_peak = cl_peak;
        r.eta_peak = cl_peak;
        r.cl_rms = cl_rms;
        r
    }

    fn verdict(rows: &[CaseRow], item: usize) -> (Verdict, String) {
        let f = &evaluate(rows)[item - 1];
        assert_eq!(f.number, item);
        (f.verdict, f.evidence.clone())
    }

    /// KC = 3, H/D = 0.5 peaking at f0 instead of 2 f0 (item 3): "does not hold" over a
    /// window of 4 periods, "not resolved" over 1.5 (bins 0.67 f0 apart).
    #[test]
    fn a_spectral_finding_over_a_short_window_is_not_resolved() {
        let long = [row(3.0, 0.5, 4.0, 1.0, 1.0)];
        assert_eq!(verdict(&long, 3).0, Verdict::DoesNotHold);
        let short = [row(3.0, 0.5, 1.5, 1.0, 1.0)];
        let (v, e) = verdict(&short, 3);
        assert_eq!(v, Verdict::NotResolved, "{e}");
        assert_eq!(v.text(), "not resolved");
        assert!(e.contains("kc3-h0.5 (1.5 periods)"), "{e}");
        // a short window elsewhere does not touch a finding it has no part in
        let other = [row(3.0, 0.5, 4.0, 2.0, 1.0), row(10.0, 0.5, 1.5, 2.0, 1.0)];
        assert_eq!(verdict(&other, 3).0, Verdict::Holds);
        assert_eq!(verdict(&other, 4).0, Verdict::NotResolved);
        // the in-line force of item 1 at f0 in every case, one window short
        assert_eq!(verdict(&other, 1).0, Verdict::NotResolved);
    }

    /// Vortex shedding at KC = 3 (item 11), period 3, nu = 0.01: the Stokes layer is
    /// sqrt(2 nu / omega) = sqrt(0.03 / pi) = 0.0977 D. At dx = 0.167 D that is 0.585 dx:
    /// "not resolved"; at dx = 0.04 D it is 2.44 dx: judged from the figures. A KC = 10
    /// case at a coarse spacing does not touch it.
    #[test]
    fn vortex_shedding_with_an_unresolved_stokes_layer_is_not_resolved() {
        let case = |kc: f64, dx: f64| {
            let mut r = row(kc, 0.5, 5.0, 2.0, 1.0);
            (r.dx, r.period, r.nu, r.diameter) = (dx, 3.0, 0.01, 1.0);
            r
        };
        let delta = (0.03 / std::f64::consts::PI).sqrt();
        let r = case(3.0, 0.167);
        assert!((stokes_layer_spacings(&r) - delta / 0.167).abs() < 1e-12);
        let (v, e) = verdict(&[r], 11);
        assert_eq!(v, Verdict::NotResolved, "{e}");
        assert!(
            e.contains("kc3-h0.5 (sqrt(2 nu / omega) = 0.098 D, 0.59 dx)"),
            "{e}"
        );
        let fine = [case(3.0, 0.04), case(10.0, 0.2)];
        assert_eq!(verdict(&fine, 11).0, Verdict::FromFigures);
        // a row that does not know its spacing cannot resolve it
        let mut unknown = case(3.0, 0.04);
        unknown.nu = f64::NAN;
        assert_eq!(verdict(&[unknown], 11).0, Verdict::NotResolved);
    }

    /// C_l rms along KC = 7 rising with H/D (item 5 fails) where the middle case has not
    /// finished: "not resolved", never "does not hold"; finished, it does not hold.
    #[test]
    fn a_trend_with_a_case_not_finished_is_not_resolved() {
        let mut rows = vec![
            row(7.0, 0.5, 4.0, 2.0, 1.0),
            row(7.0, 1.0, 4.0, 2.0, 1.5),
            row(7.0, 2.0, 4.0, 2.0, 2.0),
        ];
        assert_eq!(verdict(&rows, 5).0, Verdict::DoesNotHold);
        rows[1].status = "not run".into();
        let (v, e) = verdict(&rows, 5);
        assert_eq!(v, Verdict::NotResolved, "{e}");
        assert!(e.contains("kc7-h1 not run"), "{e}");
        rows[1].status = "failed: unstable".into();
        assert_eq!(verdict(&rows, 5).0, Verdict::NotResolved);
        // the per-case check of item 7 (C_l mean < 0) is not a trend
        assert_ne!(verdict(&rows, 7).0, Verdict::NotResolved);
        // nothing finished at all: no data, not "not resolved"
        for r in &mut rows {
            r.status = "not run".into();
        }
        assert_eq!(verdict(&rows, 5).0, Verdict::NoData);
    }

    /// C_l rms along KC = 3 rising from H/D = 1 to 2 (item 5 breaks) by less than twice
    /// the two standard errors combined: "not resolved"; with errors small enough to tell
    /// the cases apart, "does not hold"; unknown errors count as told apart.
    #[test]
    fn a_trend_within_the_period_scatter_is_not_resolved() {
        let mut rows = vec![row(3.0, 1.0, 4.0, 1.0, 0.70), row(3.0, 2.0, 4.0, 1.0, 0.75)];
        assert_eq!(verdict(&rows, 5).0, Verdict::DoesNotHold);
        rows[0].standard_errors.cl_rms = 0.03;
        rows[1].standard_errors.cl_rms = 0.02;
        let (v, e) = verdict(&rows, 5);
        assert_eq!(v, Verdict::NotResolved, "{e}");
        assert!(e.contains("within 2 standard errors"), "{e}");
        assert!(e.contains("0.7 -> 0.75"), "{e}");
        // 0.05 > 2 sqrt(0.01^2 + 0.01^2) = 0.028
        rows[0].standard_errors.cl_rms = 0.01;
        rows[1].standard_errors.cl_rms = 0.01;
        assert_eq!(verdict(&rows, 5).0, Verdict::DoesNotHold);
        // a pair that falls clearly beside one within the scatter: still not resolved
        rows.push(row(3.0, 0.5, 4.0, 1.0, 1.5));
        rows[0].standard_errors.cl_rms = 0.03;
        assert_eq!(verdict(&rows, 5).0, Verdict::NotResolved);
    }

    /// Rows along KC = 3 and 7 with the given elevation rms and its standard error.
    fn eta_rows(points: &[(f64, f64, f64, f64)]) -> Vec<CaseRow> {
        points
            .iter()
            .map(|&(kc, h, eta, se)| {
                let mut r = row(kc, h, 4.0, 1.0, 1.0);
                r.eta_rms = eta;
                r.standard_errors.eta_rms = se;
                r
            })
            .collect()
    }

    /// Equal errors s on x = 0, 1, 2: the slope's error is s / sqrt 2.
    #[test]
    fn the_slope_error_of_three_equal_errors() {
        let se = slope_standard_error(&[0.0, 1.0, 2.0], &[0.3; 3]);
        assert!((se - 0.3 / 2f64.sqrt()).abs() < 1e-15, "{se}");
    }

    /// Elevation rms falling on a line at KC = 3 (item 9): holds where the slope -0.1
    /// exceeds twice its error; with errors of 0.06 (slope error 0.056) it is not
    /// resolved, also beside a KC that holds.
    #[test]
    fn a_linear_fall_within_the_scatter_is_not_resolved() {
        let line = |kc, se| {
            [
                (kc, 0.5, 0.30, se),
                (kc, 1.0, 0.25, se),
                (kc, 2.0, 0.15, se),
            ]
        };
        assert_eq!(verdict(&eta_rows(&line(3.0, 0.01)), 9).0, Verdict::Holds);
        let (v, e) = verdict(&eta_rows(&line(3.0, 0.05)), 9);
        assert_eq!(v, Verdict::Holds, "{e}");
        let (v, e) = verdict(&eta_rows(&line(3.0, 0.06)), 9);
        assert_eq!(v, Verdict::NotResolved, "{e}");
        assert!(e.contains("within 2 standard errors of 0"), "{e}");
        let both: Vec<_> = line(3.0, 0.01).into_iter().chain(line(7.0, 0.06)).collect();
        assert_eq!(verdict(&eta_rows(&both), 9).0, Verdict::NotResolved);
        // rising beyond the scatter at one KC: partly
        let rising = [
            (7.0, 0.5, 0.15, 0.01),
            (7.0, 1.0, 0.25, 0.01),
            (7.0, 2.0, 0.30, 0.01),
        ];
        let mixed: Vec<_> = line(3.0, 0.01).into_iter().chain(rising).collect();
        assert_eq!(verdict(&eta_rows(&mixed), 9).0, Verdict::Partly);
    }

    /// Elevation rms lowest at KC = 7 (item 10): holds when KC = 7 lies below both
    /// neighbours by more than the scatter, not resolved when within it, does not hold
    /// when it lies above KC = 3 beyond it.
    #[test]
    fn lowest_at_kc7_within_the_scatter_is_not_resolved() {
        let at = |se7, eta7| {
            eta_rows(&[
                (3.0, 1.0, 0.30, 0.01),
                (7.0, 1.0, eta7, se7),
                (10.0, 1.0, 0.35, 0.01),
            ])
        };
        assert_eq!(verdict(&at(0.01, 0.2), 10).0, Verdict::Holds);
        // |0.3 - 0.2| = 0.1 <= 2 hypot(0.01, 0.06) = 0.12
        let (v, e) = verdict(&at(0.06, 0.2), 10);
        assert_eq!(v, Verdict::NotResolved, "{e}");
        assert!(e.contains("not resolved"), "{e}");
        assert_eq!(verdict(&at(0.01, 0.34), 10).0, Verdict::DoesNotHold);
    }
}
