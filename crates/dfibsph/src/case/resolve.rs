//! Validation and resolution of a `CaseInput` into a `Case`.

use super::input::*;
use super::CaseError;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// A case with every default and derived value filled in; written to
/// `case.resolved.toml` by a run.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Case {
    pub case: CaseInfo,
    pub flow: ResolvedFlow,
    pub numerics: ResolvedNumerics,
    pub tank: ResolvedTank,
    pub run: ResolvedRun,
    pub derived: Derived,
    pub fluid_blocks: Vec<Block>,
    pub bodies: Vec<ResolvedBody>,
    pub gauges: Vec<GaugeSpec>,
    pub line_probes: Vec<LineProbeSpec>,
}

impl Case {
    /// The text of `case.resolved.toml`: what a run writes, what a study compares a run
    /// directory against, and what `case::parse` reads back as this same case.
    pub fn resolved_text(&self) -> String {
        toml::to_string(self).expect("a resolved case always serialises")
    }
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct CaseInfo {
    pub name: String,
    pub description: String,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ResolvedFlow {
    pub reynolds: f64,
    /// KC = U T / D; none for a case without an oscillating body.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub keulegan_carpenter: Option<f64>,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub froude: Option<f64>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ResolvedNumerics {
    pub dx: f64,
    pub h_over_dx: f64,
    pub delta: f64,
    pub cfl: f64,
    pub sound_speed_factor: f64,
    pub background_pressure: f64,
    pub correction_min_eigenvalue: f64,
    pub kernel_correction: crate::equations::correction::CorrectionMode,
    pub body_outline_offset: f64,
    pub forcing: crate::body::forcing::Forcing,
    /// How the body is filled with particles (body-fitted rings or the fluid lattice).
    pub body_layout: crate::body::BodyLayout,
    /// How the forced particles enter the Beeman predicted state.
    pub predictor_body: crate::body::forcing::PredictorBody,
    /// How the body's particles enter the viscous term next to fluid particles.
    pub body_no_slip: crate::equations::momentum::BodyNoSlip,
    /// Cap of the no-slip factor 1 + depth/distance (used unless body_no_slip = plain).
    pub no_slip_max_factor: f64,
    pub wall_layers: usize,
    pub density_ratio_band: [f64; 2],
    /// A time step below this stops the run as unstable.
    pub min_time_step: f64,
    pub max_particles: usize,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ResolvedTank {
    pub length: f64,
    pub height: f64,
    /// Still-water level (the top of the liquid at rest).
    pub water_depth: f64,
    pub lid: bool,
    pub damping_length: f64,
    /// The damping layers' relaxation rate at the wall, per unit time
    /// (`boundary::damping::Strength::Rate`); None: the paper's factor per step.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub damping_rate: Option<f64>,
    /// Periodic along x (no side walls) / along y (no bottom wall or lid).
    pub periodic_x: bool,
    pub periodic_y: bool,
}

#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct Block {
    pub min: [f64; 2],
    pub max: [f64; 2],
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum BodyMotion {
    Oscillate,
    Fixed,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ResolvedBody {
    pub name: String,
    pub shape: String,
    pub diameter: f64,
    pub center: [f64; 2],
    pub motion: BodyMotion,
    pub direction: [f64; 2],
    /// Length of the smooth start of the oscillation, in periods (0: impulsive start).
    pub ramp_periods: f64,
    /// H/D: still-water level to the top of the body, over D (free-surface cases).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub submergence: Option<f64>,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct ResolvedRun {
    pub end_time: f64,
    pub periods: f64,
    pub sample_every: f64,
    pub snapshot_every: f64,
    pub snapshot_start: f64,
    pub analysis_periods: f64,
    /// Simulated time between checkpoints; 0: none.
    pub checkpoint_every: f64,
    /// Time the liquid settles before t = 0, the bodies held at rest and every fluid
    /// velocity relaxed at `settle_rate` (`Solver::step_with`); 0: none (the paper's start).
    #[serde(default, skip_serializing_if = "is_zero")]
    pub settle_time: f64,
    /// Relaxation rate of the fluid velocities while settling, per unit time.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub settle_rate: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct GaugeSpec {
    pub name: String,
    pub x: f64,
}

#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct LineProbeSpec {
    pub name: String,
    pub x: f64,
    pub y: [f64; 2],
    pub points: usize,
    pub phases: Vec<f64>,
}

/// Quantities derived from the case (non-dimensional, D = 1st body's diameter, U = 1).
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Derived {
    pub reference_length: f64,
    pub velocity_amplitude: f64,
    pub period: f64,
    pub omega: f64,
    pub nu: f64,
    pub gravity: [f64; 2],
    pub h: f64,
    pub c0: f64,
    pub free_surface: bool,
    /// Still-water depth used in Eq. 13 for c0.
    pub depth_for_sound_speed: f64,
    /// The deepest suction of potential flow on an oscillating body's surface,
    /// rho U (omega D/2 + 3U/2) (`eos::potential_flow_suction`); 0 without a moving body.
    pub suction_estimate: f64,
    pub amplitude: f64,
    /// Viscous limit of the time step, 0.125 h^2 / (nu beta_max): the no-slip factor
    /// (at most `no_slip_max_factor`) raises the viscous coupling of a fluid particle
    /// next to a body by up to that factor.
    pub dt_viscous: f64,
    pub dt_estimate: f64,
    pub steps_estimate: f64,
    pub particles_estimate: usize,
    pub memory_estimate_bytes: f64,
}

fn err<T>(key: impl Into<String>, reason: impl Into<String>) -> Result<T, CaseError> {
    Err(CaseError::invalid(key, reason))
}

fn positive(key: &str, v: f64) -> Result<f64, CaseError> {
    if !v.is_finite() {
        return err(key, format!("must be a finite number, got {v}"));
    }
    if v <= 0.0 {
        return err(key, format!("must be positive, got {v}"));
    }
    Ok(v)
}

fn in_range(key: &str, v: f64, lo: f64, hi: f64) -> Result<f64, CaseError> {
    if !v.is_finite() || v < lo || v > hi {
        return err(key, format!("must lie in [{lo}, {hi}], got {v}"));
    }
    Ok(v)
}

fn required<T>(key: &str, v: Option<T>) -> Result<T, CaseError> {
    v.ok_or_else(|| CaseError::invalid(key, "is required"))
}

/// Bytes per particle, measured roughly: particle arrays, Beeman history, scratch, and a
/// neighbour list of ~40 entries of 12 bytes.
pub const BYTES_PER_PARTICLE: f64 = 1100.0;

impl CaseInput {
    /// Validate every section and fill in every default and derived value. Each section
    /// of the case file is resolved by its own function, in the order in which they
    /// depend on each other: flow and numerics, the tank, the flow's scales (from the
    /// first body), the bodies, the sound speed and background pressure, the run, the
    /// probes, and the size and time-step estimates.
    pub fn resolve(self) -> Result<Case, CaseError> {
        let recorded = self.derived;
        let info = self.case.unwrap_or_default();
        let flow_in = self.flow.unwrap_or_default();
        let num_in = self.numerics.unwrap_or_default();
        let bodies_in = self.bodies.unwrap_or_default();
        let oscillating = bodies_in
            .iter()
            .any(|b| b.motion.as_deref().unwrap_or("oscillate") == "oscillate");

        let flow = resolve_flow(&flow_in, oscillating)?;
        let num = resolve_numerics(&num_in)?;
        let (tank, blocks, free_surface) = resolve_tank(
            required("tank", self.tank)?,
            self.fluid_blocks.unwrap_or_default(),
            &num,
            flow.froude.is_some(),
        )?;
        let run_in = self.run.unwrap_or_default();
        let scales = flow_scales(&flow, &bodies_in, &run_in)?;

        let mut bodies = Vec::new();
        for (k, b) in bodies_in.into_iter().enumerate() {
            bodies.push(resolve_body(
                k,
                b,
                &BodyContext {
                    length: tank.length,
                    height: tank.height,
                    periodic_x: tank.periodic_x,
                    periodic_y: tank.periodic_y,
                    water_depth: tank.water_depth,
                    free_surface,
                    blocks: &blocks,
                    h: num.h,
                    dx: num.dx,
                    amplitude: scales.amplitude,
                },
            )?);
        }
        let sound = sound_scales(&bodies, &blocks, &tank, &num, &scales);
        let background_pressure = resolve_background_pressure(
            num_in.background_pressure,
            free_surface,
            sound.suction_estimate,
        )?;
        let run = resolve_run(&run_in, scales.period)?;
        let gauges = resolve_gauges(self.gauges.unwrap_or_default(), &tank, free_surface)?;
        let line_probes = resolve_line_probes(self.line_probes.unwrap_or_default(), &tank)?;
        let particles_estimate = estimate_particles(&tank, &blocks, &num);
        if particles_estimate > num.max_particles {
            return err(
                "numerics.dx",
                format!(
                    "gives about {particles_estimate} particles, more than numerics.max_particles = {}",
                    num.max_particles
                ),
            );
        }
        let viscous_factor = num
            .body_no_slip
            .factor_cap(num.no_slip_max_factor)
            .unwrap_or(1.0);
        let dt_viscous = 0.125 * num.h * num.h / (scales.nu * viscous_factor);
        let dt_estimate = (num.cfl * num.h / (sound.c0 + scales.u_amp)).min(dt_viscous);
        let min_time_step = num_in.min_time_step.unwrap_or(1e-3 * dt_estimate);
        if !min_time_step.is_finite() || min_time_step < 0.0 {
            return err(
                "numerics.min_time_step",
                format!("must be a finite number >= 0, got {min_time_step}"),
            );
        }

        let case = Case {
            case: CaseInfo {
                name: info.name.unwrap_or_else(|| "case".into()),
                description: info.description.unwrap_or_default(),
            },
            numerics: ResolvedNumerics {
                background_pressure,
                min_time_step,
                ..num.resolved
            },
            derived: Derived {
                reference_length: scales.reference_length,
                velocity_amplitude: scales.u_amp,
                period: scales.period,
                omega: scales.omega,
                nu: scales.nu,
                gravity: [0.0, -scales.g.unwrap_or(0.0)],
                h: num.h,
                c0: sound.c0,
                free_surface,
                depth_for_sound_speed: sound.depth,
                suction_estimate: sound.suction_estimate,
                amplitude: scales.amplitude,
                dt_viscous,
                dt_estimate,
                steps_estimate: ((run.end_time + run.settle_time) / dt_estimate).ceil(),
                particles_estimate,
                memory_estimate_bytes: particles_estimate as f64 * BYTES_PER_PARTICLE,
            },
            flow,
            tank,
            run,
            fluid_blocks: blocks,
            bodies,
            gauges,
            line_probes,
        };
        if let Some(recorded) = &recorded {
            check_recorded_derived(recorded, &case.derived)?;
        }
        Ok(case)
    }
}

/// The `[derived]` table of a run's case.resolved.toml is computed again from the rest
/// of the file, never read. A value there that differs from the computed one (a case
/// edited after the run, a derived value edited in the hope of setting it, or a version
/// that computes it otherwise) would make the file say one thing and run another, so it
/// is refused. The two size estimates are left out: they estimate this version's cost,
/// not the case.
fn check_recorded_derived(recorded: &toml::Table, derived: &Derived) -> Result<(), CaseError> {
    const ESTIMATES: [&str; 2] = ["particles_estimate", "memory_estimate_bytes"];
    let computed = toml::Table::try_from(derived).expect("the derived quantities form a table");
    for (key, value) in recorded {
        let field = format!("derived.{key}");
        let Some(want) = computed.get(key) else {
            return err(
                field,
                "is not a derived quantity ([derived] records what a run computed, and is checked, not read)",
            );
        };
        if !ESTIMATES.contains(&key.as_str()) && !same_value(value, want) {
            return err(
                field,
                format!(
                    "{value} in the file, {want} computed from the rest of it: [derived] is checked, not read; set the inputs, and remove the table after editing them"
                ),
            );
        }
    }
    Ok(())
}

/// Whether a recorded value is the computed one, numbers compared as `agree` does.
fn same_value(a: &toml::Value, b: &toml::Value) -> bool {
    use toml::Value::{Array, Float, Integer};
    match (a, b) {
        (Float(x), Float(y)) => agree(*x, *y),
        (Integer(i), Float(x)) | (Float(x), Integer(i)) => agree(*i as f64, *x),
        (Array(x), Array(y)) => {
            x.len() == y.len() && x.iter().zip(y).all(|(p, q)| same_value(p, q))
        }
        _ => a == b,
    }
}

/// `[flow]`. The Keulegan-Carpenter number sets the period; it may be left out only
/// when no body oscillates (a dam break, a tank at rest).
fn resolve_flow(flow: &FlowSection, oscillating: bool) -> Result<ResolvedFlow, CaseError> {
    let reynolds = positive("flow.reynolds", required("flow.reynolds", flow.reynolds)?)?;
    let keulegan_carpenter = match (flow.keulegan_carpenter, oscillating) {
        (Some(kc), _) => Some(positive("flow.keulegan_carpenter", kc)?),
        (None, false) => None,
        (None, true) => {
            return err(
                "flow.keulegan_carpenter",
                "is required when a body oscillates",
            )
        }
    };
    let froude = match flow.froude {
        Some(f) => Some(positive("flow.froude", f)?),
        None => None,
    };
    Ok(ResolvedFlow {
        reynolds,
        keulegan_carpenter,
        froude,
    })
}

/// `[numerics]` as far as it stands on its own; the background pressure and the
/// time-step floor need the rest of the case and are filled in by `resolve`.
struct NumericsParts {
    resolved: ResolvedNumerics,
    dx: f64,
    h: f64,
    cfl: f64,
    ssf: f64,
    body_no_slip: crate::equations::momentum::BodyNoSlip,
    no_slip_max_factor: f64,
    wall_layers: usize,
    max_particles: usize,
}

fn resolve_numerics(num: &NumericsSection) -> Result<NumericsParts, CaseError> {
    let dx = positive("numerics.dx", required("numerics.dx", num.dx)?)?;
    let h_over_dx = in_range("numerics.h_over_dx", num.h_over_dx.unwrap_or(1.2), 1.0, 3.0)?;
    let delta = in_range("numerics.delta", num.delta.unwrap_or(0.1), 0.0, 1.0)?;
    let cfl = in_range("numerics.cfl", num.cfl.unwrap_or(0.2), 1e-3, 1.0)?;
    let ssf = in_range(
        "numerics.sound_speed_factor",
        num.sound_speed_factor.unwrap_or(10.0),
        1.0,
        1000.0,
    )?;
    let min_eig = in_range(
        "numerics.correction_min_eigenvalue",
        num.correction_min_eigenvalue.unwrap_or(0.3),
        1e-3,
        1.0,
    )?;
    let outline_offset = in_range(
        "numerics.body_outline_offset",
        num.body_outline_offset.unwrap_or(0.5),
        0.0,
        1.0,
    )?;
    let no_slip_max = in_range(
        "numerics.no_slip_max_factor",
        num.no_slip_max_factor.unwrap_or(3.0),
        1.0,
        100.0,
    )?;
    let h = h_over_dx * dx;
    let min_layers = (2.0 * h / dx - 1e-9).ceil() as usize;
    let wall_layers = match num.wall_layers {
        None => min_layers,
        Some(n) if n >= min_layers as i64 && n <= 20 => n as usize,
        Some(n) => {
            return err(
                "numerics.wall_layers",
                format!("must be at least ceil(2h/dx) = {min_layers} (and at most 20) so no kernel is truncated by a wall, got {n}"),
            )
        }
    };
    let band = num.density_ratio_band.unwrap_or(DEFAULT_DENSITY_RATIO_BAND);
    if !(band[0].is_finite()
        && band[1].is_finite()
        && 0.0 < band[0]
        && band[0] < 1.0
        && band[1] > 1.0)
    {
        return err(
            "numerics.density_ratio_band",
            format!("must be [low, high] with 0 < low < 1 < high, got {band:?}"),
        );
    }
    let max_particles = match num.max_particles {
        None => 50_000_000,
        Some(n) if n > 0 => n as usize,
        Some(n) => {
            return err(
                "numerics.max_particles",
                format!("must be positive, got {n}"),
            )
        }
    };
    let body_no_slip = num.body_no_slip.unwrap_or_default();
    Ok(NumericsParts {
        resolved: ResolvedNumerics {
            dx,
            h_over_dx,
            delta,
            cfl,
            sound_speed_factor: ssf,
            background_pressure: 0.0,
            correction_min_eigenvalue: min_eig,
            kernel_correction: num.kernel_correction.unwrap_or(DEFAULT_KERNEL_CORRECTION),
            body_outline_offset: outline_offset,
            forcing: num.forcing.unwrap_or(crate::body::forcing::Forcing::Volume),
            body_layout: num.body_layout.unwrap_or_default(),
            predictor_body: num.predictor_body.unwrap_or_default(),
            body_no_slip,
            no_slip_max_factor: no_slip_max,
            wall_layers,
            density_ratio_band: band,
            min_time_step: 0.0,
            max_particles,
        },
        dx,
        h,
        cfl,
        ssf,
        body_no_slip,
        no_slip_max_factor: no_slip_max,
        wall_layers,
        max_particles,
    })
}

/// The kernel gradient where no case says otherwise: plain SPH gradients. The paper's
/// corrected gradient (Eq. 8) in the momentum equation moves c_d of the quick
/// validation case by +61 % (linear no-slip continuation; docs/method-notes.md,
/// "Kernel gradient correction: where the solver departs from the paper"); every
/// validated cylinder case runs without it.
pub const DEFAULT_KERNEL_CORRECTION: crate::equations::correction::CorrectionMode =
    crate::equations::correction::CorrectionMode::None;

/// rho/rho0 outside this band stops a run as unstable. At the paper's sound speed
/// (Mach <= 0.1) the density of a liquid in motion stays within a few per cent of rho0;
/// an impact on a wall (the dam break's surge front) raises it by tens of per cent for
/// a few steps (1.19 at dx = a/25), and a divergence runs through any bound. The band
/// lets impacts through and stops a density that has halved or doubled
/// (docs/method-notes.md, "Stability guard and particles leaving").
pub const DEFAULT_DENSITY_RATIO_BAND: [f64; 2] = [0.5, 2.0];

/// The fluid velocities' relaxation rate while the liquid settles (`run.settle_rate`), per
/// unit time: below twice the angular frequency of the waves the liquid's initial
/// adjustment sends out at depth 7 D (omega > 0.25 for wavelengths up to about 190 D), so
/// that they ring down as e^(-r t / 2) rather than creep back (docs/method-notes.md,
/// "Settling before the start").
pub const DEFAULT_SETTLE_RATE: f64 = 0.5;

/// `[tank]` and `[[fluid_blocks]]`: the tank, the liquid's blocks, and whether the
/// liquid has a free surface.
fn resolve_tank(
    tank: TankSection,
    fluid_blocks: Vec<FluidBlock>,
    num: &NumericsParts,
    gravity: bool,
) -> Result<(ResolvedTank, Vec<Block>, bool), CaseError> {
    let dx = num.dx;
    let length = positive("tank.length", required("tank.length", tank.length)?)?;
    let height = positive("tank.height", required("tank.height", tank.height)?)?;
    let lid = tank.lid.unwrap_or(false);
    let periodic_x = tank.periodic_x.unwrap_or(false);
    let periodic_y = tank.periodic_y.unwrap_or(false);
    let whole_spacings = |key: &str, l: f64| -> Result<(), CaseError> {
        let n = l / dx;
        if (n - n.round()).abs() > 1e-6 * n.max(1.0) {
            return err(
                key,
                format!("{l} must be a whole number of spacings dx = {dx} along a periodic axis"),
            );
        }
        if l < 6.0 * num.h {
            return err(
                key,
                format!("{l} is shorter than three kernel supports, too short to be periodic"),
            );
        }
        Ok(())
    };
    if periodic_x {
        whole_spacings("tank.length", length)?;
    }
    if periodic_y {
        whole_spacings("tank.height", height)?;
        if lid {
            return err("tank.lid", "cannot be combined with tank.periodic_y");
        }
        if gravity {
            return err(
                "tank.periodic_y",
                "cannot be combined with gravity (flow.froude)",
            );
        }
        // a water depth of the whole height is what a run's case.resolved.toml writes
        let partial = tank.water_depth.is_some_and(|d| !agree(d, height));
        if partial || !fluid_blocks.is_empty() {
            return err(
                "tank.periodic_y",
                "fills the tank: give neither tank.water_depth nor fluid_blocks",
            );
        }
    }
    let blocks = resolve_blocks(fluid_blocks, length, height)?;
    let water_depth = match (tank.water_depth, blocks.is_empty()) {
        (Some(d), _) => {
            let d = positive("tank.water_depth", d)?;
            if d > height {
                return err(
                    "tank.water_depth",
                    format!("{d} exceeds tank.height {height}"),
                );
            }
            d
        }
        (None, false) => blocks.iter().map(|b| b.max[1]).fold(0.0, f64::max),
        (None, true) if lid || periodic_y || !gravity => height,
        (None, true) => {
            return err(
                "tank.water_depth",
                "is required for a free-surface tank (no lid, gravity on) without fluid_blocks",
            )
        }
    };
    let damping_length = tank.damping_length.unwrap_or(0.0);
    if !damping_length.is_finite() || damping_length < 0.0 || 2.0 * damping_length >= length {
        return err(
            "tank.damping_length",
            format!("must be >= 0 and less than half the tank length, got {damping_length}"),
        );
    }
    if periodic_y && 2.0 * damping_length >= height {
        return err(
            "tank.damping_length",
            format!("must be less than half the tank height in a cell periodic in y, got {damping_length}"),
        );
    }
    let damping_rate = tank.damping_rate;
    if let Some(r) = damping_rate {
        if !(r.is_finite() && r > 0.0) {
            return err("tank.damping_rate", format!("must be positive, got {r}"));
        }
        if damping_length == 0.0 {
            return err(
                "tank.damping_rate",
                "needs damping layers (tank.damping_length > 0)",
            );
        }
    }
    let closed_and_full = lid && blocks.is_empty() && water_depth >= height;
    let free_surface = !(periodic_y || closed_and_full);
    if dx > 0.25 * height.min(length) {
        return err(
            "numerics.dx",
            format!("{dx} is too coarse for a tank of {length} x {height}"),
        );
    }
    let tank = ResolvedTank {
        length,
        height,
        water_depth,
        lid,
        damping_length,
        damping_rate,
        periodic_x,
        periodic_y,
    };
    Ok((tank, blocks, free_surface))
}

/// `[[fluid_blocks]]`: rectangles of liquid inside the tank.
fn resolve_blocks(
    fluid_blocks: Vec<FluidBlock>,
    length: f64,
    height: f64,
) -> Result<Vec<Block>, CaseError> {
    let blocks: Vec<Block> = fluid_blocks
        .into_iter()
        .map(|b| Block {
            min: b.min,
            max: b.max,
        })
        .collect();
    for (k, b) in blocks.iter().enumerate() {
        let key = format!("fluid_blocks[{k}]");
        if !(b.min.iter().chain(&b.max).all(|v| v.is_finite())) {
            return err(key, "min and max must be finite");
        }
        if b.min[0] >= b.max[0] || b.min[1] >= b.max[1] {
            return err(
                key,
                format!("min {:?} must be below and left of max {:?}", b.min, b.max),
            );
        }
        if b.min[0] < 0.0 || b.min[1] < 0.0 || b.max[0] > length || b.max[1] > height {
            return err(
                key,
                format!("must lie inside the tank [0, {length}] x [0, {height}]"),
            );
        }
    }
    Ok(blocks)
}

/// The flow's scales in the units of the case (D = the first body's diameter, U = 1).
struct FlowScales {
    reference_length: f64,
    u_amp: f64,
    period: f64,
    omega: f64,
    amplitude: f64,
    nu: f64,
    g: Option<f64>,
}

/// D, U, the period T = KC D / U and its derived values, nu = U D / Re and
/// g = U^2 / (Fr^2 D). Without an oscillating body (no KC) the "period" is the run's
/// length, which `run.end_time` must then give: the analysis spans the whole run.
fn flow_scales(
    flow: &ResolvedFlow,
    bodies: &[BodySection],
    run: &RunSection,
) -> Result<FlowScales, CaseError> {
    let reference_length = match bodies.first() {
        Some(b) => positive(
            "bodies[0].diameter",
            required("bodies[0].diameter", b.diameter)?,
        )?,
        None => 1.0,
    };
    let u_amp = 1.0;
    let period = match flow.keulegan_carpenter {
        Some(kc) => kc * reference_length / u_amp,
        None => {
            // with end_time beside it (a run's case.resolved.toml), periods must be 1:
            // `resolve_run` checks that
            if run.periods.is_some() && run.end_time.is_none() {
                return err(
                    "run.periods",
                    "needs a period (flow.keulegan_carpenter); give run.end_time instead",
                );
            }
            positive(
                "run.end_time",
                required("run.end_time", run.end_time).map_err(|_| {
                    CaseError::invalid(
                        "run.end_time",
                        "is required when the case has no period (no flow.keulegan_carpenter)",
                    )
                })?,
            )?
        }
    };
    let omega = 2.0 * PI / period;
    Ok(FlowScales {
        reference_length,
        u_amp,
        period,
        omega,
        amplitude: u_amp / omega,
        nu: u_amp * reference_length / flow.reynolds,
        g: flow
            .froude
            .map(|fr| u_amp * u_amp / (fr * fr * reference_length)),
    })
}

/// The sound speed (Eq. 13) and what it rests on.
struct SoundScales {
    c0: f64,
    depth: f64,
    suction_estimate: f64,
}

fn sound_scales(
    bodies: &[ResolvedBody],
    blocks: &[Block],
    tank: &ResolvedTank,
    num: &NumericsParts,
    scales: &FlowScales,
) -> SoundScales {
    let max_body_speed = if bodies.iter().any(|b| b.motion == BodyMotion::Oscillate) {
        scales.u_amp
    } else {
        0.0
    };
    let depth = if blocks.is_empty() {
        tank.water_depth
    } else {
        blocks
            .iter()
            .map(|b| b.max[1] - b.min[1])
            .fold(0.0, f64::max)
    };
    // without gravity the velocity scale is at least U (a fixed body in a moving fluid)
    let body_speed = if scales.g.is_some() {
        max_body_speed
    } else {
        max_body_speed.max(scales.u_amp)
    };
    let c0 = crate::equations::eos::sound_speed(num.ssf, scales.g, depth, body_speed);
    let suction_estimate = if max_body_speed > 0.0 {
        crate::equations::eos::potential_flow_suction(
            scales.u_amp,
            scales.omega,
            scales.reference_length,
        )
    } else {
        0.0
    };
    SoundScales {
        c0,
        depth,
        suction_estimate,
    }
}

/// Whether two values a file gives for one quantity agree, to the rounding of their
/// decimal form in a written file.
fn agree(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0)
}

/// `[run]`: the run's length and the intervals of samples, snapshots and checkpoints.
fn resolve_run(run: &RunSection, period: f64) -> Result<ResolvedRun, CaseError> {
    let end_time = match (run.periods, run.end_time) {
        (Some(p), None) => positive("run.periods", p)? * period,
        (None, Some(t)) => positive("run.end_time", t)?,
        // both, as a run's case.resolved.toml writes them: they must tell the same length
        (Some(p), Some(t)) => {
            let t = positive("run.end_time", t)?;
            if !agree(positive("run.periods", p)? * period, t) {
                return err(
                    "run",
                    format!(
                        "periods = {p} (T = {period}) and end_time = {t} differ: give one of them"
                    ),
                );
            }
            t
        }
        (None, None) => 6.0 * period,
    };
    if !end_time.is_finite() {
        return err(
            "run",
            format!("the run length {end_time} (period T = {period:?}) is not finite"),
        );
    }
    let periods = end_time / period;
    let sample_every = positive(
        "run.sample_every",
        run.sample_every.unwrap_or(period / 200.0),
    )?;
    let snapshot_every = run.snapshot_every.unwrap_or(period / 4.0);
    if !snapshot_every.is_finite() || snapshot_every < 0.0 {
        return err(
            "run.snapshot_every",
            format!("must be >= 0 (0: no snapshots), got {snapshot_every}"),
        );
    }
    let snapshot_start = run.snapshot_start.unwrap_or((end_time - period).max(0.0));
    if !snapshot_start.is_finite() || snapshot_start < 0.0 {
        return err(
            "run.snapshot_start",
            format!("must be >= 0, got {snapshot_start}"),
        );
    }
    let analysis_periods = run.analysis_periods.unwrap_or(3.0f64.min(periods));
    if !analysis_periods.is_finite() || analysis_periods <= 0.0 || analysis_periods > periods + 1e-9
    {
        return err(
            "run.analysis_periods",
            format!(
                "must be positive and at most the run's {periods} periods, got {analysis_periods}"
            ),
        );
    }
    let checkpoint_every = run.checkpoint_every.unwrap_or(period / 20.0);
    if !checkpoint_every.is_finite() || checkpoint_every < 0.0 {
        return err(
            "run.checkpoint_every",
            format!("must be >= 0 (0: no checkpoints), got {checkpoint_every}"),
        );
    }
    let (settle_time, settle_rate) = resolve_settling(run)?;
    Ok(ResolvedRun {
        end_time,
        periods,
        sample_every,
        snapshot_every,
        snapshot_start,
        analysis_periods,
        checkpoint_every,
        settle_time,
        settle_rate,
    })
}

/// `run.settle_time` (>= 0, default 0) and `run.settle_rate` (> 0, default
/// [`DEFAULT_SETTLE_RATE`], given only with a settle time).
fn resolve_settling(run: &RunSection) -> Result<(f64, f64), CaseError> {
    let time = run.settle_time.unwrap_or(0.0);
    if !time.is_finite() || time < 0.0 {
        return err(
            "run.settle_time",
            format!("must be >= 0 (0: no settling), got {time}"),
        );
    }
    if time == 0.0 {
        return match run.settle_rate {
            Some(_) => err("run.settle_rate", "needs run.settle_time > 0".to_string()),
            None => Ok((0.0, 0.0)),
        };
    }
    let rate = positive(
        "run.settle_rate",
        run.settle_rate.unwrap_or(DEFAULT_SETTLE_RATE),
    )?;
    Ok((time, rate))
}

/// `[[gauges]]`: free-surface elevation gauges.
fn resolve_gauges(
    sections: Vec<GaugeSection>,
    tank: &ResolvedTank,
    free_surface: bool,
) -> Result<Vec<GaugeSpec>, CaseError> {
    let length = tank.length;
    let mut gauges = Vec::new();
    for (k, gsec) in sections.into_iter().enumerate() {
        let key = format!("gauges[{k}].x");
        let x = required(&key, gsec.x)?;
        if !(x.is_finite() && x > 0.0 && x < length) {
            return err(key, format!("{x} lies outside the tank (0, {length})"));
        }
        if !free_surface {
            return err(
                format!("gauges[{k}]"),
                "needs a free surface (the tank is full and closed)",
            );
        }
        gauges.push(GaugeSpec {
            name: gsec.name.unwrap_or_else(|| format!("gauge{k}")),
            x,
        });
    }
    Ok(gauges)
}

/// `[[line_probes]]`: velocity and pressure along vertical lines at given phases.
fn resolve_line_probes(
    sections: Vec<LineProbeSection>,
    tank: &ResolvedTank,
) -> Result<Vec<LineProbeSpec>, CaseError> {
    let (length, height) = (tank.length, tank.height);
    let mut line_probes = Vec::new();
    for (k, l) in sections.into_iter().enumerate() {
        let key = |s: &str| format!("line_probes[{k}].{s}");
        let x = required(&key("x"), l.x)?;
        if !(x.is_finite() && x > 0.0 && x < length) {
            return err(key("x"), format!("{x} lies outside the tank (0, {length})"));
        }
        let y = required(&key("y"), l.y)?;
        if !(y[0].is_finite() && y[1].is_finite() && y[0] >= 0.0 && y[1] <= height && y[0] < y[1]) {
            return err(
                key("y"),
                format!("must be [y0, y1] with 0 <= y0 < y1 <= {height}, got {y:?}"),
            );
        }
        let points = l.points.unwrap_or(50);
        if !(2..=100_000).contains(&points) {
            return err(
                key("points"),
                format!("must be between 2 and 100000, got {points}"),
            );
        }
        let phases = l.phases.unwrap_or_else(|| vec![0.0]);
        if phases.is_empty()
            || phases
                .iter()
                .any(|p| !(p.is_finite() && (0.0..360.0).contains(p)))
        {
            return err(
                key("phases"),
                format!("must be a non-empty list of degrees in [0, 360), got {phases:?}"),
            );
        }
        line_probes.push(LineProbeSpec {
            name: l.name.unwrap_or_else(|| format!("line{k}")),
            x,
            y,
            points: points as usize,
            phases,
        });
    }
    Ok(line_probes)
}

/// Liquid and wall particles of the case, from their areas over dx^2.
fn estimate_particles(tank: &ResolvedTank, blocks: &[Block], num: &NumericsParts) -> usize {
    let dx = num.dx;
    let fluid_area = if blocks.is_empty() {
        tank.length * tank.water_depth
    } else {
        blocks
            .iter()
            .map(|b| (b.max[0] - b.min[0]) * (b.max[1] - b.min[1]))
            .sum()
    };
    let wall_band = num.wall_layers as f64 * dx;
    let horizontal_walls = if tank.periodic_y {
        0.0
    } else if tank.lid {
        2.0
    } else {
        1.0
    };
    let vertical_walls = if tank.periodic_x { 0.0 } else { 2.0 };
    let wall_area = (tank.length + 2.0 * wall_band) * wall_band * horizontal_walls
        + vertical_walls * tank.height * wall_band;
    ((fluid_area + wall_area) / (dx * dx)).round() as usize
}

/// `numerics.background_pressure`: a number >= 0, or `"suction"` for the potential-flow
/// suction estimate. Without a free surface the default is `"suction"`: with p_b = 0
/// the pressure behind the body goes negative and the tensile instability opens voids
/// there (docs/validation.md, "Negative pressure behind the body"). With a free surface
/// p_b must be 0 (p = 0 on the surface).
fn resolve_background_pressure(
    input: Option<super::input::BackgroundPressureInput>,
    free_surface: bool,
    suction_estimate: f64,
) -> Result<f64, CaseError> {
    use super::input::BackgroundPressureInput as In;
    const KEY: &str = "numerics.background_pressure";
    let value = match input {
        None if free_surface => 0.0,
        None => suction_estimate,
        Some(In::Rule(r)) if r == "suction" => {
            if free_surface {
                return err(
                    KEY,
                    "\"suction\" needs a case without a free surface (p = 0 there)",
                );
            }
            suction_estimate
        }
        Some(In::Rule(r)) => {
            return err(
                KEY,
                format!("must be a number >= 0 or \"suction\", got \"{r}\""),
            )
        }
        Some(In::Value(v)) => v,
    };
    if !value.is_finite() || value < 0.0 {
        return err(KEY, format!("must be >= 0, got {value}"));
    }
    if value > 0.0 && free_surface {
        return err(KEY, "must be 0 with a free surface (p = 0 there)");
    }
    Ok(value)
}

const GIB: f64 = 1024.0 * 1024.0 * 1024.0;

/// A warning when the case's estimated memory exceeds 80 % of the memory this machine
/// has free now (MemAvailable of /proc/meminfo, where there is one). Whether a case is
/// valid does not depend on the machine: only `numerics.max_particles` refuses a size.
pub fn memory_warning(case: &Case) -> Option<String> {
    let avail = available_memory_bytes()?;
    let need = case.derived.memory_estimate_bytes;
    (need > 0.8 * avail).then(|| {
        format!(
            "about {} particles need ~{:.1} GiB, and this machine has {:.1} GiB available",
            case.derived.particles_estimate,
            need / GIB,
            avail / GIB
        )
    })
}

/// MemAvailable from /proc/meminfo, where there is one.
fn available_memory_bytes() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kb: f64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024.0)
}

