//! Checkpoints: the complete state of a run (solver and runner) in one versioned binary
//! file with a checksum, so a run can be resumed and finish bit-identical to a run that
//! was never interrupted.
//!
//! File layout (little endian):
//!
//! | bytes | content |
//! |---|---|
//! | 0..8 | magic `DFIBCKPT` |
//! | 8..12 | format version (u32) |
//! | 12..20 | payload length in bytes (u64) |
//! | 20..24 | CRC-32 (IEEE) of the payload (u32) |
//! | 24.. | payload: a postcard-encoded [`Checkpoint`] |
//!
//! A run keeps two files, `checkpoint.bin` (newest) and `checkpoint.prev.bin` (the one
//! before); a new checkpoint is written aside, synced and renamed into place, and only
//! then does the old newest become the previous one (`output::atomic::write_rotating`).

use crate::case::Case;
use crate::output::atomic::write_rotating;
use crate::records::SeriesMarks;
use crate::solver::SolverState;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Version of the file layout and payload; bumped whenever either changes.
pub const FORMAT_VERSION: u32 = 2;
/// The newest checkpoint in a run's output directory.
pub const FILE: &str = "checkpoint.bin";
/// The checkpoint before it, kept until the newest is whole.
pub const PREV_FILE: &str = "checkpoint.prev.bin";

const MAGIC: &[u8; 8] = b"DFIBCKPT";
const HEADER_LEN: usize = 24;

/// Everything a resumed run needs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// `CARGO_PKG_VERSION` of the program that wrote it.
    pub program_version: String,
    /// [`fingerprint`] of the case it belongs to.
    pub case_fingerprint: u64,
    pub case_name: String,
    pub solver: SolverState,
    pub runner: RunnerState,
}

/// The runner's part of a run's state: the sampling schedule and how far the series
/// files had been written (their rows are read back from the files on resume).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct RunnerState {
    pub next_sample: f64,
    pub next_snapshot: f64,
    pub next_checkpoint: f64,
    /// Samples taken so far by each line probe.
    pub probe_cycle: Vec<usize>,
    pub particle_steps: f64,
    /// Wall seconds spent before this checkpoint (over every leg of the run).
    pub wall_seconds: f64,
    pub series: SeriesMarks,
    /// The PVD series so far: (time, file name).
    pub pvd_entries: Vec<(f64, String)>,
}

/// Why a checkpoint was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CheckpointError {
    #[error("{path}: cannot read checkpoint: {reason}")]
    Io { path: String, reason: String },
    #[error("{path}: not a dfibsph checkpoint")]
    NotACheckpoint { path: String },
    #[error("{path}: checkpoint format version {found}, this program reads version {expected}; refusing to load it")]
    Format {
        path: String,
        found: u32,
        expected: u32,
    },
    #[error("{path}: truncated checkpoint ({found} of {expected} bytes)")]
    Truncated {
        path: String,
        found: u64,
        expected: u64,
    },
    #[error("{path}: corrupted checkpoint ({reason})")]
    Corrupted { path: String, reason: String },
    #[error("{path}: checkpoint written by dfibsph {found}, this is dfibsph {expected}; refusing to load it")]
    Version {
        path: String,
        found: String,
        expected: String,
    },
    #[error("{path}: checkpoint of a different case ({found:?}, fingerprint {found_fp:016x}; this case {expected:?} has {expected_fp:016x}); refusing to load it")]
    OtherCase {
        path: String,
        found: String,
        found_fp: u64,
        expected: String,
        expected_fp: u64,
    },
    #[error("no usable checkpoint in {dir}: {reasons}")]
    NoneUsable { dir: String, reasons: String },
}

/// A fingerprint of the resolved case: FNV-1a (64 bit) of its TOML, with
/// `run.checkpoint_every` left out (how often checkpoints are written does not change
/// the results, so it may differ between legs of a run).
pub fn fingerprint(case: &Case) -> u64 {
    let mut c = case.clone();
    c.run.checkpoint_every = 0.0;
    let text = toml::to_string(&c).unwrap_or_default();
    text.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3)
    })
}

/// The file's bytes: header and payload.
pub fn encode(ck: &Checkpoint) -> Vec<u8> {
    let payload = postcard::to_stdvec(ck).unwrap_or_default();
    let mut out = Vec::with_capacity(HEADER_LEN + payload.len());
    out.extend_from_slice(MAGIC);
    out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
    out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
    out.extend_from_slice(&crc32fast::hash(&payload).to_le_bytes());
    out.extend_from_slice(&payload);
    out
}

