//! The resolution of a study: the same cases at other spacings, from the study
//! directories that the study file's `[resolution]` lists, quoted at the top of the
//! report.
//!
//! The rows are read from those directories' `study.csv` when a study is run or
//! collected with its study file and kept in `OUT/resolution.json`, so that the report
//! keeps them when it is written again from the directory alone (`dfibsph plot study
//! DIR`) or after the directory has moved.

use super::report::with_error;
use super::spec::StudyError;
use super::table::{fmt_num, CaseRow};
use crate::output::atomic::write_bytes_atomic;
use crate::summary::{nan, nan_if_null};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The file in a study directory that holds the rows of its `[resolution]` studies.
pub const FILE: &str = "resolution.json";

/// One finished case of another study: its spacing, window and study quantities.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ResolutionRow {
    /// The study directory it comes from, as its last path component.
    pub study: String,
    pub case: String,
    #[serde(deserialize_with = "nan_if_null")]
    pub dx: f64,
    /// The depth of the liquid the lattice fills at that dx (NaN from a table or file
    /// written before it was recorded).
    #[serde(default = "nan", deserialize_with = "nan_if_null")]
    pub liquid_depth: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub periods: f64,
    #[serde(deserialize_with = "nan_if_null")]
    pub analysis_periods: f64,
    /// (value, standard error) of cd_rms, cl_rms, cl_mean and eta_rms.
    #[serde(deserialize_with = "pairs_nan_if_null")]
    pub quantities: [(f64, f64); 4],
}

/// serde_json writes a NaN as null; read the pairs' nulls back as NaN.
fn pairs_nan_if_null<'de, D: serde::Deserializer<'de>>(d: D) -> Result<[(f64, f64); 4], D::Error> {
    let nan = |v: Option<f64>| v.unwrap_or(f64::NAN);
    <[(Option<f64>, Option<f64>); 4]>::deserialize(d).map(|q| q.map(|(v, se)| (nan(v), nan(se))))
}

/// Names of the quantities of [`ResolutionRow::quantities`], in their order (that of
/// study.csv's `*_se` columns).
const QUANTITIES: [&str; 4] = ["cd_rms", "cl_rms", "cl_mean", "eta_rms"];

/// The quantity whose change is given as a difference, not relative: cl_mean, whose sign
/// changes with the spacing.
const CL_MEAN: usize = 2;

impl ResolutionRow {
    /// The row of a finished case of the study in directory `study`.
    pub fn of(study: &str, r: &CaseRow) -> Self {
        let values = [r.cd_rms, r.cl_rms, r.cl_mean, r.eta_rms];
        let se = r.standard_errors.columns();
        ResolutionRow {
            study: study.to_string(),
            case: r.name.clone(),
            dx: r.dx,
            liquid_depth: r.liquid_depth,
            periods: r.periods,
            analysis_periods: r.analysis_periods,
            quantities: std::array::from_fn(|q| (values[q], se[q])),
        }
    }

    /// Whether two rows come from the same case over the same window, so that their
    /// values can be compared.
    fn same_window(&self, other: &Self) -> bool {
        self.case == other.case
            && self.periods == other.periods
            && self.analysis_periods == other.analysis_periods
    }
}

/// The finished cases of each study directory in `dirs`, from its `study.csv`, and a
/// line for each directory whose table cannot be read.
pub fn gather(dirs: &[PathBuf]) -> (Vec<ResolutionRow>, Vec<String>) {
    let (mut rows, mut problems) = (Vec::new(), Vec::new());
    for dir in dirs {
        let label = dir
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| dir.display().to_string());
        let path = dir.join("study.csv");
        let read = std::fs::read_to_string(&path)
            .map_err(|e| e.to_string())
            .and_then(|text| table_rows(&label, &text));
        match read {
            Ok(r) => rows.extend(r),
            Err(e) => problems.push(format!("resolution study {}: {e}", path.display())),
        }
    }
    (rows, problems)
}

