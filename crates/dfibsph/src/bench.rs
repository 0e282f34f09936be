//! Timing the solver on this machine: particle-steps per second, for `dfibsph bench` and
//! for the wall-time estimate of `dfibsph check`.
//!
//! A timing takes one untimed warm-up step (the first builds what later steps reuse),
//! then times steps on the current rayon pool. [`estimate_rate`] times a case for a
//! fraction of a second; a case with more than [`EstimateOptions::max_particles`]
//! particles is timed on a copy at a coarser spacing (an integer multiple of its own, so
//! periodic cells stay whole), since the rate per particle barely depends on the count
//! and building a large case would take longer than the estimate is worth.

use crate::backend::profile::Profile;
use crate::backend::BackendKind;
use crate::case::{self, Case, CaseError};
use crate::solver::{Instability, Solver};
use std::time::{Duration, Instant};

/// What a timing measured.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// Particles of the timed case (at the end of the timing).
    pub particles: usize,
    /// Steps timed (after the warm-up step).
    pub steps: u64,
    /// Sum over the timed steps of the particle count.
    pub particle_steps: f64,
    pub wall_seconds: f64,
    /// Threads of the rayon pool the steps ran on.
    pub threads: usize,
    /// Wall time per phase of the timed steps.
    pub profile: Profile,
}

impl Timing {
    /// Particle-steps per second.
    pub fn rate(&self) -> f64 {
        self.particle_steps / self.wall_seconds
    }
}

/// Take one untimed warm-up step, then time steps until `steps` are done or, with
/// `budget`, until that much time has passed (at least one step either way).
pub fn time_steps(
    solver: &mut Solver,
    steps: u64,
    budget: Option<Duration>,
) -> Result<Timing, Instability> {
    solver.step()?;
    let before = solver.profile();
    let start = Instant::now();
    let mut timing = Timing {
        particles: solver.len(),
        steps: 0,
        particle_steps: 0.0,
        wall_seconds: 0.0,
        threads: rayon::current_num_threads(),
        profile: Profile::default(),
    };
    while timing.steps < steps.max(1) {
        timing.particle_steps += solver.len() as f64;
        solver.step()?;
        timing.steps += 1;
        if budget.is_some_and(|b| start.elapsed() >= b) {
            break;
        }
    }
    timing.wall_seconds = start.elapsed().as_secs_f64().max(1e-9);
    timing.particles = solver.len();
    timing.profile = solver.profile().since(&before);
    Ok(timing)
}

/// How [`estimate_rate`] times a case.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimateOptions {
    pub backend: BackendKind,
    /// Time spent on timed steps (after building the solver and one warm-up step).
    pub budget: Duration,
    /// Most timed steps.
    pub max_steps: u64,
    /// Cases estimated to have more particles are timed on a coarser copy.
    pub max_particles: usize,
}

impl Default for EstimateOptions {
    fn default() -> Self {
        EstimateOptions {
            backend: BackendKind::Fast,
            budget: Duration::from_millis(400),
            max_steps: 500,
            max_particles: 60_000,
        }
    }
}

/// A measured rate and the case it was measured on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    pub timing: Timing,
    /// The spacing of the timed case: the case's own, or a multiple of it for a copy.
    pub dx: f64,
    /// Whether a coarser copy was timed.
    pub coarsened: bool,
    /// The backend timed.
    pub backend: BackendKind,
}

impl Estimate {
    /// Wall seconds for `particle_steps` at the measured rate.
    pub fn seconds(&self, particle_steps: f64) -> f64 {
        particle_steps / self.timing.rate()
    }
}

