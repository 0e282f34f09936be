//! Where each case of a study stands, read from its run directory without changing
//! anything there: finished, failed, stopped partway (at the time of its newest valid
//! checkpoint), or not started; and the work left, in particle-steps.

use super::run::{run_dir, status, CaseStatus};
use super::{Study, StudyCase};
use std::path::Path;

/// The state of one case's run directory.
#[derive(Debug, Clone, PartialEq)]
pub enum Stand {
    Finished {
        wall_seconds: f64,
    },
    Failed(String),
    /// Started: `time` is that of its newest valid checkpoint (None: none yet), with
    /// the wall seconds spent up to it.
    Partway {
        time: Option<f64>,
        wall_seconds: f64,
    },
    NotStarted,
    /// A finished run of other settings, which running the case sets aside.
    OtherSettings,
}

#[derive(Debug, Clone)]
pub struct CaseProgress {
    pub name: String,
    pub stand: Stand,
    /// Where the case's run starts (before 0 while the liquid settles) and ends.
    pub start_time: f64,
    pub end_time: f64,
    /// The particle-steps left to run (the case's estimate for the part not run; 0 for
    /// a finished or failed case).
    pub remaining_particle_steps: f64,
    /// The speed of a finished run (NaN otherwise).
    pub particle_steps_per_second: f64,
}

/// Every case of `study` in `out`.
pub fn progress(out: &Path, study: &Study) -> Vec<CaseProgress> {
    study.cases.iter().map(|c| case_progress(out, c)).collect()
}

fn case_progress(out: &Path, c: &StudyCase) -> CaseProgress {
    let dir = run_dir(out, &c.name);
    let (end_time, d) = (c.case.run.end_time, &c.case.derived);
    let whole = d.particles_estimate as f64 * d.steps_estimate;
    let mut rate = f64::NAN;
    let stand = match status(out, c) {
        CaseStatus::Finished => {
            let s = crate::summary::read(&dir.join("summary.json"));
            rate = s.as_ref().map_or(f64::NAN, |s| s.particle_steps_per_second);
            Stand::Finished {
                wall_seconds: s.map_or(f64::NAN, |s| s.wall_seconds),
            }
        }
        CaseStatus::Failed(reason) => Stand::Failed(reason),
        CaseStatus::OtherSettings => Stand::OtherSettings,
        CaseStatus::NotRun if dir.join("case.resolved.toml").is_file() => {
            let ck = crate::checkpoint::newest_readable(&dir, &c.case);
            Stand::Partway {
                time: ck.as_ref().map(|ck| ck.solver.progress.time),
                wall_seconds: ck.map_or(0.0, |ck| ck.runner.wall_seconds),
            }
        }
        CaseStatus::NotRun => Stand::NotStarted,
    };
    let start_time = crate::setup::start_time(&c.case);
    let remaining_particle_steps = match &stand {
        Stand::Finished { .. } | Stand::Failed(_) => 0.0,
        Stand::Partway { time: Some(t), .. } => {
            whole * (1.0 - fraction_between(start_time, end_time, *t))
        }
        _ => whole,
    };
    CaseProgress {
        name: c.name.clone(),
        stand,
        start_time,
        end_time,
        remaining_particle_steps,
        particle_steps_per_second: rate,
    }
}

/// The part of a run from `start` to `end` done at time `t`, within 0-1.
fn fraction_between(start: f64, end: f64, t: f64) -> f64 {
    ((t - start) / (end - start)).clamp(0.0, 1.0)
}

impl CaseProgress {
    /// The part of the run done at time `t`, from its start (which the settling puts
    /// before 0) to its end, within 0-1.
    pub fn fraction_done(&self, t: f64) -> f64 {
        fraction_between(self.start_time, self.end_time, t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_settling_run_is_done_from_its_start_before_zero() {
        let p = |start_time| CaseProgress {
            name: "a".into(),
            stand: Stand::NotStarted,
            start_time,
            end_time: 100.0,
            remaining_particle_steps: 0.0,
            particle_steps_per_second: f64::NAN,
        };
        assert_eq!(p(0.0).fraction_done(25.0), 0.25);
        // 20 units of settling: at t = -20 nothing is done, at t = 40 half of 120 units
        assert_eq!(p(-20.0).fraction_done(-20.0), 0.0);
        assert_eq!(p(-20.0).fraction_done(40.0), 0.5);
        assert_eq!(p(-20.0).fraction_done(100.0), 1.0);
    }
}
