//! A whole run of a case: set up, step to the end time, sample the probes, write the
//! outputs (every file written aside and renamed into place), and summarise.
//!
//! Files in the output directory:
//!   case.resolved.toml, forces.csv, gauges.csv, probes.csv, summary.json,
//!   vtk/particles.pvd + vtk/snapshot_NNNNN.vtu.

use crate::case::Case;
use crate::output::atomic::write_bytes_atomic;
use crate::output::vtk::{write_vtu, Field, PointData, PvdSeries};
use crate::probes::{self, gauge, line, ForceRow, FORCE_HEADER};
use crate::solver::{Instability, Solver};
use crate::summary::{summarise, Summary};
use glam::DVec2;
use std::path::{Path, PathBuf};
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
    #[error("{0}")]
    Unstable(Instability),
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
    pub end_time: f64,
    pub step: u64,
    pub dt: f64,
    pub particles: usize,
    pub particle_steps_per_second: f64,
    pub wall_seconds: f64,
}

impl Progress {
    /// Estimated wall seconds to the end at the rate so far.
    pub fn eta_seconds(&self) -> f64 {
        if self.time <= 0.0 {
            return f64::NAN;
        }
        self.wall_seconds * (self.end_time - self.time) / self.time
    }
}

/// Options of a run.
#[derive(Clone, Debug)]
pub struct RunOptions {
    pub out_dir: PathBuf,
    /// Wall seconds between rewrites of the CSV files during the run.
    pub flush_seconds: f64,
    /// Wall seconds between progress reports.
    pub progress_seconds: f64,
}

impl RunOptions {
    pub fn new(out_dir: impl Into<PathBuf>) -> Self {
        RunOptions {
            out_dir: out_dir.into(),
            flush_seconds: 30.0,
            progress_seconds: 0.5,
        }
    }
}

/// Time series gathered during a run.
#[derive(Debug, Default, Clone)]
pub struct Records {
    pub forces: Vec<ForceRow>,
    pub gauge_t: Vec<f64>,
    pub gauge_eta: Vec<Vec<f64>>,
    pub probe_lines: Vec<String>,
}

/// Run a case to its end time.
pub fn run(
    case: &Case,
    opts: &RunOptions,
    mut progress: impl FnMut(&Progress),
) -> Result<Summary, RunError> {
    let out = &opts.out_dir;
    std::fs::create_dir_all(out.join("vtk")).map_err(io_err(out))?;
    let resolved = toml::to_string(case).expect("a resolved case always serialises");
    let path = out.join("case.resolved.toml");
    write_bytes_atomic(&path, resolved.as_bytes()).map_err(io_err(&path))?;

    let started = Instant::now();
    let mut solver = Solver::new(case);
    let mut rec = Records {
        gauge_eta: vec![Vec::new(); case.gauges.len()],
        ..Default::default()
    };
    let mut pvd = PvdSeries::new(out.join("vtk").join("particles.pvd"));
    let period = case.derived.period;
    let end = case.run.end_time;
    let mut next_sample = 0.0;
    let mut next_snapshot = case.run.snapshot_start;
    let mut probe_cycle = vec![0usize; case.line_probes.len()];
    let mut particle_steps = 0.0;
    let (mut last_flush, mut last_progress) = (Instant::now(), Instant::now());
    sample(case, &solver, &mut rec, &mut next_sample);
    if case.run.snapshot_every > 0.0 && next_snapshot <= 0.0 {
        snapshot(&solver, out, &mut pvd)?;
        next_snapshot += case.run.snapshot_every;
    }

    let outcome = loop {
        if solver.time >= end - 1e-12 * end.max(1.0) {
            break Ok(());
        }
        let n = solver.particles.len() as f64;
        match solver.step() {
            Ok(_) => {}
            Err(e) => break Err(e),
        }
        particle_steps += n;
        if solver.time >= next_sample - 1e-12 {
            sample(case, &solver, &mut rec, &mut next_sample);
        }
        sample_line_probes(case, &solver, &mut rec, &mut probe_cycle, period);
        if case.run.snapshot_every > 0.0 && solver.time >= next_snapshot - 1e-12 {
            snapshot(&solver, out, &mut pvd)?;
            while next_snapshot <= solver.time + 1e-12 {
                next_snapshot += case.run.snapshot_every;
            }
        }
        if last_flush.elapsed().as_secs_f64() > opts.flush_seconds {
            write_series(case, out, &rec)?;
            last_flush = Instant::now();
        }
        if last_progress.elapsed().as_secs_f64() > opts.progress_seconds {
            let wall = started.elapsed().as_secs_f64();
            progress(&Progress {
                time: solver.time,
                end_time: end,
                step: solver.step,
                dt: solver.last_dt.map(|d| d.dt).unwrap_or(0.0),
                particles: solver.particles.len(),
                particle_steps_per_second: particle_steps / wall,
                wall_seconds: wall,
            });
            last_progress = Instant::now();
        }
    };
    let wall = started.elapsed().as_secs_f64();
    write_series(case, out, &rec)?;
    if let Err(e) = outcome {
        // keep the unstable state for diagnosis beside the last good outputs
        let path = out.join("vtk").join("unstable.vtu");
        write_particles(&solver, &path)?;
        return Err(RunError::Unstable(e));
    }
    if case.run.snapshot_every > 0.0 && pvd.entries().last().map(|e| e.0) != Some(solver.time) {
        snapshot(&solver, out, &mut pvd)?;
    }
    let summary = summarise(case, &solver, &rec, wall, particle_steps);
    let path = out.join("summary.json");
    let json = serde_json::to_string_pretty(&summary).expect("summary serialises");
    write_bytes_atomic(&path, json.as_bytes()).map_err(io_err(&path))?;
    Ok(summary)
}

