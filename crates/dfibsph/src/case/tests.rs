//! Case-file tests: the shipped cases load, and bad input is refused with a one-line
//! message that names the key.

use super::*;

const BASE: &str = r#"
[flow]
reynolds = 100
keulegan_carpenter = 10
froude = 0.35
[numerics]
dx = 0.1
[tank]
length = 20
height = 10
water_depth = 7
damping_length = 4
[[bodies]]
diameter = 1
center_x = 10
submergence = 0.5
[[gauges]]
x = 10
"#;

fn refusal(text: &str) -> String {
    let e = parse(text, "test.toml").expect_err("must be refused");
    let msg = e.to_string();
    assert!(!msg.contains('\n'), "message must be one line: {msg}");
    msg
}

fn with(extra_replace: &[(&str, &str)]) -> String {
    let mut t = BASE.to_string();
    for (a, b) in extra_replace {
        assert!(t.contains(a), "{a}");
        t = t.replacen(a, b, 1);
    }
    t
}

/// Every `.toml` under `cases/` (the validation cases included): a study file loads as a
/// study, every other file as a case.
#[test]
fn shipped_cases_load() {
    fn walk(dir: &std::path::Path, out: &mut Vec<std::path::PathBuf>) {
        for entry in std::fs::read_dir(dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                walk(&path, out);
            } else if path.extension().is_some_and(|e| e == "toml") {
                out.push(path);
            }
        }
    }
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../cases");
    let mut files = Vec::new();
    walk(&dir, &mut files);
    let (mut cases, mut studies, mut validation) = (0, 0, 0);
    for path in &files {
        let text = std::fs::read_to_string(path).unwrap();
        let is_study = toml::from_str::<toml::Table>(&text)
            .unwrap()
            .contains_key("grid");
        if is_study {
            crate::study::spec::load(path, &crate::study::StudyFlags::default())
                .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            studies += 1;
        } else {
            load(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            cases += 1;
        }
        validation += path.parent().unwrap().ends_with("validation") as usize;
    }
    assert!(cases >= 5 && studies >= 2 && validation >= 10, "{files:?}");
}

/// Defaults that depart from the paper are the validated settings: plain kernel
/// gradients (docs/method-notes.md) and a density band that lets a wall impact through.
#[test]
fn defaults_are_the_validated_settings() {
    let c = parse(BASE, "t").unwrap();
    assert_eq!(
        c.numerics.kernel_correction,
        crate::equations::correction::CorrectionMode::None
    );
    assert_eq!(c.numerics.density_ratio_band, [0.5, 2.0]);
}

/// A case without an oscillating body needs no KC; its analysis spans the run.
#[test]
fn a_case_without_a_period_needs_its_end_time() {
    let dam = "[flow]\nreynolds = 1000\nfroude = 1\n[numerics]\ndx = 0.05\n\
               [tank]\nlength = 4\nheight = 3\n[[fluid_blocks]]\nmin = [0, 0]\nmax = [1, 2]\n";
    let c = parse(&format!("{dam}[run]\nend_time = 6\n"), "t").unwrap();
    assert_eq!(c.flow.keulegan_carpenter, None);
    assert_eq!((c.derived.period, c.run.analysis_periods), (6.0, 1.0));
    let msg = refusal(dam);
    assert!(msg.starts_with("run.end_time:"), "{msg}");
    let msg = refusal(&format!("{dam}[run]\nperiods = 2\n"));
    assert!(msg.starts_with("run.periods:"), "{msg}");
    let msg = refusal(&BASE.replace("keulegan_carpenter = 10\n", ""));
    assert!(msg.starts_with("flow.keulegan_carpenter:"), "{msg}");
}

/// In a cell periodic in x, a body near the cell's ends is named as such, not as a
/// body near a side wall.
#[test]
fn body_at_the_end_of_a_periodic_cell_is_named_so() {
    let cell = "[flow]\nreynolds = 100\nkeulegan_carpenter = 5\n[numerics]\ndx = 0.1\n\
                [tank]\nlength = 6\nheight = 6\nperiodic_x = true\nperiodic_y = true\n\
                [[bodies]]\ndiameter = 1\ncenter = [0.9, 3]\n";
    let msg = refusal(cell);
    assert!(
        msg.starts_with("bodies[0].center:") && msg.contains("periodic cell"),
        "{msg}"
    );
    assert!(!msg.contains("side wall"), "{msg}");
}

