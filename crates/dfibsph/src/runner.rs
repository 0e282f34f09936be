//! A whole run of a case: set up, step to the end time, sample the probes, write the
//! outputs (every file written aside and renamed into place), and summarise.
//!
//! Files in the output directory:
//!   case.resolved.toml, forces.csv, gauges.csv, probes.csv (`records`), summary.json,
//!   vtk/particles.pvd + vtk/snapshot_NNNNN.vtu, checkpoint.bin + checkpoint.prev.bin
//!   (see `checkpoint`); after an instability vtk/unstable.vtu and vtk/last_good.vtu.

use crate::backend::BackendKind;
use crate::case::Case;
use crate::checkpoint::{self, Checkpoint, CheckpointError, RunnerState};
use crate::output::atomic::{remove_stale_temporaries, write_bytes_atomic};
use crate::output::vtk::{write_vtu, Field, PointData, PvdSeries};
use crate::probes::{self, gauge, line};
use crate::records::{ProbeRow, Records, RowCounts, SeriesFiles};
use crate::solver::{Instability, Solver};
use crate::summary::{summarise, RunTotals, Summary};
use glam::DVec2;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// Why a run ended without finishing.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    #[error("{path}: {source}")]
    Io {
        path: String,
        #[source]
        source: std::io::Error,
    },
    /// The run went unstable. `vtk/unstable.vtu` holds the failed state,
    /// `vtk/last_good.vtu` and `checkpoint.bin` the state of the step before.
    #[error("{0}")]
    Unstable(Instability),
    /// The stop flag was raised; the run stopped after a step and wrote a checkpoint.
    #[error("interrupted at step {step}, t = {time:.6}; checkpoint written to {}", checkpoint.display())]
    Interrupted {
        step: u64,
        time: f64,
        checkpoint: PathBuf,
    },
    /// `resume` was asked for and the checkpoints in the directory were refused.
    #[error("{0}")]
    Checkpoint(CheckpointError),
    /// The backend cannot run (no GPU adapter, not enough device memory).
    #[error("{0}")]
    Backend(String),
}

fn io_err(path: &Path) -> impl FnOnce(std::io::Error) -> RunError + '_ {
    move |source| RunError::Io {
        path: path.display().to_string(),
        source,
    }
}

/// What the caller is told as the run goes.
#[derive(Clone, Copy, Debug)]
pub struct Progress {
    pub time: f64,
    /// The time the run started from: 0, or -run.settle_time for a run that lets the
    /// liquid settle first.
    pub start_time: f64,
    pub end_time: f64,
    pub step: u64,
    pub dt: f64,
    pub particles: usize,
    pub particle_steps_per_second: f64,
    pub wall_seconds: f64,
    /// Particles removed so far because they left the tank.
    pub left_domain: usize,
}

impl Progress {
    /// Estimated wall seconds to the end at the rate so far.
    pub fn eta_seconds(&self) -> f64 {
        let done = self.time - self.start_time;
        if done <= 0.0 {
            return f64::NAN;
        }
        self.wall_seconds * (self.end_time - self.time) / done
    }
}

/// Options of a run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    pub out_dir: PathBuf,
    /// Wall seconds between appends to the CSV files during the run.
    pub flush_seconds: f64,
    /// Wall seconds between progress reports.
    pub progress_seconds: f64,
    /// Continue from the newest valid checkpoint in `out_dir` (from the start when the
    /// directory holds no checkpoint).
    pub resume: bool,
    /// Raised (non-zero) by the caller, e.g. from a signal handler, to stop the run after
    /// its current step with a checkpoint (`RunError::Interrupted`).
    pub stop: Option<Arc<AtomicUsize>>,
    /// The backend that runs the loops over particles.
    pub backend: BackendKind,
}

impl RunOptions {
    pub fn new(out_dir: impl Into<PathBuf>) -> Self {
        RunOptions {
            backend: BackendKind::default(),
            out_dir: out_dir.into(),
            flush_seconds: 30.0,
            progress_seconds: 0.5,
            resume: false,
            stop: None,
        }
    }

