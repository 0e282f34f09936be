//! What the host and the kernels of `step.wgsl` agree on: the slots of the scalar
//! parameters, of a body's row, of the results and counters, and the scheme options
//! fixed at compile time. `header` writes them as WGSL constants ahead of the kernels,
//! so that each index has one definition, here.

use dfibsph::equations::correction::{CorrectionMode, RENORMALISATION_MIN_EIGENVALUE};
use dfibsph::equations::momentum::BodyNoSlip;
use std::fmt::Write;

/// Invocations per workgroup.
pub const WG: u32 = 256;

/// Slots of the f64 parameters (`fp`).
pub mod f {
    pub const H: usize = 0;
    pub const INV_H: usize = 1;
    pub const NORM: usize = 2;
    pub const SUPPORT: usize = 3;
    pub const SUPPORT2: usize = 4;
    pub const C0: usize = 5;
    pub const DELTA: usize = 6;
    pub const NU: usize = 7;
    pub const GRAVITY_X: usize = 8;
    pub const GRAVITY_Y: usize = 9;
    pub const MIN_EIGENVALUE: usize = 10;
    pub const NO_SLIP_MAX_FACTOR: usize = 11;
    pub const BACKGROUND: usize = 12;
    pub const ORIGIN_X: usize = 13;
    pub const ORIGIN_Y: usize = 14;
    pub const CELL_X: usize = 15;
    pub const CELL_Y: usize = 16;
    pub const PERIOD_X: usize = 17;
    pub const PERIOD_Y: usize = 18;
    pub const LO_X: usize = 19;
    pub const LO_Y: usize = 20;
    pub const HI_X: usize = 21;
    pub const HI_Y: usize = 22;
    pub const DT: usize = 23;
    pub const BAND_LO: usize = 24;
    pub const BAND_HI: usize = 25;
    /// Damping layers, four slots each: axis, inner edge, wall, and the strength: the
    /// rate times the step (`Strength::Rate`), or -1 for the paper's factor per step.
    pub const LAYERS: usize = 26;
    pub const LAYER_SLOTS: usize = 4;
    pub const MAX_LAYERS: usize = 8;
    pub const LEN: usize = LAYERS + LAYER_SLOTS * MAX_LAYERS;
    pub const NAMES: [(&str, usize); 28] = [
        ("H", H),
        ("INV_H", INV_H),
        ("NORM", NORM),
        ("SUPPORT", SUPPORT),
        ("SUPPORT2", SUPPORT2),
        ("C0", C0),
        ("DELTA", DELTA),
        ("NU", NU),
        ("GRAVITY_X", GRAVITY_X),
        ("GRAVITY_Y", GRAVITY_Y),
        ("MIN_EIGENVALUE", MIN_EIGENVALUE),
        ("NO_SLIP_MAX_FACTOR", NO_SLIP_MAX_FACTOR),
        ("BACKGROUND", BACKGROUND),
        ("ORIGIN_X", ORIGIN_X),
        ("ORIGIN_Y", ORIGIN_Y),
        ("CELL_X", CELL_X),
        ("CELL_Y", CELL_Y),
        ("PERIOD_X", PERIOD_X),
        ("PERIOD_Y", PERIOD_Y),
        ("LO_X", LO_X),
        ("LO_Y", LO_Y),
        ("HI_X", HI_X),
        ("HI_Y", HI_Y),
        ("DT", DT),
        ("BAND_LO", BAND_LO),
        ("BAND_HI", BAND_HI),
        ("LAYERS", LAYERS),
        ("LAYER_SLOTS", LAYER_SLOTS),
    ];
}

/// Slots of the u32 parameters (`ip`).
pub mod i {
    pub const N: usize = 0;
    pub const NX: usize = 1;
    pub const NY: usize = 2;
    pub const N_CELLS: usize = 3;
    pub const N_BODIES: usize = 4;
    pub const N_LAYERS: usize = 5;
    pub const STAGE: usize = 6;
    pub const N_BLOCKS: usize = 7;
    pub const IMPOSE_VELOCITY: usize = 8;
    pub const MOVE_RIGIDLY: usize = 9;
    pub const FORCING: usize = 10;
    pub const LEN: usize = 11;
    pub const NAMES: [(&str, usize); 11] = [
        ("N", N),
        ("NX", NX),
        ("NY", NY),
        ("N_CELLS", N_CELLS),
        ("N_BODIES", N_BODIES),
        ("N_LAYERS", N_LAYERS),
        ("STAGE", STAGE),
        ("N_BLOCKS", N_BLOCKS),
        ("IMPOSE_VELOCITY", IMPOSE_VELOCITY),
        ("MOVE_RIGIDLY", MOVE_RIGIDLY),
        ("FORCING", FORCING),
    ];
}