#[test]
fn defaults_are_the_papers_values() {
    let c = parse(BASE, "t").unwrap();
    assert_eq!(c.numerics.h_over_dx, 1.2);
    assert_eq!(c.numerics.delta, 0.1);
    assert_eq!(c.numerics.sound_speed_factor, 10.0);
    assert_eq!(c.numerics.wall_layers, 3);
    // H/D = 0.5 below a 7 D still-water level: centre at 7 - 0.5 - 0.5
    assert!((c.bodies[0].center[1] - 6.0).abs() < 1e-12);
    assert!((c.derived.c0 - 10.0 * (7.0f64).sqrt() / 0.35).abs() < 1e-9);
    assert!((c.derived.period - 10.0).abs() < 1e-12);
    assert!((c.derived.gravity[1] + 1.0 / 0.35f64.powi(2)).abs() < 1e-12);
}

#[test]
fn resolved_case_is_valid_toml() {
    let c = parse(BASE, "t").unwrap();
    let text = c.resolved_text();
    let back: toml::Table = toml::from_str(&text).unwrap();
    assert!(back.contains_key("derived") && back.contains_key("bodies"));
}

/// A run's `case.resolved.toml` (derived values, centre and submergence, periods and end
/// time all written out) reads back as the case that wrote it.
#[test]
fn resolved_case_reads_back_as_the_same_case() {
    let text = parse(BASE, "t").unwrap().resolved_text();
    let again = parse(&text, "case.resolved.toml").unwrap();
    assert_eq!(again.resolved_text(), text);
}

/// A resolved file's `[derived]` is checked against what the rest computes: an edited
/// derived value, a case edited under a stale table, or a key that is not a derived
/// quantity is refused by name; the size estimates are not checked.
#[test]
fn recorded_derived_values_that_disagree_are_refused() {
    let text = parse(BASE, "t").unwrap().resolved_text();
    let c0 = parse(BASE, "t").unwrap().derived.c0;
    let edit = |from: &str, to: &str| {
        assert!(text.contains(from), "{from}");
        text.replacen(from, to, 1)
    };
    let msg = refusal(&edit(&format!("c0 = {c0}"), "c0 = 20.0"));
    assert!(
        msg.starts_with(&format!("derived.c0: 20.0 in the file, {c0} computed")),
        "{msg}"
    );
    let msg = refusal(&edit("dx = 0.1\n", "dx = 0.05\n"));
    assert!(
        msg.starts_with("derived.") && msg.contains("computed from the rest"),
        "{msg}"
    );
    let msg = refusal(&edit("[derived]\n", "[derived]\nc1 = 3.0\n"));
    assert!(
        msg.starts_with("derived.c1: is not a derived quantity"),
        "{msg}"
    );
    let estimate = parse(BASE, "t").unwrap().derived.particles_estimate;
    let cheaper = edit(
        &format!("particles_estimate = {estimate}"),
        "particles_estimate = 1",
    );
    assert_eq!(parse(&cheaper, "t").unwrap().resolved_text(), text);
}

#[test]
fn center_and_submergence_that_disagree_are_refused() {
    let msg = refusal(&with(&[("center_x = 10", "center = [10, 5.5]")]));
    assert_eq!(
        msg,
        "bodies[0].submergence: 0.5 puts the centre at y = 6, center at y = 5.5: give one of them"
    );
    // water depth 7 - H/D 0.5 - radius 0.5
    let agreeing = parse(&with(&[("center_x = 10", "center = [10, 6]")]), "t").unwrap();
    assert_eq!(agreeing.bodies[0].center, [10.0, 6.0]);
}

#[test]
fn unknown_key_is_refused_by_name() {
    let msg = refusal(&with(&[("dx = 0.1", "dx = 0.1\nsmoothing = 2")]));
    assert!(
        msg.contains("smoothing") && msg.starts_with("test.toml:"),
        "{msg}"
    );
}

#[test]
fn wrong_type_is_refused_with_line_and_key() {
    let msg = refusal(&with(&[("dx = 0.1", "dx = \"fine\"")]));
    assert!(
        msg.starts_with("test.toml:7: numerics.dx: invalid type: string \"fine\""),
        "{msg}"
    );
    let msg = refusal(&with(&[("dx = 0.1", "dx = 0.1\nspeed = 3")]));
    assert!(
        msg.starts_with("test.toml:8: numerics.speed: unknown field `speed`"),
        "{msg}"
    );
}

#[test]
fn negative_spacing_is_refused() {
    let msg = refusal(&with(&[("dx = 0.1", "dx = -0.1")]));
    assert_eq!(msg, "numerics.dx: must be positive, got -0.1");
}