/// Why a case could not be timed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EstimateError {
    #[error("{0}")]
    Case(#[from] CaseError),
    #[error("the timing steps went unstable: {0}")]
    Unstable(#[from] Instability),
    #[error("{0}")]
    Backend(String),
}

/// The case text with `numerics.dx` set to `dx` (None if the text is not a TOML table).
pub fn with_spacing(text: &str, dx: f64) -> Option<String> {
    let mut t: toml::Table = toml::from_str(text).ok()?;
    let numerics = t
        .entry("numerics")
        .or_insert_with(|| toml::Value::Table(toml::Table::new()))
        .as_table_mut()?;
    numerics.insert("dx".into(), toml::Value::Float(dx));
    toml::to_string(&t).ok()
}

/// Time the case `text` (named `file` in messages; `case` is that text resolved) for
/// about `opts.budget` on the current rayon pool.
pub fn estimate_rate(
    case: &Case,
    text: &str,
    file: &str,
    opts: &EstimateOptions,
) -> Result<Estimate, EstimateError> {
    let n = case.derived.particles_estimate.max(1);
    let dx = case.numerics.dx;
    let mut timed = None;
    if n > opts.max_particles {
        // the smallest integer multiple of dx that brings the count under the limit and
        // that the case resolver accepts (periodic cells need whole spacings)
        let k0 = (n as f64 / opts.max_particles as f64).sqrt().ceil() as u32;
        timed = (k0..k0 + 16).find_map(|k| {
            let coarse = dx * f64::from(k);
            let t = with_spacing(text, coarse)?;
            let c = case::parse(&t, file).ok()?;
            (c.derived.particles_estimate <= opts.max_particles).then_some((c, coarse))
        });
    }
    let coarsened = timed.is_some();
    let (case, dx) = match &timed {
        Some((c, d)) => (c, *d),
        None => (case, dx),
    };
    let mut solver = Solver::with_backend(case, opts.backend).map_err(EstimateError::Backend)?;
    let timing = time_steps(&mut solver, opts.max_steps, Some(opts.budget))?;
    Ok(Estimate {
        timing,
        dx,
        coarsened,
        backend: opts.backend,
    })
}

/// A duration in words: seconds, minutes, hours or days, two or three digits.
pub fn format_duration(seconds: f64) -> String {
    if !seconds.is_finite() {
        return "unknown".into();
    }
    let s = seconds.max(0.0);
    let (v, unit) = if s < 90.0 {
        (s, "s")
    } else if s < 90.0 * 60.0 {
        (s / 60.0, "min")
    } else if s < 48.0 * 3600.0 {
        (s / 3600.0, "h")
    } else {
        (s / 86400.0, "days")
    };
    if v < 10.0 {
        format!("{v:.1} {unit}")
    } else {
        format!("{v:.0} {unit}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const QUICK: &str = include_str!("../../../cases/dutsch-kc5-quick.toml");

    #[test]
    fn durations_read_in_the_right_unit() {
        assert_eq!(format_duration(3.24), "3.2 s");
        assert_eq!(format_duration(45.0), "45 s");
        assert_eq!(format_duration(600.0), "10 min");
        assert_eq!(format_duration(3.2 * 3600.0), "3.2 h");
        assert_eq!(format_duration(30.0 * 3600.0), "30 h");
        assert_eq!(format_duration(2.5 * 86400.0), "2.5 days");
        assert_eq!(format_duration(f64::NAN), "unknown");
    }

    #[test]
    fn a_short_timing_measures_a_positive_rate() {
        let case = case::parse(QUICK, "quick").unwrap();
        let mut solver = Solver::new(&case);
        let t = time_steps(&mut solver, 3, None).unwrap();
        assert_eq!(t.steps, 3);
        assert_eq!(t.particle_steps, 3.0 * t.particles as f64);
        assert!(t.rate() > 0.0 && t.threads >= 1, "{t:?}");
        // the phases account for the timed steps and for nothing before them
        let phases = t.profile.total().as_secs_f64();
        assert!(phases > 0.0 && phases <= t.wall_seconds, "{t:?}");
        assert!(t.profile.shares().contains("rates "), "{t:?}");
        // with a budget the timing stops once it is spent
        let t = time_steps(&mut solver, 1_000_000, Some(Duration::ZERO)).unwrap();
        assert_eq!(t.steps, 1);
    }

    #[test]
    fn a_large_case_is_timed_on_a_coarser_copy_that_keeps_its_cell_whole() {
        let case = case::parse(QUICK, "quick").unwrap();
        let n = case.derived.particles_estimate;
        let opts = EstimateOptions {
            budget: Duration::from_millis(20),
            max_particles: n / 3,
            ..Default::default()
        };
        let e = estimate_rate(&case, QUICK, "quick", &opts).unwrap();
        assert!(e.coarsened, "{e:?}");
        // an integer multiple of the case's spacing, with about a third of its particles
        let k = e.dx / case.numerics.dx;
        assert!((k - k.round()).abs() < 1e-9 && k >= 2.0, "{e:?}");
        assert!(e.timing.particles <= n / 3 + n / 20, "{e:?}");
        let e = estimate_rate(&case, QUICK, "quick", &EstimateOptions::default()).unwrap();
        assert!(!e.coarsened && e.dx == case.numerics.dx, "{e:?}");
        assert!(e.seconds(1e6) > 0.0);
    }

    #[test]
    fn spacing_is_set_in_the_text() {
        let t = with_spacing(QUICK, 0.25).unwrap();
        assert_eq!(case::parse(&t, "x").unwrap().numerics.dx, 0.25);
        assert!(with_spacing("not toml [", 0.1).is_none());
    }
}
