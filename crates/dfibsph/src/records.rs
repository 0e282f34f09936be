//! The time series a run records (the force on each body, the free-surface elevation at
//! each gauge, velocity and pressure along each line probe), the CSV files that hold them,
//! and their typed readback.
//!
//! The files grow by appending: each flush writes the rows recorded since the last one
//! and syncs the file. A checkpoint stores each file's [`FileMark`] (rows and bytes at the
//! checkpoint); a resumed run cuts each file back to its mark and reads the rows back, so
//! an interrupted run never leaves a row twice or half a row in a file it continues. The
//! readers take only whole lines, so a file whose last line a kill cut short reads as the
//! rows before it.
//!
//! Every file is written and read through the same serde structs ([`ForceRow`],
//! [`ProbeRow`]; a gauge row is `[t, eta_0, eta_1, ...]`), so a renamed field is an error
//! on readback, never a silent NaN.

use crate::case::Case;
use serde::{Deserialize, Serialize};
use std::fs::OpenOptions;
use std::io::{self, Write};
use std::path::{Path, PathBuf};

/// One row of `forces.csv`: a body's kinematics and force at one sample. Coefficients are
/// C = F / (0.5 rho0 U^2 D) with rho0 = U = 1: in-line C_d from F_x, transverse C_l from F_y.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ForceRow {
    /// The body's name in the case.
    pub body: String,
    pub t: f64,
    pub x: f64,
    pub y: f64,
    pub u: f64,
    pub v: f64,
    pub ax: f64,
    pub ay: f64,
    /// The force of the immersed boundary alone (Eq. 11).
    pub fx_ib: f64,
    pub fy_ib: f64,
    /// F = F_ib + M_in a_s, the force on the body.
    pub fx: f64,
    pub fy: f64,
    pub cd: f64,
    pub cl: f64,
}

/// The header of `forces.csv` (the fields of [`ForceRow`]).
pub const FORCE_HEADER: &str = "body,t,x,y,u,v,ax,ay,fx_ib,fy_ib,fx,fy,cd,cl";
/// The header of `probes.csv` (the fields of [`ProbeRow`]).
pub const PROBE_HEADER: &str = "probe,cycle,phase,x,y,u,v,p";

/// One point of one line probe at one phase of one cycle: the interpolated velocity and
/// the pressure relative to the ambient (p - p_b); NaN where no liquid is near.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProbeRow {
    pub probe: String,
    pub cycle: usize,
    /// Degrees within the cycle.
    pub phase: f64,
    pub x: f64,
    pub y: f64,
    pub u: f64,
    pub v: f64,
    pub p: f64,
}

/// Time series gathered during a run, in the order they were sampled.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct Records {
    pub forces: Vec<ForceRow>,
    /// Sample times of the gauges.
    pub gauge_t: Vec<f64>,
    /// eta - still-water depth, per gauge, at `gauge_t` (NaN where no surface was found).
    pub gauge_eta: Vec<Vec<f64>>,
    pub probes: Vec<ProbeRow>,
}

/// Rows of each series: forces, gauges, probes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RowCounts {
    pub forces: u64,
    pub gauges: u64,
    pub probes: u64,
}

impl Records {
    /// Empty records for a case's gauges.
    pub fn for_case(case: &Case) -> Self {
        Records {
            gauge_eta: vec![Vec::new(); case.gauges.len()],
            ..Default::default()
        }
    }

    /// The whole rows of the series files in `dir` (forces, gauges, probes) of `case`.
    pub fn read(dir: &Path, case: &Case) -> Result<Self, SeriesError> {
        Ok(Records {
            forces: read_rows(&dir.join(FORCES_FILE), FORCE_HEADER)?,
            probes: read_rows(&dir.join(PROBES_FILE), PROBE_HEADER)?,
            ..read_gauges(&dir.join(GAUGES_FILE), case)?
        })
    }

    pub fn rows(&self) -> RowCounts {
        RowCounts {
            forces: self.forces.len() as u64,
            gauges: self.gauge_t.len() as u64,
            probes: self.probes.len() as u64,
        }
    }

    /// Drop every row after the first `rows`.
    pub fn truncate(&mut self, rows: RowCounts) {
        self.forces.truncate(rows.forces as usize);
        self.gauge_t.truncate(rows.gauges as usize);
        for g in &mut self.gauge_eta {
            g.truncate(rows.gauges as usize);
        }
        self.probes.truncate(rows.probes as usize);
    }
}

/// How far a series file had been written: its rows (below the header) and its length.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct FileMark {
    pub rows: u64,
    pub bytes: u64,
}

/// The marks of the three series files.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct SeriesMarks {
    pub forces: FileMark,
    pub gauges: FileMark,
    pub probes: FileMark,
}

