//! Running a study: N cases at a time, each on its own rayon pool, resumable.
//!
//! Layout of the study directory `DIR`:
//!   study.json            the manifest: name, grid, case names in grid order
//!   cases/NAME.toml       the expanded case file of each grid point
//!   runs/NAME/            the run's outputs (as `dfibsph run` writes them)
//!   runs/NAME/failure.txt written instead of summary.json when the case failed
//!
//! A case counts as finished when `runs/NAME/summary.json` parses and
//! `runs/NAME/case.resolved.toml` is exactly the resolved case the study expands to now
//! (so a changed study reruns the cases it changed). The runner writes summary.json last,
//! atomically, so an interrupted case has none: its directory is removed and it reruns.
//! A failed case (unstable, I/O error, panic) keeps its failure.txt and is not rerun
//! unless `retry_failed` is set; the other cases go on.

use super::spec::{Study, StudyCase, StudyError};
use crate::output::atomic::write_bytes_atomic;
use crate::runner::{self, RunOptions};
use serde::{Deserialize, Serialize};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};

/// How to run a study.
#[derive(Debug, Clone)]
pub struct StudyOptions {
    pub out: PathBuf,
    /// Cases run at the same time (at least 1).
    pub jobs: usize,
    /// Threads shared among the jobs: each case gets max(1, threads / jobs).
    pub threads: usize,
    /// Rerun cases that failed before.
    pub retry_failed: bool,
    /// The backend that runs each case.
    pub backend: crate::backend::BackendKind,
}

/// What happens to a case, as it happens.
#[derive(Debug, Clone)]
pub enum Event {
    /// Finished (or failed) in an earlier invocation with the same case: kept.
    Kept {
        case: String,
        failed: bool,
    },
    /// Started: `index` of `total` cases to run this time, on `threads` threads.
    Started {
        case: String,
        index: usize,
        total: usize,
        threads: usize,
    },
    Finished {
        case: String,
        wall_seconds: f64,
    },
    Failed {
        case: String,
        reason: String,
    },
    /// A finished run of an earlier version of the case (other settings or program
    /// version) was moved aside to `to`, not deleted, before the case is rerun.
    SetAside {
        case: String,
        to: PathBuf,
    },
}

/// The state of a case's run directory.
#[derive(Debug, Clone, PartialEq)]
pub enum CaseStatus {
    Finished,
    Failed(String),
    NotRun,
}

/// The manifest `DIR/study.json`.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Manifest {
    pub name: String,
    pub description: String,
    pub keulegan_carpenter: Vec<f64>,
    pub submergence: Vec<f64>,
    pub cases: Vec<String>,
}

/// The run directory of a case.
pub fn run_dir(out: &Path, case: &str) -> PathBuf {
    out.join("runs").join(case)
}

/// Read the manifest of a study directory.
pub fn read_manifest(out: &Path) -> Result<Manifest, StudyError> {
    let path = out.join("study.json");
    let text = std::fs::read_to_string(&path).map_err(|e| StudyError::io(&path, e))?;
    serde_json::from_str(&text).map_err(|e| StudyError::io(&path, e))
}

/// The status of `case` in `out`, compared against its resolved case text.
pub fn status(out: &Path, case: &StudyCase) -> CaseStatus {
    let dir = run_dir(out, &case.name);
    let want = toml::to_string(&case.case).unwrap_or_default();
    match std::fs::read_to_string(dir.join("case.resolved.toml")) {
        Ok(have) if have == want => {}
        _ => return CaseStatus::NotRun,
    }
    if crate::summary::read(&dir.join("summary.json")).is_ok() {
        return CaseStatus::Finished;
    }
    match std::fs::read_to_string(dir.join("failure.txt")) {
        Ok(reason) => CaseStatus::Failed(reason.trim().to_string()),
        Err(_) => CaseStatus::NotRun,
    }
}

/// Move a finished run directory that no longer matches its case to the first free
/// `NAME.superseded-K` beside it: finished work is never deleted.
fn set_aside(dir: &Path) -> Result<PathBuf, StudyError> {
    let name = dir
        .file_name()
        .unwrap_or_default()
        .to_string_lossy()
        .into_owned();
    let to = (1..)
        .map(|k| dir.with_file_name(format!("{name}.superseded-{k}")))
        .find(|p| !p.exists())
        .unwrap_or_else(|| dir.with_file_name(format!("{name}.superseded")));
    std::fs::rename(dir, &to).map_err(|e| StudyError::io(dir, e))?;
    Ok(to)
}