/// The rows of the finished cases in the text of a `study.csv` (as
/// [`super::table::csv_text`] writes it); a column missing from an older table reads as
/// NaN.
fn table_rows(study: &str, text: &str) -> Result<Vec<ResolutionRow>, String> {
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().ok_or("empty")?.split(',').collect();
    let column = |name: &str| head.iter().position(|h| *h == name);
    let (case, status) = match (column("case"), column("status")) {
        (Some(c), Some(s)) => (c, s),
        _ => return Err("no case or status column".into()),
    };
    let mut rows = Vec::new();
    for line in lines.filter(|l| !l.is_empty()) {
        let cells: Vec<&str> = line.split(',').collect();
        if cells.get(status) != Some(&"ok") {
            continue;
        }
        let num = |name: &str| {
            column(name)
                .and_then(|k| cells.get(k))
                .and_then(|v| v.parse::<f64>().ok())
                .unwrap_or(f64::NAN)
        };
        let pair = |q: &str| (num(q), num(&format!("{q}_se")));
        rows.push(ResolutionRow {
            study: study.to_string(),
            case: cells.get(case).ok_or("a row without its case")?.to_string(),
            dx: num("dx"),
            liquid_depth: num("liquid_depth"),
            periods: num("periods"),
            analysis_periods: num("analysis_periods"),
            quantities: QUANTITIES.map(pair),
        });
    }
    Ok(rows)
}

/// Write the rows of the study's `[resolution]` directories into `out` (atomically), or
/// remove an earlier file where the study lists none. Returns the directories that could
/// not be read.
pub fn write(out: &Path, dirs: &[PathBuf]) -> Result<Vec<String>, StudyError> {
    let path = out.join(FILE);
    if dirs.is_empty() {
        return match std::fs::remove_file(&path) {
            Err(e) if e.kind() != std::io::ErrorKind::NotFound => Err(StudyError::io(&path, e)),
            _ => Ok(Vec::new()),
        };
    }
    let (rows, problems) = gather(dirs);
    let text = serde_json::to_string_pretty(&rows).map_err(|e| StudyError::io(&path, e))?;
    write_bytes_atomic(&path, text.as_bytes()).map_err(|e| StudyError::io(&path, e))?;
    Ok(problems)
}

/// The rows kept in `out` (none without the file).
pub fn read(out: &Path) -> Result<Vec<ResolutionRow>, StudyError> {
    let path = out.join(FILE);
    match std::fs::read_to_string(&path) {
        Ok(text) => serde_json::from_str(&text).map_err(|e| StudyError::io(&path, e)),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(Vec::new()),
        Err(e) => Err(StudyError::io(&path, e)),
    }
}

/// The change from the coarser to the finer of two values: relative to the finer value
/// (as a share), except for cl_mean, whose sign changes with the spacing, where it is the
/// difference; and that difference over the two values' combined standard error.
fn change(quantity: usize, coarse: (f64, f64), fine: (f64, f64)) -> (f64, f64) {
    let d = fine.0 - coarse.0;
    let combined = coarse.1.hypot(fine.1);
    let relative = if quantity == CL_MEAN {
        d
    } else {
        d / fine.0.abs()
    };
    (relative, d.abs() / combined)
}

fn format_change(quantity: usize, (c, over_se): (f64, f64)) -> String {
    let c = if quantity == CL_MEAN {
        format!("{c:+.3}")
    } else {
        format!("{:+.1} %", 100.0 * c)
    };
    if over_se.is_finite() {
        format!("{c} ({over_se:.1} se)")
    } else {
        c
    }
}

/// How the report's section names the study's own rows.
const OWN: &str = "this study";

/// Groups of rows of one case over one window, coarsest spacing first, in the order of
/// the study's own cases, for the cases that some other study holds.
fn groups<'a>(own: &[CaseRow], all: &'a [ResolutionRow]) -> Vec<Vec<&'a ResolutionRow>> {
    let mut groups: Vec<Vec<&ResolutionRow>> = Vec::new();
    let elsewhere = |name: &String| all.iter().any(|r| &r.case == name && r.study != OWN);
    for name in own.iter().map(|r| &r.name).filter(|n| elsewhere(n)) {
        for r in all.iter().filter(|r| &r.case == name) {
            match groups.iter_mut().find(|g| g[0].same_window(r)) {
                Some(g) => g.push(r),
                None => groups.push(vec![r]),
            }
        }
    }
    for g in &mut groups {
        g.sort_by(|a, b| b.dx.total_cmp(&a.dx));
    }
    groups
}