    fn stop_requested(&self) -> bool {
        self.stop
            .as_ref()
            .is_some_and(|s| s.load(Ordering::SeqCst) != 0)
    }
}

/// Run a case to its end time (or, with `opts.resume`, continue it from its newest
/// checkpoint). Every output is a function of the case alone: a resumed run finishes
/// with the same bytes as one that was never interrupted (timing fields apart).
pub fn run(
    case: &Case,
    opts: &RunOptions,
    mut progress: impl FnMut(&Progress),
) -> Result<Summary, RunError> {
    let out = &opts.out_dir;
    let start = match opts.resume {
        true => checkpoint::find_latest(out, case)
            .map_err(RunError::Checkpoint)?
            .map(|f| f.checkpoint),
        false => None,
    };
    run_from(case, opts, start, &mut progress)
}

/// Run a case from a given checkpoint (or from t = 0 with `None`); `opts.resume` is not
/// looked at. A caller that wants to report which checkpoint it resumes from finds it
/// with `checkpoint::find_latest` and passes it here.
pub fn run_from(
    case: &Case,
    opts: &RunOptions,
    start: Option<Checkpoint>,
    mut progress: impl FnMut(&Progress),
) -> Result<Summary, RunError> {
    let out = &opts.out_dir;
    if let Some(ck) = &start {
        // before case.resolved.toml is written anew: a lengthened run is told by it
        let path = out.join(checkpoint::FILE).display().to_string();
        checkpoint::check_belongs(ck, case, Some(out), &path).map_err(RunError::Checkpoint)?;
    }
    prepare_out_dir(case, out)?;
    let mut st = match start {
        Some(ck) => RunState::resume(case, out, ck, opts.backend)?,
        None => RunState::fresh(case, out, opts.backend)?,
    };
    st.advance(opts, &mut progress)?;
    st.finish()
}

/// Create the output directory, remove temporaries a killed run left behind, and write
/// `case.resolved.toml`.
fn prepare_out_dir(case: &Case, out: &Path) -> Result<(), RunError> {
    let vtk = out.join("vtk");
    std::fs::create_dir_all(&vtk).map_err(io_err(out))?;
    for dir in [out, &vtk] {
        remove_stale_temporaries(dir).map_err(io_err(dir))?;
    }
    let resolved = case.resolved_text();
    let path = out.join("case.resolved.toml");
    write_bytes_atomic(&path, resolved.as_bytes()).map_err(io_err(&path))
}

/// A run in progress: the solver, what was recorded, and the schedule of samples,
/// snapshots and checkpoints.
struct RunState<'a> {
    case: &'a Case,
    out: &'a Path,
    solver: Solver,
    rec: Records,
    files: SeriesFiles,
    pvd: PvdSeries,
    next_sample: f64,
    next_snapshot: f64,
    next_checkpoint: f64,
    probe_cycle: Vec<usize>,
    particle_steps: f64,
    /// Wall seconds of earlier legs of the run.
    wall_before: f64,
    started: Instant,
}

impl<'a> RunState<'a> {
    /// The state at t = 0, with its first sample (and snapshot, if one is due).
    fn fresh(case: &'a Case, out: &'a Path, backend: BackendKind) -> Result<Self, RunError> {
        let started = Instant::now();
        let solver = Solver::with_backend(case, backend).map_err(RunError::Backend)?;
        let files = SeriesFiles::create(out, case).map_err(io_err(out))?;
        let mut st = RunState {
            case,
            out,
            solver,
            rec: Records::for_case(case),
            files,
            pvd: PvdSeries::new(out.join("vtk").join("particles.pvd")),
            next_sample: 0.0,
            next_snapshot: case.run.snapshot_start,
            next_checkpoint: first_checkpoint_time(case),
            probe_cycle: vec![0usize; case.line_probes.len()],
            particle_steps: 0.0,
            wall_before: 0.0,
            started,
        };
        // a run that settles first starts before t = 0: its records begin at the first
        // step at or after t = 0 (`observe`)
        if st.solver.progress.time >= 0.0 {
            sample(case, &st.solver, &mut st.rec, &mut st.next_sample);
            if case.run.snapshot_every > 0.0 && st.next_snapshot <= 0.0 {
                snapshot(&st.solver, out, &mut st.pvd)?;
                st.next_snapshot += case.run.snapshot_every;
            }
        }
        Ok(st)
    }