/// Run every case of `study` that is not finished; returns the names that failed (this
/// time or kept from before).
pub fn run_study(
    study: &Study,
    opts: &StudyOptions,
    on_event: &(dyn Fn(Event) + Sync),
) -> Result<Vec<String>, StudyError> {
    prepare(study, &opts.out)?;
    let mut todo = Vec::new();
    let mut failed = Vec::new();
    for c in &study.cases {
        match status(&opts.out, c) {
            CaseStatus::Finished => on_event(Event::Kept {
                case: c.name.clone(),
                failed: false,
            }),
            CaseStatus::Failed(_) if !opts.retry_failed => {
                failed.push(c.name.clone());
                on_event(Event::Kept {
                    case: c.name.clone(),
                    failed: true,
                });
            }
            _ => todo.push(c),
        }
    }
    for c in &todo {
        let dir = run_dir(&opts.out, &c.name);
        if dir.join("summary.json").exists() {
            let to = set_aside(&dir)?;
            on_event(Event::SetAside {
                case: c.name.clone(),
                to,
            });
        } else if dir.exists() {
            std::fs::remove_dir_all(&dir).map_err(|e| StudyError::io(&dir, e))?;
        }
    }
    let jobs = opts.jobs.max(1).min(todo.len().max(1));
    let threads = (opts.threads / jobs).max(1);
    let next = AtomicUsize::new(0);
    let new_failures = std::sync::Mutex::new(Vec::new());
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build();
                loop {
                    let k = next.fetch_add(1, Ordering::SeqCst);
                    let Some(c) = todo.get(k) else { break };
                    on_event(Event::Started {
                        case: c.name.clone(),
                        index: k + 1,
                        total: todo.len(),
                        threads,
                    });
                    let result = match &pool {
                        Ok(p) => p.install(|| run_case(&opts.out, c, opts.backend)),
                        Err(e) => Err(format!("cannot start {threads} threads: {e}")),
                    };
                    match result {
                        Ok(wall_seconds) => on_event(Event::Finished {
                            case: c.name.clone(),
                            wall_seconds,
                        }),
                        Err(reason) => {
                            record_failure(&opts.out, &c.name, &reason);
                            if let Ok(mut f) = new_failures.lock() {
                                f.push(c.name.clone());
                            }
                            on_event(Event::Failed {
                                case: c.name.clone(),
                                reason,
                            });
                        }
                    }
                }
            });
        }
    });
    failed.extend(new_failures.into_inner().unwrap_or_default());
    Ok(failed)
}

/// Write the manifest and the expanded case files.
fn prepare(study: &Study, out: &Path) -> Result<(), StudyError> {
    let cases_dir = out.join("cases");
    std::fs::create_dir_all(&cases_dir).map_err(|e| StudyError::io(&cases_dir, e))?;
    std::fs::create_dir_all(out.join("runs")).map_err(|e| StudyError::io(out, e))?;
    let manifest = Manifest {
        name: study.name.clone(),
        description: study.description.clone(),
        keulegan_carpenter: study.keulegan_carpenter.clone(),
        submergence: study.submergence.clone(),
        cases: study.cases.iter().map(|c| c.name.clone()).collect(),
    };
    let path = out.join("study.json");
    let json = serde_json::to_string_pretty(&manifest).expect("manifest serialises");
    write_bytes_atomic(&path, json.as_bytes()).map_err(|e| StudyError::io(&path, e))?;
    for c in &study.cases {
        let path = cases_dir.join(format!("{}.toml", c.name));
        write_bytes_atomic(&path, c.text.as_bytes()).map_err(|e| StudyError::io(&path, e))?;
    }
    Ok(())
}

/// Run one case into its directory; the wall seconds, or why it failed (one line).
fn run_case(
    out: &Path,
    c: &StudyCase,
    backend: crate::backend::BackendKind,
) -> Result<f64, String> {
    let opts = RunOptions {
        backend,
        ..RunOptions::new(run_dir(out, &c.name))
    };
    let result = catch_unwind(AssertUnwindSafe(|| runner::run(&c.case, &opts, |_| {})));
    match result {
        Ok(Ok(summary)) => Ok(summary.wall_seconds),
        Ok(Err(runner::RunError::Unstable(e))) => Err(format!("unstable: {e}")),
        Ok(Err(e)) => Err(format!("I/O: {e}")),
        Err(panic) => {
            let msg = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown".into());
            Err(format!("panicked: {msg}"))
        }
    }
}

fn record_failure(out: &Path, case: &str, reason: &str) {
    let dir = run_dir(out, case);
    // the run may have failed before creating its directory
    let _ = std::fs::create_dir_all(&dir);
    let _ = write_bytes_atomic(&dir.join("failure.txt"), format!("{reason}\n").as_bytes());
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A superseded finished run is renamed to the first free NAME.superseded-K, with
    /// its files intact.
    #[test]
    fn set_aside_keeps_every_superseded_run() {
        let root = std::env::temp_dir().join(format!("dfibsph-set-aside-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&root);
        let dir = root.join("kc3-h0.5");
        for k in 1..=2 {
            std::fs::create_dir_all(&dir).unwrap();
            std::fs::write(dir.join("summary.json"), format!("{{\"k\": {k}}}")).unwrap();
            let to = set_aside(&dir).unwrap();
            assert_eq!(to, root.join(format!("kc3-h0.5.superseded-{k}")));
            assert!(!dir.exists());
            let kept = std::fs::read_to_string(to.join("summary.json")).unwrap();
            assert_eq!(kept, format!("{{\"k\": {k}}}"));
        }
        std::fs::remove_dir_all(&root).unwrap();
    }
}