/// The report's section: every row of the study's cases that another study holds, at
/// each spacing (its own finished rows among them), and the change between the two
/// finest spacings of each case and window. Empty where the study names no other study
/// or none holds its cases.
pub fn section(own: &[CaseRow], other: &[ResolutionRow]) -> String {
    let mut all: Vec<ResolutionRow> = own
        .iter()
        .filter(|r| r.ok())
        .map(|r| ResolutionRow::of(OWN, r))
        .collect();
    all.extend(other.iter().cloned());
    let groups = groups(own, &all);
    if groups.is_empty() {
        return String::new();
    }
    let cell = |(v, se): (f64, f64)| with_error(v, se);
    let mut s = String::from(
        "## Resolution\n\nThe study quantities of this study's cases at other spacings, from the \
         study directories of the study file's `[resolution]` (read when the report was \
         written), and this study's own finished rows of those cases. Values of one case are compared \
         only over the same window (run length and analysed periods).\n\n",
    );
    s += "| case | dx | liquid depth | periods (analysed) | cd_rms | cl_rms | cl_mean | eta_rms | study |\n";
    s += "| --- | --- | --- | --- | --- | --- | --- | --- | --- |\n";
    for r in groups.iter().flatten() {
        let q = r.quantities.map(cell);
        s += &format!(
            "| {} | {} | {} | {} ({}) | {} | {} | {} | {} | {} |\n",
            r.case,
            fmt_num(r.dx),
            fmt_num(r.liquid_depth),
            fmt_num(r.periods),
            fmt_num(r.analysis_periods),
            q[0],
            q[1],
            q[2],
            q[3],
            r.study
        );
    }
    let compared: Vec<_> = groups.iter().filter(|g| g.len() >= 2).collect();
    if compared.is_empty() {
        return s;
    }
    s += "\nThe change between the two finest spacings of each case and window, relative to \
          the finer value (cl_mean: the difference), with the difference over the two values' \
          combined standard error in brackets (below 2 the window cannot tell the two spacings \
          apart):\n\n";
    s += "| case | periods (analysed) | dx | cd_rms | cl_rms | cl_mean | eta_rms |\n";
    s += "| --- | --- | --- | --- | --- | --- | --- |\n";
    for g in compared {
        let (coarse, fine) = (g[g.len() - 2], g[g.len() - 1]);
        let changes: Vec<String> = (0..QUANTITIES.len())
            .map(|q| format_change(q, change(q, coarse.quantities[q], fine.quantities[q])))
            .collect();
        s += &format!(
            "| {} | {} ({}) | {} to {} | {} |\n",
            fine.case,
            fmt_num(fine.periods),
            fmt_num(fine.analysis_periods),
            fmt_num(coarse.dx),
            fmt_num(fine.dx),
            changes.join(" | ")
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::super::table::csv_text;
    use super::*;

    fn own(name: &str, dx: f64, periods: f64, cd: (f64, f64)) -> CaseRow {
        let mut r = super::super::table::read_row(Path::new("/nonexistent"), name, 10.0, 0.5);
        r.status = "ok".into();
        (r.dx, r.periods, r.analysis_periods) = (dx, periods, periods / 2.0);
        r.liquid_depth = crate::setup::layers_below(7.0, dx);
        (r.cd_rms, r.standard_errors.cd_rms) = cd;
        (r.cl_rms, r.standard_errors.cl_rms) = (0.5, 0.01);
        (r.cl_mean, r.standard_errors.cl_mean) = (0.1, 0.02);
        (r.eta_rms, r.standard_errors.eta_rms) = (0.06, 0.001);
        r
    }

    /// The change between the two finest spacings: relative for the rms values, the
    /// difference for cl_mean, each over the combined standard error.
    #[test]
    fn change_between_the_two_finest_spacings() {
        let (c, over) = change(0, (2.5, 0.03), (2.4, 0.04));
        assert!((c - (-0.1 / 2.4)).abs() < 1e-15, "{c}");
        assert!((over - 0.1 / 0.05).abs() < 1e-12, "{over}");
        let (c, over) = change(2, (-0.147, 0.020), (0.067, 0.012));
        assert!((c - 0.214).abs() < 1e-12, "{c}");
        assert!((over - 0.214 / (0.02f64.hypot(0.012))).abs() < 1e-12);
        assert_eq!(format_change(0, (-0.014, 1.44)), "-1.4 % (1.4 se)");
        assert_eq!(format_change(2, (0.214, 9.17)), "+0.214 (9.2 se)");
    }

    /// Rows of one case over another window are listed but never compared with the
    /// study's own, and the two finest of one window are the ones compared.
    #[test]
    fn only_rows_of_the_same_window_are_compared() {
        let mine = vec![
            own("kc10-h0.5", 0.167, 10.0, (2.40, 0.02)),
            own("kc3-h1", 0.167, 10.0, (3.5, 0.02)),
        ];
        let other = |study: &str, dx: f64, periods: f64, cd: f64| {
            let mut r = ResolutionRow::of(study, &own("kc10-h0.5", dx, periods, (cd, 0.01)));
            r.study = study.into();
            r
        };
        let rows = vec![
            other("convergence-dx0.2", 0.2, 6.0, 2.433),
            other("convergence-dx0.14", 0.14, 6.0, 2.399),
            other("convergence-dx0.167", 0.167, 6.0, 2.5),
            other("grid-dx0.2", 0.2, 10.0, 2.419),
        ];
        let s = section(&mine, &rows);
        // the 6-period window: 0.167 to 0.14 D; the 10-period one: 0.2 to 0.167 D
        assert!(
            s.contains("| kc10-h0.5 | 6 (3) | 0.167 to 0.14 | -4.2 % (7.1 se) |"),
            "{s}"
        );
        assert!(
            s.contains("| kc10-h0.5 | 10 (5) | 0.2 to 0.167 | -0.8 % (0.8 se) |"),
            "{s}"
        );
        assert!(s.contains("| this study |"), "{s}");
        assert_eq!(s.matches("| kc10-h0.5 | 0.2 |").count(), 2, "{s}");
        // a case of this study that no other study holds is left out
        assert!(!s.contains("kc3-h1"), "{s}");
        // a row whose own study holds none of these cases is not listed
        let unrelated = vec![ResolutionRow {
            case: "kc7-h2".into(),
            ..other("kc3", 0.1, 10.0, 3.0)
        }];
        assert_eq!(section(&mine, &unrelated), "");
    }

    /// A row read back from study.csv is the row it was written from, to the table's
    /// six decimals; cases that did not finish are left out.
    #[test]
    fn rows_read_back_from_study_csv() {
        let mut failed = own("kc3-h1", 0.1, 10.0, (3.0, 0.1));
        failed.status = "failed: unstable, at t = 3".into();
        let ok = own("kc3-h0.5", 0.1, 10.0, (3.749123, 0.013));
        let rows = table_rows("convergence", &csv_text(&[ok.clone(), failed])).unwrap();
        assert_eq!(rows, vec![ResolutionRow::of("convergence", &ok)]);
        // an older table without the standard errors
        let old = "case,dx,periods,analysis_periods,status,cd_rms\nkc3-h0.5,0.2,10,4,ok,3.8\n";
        let r = &table_rows("old", old).unwrap()[0];
        assert_eq!((r.dx, r.quantities[0].0), (0.2, 3.8));
        assert!(r.quantities[0].1.is_nan() && r.quantities[1].0.is_nan());
        assert!(table_rows("bad", "a,b\n1,2\n").is_err());
        // the NaNs of a row survive the round trip through resolution.json
        let json = serde_json::to_string(&vec![r.clone()]).unwrap();
        let back: Vec<ResolutionRow> = serde_json::from_str(&json).unwrap();
        assert_eq!((back[0].dx, back[0].quantities[0].0), (0.2, 3.8));
        assert!(back[0].quantities[0].1.is_nan() && back[0].quantities[3].0.is_nan());
        // the liquid depth: from the table, and NaN from a file written without it
        assert_eq!(rows[0].liquid_depth, 7.0);
        let fine = own("kc10-h0.5", 0.12, 6.0, (2.49, 0.01));
        let back = table_rows("c", &csv_text(&[fine])).unwrap();
        assert!(
            (back[0].liquid_depth - 6.96).abs() < 1e-9,
            "{}",
            back[0].liquid_depth
        );
        assert!(r.liquid_depth.is_nan());
        let without = json.replace("\"liquid_depth\":null,", "");
        assert!(!without.contains("liquid_depth"), "{without}");
        let back: Vec<ResolutionRow> = serde_json::from_str(&without).unwrap();
        assert!(back[0].liquid_depth.is_nan());
    }

    /// The rows of the listed directories are kept in the study directory, and a study
    /// that lists none removes the file; an unreadable directory is named, not fatal.
    #[test]
    fn rows_are_kept_in_the_study_directory() {
        let out = std::env::temp_dir().join(format!("dfibsph-resolution-{}", std::process::id()));
        std::fs::create_dir_all(&out).unwrap();
        let missing = out.join("no-such-study");
        let problems = write(&out, std::slice::from_ref(&missing)).unwrap();
        assert_eq!(problems.len(), 1);
        assert!(problems[0].contains("no-such-study"), "{problems:?}");
        assert_eq!(read(&out).unwrap(), Vec::new());
        assert!(out.join(FILE).exists());
        write(&out, &[]).unwrap();
        assert!(!out.join(FILE).exists());
        std::fs::remove_dir_all(&out).unwrap();
    }
}