    /// The state held by a checkpoint (already checked to belong to `case`).
    fn resume(
        case: &'a Case,
        out: &'a Path,
        ck: Checkpoint,
        backend: BackendKind,
    ) -> Result<Self, RunError> {
        let started = Instant::now();
        let path = out.join(checkpoint::FILE).display().to_string();
        let inconsistent = |reason: String| {
            RunError::Checkpoint(CheckpointError::Corrupted {
                path: path.clone(),
                reason,
            })
        };
        let r = ck.runner;
        if r.probe_cycle.len() != case.line_probes.len() {
            return Err(inconsistent("probe records do not match the case".into()));
        }
        let mut solver = Solver::with_backend(case, backend).map_err(RunError::Backend)?;
        solver.restore(ck.solver).map_err(inconsistent)?;
        let (files, rec) = SeriesFiles::resume(out, case, r.series).map_err(|e| {
            RunError::Checkpoint(CheckpointError::Corrupted {
                path: e.path,
                reason: format!(
                    "{}; the series files do not continue the checkpoint",
                    e.reason
                ),
            })
        })?;
        let pvd = PvdSeries::with_entries(out.join("vtk").join("particles.pvd"), r.pvd_entries);
        if !pvd.entries().is_empty() {
            pvd.rewrite().map_err(io_err(pvd.path()))?;
        }
        Ok(RunState {
            case,
            out,
            solver,
            rec,
            files,
            pvd,
            next_sample: r.next_sample,
            next_snapshot: r.next_snapshot,
            next_checkpoint: r.next_checkpoint,
            probe_cycle: r.probe_cycle,
            particle_steps: r.particle_steps,
            wall_before: r.wall_seconds,
            started,
        })
    }

    fn wall_seconds(&self) -> f64 {
        self.wall_before + self.started.elapsed().as_secs_f64()
    }

    /// Copy the state held in memory for a replay into `recent`, reusing its
    /// allocations: the solver, the schedule, and the rows recorded so far.
    fn keep_recent(&self, recent: &mut Recent) {
        recent.ck.solver = self.solver.state();
        self.fill_runner(&mut recent.ck.runner);
        recent.rows = self.rec.rows();
    }

    fn fill_runner(&self, r: &mut RunnerState) {
        r.next_sample = self.next_sample;
        r.next_snapshot = self.next_snapshot;
        r.next_checkpoint = self.next_checkpoint;
        r.probe_cycle.clone_from(&self.probe_cycle);
        r.particle_steps = self.particle_steps;
        r.wall_seconds = self.wall_seconds();
        r.series = self.files.marks();
        r.pvd_entries.clear();
        r.pvd_entries.extend_from_slice(self.pvd.entries());
    }

    /// The whole state as a checkpoint.
    fn to_checkpoint(&self) -> Checkpoint {
        let mut runner = RunnerState::default();
        self.fill_runner(&mut runner);
        Checkpoint {
            program_version: env!("CARGO_PKG_VERSION").to_string(),
            case_fingerprint: checkpoint::fingerprint(self.case),
            case_name: self.case.case.name.clone(),
            solver: self.solver.state(),
            runner,
        }
    }