struct BodyContext<'a> {
    length: f64,
    height: f64,
    periodic_x: bool,
    periodic_y: bool,
    water_depth: f64,
    free_surface: bool,
    blocks: &'a [Block],
    h: f64,
    dx: f64,
    amplitude: f64,
}

fn resolve_body(k: usize, b: BodySection, cx: &BodyContext) -> Result<ResolvedBody, CaseError> {
    let key = |s: &str| format!("bodies[{k}].{s}");
    let shape = b.shape.unwrap_or_else(|| "circle".into());
    if shape != "circle" {
        return err(
            key("shape"),
            format!("unknown shape {shape:?} (known: \"circle\")"),
        );
    }
    let d = positive(&key("diameter"), required(&key("diameter"), b.diameter)?)?;
    if d < 4.0 * cx.dx {
        return err(
            key("diameter"),
            format!("{d} spans fewer than 4 particle spacings (dx = {})", cx.dx),
        );
    }
    let r = 0.5 * d;
    // the centre's depth below still water that a submergence H/D gives
    let depth_of = |s: f64| -> Result<f64, CaseError> {
        if !cx.free_surface {
            return err(
                key("submergence"),
                "needs a free surface (the tank is full and closed)",
            );
        }
        if !s.is_finite() || s <= 0.0 {
            return err(
                key("submergence"),
                format!("must be positive (H/D, still water to body top), got {s}"),
            );
        }
        Ok(cx.water_depth - s * d - r)
    };
    let (center, submergence) = match (b.center, b.center_x, b.submergence) {
        (Some(c), None, None) => (c, None),
        (None, Some(x), Some(s)) => ([x, depth_of(s)?], Some(s)),
        // both, as a run's case.resolved.toml writes them: they must put the body at the
        // same depth
        (Some(c), None, Some(s)) => {
            let y = depth_of(s)?;
            if !agree(y, c[1]) {
                return err(
                    key("submergence"),
                    format!(
                        "{s} puts the centre at y = {y}, center at y = {}: give one of them",
                        c[1]
                    ),
                );
            }
            (c, Some(s))
        }
        (Some(_), Some(_), _) => {
            return err(
                key("center"),
                "give either center or center_x with submergence, not both",
            )
        }
        (None, _, _) => {
            return err(
                key("center"),
                "is required (or center_x together with submergence)",
            )
        }
    };
    if !(center[0].is_finite() && center[1].is_finite()) {
        return err(key("center"), "must be finite");
    }
    let motion = match b.motion.as_deref().unwrap_or("oscillate") {
        "oscillate" => BodyMotion::Oscillate,
        "fixed" => BodyMotion::Fixed,
        other => {
            return err(
                key("motion"),
                format!("unknown motion {other:?} (known: \"oscillate\", \"fixed\")"),
            )
        }
    };
    let dir = b.direction.unwrap_or([1.0, 0.0]);
    let norm = (dir[0] * dir[0] + dir[1] * dir[1]).sqrt();
    if !(norm.is_finite() && norm > 0.0) {
        return err(
            key("direction"),
            format!("must be a non-zero vector, got {dir:?}"),
        );
    }
    let dir = [dir[0] / norm, dir[1] / norm];
    let ramp_periods = resolve_ramp(b.ramp_periods, motion, &key)?;
    // The swept extent of the body over its motion must stay inside the tank, clear of
    // the walls by one kernel support.
    let excursion = if motion == BodyMotion::Oscillate {
        cx.amplitude
    } else {
        0.0
    };
    let (ex, ey) = (excursion * dir[0].abs(), excursion * dir[1].abs());
    let clear = 2.0 * cx.h;
    let (x0, x1) = (center[0] - r - ex, center[0] + r + ex);
    if x0 < clear || x1 > cx.length - clear {
        let what = if cx.periodic_x {
            format!("crosses or comes within 2h of the ends x = 0 and x = {} of the periodic cell (a body may not straddle them)", cx.length)
        } else {
            "leaves the tank or comes within 2h of a side wall".to_string()
        };
        return err(
            key("center"),
            format!("the body (x from {x0:.3} to {x1:.3} over its motion) {what}"),
        );
    }
    let (y0, y1) = (center[1] - r - ey, center[1] + r + ey);
    if y0 < clear || y1 > cx.height - clear {
        let what = if cx.periodic_y {
            format!("crosses or comes within 2h of the ends y = 0 and y = {} of the periodic cell (a body may not straddle them)", cx.height)
        } else {
            "leaves the tank or comes within 2h of the bottom or top".to_string()
        };
        return err(
            key("center"),
            format!("the body (y from {y0:.3} to {y1:.3} over its motion) {what}"),
        );
    }
    let top = center[1] + r + ey;
    let covered = if cx.blocks.is_empty() {
        !cx.free_surface || top <= cx.water_depth - cx.dx
    } else {
        cx.blocks.iter().any(|bl| {
            center[0] - r - ex >= bl.min[0]
                && center[0] + r + ex <= bl.max[0]
                && center[1] - r - ey >= bl.min[1]
                && top <= bl.max[1] - cx.dx
        })
    };
    if !covered {
        return err(
            key("center"),
            format!("the body (top at y = {top:.3}) is not covered by liquid"),
        );
    }
    Ok(ResolvedBody {
        name: b.name.unwrap_or_else(|| format!("body{k}")),
        shape,
        diameter: d,
        center,
        motion,
        direction: dir,
        ramp_periods,
        submergence,
    })
}