/// Check the header and checksum and decode the payload; `path` names the file in
/// messages. Never panics, whatever the bytes.
pub fn decode(bytes: &[u8], path: &str) -> Result<Checkpoint, CheckpointError> {
    let p = || path.to_string();
    if bytes.len() < 8 || &bytes[..8] != MAGIC {
        return Err(CheckpointError::NotACheckpoint { path: p() });
    }
    if bytes.len() < HEADER_LEN {
        return Err(CheckpointError::Truncated {
            path: p(),
            found: bytes.len() as u64,
            expected: HEADER_LEN as u64,
        });
    }
    let word = |k: usize| u32::from_le_bytes([bytes[k], bytes[k + 1], bytes[k + 2], bytes[k + 3]]);
    let format = word(8);
    if format != FORMAT_VERSION {
        return Err(CheckpointError::Format {
            path: p(),
            found: format,
            expected: FORMAT_VERSION,
        });
    }
    let len = u64::from(word(12)) | (u64::from(word(16)) << 32);
    let crc = word(20);
    let payload = &bytes[HEADER_LEN..];
    let expected = (HEADER_LEN as u64).saturating_add(len);
    if (payload.len() as u64) != len {
        let kind = if (payload.len() as u64) < len {
            CheckpointError::Truncated {
                path: p(),
                found: bytes.len() as u64,
                expected,
            }
        } else {
            CheckpointError::Corrupted {
                path: p(),
                reason: format!("{} bytes, the header says {expected}", bytes.len()),
            }
        };
        return Err(kind);
    }
    if crc32fast::hash(payload) != crc {
        return Err(CheckpointError::Corrupted {
            path: p(),
            reason: "checksum mismatch".into(),
        });
    }
    postcard::from_bytes(payload).map_err(|e| CheckpointError::Corrupted {
        path: p(),
        reason: format!("cannot decode: {e}"),
    })
}

/// Read and decode one checkpoint file.
pub fn read(path: &Path) -> Result<Checkpoint, CheckpointError> {
    let name = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| CheckpointError::Io {
        path: name.clone(),
        reason: e.to_string(),
    })?;
    decode(&bytes, &name)
}

/// Refuse a checkpoint of another program version or another case. With
/// `lengthening_in`, a checkpoint of the case in that directory's `case.resolved.toml`
/// also belongs to a case that lengthens the run ([`lengthens`]).
pub fn check_belongs(
    ck: &Checkpoint,
    case: &Case,
    lengthening_in: Option<&Path>,
    path: &str,
) -> Result<(), CheckpointError> {
    let version = env!("CARGO_PKG_VERSION");
    if ck.program_version != version {
        return Err(CheckpointError::Version {
            path: path.to_string(),
            found: ck.program_version.clone(),
            expected: version.to_string(),
        });
    }
    let fp = fingerprint(case);
    if ck.case_fingerprint != fp && !lengthening_in.is_some_and(|d| lengthens(ck, case, d)) {
        return Err(CheckpointError::OtherCase {
            path: path.to_string(),
            found: ck.case_name.clone(),
            found_fp: ck.case_fingerprint,
            expected: case.case.name.clone(),
            expected_fp: fp,
        });
    }
    Ok(())
}

/// Whether `case` lengthens the run in `dir` that wrote `ck`: the directory's
/// `case.resolved.toml` is the case of the checkpoint, `case` differs from it only in
/// where the run ends (run.periods, run.end_time, run.analysis_periods, and what is
/// derived from them: the step estimate and the default run.snapshot_start), and it
/// ends no earlier. Nothing of a step depends on the end (the last step is not
/// shortened to meet it), so the lengthened run continues with the steps, and the
/// records, of a run of `case` from the start; its snapshots keep the schedule the
/// checkpoint holds.
pub fn lengthens(ck: &Checkpoint, case: &Case, dir: &Path) -> bool {
    let Ok(text) = std::fs::read_to_string(dir.join("case.resolved.toml")) else {
        return false;
    };
    let Ok(before) = crate::case::parse(&text, "case.resolved.toml") else {
        return false;
    };
    fingerprint(&before) == ck.case_fingerprint
        && case.run.end_time >= before.run.end_time
        && fingerprint(&without_end(&before)) == fingerprint(&without_end(case))
}

/// The case with where it ends left out.
fn without_end(case: &Case) -> Case {
    let mut c = case.clone();
    c.run.end_time = 0.0;
    c.run.periods = 0.0;
    c.run.analysis_periods = 0.0;
    c.run.snapshot_start = 0.0;
    c.derived.steps_estimate = 0.0;
    c
}