/// The file names of the series.
pub const FORCES_FILE: &str = "forces.csv";
pub const GAUGES_FILE: &str = "gauges.csv";
pub const PROBES_FILE: &str = "probes.csv";

/// An error on a series file, naming it.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {reason}")]
pub struct SeriesError {
    pub path: String,
    pub reason: String,
    /// The file could not be read at all (as against read and found malformed).
    pub unreadable: bool,
}

fn series_err(path: &Path, reason: impl std::fmt::Display) -> SeriesError {
    SeriesError {
        path: path.display().to_string(),
        reason: reason.to_string(),
        unreadable: false,
    }
}

/// The series files of a run's output directory and how far each has been written.
#[derive(Debug)]
pub struct SeriesFiles {
    dir: PathBuf,
    marks: SeriesMarks,
}

fn gauge_header(case: &Case) -> String {
    std::iter::once("t")
        .chain(case.gauges.iter().map(|g| g.name.as_str()))
        .collect::<Vec<_>>()
        .join(",")
}

fn csv_bytes<T: Serialize>(rows: impl IntoIterator<Item = T>) -> io::Result<Vec<u8>> {
    let mut w = csv::WriterBuilder::new()
        .has_headers(false)
        .from_writer(Vec::new());
    for r in rows {
        w.serialize(r).map_err(io::Error::other)?;
    }
    w.into_inner().map_err(|e| io::Error::other(e.to_string()))
}

/// Append `bytes` to `path`, sync it, and return its new length.
fn append(path: &Path, bytes: &[u8]) -> io::Result<u64> {
    let mut f = OpenOptions::new().append(true).open(path)?;
    if !bytes.is_empty() {
        f.write_all(bytes)?;
        f.sync_data()?;
    }
    Ok(f.metadata()?.len())
}

impl SeriesFiles {
    /// Start the three files afresh in `dir`, each holding its header alone.
    pub fn create(dir: &Path, case: &Case) -> io::Result<Self> {
        let mut marks = SeriesMarks::default();
        let headers = [
            (FORCES_FILE, FORCE_HEADER.to_string(), &mut marks.forces),
            (GAUGES_FILE, gauge_header(case), &mut marks.gauges),
            (PROBES_FILE, PROBE_HEADER.to_string(), &mut marks.probes),
        ];
        for (name, header, mark) in headers {
            let line = format!("{header}\n");
            crate::output::atomic::write_bytes_atomic(&dir.join(name), line.as_bytes())?;
            *mark = FileMark {
                rows: 0,
                bytes: line.len() as u64,
            };
        }
        Ok(SeriesFiles {
            dir: dir.to_path_buf(),
            marks,
        })
    }

    /// Continue the files of `dir` from the marks of a checkpoint: cut each file back to
    /// its mark and read its rows back.
    pub fn resume(
        dir: &Path,
        case: &Case,
        marks: SeriesMarks,
    ) -> Result<(Self, Records), SeriesError> {
        for (name, mark) in [
            (FORCES_FILE, marks.forces),
            (GAUGES_FILE, marks.gauges),
            (PROBES_FILE, marks.probes),
        ] {
            cut_back(&dir.join(name), mark.bytes)?;
        }
        let rec = Records::read(dir, case)?;
        let rows = rec.rows();
        let expected = RowCounts {
            forces: marks.forces.rows,
            gauges: marks.gauges.rows,
            probes: marks.probes.rows,
        };
        if rows != expected {
            return Err(series_err(
                dir,
                format!("the series files hold {rows:?} rows where the checkpoint recorded {expected:?}"),
            ));
        }
        Ok((
            SeriesFiles {
                dir: dir.to_path_buf(),
                marks,
            },
            rec,
        ))
    }

    /// How far each file has been written.
    pub fn marks(&self) -> SeriesMarks {
        self.marks
    }

    /// Append the rows of `rec` that the files do not hold yet.
    pub fn append(&mut self, case: &Case, rec: &Records) -> io::Result<()> {
        let m = &mut self.marks;
        let from = m.forces.rows as usize;
        let bytes = csv_bytes(&rec.forces[from..])?;
        m.forces = FileMark {
            rows: rec.forces.len() as u64,
            bytes: append(&self.dir.join(FORCES_FILE), &bytes)?,
        };
        let from = m.gauges.rows as usize;
        let rows = (from..rec.gauge_t.len()).map(|k| {
            std::iter::once(rec.gauge_t[k])
                .chain(rec.gauge_eta.iter().map(|g| g[k]))
                .collect::<Vec<f64>>()
        });
        let bytes = csv_bytes(rows)?;
        m.gauges = FileMark {
            rows: rec.gauge_t.len() as u64,
            bytes: append(&self.dir.join(GAUGES_FILE), &bytes)?,
        };
        debug_assert!(case.gauges.len() == rec.gauge_eta.len());
        let from = m.probes.rows as usize;
        let bytes = csv_bytes(&rec.probes[from..])?;
        m.probes = FileMark {
            rows: rec.probes.len() as u64,
            bytes: append(&self.dir.join(PROBES_FILE), &bytes)?,
        };
        Ok(())
    }
}