/// The start ramp of an oscillating body, in periods: 0 (the paper's impulsive start) or at
/// least half a period, so that the ramped motion never outruns U (the sound-speed rule
/// rests on U). Default half a period.
fn resolve_ramp(
    value: Option<f64>,
    motion: BodyMotion,
    key: &dyn Fn(&str) -> String,
) -> Result<f64, CaseError> {
    const DEFAULT_RAMP_PERIODS: f64 = 0.5;
    match (motion, value) {
        // 0 is what a fixed body's case.resolved.toml holds, so it reads back
        (BodyMotion::Fixed, Some(0.0)) => Ok(0.0),
        (BodyMotion::Fixed, Some(_)) => err(
            key("ramp_periods"),
            "applies only to motion = \"oscillate\"",
        ),
        (BodyMotion::Fixed, None) => Ok(0.0),
        (BodyMotion::Oscillate, None) => Ok(DEFAULT_RAMP_PERIODS),
        (BodyMotion::Oscillate, Some(v)) if v == 0.0 || (v.is_finite() && v >= 0.5) => Ok(v),
        (BodyMotion::Oscillate, Some(v)) => err(
            key("ramp_periods"),
            format!("must be 0 (impulsive start) or at least 0.5 periods, got {v}"),
        ),
    }
}