/// A body's row in `bodies`: centre, velocity, acceleration (at the state the kernels
/// see), radius; and the step's body velocity u_s(t + dt) and displacement dx_s.
pub mod body {
    pub const CENTRE: usize = 0;
    pub const VELOCITY: usize = 2;
    pub const ACCELERATION: usize = 4;
    pub const RADIUS: usize = 6;
    pub const U_NEW: usize = 8;
    pub const DX: usize = 10;
    pub const STRIDE: usize = 16;
}

/// Rows (vec4 of f64) of `results`: the maxima, then one row per body force.
pub const RESULT_MAX: usize = 0;
pub const RESULT_FORCES: usize = 1;
/// Slots of `counters`: the lowest bad id, the removed particles per kind, the captured.
pub const COUNTER_BAD: usize = 0;
pub const COUNTER_REMOVED: usize = 1;
pub const COUNTER_CAPTURED: usize = 4;
pub const N_COUNTERS: usize = 5;

pub const STAGE_PREDICTED: u32 = 0;
pub const STAGE_NEW: u32 = 1;
pub const FORCING_BODY_PARTICLES: u32 = 0;
pub const FORCING_VOLUME: u32 = 1;

fn correction_mode(m: CorrectionMode) -> u32 {
    match m {
        CorrectionMode::All => 0,
        CorrectionMode::OutsideBodies => 1,
        CorrectionMode::AwayFromBodies => 2,
        CorrectionMode::None => 3,
    }
}

fn no_slip(m: BodyNoSlip) -> u32 {
    match m {
        BodyNoSlip::Extrapolated => 0,
        BodyNoSlip::Quadratic => 1,
        BodyNoSlip::Plain => 2,
    }
}

/// The WGSL constants the kernels are compiled with: every index above, and the scheme
/// options, so that no kernel branches on a setting at run time.
pub fn header(mode: CorrectionMode, slip: BodyNoSlip) -> String {
    let mut s = String::new();
    let mut u = |name: &str, v: u32| writeln!(s, "const {name}: u32 = {v}u;").unwrap();
    u("WG", WG);
    for (name, k) in f::NAMES {
        u(&format!("F_{name}"), k as u32);
    }
    for (name, k) in i::NAMES {
        u(&format!("I_{name}"), k as u32);
    }
    u("B_CENTRE", body::CENTRE as u32);
    u("B_VELOCITY", body::VELOCITY as u32);
    u("B_ACCELERATION", body::ACCELERATION as u32);
    u("B_RADIUS", body::RADIUS as u32);
    u("B_U_NEW", body::U_NEW as u32);
    u("B_DX", body::DX as u32);
    u("BODY_STRIDE", body::STRIDE as u32);
    u("RESULT_MAX", RESULT_MAX as u32);
    u("RESULT_FORCES", RESULT_FORCES as u32);
    u("COUNTER_BAD", COUNTER_BAD as u32);
    u("COUNTER_REMOVED", COUNTER_REMOVED as u32);
    u("COUNTER_CAPTURED", COUNTER_CAPTURED as u32);
    u("STAGE_NEW", STAGE_NEW);
    u("FORCING_VOLUME", FORCING_VOLUME);
    u(
        "MODE_OUTSIDE_BODIES",
        correction_mode(CorrectionMode::OutsideBodies),
    );
    u(
        "MODE_AWAY_FROM_BODIES",
        correction_mode(CorrectionMode::AwayFromBodies),
    );
    u("MODE_NONE", correction_mode(CorrectionMode::None));
    u("CORRECTION_MODE", correction_mode(mode));
    u("NO_SLIP_QUADRATIC", no_slip(BodyNoSlip::Quadratic));
    u("NO_SLIP_PLAIN", no_slip(BodyNoSlip::Plain));
    u("NO_SLIP", no_slip(slip));
    writeln!(
        s,
        "const RENORMALISATION_MIN_EIGENVALUE: f64 = {:?}lf;",
        RENORMALISATION_MIN_EIGENVALUE
    )
    .unwrap();
    s
}
