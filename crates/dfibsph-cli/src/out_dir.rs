//! What a `--out` directory holds already, and the refusal to run into one that holds a
//! run (or a study) unless `--resume` continues it or `--force` clears it first, so that
//! the files of an old run and a new one are never mixed.

use crate::{bad_input, refuse};
use dfibsph::checkpoint;
use dfibsph::study::resolution;
use std::path::Path;
use std::process::ExitCode;

/// The kind of directory a command writes: the entries that mark one, those it leaves
/// alone, and whether other files there are refused.
pub struct Kind {
    /// "a run", "a study run": for the messages.
    pub what: &'static str,
    /// "a run's", "a study's".
    pub whose: &'static str,
    /// Entries any of which make the directory one of this kind.
    pub markers: &'static [&'static str],
    /// The other entries a run of this kind writes: `--force` clears these and the
    /// markers, and nothing else.
    pub outputs: &'static [&'static str],
    /// Entries that count as nothing (a job script written before).
    pub ignored: &'static [&'static str],
    /// Whether a directory holding other files (and no marker) is refused: a study's
    /// directory is its own; a run may write beside a user's files.
    pub refuse_other: bool,
}

/// A run directory: what `dfibsph run` writes.
pub const RUN: Kind = Kind {
    what: "a run",
    whose: "a run's",
    markers: &[
        "case.resolved.toml",
        "forces.csv",
        "gauges.csv",
        "probes.csv",
        "summary.json",
        checkpoint::FILE,
        checkpoint::PREV_FILE,
        "vtk",
    ],
    outputs: &["cd-cycle.png", "vorticity.png"],
    ignored: &[],
    refuse_other: false,
};

/// A study directory: what `dfibsph study` writes.
pub const STUDY: Kind = Kind {
    what: "a study run",
    whose: "a study's",
    markers: &["study.json", "cases", "runs"],
    outputs: &[
        "study.csv",
        "report.md",
        "figures",
        "failures.txt",
        resolution::FILE,
        "slurm",
    ],
    ignored: &["slurm"],
    refuse_other: true,
};

#[derive(Debug, PartialEq)]
enum State {
    /// Missing, empty, or only ignored entries.
    Empty,
    /// At least one marker of the kind.
    Holds,
    /// Other files only: never cleared.
    Other,
}

fn state(out: &Path, kind: &Kind) -> Result<State, std::io::Error> {
    let entries = match std::fs::read_dir(out) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(State::Empty),
        Err(e) => return Err(e),
    };
    let mut state = State::Empty;
    for e in entries {
        let name = e?.file_name();
        let name = name.to_str().unwrap_or("");
        if kind.markers.contains(&name) {
            return Ok(State::Holds);
        }
        if !kind.ignored.contains(&name) {
            state = State::Other;
        }
    }
    Ok(state)
}

/// Refuse to run into a directory holding a run of `kind` unless `resume` (continue it)
/// or `force` (clear it first); never clear a directory that holds none.
pub fn check(out: &Path, kind: &Kind, resume: bool, force: bool) -> Result<(), ExitCode> {
    let state = state(out, kind)
        .map_err(|e| refuse(&format!("{}: cannot read: {e}", out.display()), true))?;
    match state {
        State::Empty => Ok(()),
        State::Other if kind.refuse_other => Err(bad_input(&format!(
            "--out {}: holds files that are not {}; choose a new or empty directory",
            out.display(),
            kind.whose
        ))),
        State::Other => Ok(()),
        State::Holds if resume => Ok(()),
        State::Holds if force => clear(out, kind)
            .map_err(|e| refuse(&format!("{}: cannot clear: {e}", out.display()), true)),
        State::Holds => Err(bad_input(&format!(
            "--out {}: holds {} already; add --resume to continue it or --force to clear it and start again",
            out.display(),
            kind.what
        ))),
    }
}

/// Remove what a run of `kind` wrote into `out`, and nothing else.
fn clear(out: &Path, kind: &Kind) -> Result<(), std::io::Error> {
    for name in kind.markers.iter().chain(kind.outputs) {
        let path = out.join(name);
        match std::fs::symlink_metadata(&path) {
            Ok(m) if m.is_dir() => std::fs::remove_dir_all(&path)?,
            Ok(_) => std::fs::remove_file(&path)?,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => {}
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir(name: &str, files: &[&str]) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("dfibsph-out-dir-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        for f in files {
            std::fs::write(d.join(f), "x").unwrap();
        }
        d
    }

    #[test]
    fn a_directory_is_told_by_its_markers() {
        let run = dir("run", &["forces.csv", "notes.txt"]);
        assert_eq!(state(&run, &RUN).unwrap(), State::Holds);
        assert_eq!(state(&run, &STUDY).unwrap(), State::Other);
        let slurm = dir("slurm", &["slurm"]);
        assert_eq!(state(&slurm, &STUDY).unwrap(), State::Empty);
        assert_eq!(state(&slurm, &RUN).unwrap(), State::Other);
        assert_eq!(state(&run.join("missing"), &RUN).unwrap(), State::Empty);
        for d in [run, slurm] {
            std::fs::remove_dir_all(d).unwrap();
        }
    }

    #[test]
    fn a_run_is_kept_unless_resumed_or_cleared() {
        let run = dir("keep", &["case.resolved.toml", "forces.csv", "notes.txt"]);
        std::fs::create_dir(run.join("vtk")).unwrap();
        std::fs::write(run.join("vtk").join("particles_0000.vtu"), "x").unwrap();
        assert!(check(&run, &RUN, false, false).is_err());
        assert!(run.join("case.resolved.toml").is_file());
        assert!(check(&run, &RUN, true, false).is_ok());
        assert!(run.join("case.resolved.toml").is_file());
        // --force clears the run's own files, never the user's beside them
        assert!(check(&run, &RUN, false, true).is_ok());
        let left: Vec<_> = std::fs::read_dir(&run)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(left, vec![std::ffi::OsString::from("notes.txt")]);
        assert!(check(&run, &RUN, false, false).is_ok());
        // a run may write beside other files; a study may not
        assert!(check(&run, &STUDY, false, true).is_err());
        assert!(run.join("notes.txt").is_file());
        std::fs::remove_dir_all(run).unwrap();
    }
}