    /// The state `recent` held: the solver, the schedule and the records as they were.
    /// The series files are left as they are: the replay from here appends only the rows
    /// they do not hold yet, which are the rows the interrupted leg recorded.
    fn rewind(&mut self, recent: Recent) -> Result<(), RunError> {
        let r = recent.ck.runner;
        self.solver.restore(recent.ck.solver).map_err(|reason| {
            RunError::Checkpoint(CheckpointError::Corrupted {
                path: "the state held in memory".into(),
                reason,
            })
        })?;
        self.next_sample = r.next_sample;
        self.next_snapshot = r.next_snapshot;
        self.next_checkpoint = r.next_checkpoint;
        self.probe_cycle = r.probe_cycle;
        self.particle_steps = r.particle_steps;
        self.pvd = PvdSeries::with_entries(self.pvd.path().to_path_buf(), r.pvd_entries);
        self.rec.truncate(recent.rows);
        Ok(())
    }

    /// Append the rows recorded since the last flush to the CSV files.
    fn flush_series(&mut self) -> Result<(), RunError> {
        self.files
            .append(self.case, &self.rec)
            .map_err(io_err(self.out))
    }

    /// Write the CSVs and a checkpoint of the current state.
    fn write_checkpoint(&mut self) -> Result<PathBuf, RunError> {
        self.flush_series()?;
        let path = self.out.join(checkpoint::FILE);
        checkpoint::write(self.out, &self.to_checkpoint())
            .map(|(p, _)| p)
            .map_err(io_err(&path))
    }

    fn done(&self) -> bool {
        let end = self.case.run.end_time;
        self.solver.progress.time >= end - 1e-12 * end.max(1.0)
    }

    /// Step to the end time, or until stopped or unstable.
    fn advance(
        &mut self,
        opts: &RunOptions,
        progress: &mut impl FnMut(&Progress),
    ) -> Result<(), RunError> {
        let (mut last_flush, mut last_progress) = (Instant::now(), Instant::now());
        let mut recent = Recent {
            ck: self.to_checkpoint(),
            rows: self.rec.rows(),
        };
        while !self.done() {
            if opts.stop_requested() {
                let checkpoint = self.write_checkpoint()?;
                return Err(RunError::Interrupted {
                    step: self.solver.progress.step,
                    time: self.solver.progress.time,
                    checkpoint,
                });
            }
            if self.solver.progress.step >= recent.ck.solver.progress.step + RECENT_EVERY {
                self.keep_recent(&mut recent);
            }
            let before = self.solver.progress.step;
            self.step_and_observe()
                .map_err(|e| self.failed(e, before, recent.clone()))?;
            if self.case.run.checkpoint_every > 0.0
                && self.solver.progress.time >= self.next_checkpoint
            {
                self.write_checkpoint()?;
                while self.next_checkpoint <= self.solver.progress.time {
                    self.next_checkpoint += self.case.run.checkpoint_every;
                }
            }
            if last_flush.elapsed().as_secs_f64() > opts.flush_seconds {
                self.flush_series()?;
                last_flush = Instant::now();
            }
            if last_progress.elapsed().as_secs_f64() > opts.progress_seconds {
                progress(&self.progress());
                last_progress = Instant::now();
            }
        }
        Ok(())
    }

    /// One step and the samples and snapshots due after it.
    fn step_and_observe(&mut self) -> Result<(), RunError> {
        let n = self.solver.len() as f64;
        self.solver.step().map_err(RunError::Unstable)?;
        self.particle_steps += n;
        self.observe()
    }

    /// Replay from `recent` (a state held in memory) to step `target`, without writing
    /// checkpoints: the same steps as before, so the same bits.
    fn replay(&mut self, target: u64) -> Result<(), RunError> {
        while self.solver.progress.step < target {
            self.step_and_observe()?;
        }
        Ok(())
    }

    /// Samples, line probes and snapshots due after a step.
    fn observe(&mut self) -> Result<(), RunError> {
        let (case, solver) = (self.case, &self.solver);
        if solver.progress.time >= self.next_sample - 1e-12 {
            sample(case, solver, &mut self.rec, &mut self.next_sample);
        }
        let period = case.derived.period;
        sample_line_probes(case, solver, &mut self.rec, &mut self.probe_cycle, period);
        if case.run.snapshot_every > 0.0 && solver.progress.time >= self.next_snapshot - 1e-12 {
            snapshot(solver, self.out, &mut self.pvd)?;
            while self.next_snapshot <= solver.progress.time + 1e-12 {
                self.next_snapshot += case.run.snapshot_every;
            }
        }
        Ok(())
    }

