//! Running a study: N cases at a time, each on its own rayon pool, resumably.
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
//! atomically, so an interrupted case has none. With `resume`, an interrupted case whose
//! `case.resolved.toml` is still the case the study expands to continues from its newest
//! valid checkpoint (bit-identical to a run never interrupted); otherwise its directory
//! is removed and it starts from t = 0 (with an [`Event::Restarted`] saying why, when it
//! had a checkpoint). A failed case (unstable, I/O error, panic) keeps its failure.txt
//! and is not rerun unless `retry_failed` is set; the other cases go on. When the stop
//! flag is raised, every running case stops after its step with a checkpoint
//! ([`Event::Interrupted`]) and no further case starts.

use super::spec::{Study, StudyCase, StudyError};
use crate::checkpoint::{self, Checkpoint};
use crate::output::atomic::write_bytes_atomic;
use crate::runner::{self, RunError, RunOptions};
use serde::{Deserialize, Serialize};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// How to run a study.
#[derive(Debug, Clone)]
pub struct StudyOptions {
    pub out: PathBuf,
    /// Cases run at the same time (at least 1).
    pub jobs: usize,
    /// Threads shared among the jobs: each case gets max(1, threads / jobs), where jobs
    /// is at most the number of cases to run ([`plan`]).
    pub threads: usize,
    /// Rerun cases that failed before.
    pub retry_failed: bool,
    /// The backend that runs each case.
    pub backend: crate::backend::BackendKind,
    /// Continue an unfinished case from its newest valid checkpoint (else it starts
    /// from t = 0).
    pub resume: bool,
    /// Run only the case of this name (the others are neither run nor touched).
    pub only: Option<String>,
    /// Raised (non-zero) by the caller, e.g. from a signal handler: every running case
    /// stops after its step with a checkpoint, and no further case starts.
    pub stop: Option<Arc<AtomicUsize>>,
}

impl StudyOptions {
    /// One case at a time on one thread, resuming, every case, the default backend.
    pub fn new(out: impl Into<PathBuf>) -> Self {
        StudyOptions {
            out: out.into(),
            jobs: 1,
            threads: 1,
            retry_failed: false,
            backend: Default::default(),
            resume: true,
            only: None,
            stop: None,
        }
    }

    fn stop_requested(&self) -> bool {
        self.stop
            .as_ref()
            .is_some_and(|s| s.load(Ordering::SeqCst) != 0)
    }
}

/// What happens to a case, as it happens.
#[derive(Debug, Clone)]
pub enum Event {
    /// Finished (or failed) in an earlier invocation with the same case: kept.
    Kept {
        case: String,
        failed: bool,
    },
    /// Started: `index` of `total` cases to run this time, on `threads` threads; from a
    /// checkpoint at `resumed_from` = (step, time), or from t = 0 with `None`.
    Started {
        case: String,
        index: usize,
        total: usize,
        threads: usize,
        resumed_from: Option<(u64, f64)>,
    },
    /// An unfinished case with a checkpoint that cannot be continued (`reason`: the case
    /// changed since, or the checkpoint was refused): its directory is removed and the
    /// case starts from t = 0.
    Restarted {
        case: String,
        reason: String,
    },
    /// A checkpoint passed over (truncated, corrupted, or a stale one of another case)
    /// for the other one, which the case resumes from.
    CheckpointSkipped {
        case: String,
        reason: String,
    },
    /// Stopped by the stop flag after a step, with a checkpoint: the case continues
    /// from it next time (with `resume`).
    Interrupted {
        case: String,
        step: u64,
        time: f64,
        checkpoint: PathBuf,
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
    /// The run directory holds a finished run of other settings (another resolved
    /// case: a different `--dx`, or an edited study or base case); running the case
    /// sets it aside.
    OtherSettings,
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
    let want = case.case.resolved_text();
    let finished = || crate::summary::read(&dir.join("summary.json")).is_ok();
    match std::fs::read_to_string(dir.join("case.resolved.toml")) {
        Ok(have) if have == want => {}
        Ok(_) if finished() => return CaseStatus::OtherSettings,
        _ => return CaseStatus::NotRun,
    }
    if finished() {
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

/// What an invocation will do: the cases it will run, how many at a time, and the
/// threads each case gets.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The cases to run (not finished, or failed with `retry_failed`), in grid order.
    pub to_run: Vec<String>,
    /// Finished cases kept as they are.
    pub finished: Vec<String>,
    /// Failed cases kept as they are (without `retry_failed`).
    pub failed: Vec<String>,
    /// The cases of `to_run` whose run directory holds a finished run of other
    /// settings ([`CaseStatus::OtherSettings`]).
    pub other_settings: Vec<String>,
    /// Cases run at the same time: `opts.jobs`, at most the number to run, at least 1.
    pub jobs: usize,
    /// Threads of each case's rayon pool: max(1, `opts.threads` / `jobs`).
    pub threads_per_case: usize,
}

/// The cases `opts` selects (all, or the one named by `opts.only`).
fn selected<'s>(study: &'s Study, opts: &StudyOptions) -> Vec<&'s StudyCase> {
    study
        .cases
        .iter()
        .filter(|c| opts.only.as_ref().is_none_or(|n| *n == c.name))
        .collect()
}