#[test]
fn missing_required_key() {
    let msg = refusal(&with(&[("reynolds = 100\n", "")]));
    assert_eq!(msg, "flow.reynolds: is required");
}

#[test]
fn body_outside_the_tank_is_refused() {
    let msg = refusal(&with(&[("center_x = 10", "center_x = 19.8")]));
    assert!(msg.starts_with("bodies[0].center:"), "{msg}");
}

#[test]
fn body_not_covered_by_liquid_is_refused() {
    let msg = refusal(&with(&[(
        "center_x = 10\nsubmergence = 0.5",
        "center = [10, 6.8]",
    )]));
    assert!(msg.contains("not covered by liquid"), "{msg}");
}

#[test]
fn gauge_outside_the_tank_is_refused() {
    let msg = refusal(&with(&[("[[gauges]]\nx = 10", "[[gauges]]\nx = 25")]));
    assert!(msg.starts_with("gauges[0].x:"), "{msg}");
}

#[test]
fn case_too_large_is_refused() {
    let msg = refusal(&with(&[("dx = 0.1", "dx = 0.0005")]));
    assert!(
        msg.starts_with("numerics.dx:") && msg.contains("particles"),
        "{msg}"
    );
}

#[test]
fn periods_and_end_time_that_disagree_are_refused() {
    let msg = refusal(&format!("{BASE}\n[run]\nperiods = 2\nend_time = 5\n"));
    assert_eq!(
        msg,
        "run: periods = 2 (T = 10) and end_time = 5 differ: give one of them"
    );
    let agreeing = format!("{BASE}\n[run]\nperiods = 2\nend_time = 20\n");
    assert_eq!(parse(&agreeing, "t").unwrap().run.end_time, 20.0);
}

#[test]
fn unknown_shape_and_motion_are_refused() {
    let msg = refusal(&with(&[(
        "diameter = 1",
        "diameter = 1\nshape = \"square\"",
    )]));
    assert!(msg.starts_with("bodies[0].shape:"), "{msg}");
    let msg = refusal(&with(&[(
        "diameter = 1",
        "diameter = 1\nmotion = \"spin\"",
    )]));
    assert!(msg.starts_with("bodies[0].motion:"), "{msg}");
}

#[test]
fn periodic_axis_needs_whole_spacings() {
    let msg = refusal(&with(&[
        ("length = 20", "length = 20.05\nperiodic_x = true"),
        ("damping_length = 4", "damping_length = 0"),
    ]));
    assert!(msg.starts_with("tank.length:"), "{msg}");
    // damping layers on a periodic seam are a far-field frame: accepted
    parse(
        &with(&[("length = 20", "length = 20\nperiodic_x = true")]),
        "t.toml",
    )
    .unwrap();
}

#[test]
fn damping_frame_of_a_periodic_cell_must_fit_its_height() {
    let cell = |damping: f64| {
        format!(
            "[flow]\nreynolds = 100\nkeulegan_carpenter = 5\n[numerics]\ndx = 0.1\n\
             [tank]\nlength = 8\nheight = 6\nperiodic_x = true\nperiodic_y = true\n\
             damping_length = {damping}\n[[bodies]]\ndiameter = 1\ncenter = [4, 3]\n"
        )
    };
    parse(&cell(1.5), "t.toml").unwrap();
    let msg = refusal(&cell(3.5));
    assert!(msg.contains("height"), "{msg}");
    assert!(msg.starts_with("tank.damping_length:"), "{msg}");
}

#[test]
fn too_few_wall_layers_are_refused() {
    let msg = refusal(&with(&[("dx = 0.1", "dx = 0.1\nwall_layers = 2")]));
    assert!(msg.starts_with("numerics.wall_layers:"), "{msg}");
}

#[test]
fn unreadable_file_is_one_line() {
    let e = load(std::path::Path::new("/nonexistent/case.toml")).unwrap_err();
    assert!(e
        .to_string()
        .starts_with("/nonexistent/case.toml: cannot read"));
}

#[test]
fn a_file_that_is_not_utf8_is_bad_input_at_its_line() {
    let path = std::env::temp_dir().join(format!("dfibsph-not-utf8-{}.toml", std::process::id()));
    std::fs::write(&path, b"[case]\nname = \"a\"\n\xff\xfe = 1\n").unwrap();
    let e = load(&path).unwrap_err();
    std::fs::remove_file(&path).unwrap();
    assert!(!e.is_io(), "{e}");
    assert!(
        matches!(&e, CaseError::Syntax { line: 3, reason, .. } if reason.contains("not UTF-8")),
        "{e}"
    );
    let missing = load(std::path::Path::new("/nonexistent/case.toml")).unwrap_err();
    assert!(missing.is_io(), "{missing}");
}