/// Write a checkpoint into `dir` as `checkpoint.bin`, keeping the one before as
/// `checkpoint.prev.bin`. Returns the path and the file size.
pub fn write(dir: &Path, ck: &Checkpoint) -> std::io::Result<(PathBuf, usize)> {
    let bytes = encode(ck);
    let path = dir.join(FILE);
    write_rotating(&path, &dir.join(PREV_FILE), &bytes)?;
    Ok((path, bytes.len()))
}

/// A checkpoint chosen for resuming, with the files that were passed over and why.
#[derive(Debug)]
pub struct Found {
    pub checkpoint: Checkpoint,
    pub path: PathBuf,
    pub skipped: Vec<CheckpointError>,
}

/// The newest checkpoint of `case` in `dir` that reads whole and belongs to the case
/// itself (not to a shorter run it lengthens: a study does not lengthen its cases), for
/// a look at how far a run got: unlike [`find_latest`] it renames nothing and reports
/// nothing.
pub fn newest_readable(dir: &Path, case: &Case) -> Option<Checkpoint> {
    [FILE, PREV_FILE]
        .iter()
        .filter_map(|name| {
            let path = dir.join(name);
            let ck = read(&path).ok()?;
            check_belongs(&ck, case, None, &path.display().to_string()).ok()?;
            Some(ck)
        })
        .max_by_key(|ck| ck.solver.progress.step)
}