/// Classify the selected cases of `study` in `opts.out` (reads the directory, changes
/// nothing). An `opts.only` that names no case of the study is refused.
pub fn plan(study: &Study, opts: &StudyOptions) -> Result<Plan, StudyError> {
    if let Some(name) = &opts.only {
        if !study.cases.iter().any(|c| c.name == *name) {
            let names: Vec<&str> = study.cases.iter().map(|c| c.name.as_str()).collect();
            return Err(StudyError::Input(crate::case::CaseError::invalid(
                "--case",
                format!(
                    "the study has no case {name:?} (its cases: {})",
                    names.join(", ")
                ),
            )));
        }
    }
    let mut p = Plan {
        to_run: Vec::new(),
        finished: Vec::new(),
        failed: Vec::new(),
        other_settings: Vec::new(),
        jobs: 1,
        threads_per_case: 1,
    };
    for c in selected(study, opts) {
        match status(&opts.out, c) {
            CaseStatus::Finished => p.finished.push(c.name.clone()),
            CaseStatus::Failed(_) if !opts.retry_failed => p.failed.push(c.name.clone()),
            CaseStatus::OtherSettings => {
                p.other_settings.push(c.name.clone());
                p.to_run.push(c.name.clone());
            }
            _ => p.to_run.push(c.name.clone()),
        }
    }
    p.jobs = opts.jobs.max(1).min(p.to_run.len().max(1));
    p.threads_per_case = (opts.threads / p.jobs).max(1);
    Ok(p)
}