/// Record forces and gauges at the current state, and schedule the next sample.
fn sample(case: &Case, solver: &Solver, rec: &mut Records, next: &mut f64) {
    rec.forces
        .extend(probes::force_rows(solver, case.derived.reference_length));
    if !case.gauges.is_empty() {
        rec.gauge_t.push(solver.time);
        let fields = solver.fields();
        for (g, series) in case.gauges.iter().zip(rec.gauge_eta.iter_mut()) {
            let y = gauge::surface_height(
                &fields,
                solver.cells(),
                &solver.scheme.kernel,
                g.x,
                case.numerics.dx,
            );
            series.push(y.map(|y| y - case.tank.water_depth).unwrap_or(f64::NAN));
        }
    }
    while *next <= solver.time + 1e-12 {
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
            if solver.time < t_at - 1e-12 {
                break;
            }
            let fields = solver.fields();
            for at in line::points(lp.x, lp.y, lp.points) {
                let (u, p) = line::interpolate(&fields, solver.cells(), &solver.scheme.kernel, at)
                    .unwrap_or((DVec2::splat(f64::NAN), f64::NAN));
                rec.probe_lines.push(format!(
                    "{},{},{:?},{:?},{:?},{:?},{:?},{:?}",
                    lp.name, c, ph, at.x, at.y, u.x, u.y, p
                ));
            }
            cycle[k] += 1;
        }
    }
}

/// Rewrite forces.csv, gauges.csv and probes.csv whole.
fn write_series(case: &Case, out: &Path, rec: &Records) -> Result<(), RunError> {
    let mut s = String::with_capacity(rec.forces.len() * 200);
    s.push_str(FORCE_HEADER);
    s.push('\n');
    for r in &rec.forces {
        s.push_str(&r.csv_line(&case.bodies[r.body].name));
        s.push('\n');
    }
    let path = out.join("forces.csv");
    write_bytes_atomic(&path, s.as_bytes()).map_err(io_err(&path))?;

    let mut s = String::from("t");
    for g in &case.gauges {
        s.push(',');
        s.push_str(&g.name);
    }
    s.push('\n');
    for (k, t) in rec.gauge_t.iter().enumerate() {
        s.push_str(&format!("{t:?}"));
        for series in &rec.gauge_eta {
            s.push_str(&format!(",{:?}", series[k]));
        }
        s.push('\n');
    }
    let path = out.join("gauges.csv");
    write_bytes_atomic(&path, s.as_bytes()).map_err(io_err(&path))?;

    let mut s = String::from("probe,cycle,phase,x,y,u,v,p\n");
    for l in &rec.probe_lines {
        s.push_str(l);
        s.push('\n');
    }
    let path = out.join("probes.csv");
    write_bytes_atomic(&path, s.as_bytes()).map_err(io_err(&path))
}

/// Write a VTU snapshot of the current state and add it to the PVD series.
fn snapshot(solver: &Solver, out: &Path, pvd: &mut PvdSeries) -> Result<(), RunError> {
    let name = format!("snapshot_{:05}.vtu", pvd.entries().len());
    let path = out.join("vtk").join(&name);
    write_particles(solver, &path)?;
    let pvd_path = pvd.path().to_path_buf();
    pvd.push(solver.time, &name).map_err(io_err(&pvd_path))
}

/// Particles in their original (id) order with the fields ParaView shows.
pub fn write_particles(solver: &Solver, path: &Path) -> Result<(), RunError> {
    let p = &solver.particles;
    let mut order: Vec<usize> = (0..p.len()).collect();
    order.sort_by_key(|&i| p.id[i]);
    let vort = solver.vorticity();
    let pick = |v: &[f64]| -> Vec<f64> { order.iter().map(|&i| v[i]).collect() };
    let x: Vec<DVec2> = order.iter().map(|&i| p.x[i]).collect();
    let vel: Vec<DVec2> = order.iter().map(|&i| p.v[i]).collect();
    let kind: Vec<i32> = order.iter().map(|&i| p.kind[i] as i32).collect();
    let id: Vec<i32> = order.iter().map(|&i| p.id[i] as i32).collect();
    let (pr, rho, eta, w) = (pick(&p.p), pick(&p.rho), pick(&p.eta), pick(&vort));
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
