//! The case file as written: every key optional where it has a default. Unknown keys
//! are refused (`deny_unknown_fields`), so a misspelt key is an error, not a silent default.

use serde::Deserialize;

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseInput {
    pub case: Option<CaseSection>,
    pub flow: Option<FlowSection>,
    pub numerics: Option<NumericsSection>,
    pub tank: Option<TankSection>,
    pub fluid_blocks: Option<Vec<FluidBlock>>,
    pub bodies: Option<Vec<BodySection>>,
    pub run: Option<RunSection>,
    pub gauges: Option<Vec<GaugeSection>>,
    pub line_probes: Option<Vec<LineProbeSection>>,
    /// The derived quantities a run's `case.resolved.toml` records, so that such a file
    /// runs again as a case. They are computed again from the rest and checked against
    /// these (`check_recorded_derived`), never read.
    pub derived: Option<toml::Table>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CaseSection {
    pub name: Option<String>,
    pub description: Option<String>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FlowSection {
    pub reynolds: Option<f64>,
    pub keulegan_carpenter: Option<f64>,
    pub froude: Option<f64>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NumericsSection {
    pub dx: Option<f64>,
    pub h_over_dx: Option<f64>,
    pub delta: Option<f64>,
    pub cfl: Option<f64>,
    pub sound_speed_factor: Option<f64>,
    pub background_pressure: Option<BackgroundPressureInput>,
    pub correction_min_eigenvalue: Option<f64>,
    pub kernel_correction: Option<crate::equations::correction::CorrectionMode>,
    pub body_outline_offset: Option<f64>,
    pub forcing: Option<crate::body::forcing::Forcing>,
    pub body_layout: Option<crate::body::BodyLayout>,
    pub predictor_body: Option<crate::body::forcing::PredictorBody>,
    pub body_no_slip: Option<crate::equations::momentum::BodyNoSlip>,
    pub no_slip_max_factor: Option<f64>,
    pub wall_layers: Option<i64>,
    pub density_ratio_band: Option<[f64; 2]>,
    pub min_time_step: Option<f64>,
    pub max_particles: Option<i64>,
}

/// `numerics.background_pressure`: a number, or the name of a rule (`"suction"`).
#[derive(Debug, Clone)]
pub enum BackgroundPressureInput {
    Value(f64),
    Rule(String),
}

impl<'de> Deserialize<'de> for BackgroundPressureInput {
    fn deserialize<D: serde::Deserializer<'de>>(d: D) -> Result<Self, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = BackgroundPressureInput;
            fn expecting(&self, f: &mut std::fmt::Formatter) -> std::fmt::Result {
                f.write_str("a number >= 0 or \"suction\" for numerics.background_pressure")
            }
            fn visit_f64<E>(self, v: f64) -> Result<Self::Value, E> {
                Ok(BackgroundPressureInput::Value(v))
            }
            fn visit_i64<E>(self, v: i64) -> Result<Self::Value, E> {
                Ok(BackgroundPressureInput::Value(v as f64))
            }
            fn visit_u64<E>(self, v: u64) -> Result<Self::Value, E> {
                Ok(BackgroundPressureInput::Value(v as f64))
            }
            fn visit_str<E>(self, v: &str) -> Result<Self::Value, E> {
                Ok(BackgroundPressureInput::Rule(v.to_owned()))
            }
        }
        d.deserialize_any(V)
    }
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TankSection {
    pub length: Option<f64>,
    pub height: Option<f64>,
    pub water_depth: Option<f64>,
    pub lid: Option<bool>,
    pub damping_length: Option<f64>,
    pub damping_rate: Option<f64>,
    pub periodic_x: Option<bool>,
    pub periodic_y: Option<bool>,
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FluidBlock {
    pub min: [f64; 2],
    pub max: [f64; 2],
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BodySection {
    pub name: Option<String>,
    pub shape: Option<String>,
    pub diameter: Option<f64>,
    pub center: Option<[f64; 2]>,
    pub center_x: Option<f64>,
    pub submergence: Option<f64>,
    pub motion: Option<String>,
    pub direction: Option<[f64; 2]>,
    pub ramp_periods: Option<f64>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunSection {
    pub periods: Option<f64>,
    pub end_time: Option<f64>,
    pub sample_every: Option<f64>,
    pub snapshot_every: Option<f64>,
    pub snapshot_start: Option<f64>,
    pub analysis_periods: Option<f64>,
    pub checkpoint_every: Option<f64>,
    pub settle_time: Option<f64>,
    pub settle_rate: Option<f64>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaugeSection {
    pub name: Option<String>,
    pub x: Option<f64>,
}

#[derive(Debug, Clone, Default, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LineProbeSection {
    pub name: Option<String>,
    pub x: Option<f64>,
    pub y: Option<[f64; 2]>,
    pub points: Option<i64>,
    pub phases: Option<Vec<f64>>,
}