#[test]
fn start_ramp_is_zero_or_at_least_half_a_period() {
    let ramp = |v: &str| {
        with(&[(
            "center_x = 10",
            &format!("center_x = 10\nramp_periods = {v}"),
        )])
    };
    let case = parse(&ramp("0"), "t.toml").unwrap();
    assert_eq!(case.bodies[0].ramp_periods, 0.0);
    assert_eq!(
        parse(&ramp("1.5"), "t.toml").unwrap().bodies[0].ramp_periods,
        1.5
    );
    assert_eq!(parse(BASE, "t.toml").unwrap().bodies[0].ramp_periods, 0.5);
    let msg = refusal(&ramp("0.3"));
    assert!(msg.starts_with("bodies[0].ramp_periods:"), "{msg}");
    let msg = refusal(&with(&[(
        "center_x = 10",
        "center_x = 10\nmotion = \"fixed\"\nramp_periods = 1",
    )]));
    assert!(msg.starts_with("bodies[0].ramp_periods:"), "{msg}");
}

const PERIODIC_KC5: &str = r#"
[flow]
reynolds = 100
keulegan_carpenter = 5
[numerics]
dx = 0.1
[tank]
length = 6
height = 6
periodic_x = true
periodic_y = true
[[bodies]]
diameter = 1
center = [3, 3]
"#;

#[test]
fn background_pressure_defaults_to_the_suction_estimate_without_a_free_surface() {
    // KC = 5: omega = 2 pi / 5, suction rho U (omega D / 2 + 3 U / 2)
    let want = std::f64::consts::PI / 5.0 + 1.5;
    let c = parse(PERIODIC_KC5, "t.toml").unwrap();
    assert!(!c.derived.free_surface);
    assert!((c.derived.suction_estimate - want).abs() < 1e-12);
    assert_eq!(c.numerics.background_pressure, c.derived.suction_estimate);
    let named = PERIODIC_KC5.replace("dx = 0.1", "dx = 0.1\nbackground_pressure = \"suction\"");
    assert_eq!(
        parse(&named, "t.toml")
            .unwrap()
            .numerics
            .background_pressure,
        c.numerics.background_pressure
    );
    let zero = PERIODIC_KC5.replace("dx = 0.1", "dx = 0.1\nbackground_pressure = 0");
    assert_eq!(
        parse(&zero, "t.toml").unwrap().numerics.background_pressure,
        0.0
    );
    // the resolved file records the number the rule gave
    let text = c.resolved_text();
    assert!(
        text.contains(&format!("background_pressure = {}", want)),
        "{text}"
    );
    // with a free surface the default stays 0
    assert_eq!(
        parse(BASE, "t.toml").unwrap().numerics.background_pressure,
        0.0
    );
}

#[test]
fn bad_background_pressure_is_refused() {
    for (value, why) in [
        ("-1", "must be >= 0"),
        ("\"vacuum\"", "must be a number >= 0 or \"suction\""),
        ("true", "expected a number >= 0 or \"suction\""),
    ] {
        let t = PERIODIC_KC5.replace(
            "dx = 0.1",
            &format!("dx = 0.1\nbackground_pressure = {value}"),
        );
        let msg = refusal(&t);
        assert!(
            msg.contains("background_pressure") && msg.contains(why),
            "{msg}"
        );
    }
    let fs = with(&[("dx = 0.1", "dx = 0.1\nbackground_pressure = \"suction\"")]);
    assert!(refusal(&fs).contains("needs a case without a free surface"));
    let fs = with(&[("dx = 0.1", "dx = 0.1\nbackground_pressure = 1")]);
    assert!(refusal(&fs).contains("must be 0 with a free surface"));
}