/// Cut `path` back to `bytes`; refuse a file shorter than that.
fn cut_back(path: &Path, bytes: u64) -> Result<(), SeriesError> {
    let f = OpenOptions::new()
        .write(true)
        .open(path)
        .map_err(|e| series_err(path, e))?;
    let len = f.metadata().map_err(|e| series_err(path, e))?.len();
    if len < bytes {
        return Err(series_err(
            path,
            format!("holds {len} bytes, fewer than the {bytes} the checkpoint recorded"),
        ));
    }
    f.set_len(bytes).map_err(|e| series_err(path, e))?;
    f.sync_data().map_err(|e| series_err(path, e))
}

/// The whole lines of a file (up to its last newline).
fn whole_lines(path: &Path) -> Result<Vec<u8>, SeriesError> {
    let mut bytes = std::fs::read(path).map_err(|e| SeriesError {
        unreadable: true,
        ..series_err(path, e)
    })?;
    let end = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
    bytes.truncate(end);
    Ok(bytes)
}

/// The rows of a CSV file written from `T`, checking its header.
pub fn read_rows<T: for<'de> Deserialize<'de>>(
    path: &Path,
    header: &str,
) -> Result<Vec<T>, SeriesError> {
    let bytes = whole_lines(path)?;
    let mut rdr = csv::Reader::from_reader(bytes.as_slice());
    let found = rdr.headers().map_err(|e| series_err(path, e))?;
    let found = found.iter().collect::<Vec<_>>().join(",");
    if found != header {
        return Err(series_err(
            path,
            format!("header {found:?}, expected {header:?}"),
        ));
    }
    rdr.deserialize()
        .enumerate()
        .map(|(n, r)| r.map_err(|e| series_err(path, format!("row {}: {e}", n + 2))))
        .collect()
}

/// The gauge names of a `gauges.csv` (its header after `t`) and its rows
/// `[t, eta_0, eta_1, ...]`, whole lines only.
pub fn read_gauge_file(path: &Path) -> Result<(Vec<String>, Vec<Vec<f64>>), SeriesError> {
    let bytes = whole_lines(path)?;
    let mut rdr = csv::Reader::from_reader(bytes.as_slice());
    let header = rdr.headers().map_err(|e| series_err(path, e))?.clone();
    if header.get(0) != Some("t") {
        return Err(series_err(path, "the first column must be t"));
    }
    let names: Vec<String> = header.iter().skip(1).map(str::to_string).collect();
    let rows: Vec<Vec<f64>> = rdr
        .deserialize()
        .enumerate()
        .map(|(n, r)| r.map_err(|e| series_err(path, format!("row {}: {e}", n + 2))))
        .collect::<Result<_, _>>()?;
    if let Some(n) = rows.iter().position(|r| r.len() != names.len() + 1) {
        return Err(series_err(
            path,
            format!(
                "row {}: {} values, expected {}",
                n + 2,
                rows[n].len(),
                names.len() + 1
            ),
        ));
    }
    Ok((names, rows))
}