/// The newest valid checkpoint of `case` in `dir`: `Ok(None)` when there is no
/// checkpoint file at all; a truncated or corrupted file is passed over for the other
/// one (and renamed to `NAME.corrupt`, so that the next rotation cannot push the good
/// one out). A whole checkpoint of another case or program version is never loaded: it
/// is passed over when the other file is a checkpoint of this case (a stale previous
/// checkpoint left by an earlier run in the same directory), and refused otherwise.
pub fn find_latest(dir: &Path, case: &Case) -> Result<Option<Found>, CheckpointError> {
    let mut best: Option<(Checkpoint, PathBuf)> = None;
    let mut skipped = Vec::new();
    let mut bad_paths = Vec::new();
    let mut foreign = Vec::new();
    let mut any = false;
    for name in [FILE, PREV_FILE] {
        let path = dir.join(name);
        if !path.exists() {
            continue;
        }
        any = true;
        let ck = match read(&path) {
            Ok(ck) => ck,
            Err(e) => {
                skipped.push(e);
                bad_paths.push(path);
                continue;
            }
        };
        if let Err(e) = check_belongs(&ck, case, Some(dir), &path.display().to_string()) {
            foreign.push(e);
            continue;
        }
        let newer = best
            .as_ref()
            .is_none_or(|(b, _)| ck.solver.progress.step > b.solver.progress.step);
        if newer {
            best = Some((ck, path));
        }
    }
    if best.is_some() {
        for p in bad_paths {
            let mut aside = p.clone().into_os_string();
            aside.push(".corrupt");
            let _ = std::fs::rename(&p, aside);
        }
    }
    if best.is_none() && !foreign.is_empty() {
        return Err(foreign.swap_remove(0));
    }
    skipped.extend(foreign);
    match best {
        Some((checkpoint, path)) => Ok(Some(Found {
            checkpoint,
            path,
            skipped,
        })),
        None if any => Err(CheckpointError::NoneUsable {
            dir: dir.display().to_string(),
            reasons: skipped
                .iter()
                .map(|e| e.to_string())
                .collect::<Vec<_>>()
                .join("; "),
        }),
        None => Ok(None),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Checkpoint {
        let mut solver = SolverState::default();
        solver.particles.push(
            crate::particles::Kind::Fluid,
            glam::DVec2::new(0.1, f64::MIN_POSITIVE),
            glam::DVec2::new(-0.0, 1e300),
            1.0,
            1.0 + f64::EPSILON,
        );
        solver.progress.time = 0.1 + 0.2;
        solver.progress.step = 7;
        Checkpoint {
            program_version: env!("CARGO_PKG_VERSION").into(),
            case_fingerprint: 42,
            case_name: "t".into(),
            solver,
            runner: RunnerState {
                next_sample: 0.35,
                probe_cycle: vec![3],
                pvd_entries: vec![(0.25, "snapshot_00000.vtu".into())],
                ..Default::default()
            },
        }
    }

    #[test]
    fn round_trip_is_bit_exact() {
        let ck = sample();
        let back = decode(&encode(&ck), "x").unwrap();
        assert_eq!(back, ck);
        let (a, b) = (back.solver.particles.v[0], ck.solver.particles.v[0]);
        assert_eq!(a.x.to_bits(), b.x.to_bits());
    }

    #[test]
    fn every_truncation_and_every_flipped_byte_is_refused() {
        let bytes = encode(&sample());
        for n in 0..bytes.len() {
            assert!(decode(&bytes[..n], "x").is_err(), "truncated to {n}");
        }
        for k in 0..bytes.len() {
            let mut b = bytes.clone();
            b[k] ^= 0x10;
            assert!(decode(&b, "x").is_err(), "byte {k} flipped");
        }
    }

    fn quick_case(extra: &str) -> Case {
        let text = include_str!("../../../cases/dutsch-kc5-quick.toml");
        crate::case::parse(
            &text.replace("\ndx = 0.1\n", &format!("\ndx = 0.1\n{extra}\n")),
            "q",
        )
        .unwrap()
    }

    fn of_case(case: &Case, step: u64, version: &str) -> Checkpoint {
        let mut ck = sample();
        ck.case_fingerprint = fingerprint(case);
        ck.solver.progress.step = step;
        ck.program_version = version.into();
        ck
    }

    #[test]
    fn foreign_checkpoints_are_refused_or_passed_over() {
        let dir = std::env::temp_dir().join(format!("dfibsph-find-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (this, other) = (quick_case(""), quick_case("delta = 0.2"));
        let v = env!("CARGO_PKG_VERSION");
        // only another case's checkpoints: refused, naming the case
        std::fs::write(dir.join(FILE), encode(&of_case(&other, 9, v))).unwrap();
        let e = find_latest(&dir, &this).unwrap_err();
        assert!(e.to_string().contains("different case"), "{e}");
        // another program version: refused, naming both versions
        std::fs::write(dir.join(FILE), encode(&of_case(&this, 9, "0.0.1"))).unwrap();
        let e = find_latest(&dir, &this).unwrap_err();
        assert!(e.to_string().contains("dfibsph 0.0.1"), "{e}");
        // a stale previous checkpoint of another case beside this case's newest: passed over
        std::fs::write(dir.join(FILE), encode(&of_case(&this, 3, v))).unwrap();
        std::fs::write(dir.join(PREV_FILE), encode(&of_case(&other, 50, v))).unwrap();
        let f = find_latest(&dir, &this).unwrap().unwrap();
        assert_eq!((f.checkpoint.solver.progress.step, f.skipped.len()), (3, 1));
        // checkpoint_every is not part of the fingerprint; other keys are
        assert_eq!(fingerprint(&this), fingerprint(&quick_case("")));
        let mut c = this.clone();
        c.run.checkpoint_every = 1.0;
        assert_eq!(fingerprint(&this), fingerprint(&c));
        assert_ne!(fingerprint(&this), fingerprint(&other));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_case_that_only_ends_later_lengthens_the_run_of_its_directory() {
        let dir = std::env::temp_dir().join(format!("dfibsph-lengthen-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let this = quick_case("");
        let ck = of_case(&this, 9, env!("CARGO_PKG_VERSION"));
        let mut later = this.clone();
        later.run.end_time *= 2.0;
        later.run.analysis_periods *= 2.0;
        later.derived.steps_estimate *= 2.0;
        later.run.snapshot_start = later.run.end_time - later.derived.period;
        // without the directory's case.resolved.toml nothing says what the run was
        assert!(!lengthens(&ck, &later, &dir));
        std::fs::write(dir.join("case.resolved.toml"), this.resolved_text()).unwrap();
        assert!(lengthens(&ck, &later, &dir));
        let p = dir.join(FILE).display().to_string();
        assert!(check_belongs(&ck, &later, Some(&dir), &p).is_ok());
        let mut earlier = this.clone();
        earlier.run.end_time *= 0.5;
        assert!(!lengthens(&ck, &earlier, &dir));
        let mut other = later.clone();
        other.numerics.delta += 0.1;
        assert!(!lengthens(&ck, &other, &dir));
        let e = check_belongs(&ck, &other, Some(&dir), &p).unwrap_err();
        assert!(e.to_string().contains("different case"), "{e}");
        // the study's look at how far a run got does not lengthen
        std::fs::write(dir.join(FILE), encode(&ck)).unwrap();
        assert!(newest_readable(&dir, &later).is_none());
        assert!(newest_readable(&dir, &this).is_some());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn other_format_versions_are_named() {
        let mut bytes = encode(&sample());
        bytes[8] = 9;
        let e = decode(&bytes, "x").unwrap_err();
        assert!(e.to_string().contains("format version 9"), "{e}");
    }
}