/// Run every selected case of `study` that is not finished; returns the names that
/// failed (this time or kept from before). Cases stopped by the stop flag are reported
/// by [`Event::Interrupted`] and are not failures.
pub fn run_study(
    study: &Study,
    opts: &StudyOptions,
    on_event: &(dyn Fn(Event) + Sync),
) -> Result<Vec<String>, StudyError> {
    let plan = plan(study, opts)?;
    prepare(study, &opts.out)?;
    for c in &plan.finished {
        on_event(Event::Kept {
            case: c.clone(),
            failed: false,
        });
    }
    for c in &plan.failed {
        on_event(Event::Kept {
            case: c.clone(),
            failed: true,
        });
    }
    let todo: Vec<&StudyCase> = selected(study, opts)
        .into_iter()
        .filter(|c| plan.to_run.contains(&c.name))
        .collect();
    let (jobs, threads) = (plan.jobs, plan.threads_per_case);
    let next = AtomicUsize::new(0);
    let new_failures = std::sync::Mutex::new(Vec::new());
    let io_error = std::sync::Mutex::new(None);
    std::thread::scope(|s| {
        for _ in 0..jobs {
            s.spawn(|| {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build();
                loop {
                    if opts.stop_requested() {
                        break;
                    }
                    let k = next.fetch_add(1, Ordering::SeqCst);
                    let Some(c) = todo.get(k) else { break };
                    let start = match start_point(&opts.out, c, opts.resume, on_event) {
                        Ok(s) => s,
                        Err(e) => {
                            if let Ok(mut slot) = io_error.lock() {
                                slot.get_or_insert(e);
                            }
                            break;
                        }
                    };
                    on_event(Event::Started {
                        case: c.name.clone(),
                        index: k + 1,
                        total: todo.len(),
                        threads,
                        resumed_from: start
                            .as_ref()
                            .map(|ck| (ck.solver.progress.step, ck.solver.progress.time)),
                    });
                    let result = match &pool {
                        Ok(p) => p.install(|| run_case(&opts.out, c, opts, start)),
                        Err(e) => Err(Ended::Failed(format!(
                            "cannot start {threads} threads: {e}"
                        ))),
                    };
                    match result {
                        Ok(wall_seconds) => on_event(Event::Finished {
                            case: c.name.clone(),
                            wall_seconds,
                        }),
                        Err(Ended::Interrupted {
                            step,
                            time,
                            checkpoint,
                        }) => on_event(Event::Interrupted {
                            case: c.name.clone(),
                            step,
                            time,
                            checkpoint,
                        }),
                        Err(Ended::Failed(reason)) => {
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
    if let Some(e) = io_error.into_inner().unwrap_or_default() {
        return Err(e);
    }
    let mut failed = plan.failed;
    failed.extend(new_failures.into_inner().unwrap_or_default());
    Ok(failed)
}

/// Get a case's run directory ready to run and choose where the case starts: a
/// finished run of an earlier version of the case is set aside; an unfinished run of
/// this case with a valid checkpoint is continued (with `resume`); anything else is
/// removed and the case starts from t = 0.
fn start_point(
    out: &Path,
    c: &StudyCase,
    resume: bool,
    on_event: &(dyn Fn(Event) + Sync),
) -> Result<Option<Checkpoint>, StudyError> {
    let dir = run_dir(out, &c.name);
    if dir.join("summary.json").exists() {
        let to = set_aside(&dir)?;
        on_event(Event::SetAside {
            case: c.name.clone(),
            to,
        });
        return Ok(None);
    }
    if !dir.exists() {
        return Ok(None);
    }
    let has_checkpoint =
        dir.join(checkpoint::FILE).exists() || dir.join(checkpoint::PREV_FILE).exists();
    // a failed case reruns from the start (its checkpoint would fail the same way)
    let failed = dir.join("failure.txt").exists();
    if resume && has_checkpoint && !failed {
        let restart = |reason: String| {
            on_event(Event::Restarted {
                case: c.name.clone(),
                reason,
            })
        };
        if !resolved_matches(&dir, c) {
            restart("the case changed since its checkpoint was written".into());
        } else {
            match checkpoint::find_latest(&dir, &c.case) {
                Ok(Some(found)) => {
                    for e in &found.skipped {
                        on_event(Event::CheckpointSkipped {
                            case: c.name.clone(),
                            reason: e.to_string(),
                        });
                    }
                    return Ok(Some(found.checkpoint));
                }
                Ok(None) => {}
                Err(e) => restart(e.to_string()),
            }
        }
    }
    std::fs::remove_dir_all(&dir).map_err(|e| StudyError::io(&dir, e))?;
    Ok(None)
}

/// Whether the run directory's `case.resolved.toml` is the case the study expands to.
fn resolved_matches(dir: &Path, c: &StudyCase) -> bool {
    let want = c.case.resolved_text();
    std::fs::read_to_string(dir.join("case.resolved.toml")).is_ok_and(|have| have == want)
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

/// How a case that did not finish ended.
enum Ended {
    /// Stopped by the stop flag, with a checkpoint.
    Interrupted {
        step: u64,
        time: f64,
        checkpoint: PathBuf,
    },
    /// Failed: why, in one line.
    Failed(String),
}

/// Run one case into its directory (from `start`, or from t = 0); the wall seconds, or
/// how it ended.
fn run_case(
    out: &Path,
    c: &StudyCase,
    opts: &StudyOptions,
    start: Option<Checkpoint>,
) -> Result<f64, Ended> {
    let run_opts = RunOptions {
        backend: opts.backend,
        stop: opts.stop.clone(),
        ..RunOptions::new(run_dir(out, &c.name))
    };
    let result = catch_unwind(AssertUnwindSafe(|| {
        runner::run_from(&c.case, &run_opts, start, |_| {})
    }));
    match result {
        Ok(Ok(summary)) => Ok(summary.wall_seconds),
        Ok(Err(RunError::Interrupted {
            step,
            time,
            checkpoint,
        })) => Err(Ended::Interrupted {
            step,
            time,
            checkpoint,
        }),
        Ok(Err(RunError::Unstable(e))) => Err(Ended::Failed(format!("unstable: {e}"))),
        Ok(Err(RunError::Checkpoint(e))) => Err(Ended::Failed(format!("checkpoint: {e}"))),
        Ok(Err(e)) => Err(Ended::Failed(format!("I/O: {e}"))),
        Err(panic) => {
            let msg = panic
                .downcast_ref::<String>()
                .cloned()
                .or_else(|| panic.downcast_ref::<&str>().map(|s| s.to_string()))
                .unwrap_or_else(|| "unknown".into());
            Err(Ended::Failed(format!("panicked: {msg}")))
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