    fn progress(&self) -> Progress {
        let wall = self.wall_seconds();
        Progress {
            time: self.solver.progress.time,
            start_time: crate::setup::start_time(self.case),
            end_time: self.case.run.end_time,
            step: self.solver.progress.step,
            dt: self.solver.progress.last_dt.map(|d| d.dt).unwrap_or(0.0),
            particles: self.solver.len(),
            particle_steps_per_second: self.particle_steps / wall,
            wall_seconds: wall,
            left_domain: self.solver.progress.left_domain,
        }
    }

    /// After a failed step: keep the outputs up to the last good sample, the failed
    /// state in `vtk/unstable.vtu`, and the state of the step before in
    /// `vtk/last_good.vtu` and a checkpoint. A failed time-step check leaves the state
    /// as it was; otherwise the state of the step before is rebuilt by replaying from
    /// `recent`, the copy of the state kept every `RECENT_EVERY` steps (a copy before
    /// every step would cost about 3 % of the run, see docs/reliability.md).
    fn failed(&mut self, e: RunError, before: u64, recent: Recent) -> RunError {
        if !matches!(e, RunError::Unstable(_)) {
            return e;
        }
        let result = (|| {
            self.flush_series()?;
            write_particles(&self.solver, &self.out.join("vtk").join("unstable.vtu"))?;
            if self.solver.progress.step != before {
                self.rewind(recent)?;
                self.replay(before)?;
            }
            write_particles(&self.solver, &self.out.join("vtk").join("last_good.vtu"))?;
            self.write_checkpoint()
        })();
        match result {
            Ok(_) => e,
            Err(io) => io,
        }
    }

    /// The final snapshot, CSVs, a final checkpoint (so `--resume` of a finished run
    /// only rewrites its outputs) and summary.json.
    fn finish(mut self) -> Result<Summary, RunError> {
        let (case, out) = (self.case, self.out);
        let t = self.solver.progress.time;
        if case.run.snapshot_every > 0.0 && self.pvd.entries().last().map(|e| e.0) != Some(t) {
            snapshot(&self.solver, out, &mut self.pvd)?;
        }
        if case.run.checkpoint_every > 0.0 {
            self.write_checkpoint()?;
        } else {
            self.flush_series()?;
        }
        let progress = &self.solver.progress;
        let totals = RunTotals {
            counts: self.solver.counts(),
            steps: progress.step,
            time: progress.time,
            left_domain: progress.left_domain,
            captured_by_bodies: progress.captured,
            inside_mass: progress
                .body_samples
                .iter()
                .map(|s| s.force.inside_mass)
                .collect(),
            wall_seconds: self.wall_seconds(),
            particle_steps: self.particle_steps,
        };
        let summary = summarise(case, &self.rec, &totals);
        let path = out.join("summary.json");
        crate::summary::write(&path, &summary).map_err(io_err(&path))?;
        Ok(summary)
    }
}

/// A copy of the state held in memory, from which the step before an instability is
/// replayed: a checkpoint (never written) and the rows recorded up to it.
#[derive(Clone)]
struct Recent {
    ck: Checkpoint,
    rows: RowCounts,
}

/// Steps between the copies of the state held in memory, from which the step before an
/// instability is replayed (at most this many steps).
const RECENT_EVERY: u64 = 20;

/// The first checkpoint time of a fresh run (never, with `checkpoint_every` = 0).
fn first_checkpoint_time(case: &Case) -> f64 {
    match case.run.checkpoint_every {
        e if e > 0.0 => crate::setup::start_time(case) + e,
        _ => f64::INFINITY,
    }
}

