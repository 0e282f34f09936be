//! The weakly compressible liquid rings as sound in its water column, at nearly the
//! column's quarter-wave frequency c0 / (4 L) (`eos::quarter_wave_sound_frequency`), and
//! a summary leaves that frequency out of its spectral peaks (`summary::peak_band`).
//!
//! A fixed cylinder (D = 1, its top 1 D below the surface) in a still column 7 D deep
//! and 4 D wide (periodic in x), dx = 0.2 D: the start from rest sets the column ringing,
//! and the lift on the cylinder carries it. Measured: the lift peaks at 2.395 per unit
//! time with c0 = 10 sqrt(g L) and at 3.624 with 15 sqrt(g L), 0.887 and 0.895 of
//! c0 / (4 L): the frequency goes with c0 (ratio 1.513), so it is sound, not a frequency
//! of the flow, which would not move with c0. The study's tanks show the same ringing in
//! the lift at about 2.5 per unit time (docs/method-notes.md, "Sound in the water column").

use dfibsph::analysis::{peak_f_over_f0, spectrum};
use dfibsph::case;
use dfibsph::equations::eos::quarter_wave_sound_frequency;
use dfibsph::records::{read_rows, ForceRow, FORCE_HEADER};
use dfibsph::runner::{run, RunOptions};
use dfibsph::summary::{peak_band, resummarise};

fn column(sound_speed_factor: f64, periods: f64) -> case::Case {
    let text = format!(
        r#"
[case]
name = "column"
[flow]
reynolds = 100
keulegan_carpenter = 7
froude = 0.35
[numerics]
dx = 0.2
sound_speed_factor = {sound_speed_factor}
[tank]
length = 4
height = 10
water_depth = 7
periodic_x = true
[[bodies]]
name = "cylinder"
shape = "circle"
diameter = 1
center_x = 2
submergence = 1
motion = "fixed"
[run]
periods = {periods}
analysis_periods = {periods}
sample_every = 0.01
[[gauges]]
name = "above_cylinder"
x = 2
"#
    );
    case::parse(&text, "column").unwrap()
}

fn temp_dir(tag: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("dfibsph-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    dir
}

/// The frequency (per unit time) of the largest peak of the lift over the last 1.4
/// periods of a run of `c`, with no top to the band.
fn lift_peak(c: &case::Case) -> f64 {
    let dir = temp_dir(&format!("column-{}", c.numerics.sound_speed_factor));
    run(c, &RunOptions::new(&dir), |_| {}).unwrap();
    let rows: Vec<ForceRow> = read_rows(&dir.join("forces.csv"), FORCE_HEADER).unwrap();
    std::fs::remove_dir_all(&dir).unwrap();
    let t0 = rows.last().unwrap().t - 1.4 * c.derived.period;
    let (t, cl): (Vec<f64>, Vec<f64>) = rows
        .iter()
        .filter(|r| r.t >= t0)
        .map(|r| (r.t, r.cl))
        .unzip();
    let f0 = 1.0 / c.derived.period;
    f0 * peak_f_over_f0(&spectrum(&t, &cl, f0), [0.25, f64::INFINITY]).unwrap()
}

#[test]
fn a_still_water_column_rings_at_its_quarter_wave_sound_frequency() {
    let mut found = Vec::new();
    for factor in [10.0, 15.0] {
        let c = column(factor, 1.5);
        let f = lift_peak(&c);
        let quarter = quarter_wave_sound_frequency(c.derived.c0, c.tank.water_depth);
        eprintln!(
            "c0 = {:.3}: lift peak {f:.4} per unit time, c0/(4 L) = {quarter:.4}, ratio {:.4}",
            c.derived.c0,
            f / quarter
        );
        // measured 0.887 and 0.895; the band's top lies at 2/3 of c0/(4 L)
        assert!((0.85..0.95).contains(&(f / quarter)), "{f} vs {quarter}");
        assert!(f * c.derived.period > peak_band(&c)[1]);
        found.push(f);
    }
    // the frequency goes with c0 (measured 1.513)
    let ratio = found[1] / found[0];
    assert!((ratio - 1.5).abs() < 0.02, "f ratio {ratio}");
}

/// `resummarise` reads a finished run's records and gives back its summary.json byte
/// for byte (the run's own statistics kept, the analysis done again).
#[test]
fn a_summary_written_again_from_the_records_is_the_runs_own() {
    let c = column(10.0, 0.3);
    let dir = temp_dir("resummarise");
    run(&c, &RunOptions::new(&dir), |_| {}).unwrap();
    let written = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let again = serde_json::to_string_pretty(&resummarise(&dir).unwrap()).unwrap();
    assert_eq!(written, again);
    std::fs::remove_dir_all(&dir).unwrap();
}