/// The rows of `gauges.csv` for the gauges of `case`.
pub fn read_gauges(path: &Path, case: &Case) -> Result<Records, SeriesError> {
    let (names, rows) = read_gauge_file(path)?;
    let header = gauge_header(case);
    let found = std::iter::once("t".to_string())
        .chain(names)
        .collect::<Vec<_>>()
        .join(",");
    if found != header {
        return Err(series_err(
            path,
            format!("header {found:?}, expected {header:?}"),
        ));
    }
    let mut rec = Records::for_case(case);
    for row in rows {
        rec.gauge_t.push(row[0]);
        for (g, y) in rec.gauge_eta.iter_mut().zip(&row[1..]) {
            g.push(*y);
        }
    }
    Ok(rec)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn case() -> Case {
        crate::case::parse(
            "[flow]\nreynolds = 100\nkeulegan_carpenter = 2\nfroude = 0.5\n[numerics]\n\
             dx = 0.1\n[tank]\nlength = 6\nheight = 3\nwater_depth = 2.5\n[[bodies]]\n\
             name = \"cyl\"\ndiameter = 1\ncenter_x = 3\nsubmergence = 0.5\n\
             [[gauges]]\nname = \"g0\"\nx = 1\n[[gauges]]\nname = \"g1\"\nx = 5\n",
            "t",
        )
        .unwrap()
    }

    fn sample(rec: &mut Records, k: usize) {
        let t = k as f64 * 0.1 + 1e-17;
        rec.forces.push(ForceRow {
            body: "cyl".into(),
            t,
            x: 3.0 + t.sin(),
            y: 1.0 / 3.0,
            u: t.cos(),
            v: 0.0,
            ax: -t.sin(),
            ay: f64::MIN_POSITIVE,
            fx_ib: 1e-300,
            fy_ib: -2.5e7,
            fx: t * 1.1,
            fy: -0.0,
            cd: t * 2.2,
            cl: f64::NAN,
        });
        rec.gauge_t.push(t);
        rec.gauge_eta[0].push(t / 7.0);
        rec.gauge_eta[1].push(if k.is_multiple_of(3) { f64::NAN } else { -t });
        rec.probes.push(ProbeRow {
            probe: "x=0.6, left".into(),
            cycle: k / 4,
            phase: 90.0 * (k % 4) as f64,
            x: 0.1,
            y: 0.2 * k as f64,
            u: f64::NAN,
            v: 1e-9,
            p: -3.25,
        });
    }

    /// NaN == NaN, for comparing records bit by bit.
    fn same(a: &Records, b: &Records) -> bool {
        format!("{a:?}") == format!("{b:?}")
    }

    /// Appending in pieces, cutting back to a mark and reading back gives the rows that
    /// were written, bit for bit (NaN, -0, subnormal and 1e-300 included).
    #[test]
    fn rows_round_trip_through_append_cut_and_readback() {
        let dir = tempfile::tempdir().unwrap();
        let c = case();
        let mut files = SeriesFiles::create(dir.path(), &c).unwrap();
        let mut rec = Records::for_case(&c);
        for k in 0..5 {
            sample(&mut rec, k);
        }
        files.append(&c, &rec).unwrap();
        let mark = files.marks();
        let at_mark = rec.clone();
        for k in 5..9 {
            sample(&mut rec, k);
            files.append(&c, &rec).unwrap();
        }
        let (_, all) = SeriesFiles::resume(dir.path(), &c, files.marks()).unwrap();
        assert!(same(&all, &rec));
        assert_eq!(all.forces[3].fy.to_bits(), (-0.0f64).to_bits());
        // a half-written line past the mark (a kill during an append) is cut away
        let mut f = OpenOptions::new()
            .append(true)
            .open(dir.path().join(FORCES_FILE))
            .unwrap();
        f.write_all(b"cyl,1.5,3.0,0.3").unwrap();
        let (mut files, back) = SeriesFiles::resume(dir.path(), &c, mark).unwrap();
        assert!(same(&back, &at_mark));
        // and the files go on from there as if never interrupted
        files.append(&c, &rec).unwrap();
        let (_, again) = SeriesFiles::resume(dir.path(), &c, files.marks()).unwrap();
        assert!(same(&again, &rec));
    }

    #[test]
    fn a_file_shorter_than_its_mark_or_with_another_header_is_refused() {
        let dir = tempfile::tempdir().unwrap();
        let c = case();
        let mut files = SeriesFiles::create(dir.path(), &c).unwrap();
        let mut rec = Records::for_case(&c);
        sample(&mut rec, 1);
        files.append(&c, &rec).unwrap();
        let mut long = files.marks();
        long.forces.bytes += 1;
        let e = SeriesFiles::resume(dir.path(), &c, long).unwrap_err();
        assert!(
            e.to_string().contains("forces.csv") && e.reason.contains("fewer"),
            "{e}"
        );
        let path = dir.path().join(FORCES_FILE);
        let text = std::fs::read_to_string(&path).unwrap();
        std::fs::write(&path, text.replacen("cd,cl", "c_d,cl", 1)).unwrap();
        let e = read_rows::<ForceRow>(&path, FORCE_HEADER).unwrap_err();
        assert!(e.reason.contains("header"), "{e}");
    }

    /// A readback of a file whose last line was cut short reads the whole lines.
    #[test]
    fn a_cut_last_line_is_not_read() {
        let dir = tempfile::tempdir().unwrap();
        let c = case();
        let mut files = SeriesFiles::create(dir.path(), &c).unwrap();
        let mut rec = Records::for_case(&c);
        sample(&mut rec, 1);
        sample(&mut rec, 2);
        files.append(&c, &rec).unwrap();
        let path = dir.path().join(PROBES_FILE);
        let len = std::fs::metadata(&path).unwrap().len();
        OpenOptions::new()
            .write(true)
            .open(&path)
            .unwrap()
            .set_len(len - 3)
            .unwrap();
        let rows: Vec<ProbeRow> = read_rows(&path, PROBE_HEADER).unwrap();
        assert_eq!(format!("{rows:?}"), format!("{:?}", &rec.probes[..1]));
    }
}