/// Record forces and gauges at the current state, and schedule the next sample.
fn sample(case: &Case, solver: &Solver, rec: &mut Records, next: &mut f64) {
    rec.forces.extend(probes::force_rows(solver, case));
    if !case.gauges.is_empty() {
        rec.gauge_t.push(solver.progress.time);
        let seen = solver.observe();
        let fields = seen.fields();
        for (g, series) in case.gauges.iter().zip(rec.gauge_eta.iter_mut()) {
            let y =
                gauge::surface_height(&fields, &seen.cells, &seen.kernel, g.x, case.numerics.dx);
            series.push(y.map(|y| y - case.tank.water_depth).unwrap_or(f64::NAN));
        }
    }
    while *next <= solver.progress.time + 1e-12 {
        *next += case.run.sample_every;
    }
}

/// Sample each line probe at the first step at or after each of its phases of each cycle.
fn sample_line_probes(
    case: &Case,
    solver: &Solver,
    rec: &mut Records,
    cycle: &mut [usize],
    period: f64,
) {
    for (k, lp) in case.line_probes.iter().enumerate() {
        // phases in order within a cycle; cycle[k] counts samples taken
        let per_cycle = lp.phases.len();
        loop {
            let (c, ph) = (cycle[k] / per_cycle, lp.phases[cycle[k] % per_cycle]);
            let t_at = (c as f64 + ph / 360.0) * period;
            if solver.progress.time < t_at - 1e-12 {
                break;
            }
            let seen = solver.observe();
            let fields = seen.fields();
            for at in line::points(lp.x, lp.y, lp.points) {
                let (u, p) = line::interpolate(&fields, &seen.cells, &seen.kernel, at)
                    .unwrap_or((DVec2::splat(f64::NAN), f64::NAN));
                rec.probes.push(ProbeRow {
                    probe: lp.name.clone(),
                    cycle: c,
                    phase: ph,
                    x: at.x,
                    y: at.y,
                    u: u.x,
                    v: u.y,
                    p: p - seen.background_pressure,
                });
            }
            cycle[k] += 1;
        }
    }
}

/// Write a VTU snapshot of the current state and add it to the PVD series.
fn snapshot(solver: &Solver, out: &Path, pvd: &mut PvdSeries) -> Result<(), RunError> {
    let name = format!("snapshot_{:05}.vtu", pvd.entries().len());
    let path = out.join("vtk").join(&name);
    write_particles(solver, &path)?;
    let pvd_path = pvd.path().to_path_buf();
    pvd.push(solver.progress.time, &name)
        .map_err(io_err(&pvd_path))
}

/// Particles in their original (id) order with the fields ParaView shows.
pub fn write_particles(solver: &Solver, path: &Path) -> Result<(), RunError> {
    let seen = solver.observe();
    let p = &seen.particles;
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by_key(|&i| p.id[i]);
    let vort = seen.vorticity();
    let pick = |v: &[f64]| -> Vec<f64> { order.iter().map(|&i| v[i]).collect() };
    let x: Vec<DVec2> = order.iter().map(|&i| p.x[i]).collect();
    let vel: Vec<DVec2> = order.iter().map(|&i| p.v[i]).collect();
    let kind: Vec<i32> = order.iter().map(|&i| p.kind[i] as i32).collect();
    let id: Vec<i32> = order.iter().map(|&i| p.id[i] as i32).collect();
    let (pr, rho, eta, w) = (
        pick(&seen.gauge_pressure()),
        pick(&p.rho),
        pick(&p.eta),
        pick(&vort),
    );
    let fields = [
        Field {
            name: "velocity",
            data: PointData::Vector(&vel),
        },
        Field {
            name: "pressure",
            data: PointData::Scalar(&pr),
        },
        Field {
            name: "density",
            data: PointData::Scalar(&rho),
        },
        Field {
            name: "kind",
            data: PointData::Int(&kind),
        },
        Field {
            name: "eta",
            data: PointData::Scalar(&eta),
        },
        Field {
            name: "vorticity",
            data: PointData::Scalar(&w),
        },
        Field {
            name: "id",
            data: PointData::Int(&id),
        },
    ];
    write_vtu(path, &x, &fields).map_err(io_err(path))
}