#[test]
fn body_no_slip_defaults_and_refusals() {
    use crate::equations::momentum::BodyNoSlip;
    let c = parse(BASE, "t.toml").unwrap();
    assert_eq!(c.numerics.body_no_slip, BodyNoSlip::Quadratic);
    assert_eq!(c.numerics.no_slip_max_factor, 3.0);
    // the viscous time-step limit is divided by the cap
    let plain = with(&[("dx = 0.1", "dx = 0.1\nbody_no_slip = \"plain\"")]);
    let p = parse(&plain, "t.toml").unwrap();
    assert!(
        (p.derived.dt_viscous - 3.0 * c.derived.dt_viscous).abs() < 1e-12 * p.derived.dt_viscous
    );
    // the linear continuation has the same viscous coupling cap
    let lin = with(&[("dx = 0.1", "dx = 0.1\nbody_no_slip = \"extrapolated\"")]);
    let l = parse(&lin, "t.toml").unwrap();
    assert_eq!(l.numerics.body_no_slip, BodyNoSlip::Extrapolated);
    assert_eq!(l.derived.dt_viscous, c.derived.dt_viscous);
    for (line, why) in [
        ("no_slip_max_factor = 0.5", "no_slip_max_factor"),
        ("no_slip_max_factor = \"big\"", "expected f64"),
        ("body_no_slip = \"mirror\"", "unknown variant"),
    ] {
        let t = with(&[("dx = 0.1", &format!("dx = 0.1\n{line}"))]);
        let msg = refusal(&t);
        assert!(msg.contains(why), "{line}: {msg}");
    }
}

#[test]
fn predictor_body_default_and_choices() {
    use crate::body::forcing::PredictorBody;
    let get = |line: &str| {
        let t = with(&[("dx = 0.1", &format!("dx = 0.1\n{line}"))]);
        parse(&t, "t.toml").unwrap().numerics.predictor_body
    };
    assert_eq!(
        parse(BASE, "t.toml").unwrap().numerics.predictor_body,
        PredictorBody::Paper
    );
    assert_eq!(get("predictor_body = \"rigid\""), PredictorBody::Rigid);
    assert_eq!(
        get("predictor_body = \"velocity\""),
        PredictorBody::Velocity
    );
    let old = with(&[("dx = 0.1", "dx = 0.1\npredictor_forcing = true")]);
    assert!(refusal(&old).contains("unknown field `predictor_forcing`"));
    let bad = with(&[("dx = 0.1", "dx = 0.1\npredictor_body = \"ahead\"")]);
    assert!(refusal(&bad).contains("unknown variant"));
}

#[test]
fn damping_rate_must_be_positive_and_needs_layers() {
    let case = |rate: &str, length: &str| {
        with(&[(
            "damping_length = 4",
            &format!("damping_length = {length}\ndamping_rate = {rate}"),
        )])
    };
    let c = parse(&case("2.5", "4"), "t.toml").unwrap();
    assert_eq!(c.tank.damping_rate, Some(2.5));
    for bad in ["0", "-1", "nan"] {
        let msg = refusal(&case(bad, "4"));
        assert!(
            msg.starts_with("tank.damping_rate: must be positive"),
            "{msg}"
        );
    }
    let msg = refusal(&case("2.5", "0"));
    assert!(
        msg.starts_with("tank.damping_rate: needs damping layers"),
        "{msg}"
    );
    // without it the layers keep the paper's factor per step
    assert_eq!(parse(&with(&[]), "t.toml").unwrap().tank.damping_rate, None);
}

#[test]
fn settling_is_off_unless_asked_for_and_its_keys_are_checked() {
    let c = parse(BASE, "test.toml").unwrap();
    assert_eq!((c.run.settle_time, c.run.settle_rate), (0.0, 0.0));
    assert!(!c.resolved_text().contains("settle"));
    let c = parse(&format!("{BASE}[run]\nsettle_time = 5\n"), "test.toml").unwrap();
    assert_eq!(
        (c.run.settle_time, c.run.settle_rate),
        (5.0, DEFAULT_SETTLE_RATE)
    );
    let steps = (c.run.end_time + 5.0) / c.derived.dt_estimate;
    assert_eq!(c.derived.steps_estimate, steps.ceil());
    let again = parse(&c.resolved_text(), "case.resolved.toml").unwrap();
    assert_eq!(
        (again.run.settle_time, again.run.settle_rate),
        (5.0, DEFAULT_SETTLE_RATE)
    );
    for (extra, key) in [
        ("settle_time = -1", "run.settle_time:"),
        (
            "settle_rate = 2",
            "run.settle_rate: needs run.settle_time > 0",
        ),
        (
            "settle_time = 5\nsettle_rate = 0",
            "run.settle_rate: must be positive",
        ),
    ] {
        let msg = refusal(&format!("{BASE}[run]\n{extra}\n"));
        assert!(msg.contains(key), "{msg}");
    }
}
