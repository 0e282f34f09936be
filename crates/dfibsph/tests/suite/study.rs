//! Studies: every shipped case and study file resolves, expansion of the shipped paper
//! study, one-line errors for bad study files, a coarse two-case study run end to end
//! (study.csv, figures, report.md), resuming after an interruption, and failing cases
//! reported while the rest go on.

use dfibsph::analysis::waves::LinearWave;
use dfibsph::study::{self, run_study, Event, StudyOptions};
use std::path::{Path, PathBuf};
use std::time::Duration;

/// A tiny free-surface case (about a second on one core).
const TINY_BASE: &str = include_str!("../data/tiny-study-base.toml");

const TINY_STUDY: &str = r#"
[study]
name = "tiny"
base_case = "base.toml"
snapshots_per_period = 8
[grid]
keulegan_carpenter = [1, 1.5]
submergence = [0.5]
"#;

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("dfibsph-study-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Write the tiny base case and `study` into a fresh directory; the study file's path.
fn tiny(name: &str, study: &str) -> PathBuf {
    let d = temp(name);
    std::fs::write(d.join("base.toml"), TINY_BASE).unwrap();
    std::fs::write(d.join("study.toml"), study).unwrap();
    d.join("study.toml")
}

fn opts(out: &Path) -> StudyOptions {
    StudyOptions {
        jobs: 2,
        threads: 2,
        ..StudyOptions::new(out)
    }
}

fn csv_rows(out: &Path) -> Vec<Vec<String>> {
    let text = std::fs::read_to_string(out.join("study.csv")).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap(), study::table::CSV_HEADER);
    lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect()
}

fn png_size(path: &Path) -> (u32, u32) {
    let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let r = png::Decoder::new(std::io::Cursor::new(bytes))
        .read_info()
        .unwrap();
    let info = r.info();
    (info.width, info.height)
}

/// Every `.toml` below `cases/` (the examples, the paper's study, the validation and
/// tank-check files) reads and resolves: a study file to all its cases, a case file to
/// its case. A change of the formats that leaves a shipped file behind fails here. Each
/// case, as its run writes it to `case.resolved.toml`, reads back as the same case.
#[test]
fn every_shipped_case_and_study_file_resolves() {
    let root = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../../cases"));
    let mut dirs = vec![root.to_path_buf()];
    let (mut cases, mut studies) = (0, 0);
    while let Some(dir) = dirs.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                dirs.push(path);
                continue;
            }
            if path.extension().and_then(|e| e.to_str()) != Some("toml") {
                continue;
            }
            let text = dfibsph::case::read_text(&path).unwrap();
            if study::is_study_text(&text) {
                let s = study::load(&path, &study::StudyFlags::default())
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                assert!(!s.cases.is_empty(), "{}: no cases", path.display());
                for c in &s.cases {
                    assert_reads_back(&c.case, &format!("{} {}", path.display(), c.name));
                }
                studies += 1;
            } else {
                let case = dfibsph::case::parse(&text, &path.display().to_string())
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                assert_reads_back(&case, &path.display().to_string());
                cases += 1;
            }
        }
    }
    // cases/ holds both kinds; a walk that found none of one kind has gone wrong
    assert!(
        cases >= 10 && studies >= 10,
        "{cases} case files, {studies} study files"
    );
}

/// `case` as a run writes it to `case.resolved.toml` parses as a case file again, to the
/// same resolved case.
fn assert_reads_back(case: &dfibsph::case::Case, what: &str) {
    let text = case.resolved_text();
    let again = dfibsph::case::parse(&text, "case.resolved.toml")
        .unwrap_or_else(|e| panic!("{what}: its case.resolved.toml: {e}"));
    assert_eq!(again.resolved_text(), text, "{what}");
}

#[test]
fn paper_study_expands_to_the_paper_grid() {
    let path = Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../cases/paper-study.toml"
    ));
    let s = study::load(path, &study::StudyFlags::default()).unwrap();
    assert_eq!(s.cases.len(), 15);
    assert_eq!(s.cases[0].name, "kc3-h0.5");
    assert_eq!(s.cases[14].name, "kc10-h2");
    assert_eq!(s.cases[1].name, "kc3-h0.75");
    for c in &s.cases {
        let case = &c.case;
        let t = c.keulegan_carpenter; // T = KC D / U with D = U = 1
        assert!((case.derived.period - t).abs() < 1e-12, "{}", c.name);
        assert!((case.run.end_time - 10.0 * t).abs() < 1e-9);
        assert_eq!(case.run.analysis_periods, 5.0);
        assert!((case.run.sample_every - t / 200.0).abs() < 1e-12);
        assert!((case.run.snapshot_every - t / 4.0).abs() < 1e-12);
        assert!((case.run.snapshot_start - 9.0 * t).abs() < 1e-9);
        assert_eq!(case.bodies[0].submergence, Some(c.submergence));
        // the top of the cylinder H below the still-water level 7
        let top = case.bodies[0].center[1] + 0.5;
        assert!((7.0 - top - c.submergence).abs() < 1e-12);
        assert_eq!(case.numerics.dx, 0.04);
        // [layout]: layers 1.5 L wide at KC = 3 and 3 L at KC = 7 and 10; 12 gauges a
        // side over half a wavelength, from 7 D to 7 D + L/2 at KC = 3 and from 12 D to
        // 12 D + L/2 at KC = 7 and 10, 2 D to the layer, the body in the middle; L from
        // omega^2 = g k tanh(k h); at KC = 10 the liquid settles for 2 periods
        let l = LinearWave::of_period(t, 1.0 / 0.35f64.powi(2), 7.0)
            .unwrap()
            .wavelength;
        let (width, inner, spacing, settle) = if c.keulegan_carpenter == 3.0 {
            (1.5, 7.0, 0.5, 0.0)
        } else if c.keulegan_carpenter == 7.0 {
            (3.0, 12.0, 0.5, 0.0)
        } else {
            (3.0, 12.0, 0.5, 2.0 * t)
        };
        assert_eq!(case.run.settle_time, settle, "{}", c.name);
        // the layers relax at 4 omega at KC = 3 and 7 and at 2 omega at KC = 10
        let rate = if c.keulegan_carpenter == 10.0 {
            2.0
        } else {
            4.0
        };
        let got = case.tank.damping_rate.expect("a rate layer");
        let want = rate * case.derived.omega;
        assert!((got - want).abs() < 1e-12, "{}: {got}", c.name);
        let outer = inner + spacing * l;
        let half = outer + 2.0 + width * l;
        assert!((case.tank.length - 2.0 * half).abs() < 1e-9, "{}", c.name);
        assert!((case.tank.damping_length - width * l).abs() < 1e-9);
        let x0 = case.bodies[0].center[0];
        assert!((x0 - half).abs() < 1e-9);
        let at: Vec<(&str, f64)> = case
            .gauges
            .iter()
            .map(|g| (g.name.as_str(), g.x - x0))
            .collect();
        assert_eq!(at.len(), 25);
        assert_eq!(at[0], ("above_cylinder", 0.0));
        let (left, right) = at[1..].split_at(12);
        for (j, (&(ln, lx), &(rn, rx))) in left.iter().rev().zip(right).enumerate() {
            let d = inner + (outer - inner) * j as f64 / 11.0;
            let name = match j {
                0 => "inner".to_string(),
                11 => "outer".to_string(),
                _ => format!("row_{j:02}"),
            };
            assert_eq!(
                (ln, rn),
                (&*format!("left_{name}"), &*format!("right_{name}"))
            );
            assert!(
                (lx + d).abs() < 1e-9 && (rx - d).abs() < 1e-9,
                "{ln}: {lx}, {rx}"
            );
        }
        assert_eq!(case.case.name, c.name);
    }
    // the wavelengths at KC = 3, 7, 10 are about 12, 47 and 71 D
    let lengths: Vec<f64> = [0, 5, 10]
        .iter()
        .map(|&k| s.cases[k].case.tank.length)
        .collect();
    assert!((lengths[0] - 64.72).abs() < 0.01);
    assert!(
        (lengths[1] - 355.60).abs() < 0.01 && (lengths[2] - 527.18).abs() < 0.01,
        "{lengths:?}"
    );
    let s = study::load(path, &study::StudyFlags::dx(Some(0.1))).unwrap();
    assert!(s.cases.iter().all(|c| c.case.numerics.dx == 0.1));
}

/// `length_factor = 2` doubles the tank, keeping the layers and the gauges' distances
/// from the body; bad `[layout]` values are refused in one line naming the key.
#[test]
fn layout_sizes_the_tank_and_refuses_bad_values() {
    let base = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../cases/paper-kc10-h0.5.toml"
    );
    let study_text = |layout: &str, extra: &str| {
        format!(
            "[study]\nbase_case = \"{base}\"\n[grid]\nkeulegan_carpenter = [3, 10]\n\
             submergence = [1]\n[layout]\n{layout}\n{extra}"
        )
    };
    let load = |text: &str| {
        study::parse(
            text,
            "t.toml",
            Path::new("/"),
            &study::StudyFlags::default(),
        )
    };
    let one = load(&study_text("damping_wavelengths = 1\ngauge_offset = 5", "")).unwrap();
    let two = load(&study_text(
        "damping_wavelengths = 1\ngauge_offset = 5\nlength_factor = 2",
        "",
    ))
    .unwrap();
    for (a, b) in one.cases.iter().zip(&two.cases) {
        let (a, b) = (&a.case, &b.case);
        assert!((b.tank.length - 2.0 * a.tank.length).abs() < 1e-9);
        assert_eq!(a.tank.damping_length, b.tank.damping_length);
        let rel = |c: &dfibsph::case::Case| -> Vec<f64> {
            c.gauges
                .iter()
                .map(|g| g.x - c.bodies[0].center[0])
                .collect()
        };
        let (ra, rb) = (rel(a), rel(b));
        assert!(ra.iter().zip(&rb).all(|(x, y)| (x - y).abs() < 1e-9));
        assert_eq!(a.tank.damping_rate, None);
    }
    // damping_rate is in units of the forcing's omega = 2 pi / KC
    let rated = load(&study_text(
        "damping_wavelengths = 1\ngauge_offset = 5\ndamping_rate = 4",
        "",
    ))
    .unwrap();
    for (c, kc) in rated.cases.iter().zip([3.0, 10.0]) {
        let want = 4.0 * std::f64::consts::TAU / kc;
        assert!((c.case.tank.damping_rate.unwrap() - want).abs() < 1e-12);
    }
    // or one rate per KC
    let per_kc = load(&study_text(
        "damping_wavelengths = 1\ngauge_offset = 5\ndamping_rate = [4, 2]",
        "",
    ))
    .unwrap();
    for (c, (kc, r)) in per_kc.cases.iter().zip([(3.0, 4.0), (10.0, 2.0)]) {
        let want = r * std::f64::consts::TAU / kc;
        assert!((c.case.tank.damping_rate.unwrap() - want).abs() < 1e-12);
    }
    // a middle gauge a tenth of L beyond the inner one on each side, in x order
    let three = load(&study_text(
        "damping_wavelengths = 1\ngauge_offset = 5\nmiddle_gauge_wavelengths = 0.1",
        "",
    ))
    .unwrap();
    for (a, b) in one.cases.iter().zip(&three.cases) {
        let (a, b) = (&a.case, &b.case);
        assert_eq!(a.tank.length, b.tank.length);
        let l = LinearWave::of_period(b.derived.period, 1.0 / 0.35f64.powi(2), 7.0)
            .unwrap()
            .wavelength;
        let x0 = b.bodies[0].center[0];
        let names: Vec<&str> = b.gauges.iter().map(|g| g.name.as_str()).collect();
        assert_eq!(
            names,
            [
                "above_cylinder",
                "left_outer",
                "left_middle",
                "left_inner",
                "right_inner",
                "right_middle",
                "right_outer"
            ]
        );
        assert!((b.gauges[2].x - (x0 - 5.0 - 0.1 * l)).abs() < 1e-9);
        assert!((b.gauges[5].x - (x0 + 5.0 + 0.1 * l)).abs() < 1e-9);
        // the other gauges where two a side put them
        let kept: Vec<f64> = [0, 1, 3, 4, 6].iter().map(|&m| b.gauges[m].x).collect();
        let two_x: Vec<f64> = a.gauges.iter().map(|g| g.x).collect();
        assert_eq!(kept, two_x);
    }
    // with three gauges a side, an outer spacing of L/2 is allowed
    assert!(load(&study_text(
        "damping_wavelengths = 1\ngauge_offset = 5\ngauge_spacing_wavelengths = 0.5\n\
         middle_gauge_wavelengths = 0.2",
        "",
    ))
    .is_ok());
    // without it in [layout], overrides.tank.damping_rate stays the user's
    let own = load(&study_text(
        "damping_wavelengths = 1\ngauge_offset = 5",
        "[overrides.tank]\ndamping_rate = 1.5\n",
    ))
    .unwrap();
    assert!(own
        .cases
        .iter()
        .all(|c| c.case.tank.damping_rate == Some(1.5)));
    // one layer width per KC, in the grid's order: 1 L at KC = 3, 2 L at KC = 10, the
    // tank longer by the difference on each side and the gauges where one width puts them
    let per_kc = load(&study_text(
        "damping_wavelengths = [1, 2]\ngauge_offset = 5",
        "",
    ))
    .unwrap();
    for ((a, b), width) in one.cases.iter().zip(&per_kc.cases).zip([1.0, 2.0]) {
        let (a, b) = (&a.case, &b.case);
        let l = LinearWave::of_period(b.derived.period, 1.0 / 0.35f64.powi(2), 7.0)
            .unwrap()
            .wavelength;
        assert!((b.tank.damping_length - width * l).abs() < 1e-9);
        let extra = 2.0 * (width - 1.0) * l;
        assert!((b.tank.length - a.tank.length - extra).abs() < 1e-9);
        let x0 = |c: &dfibsph::case::Case| c.bodies[0].center[0];
        for (ga, gb) in a.gauges.iter().zip(&b.gauges) {
            assert!(((gb.x - x0(b)) - (ga.x - x0(a))).abs() < 1e-9);
        }
    }
    // a row of five gauges a side, evenly from the inner to the outer one, named
    // outwards; the inner gauge 5 D out at KC = 3 and 12 D at KC = 10, the outer one L/4
    // beyond it at KC = 3 and L/2 at KC = 10
    let row = load(&study_text(
        "damping_wavelengths = 1\ngauge_offset = [5, 12]\n\
         gauge_spacing_wavelengths = [0.25, 0.5]\ngauges_per_side = 5",
        "",
    ))
    .unwrap();
    for (c, (inner, spacing)) in row.cases.iter().zip([(5.0, 0.25), (12.0, 0.5)]) {
        let c = &c.case;
        let l = LinearWave::of_period(c.derived.period, 1.0 / 0.35f64.powi(2), 7.0)
            .unwrap()
            .wavelength;
        let x0 = c.bodies[0].center[0];
        let at: Vec<(&str, f64)> = c
            .gauges
            .iter()
            .map(|g| (g.name.as_str(), g.x - x0))
            .collect();
        let d = |j: f64| inner + j * spacing * l / 4.0;
        let want = [
            ("above_cylinder", 0.0),
            ("left_outer", -d(4.0)),
            ("left_row_03", -d(3.0)),
            ("left_row_02", -d(2.0)),
            ("left_row_01", -d(1.0)),
            ("left_inner", -d(0.0)),
            ("right_inner", d(0.0)),
            ("right_row_01", d(1.0)),
            ("right_row_02", d(2.0)),
            ("right_row_03", d(3.0)),
            ("right_outer", d(4.0)),
        ];
        assert_eq!(at.len(), want.len());
        for ((n, x), (wn, wx)) in at.iter().zip(want) {
            assert_eq!(*n, wn);
            assert!((x - wx).abs() < 1e-9, "{n}: {x} vs {wx}");
        }
        let half = d(4.0) + l;
        assert!((c.tank.length - 2.0 * half).abs() < 1e-9);
        assert_eq!(c.run.settle_time, 0.0);
    }
    // the liquid settles for a number of periods per KC: none at KC = 3, 2 T at KC = 10
    let settled = load(&study_text(
        "damping_wavelengths = 1\ngauge_offset = 5\nsettle_periods = [0, 2]",
        "",
    ))
    .unwrap();
    let settle: Vec<f64> = settled
        .cases
        .iter()
        .map(|c| c.case.run.settle_time)
        .collect();
    assert_eq!(settle, [0.0, 20.0]);
    let bad = [
        (
            "damping_wavelengths = [1, 2, 3]\ngauge_offset = 5",
            "",
            "layout.damping_wavelengths",
        ),
        (
            "damping_wavelengths = [1, -2]\ngauge_offset = 5",
            "",
            "layout.damping_wavelengths",
        ),
        (
            "damping_wavelengths = \"wide\"\ngauge_offset = 5",
            "",
            "one per grid.keulegan_carpenter value",
        ),
        (
            "damping_wavelengths = 0\ngauge_offset = 5",
            "",
            "layout.damping_wavelengths",
        ),
        ("damping_wavelengths = 1", "", "gauge_offset"),
        (
            "damping_wavelengths = 1\ngauge_offset = 5\ngauge_spacing_wavelengths = 0.5",
            "",
            "layout.gauge_spacing_wavelengths",
        ),
        (
            "damping_wavelengths = 1\ngauge_offset = 5\nlength_factor = 0.5",
            "",
            "layout.length_factor",
        ),
        (
            "damping_wavelengths = 1\ngauge_offset = 5\nclearance = -1",
            "",
            "layout.clearance",
        ),
        // at KC = 10 the body reaches 10/(2 pi) + 1/2 = 2.09 D from its mean x
        (
            "damping_wavelengths = 1\ngauge_offset = 2",
            "",
            "layout.gauge_offset",
        ),
        (
            "damping_wavelengths = 1\ngauge_offset = 5",
            "[[overrides.gauges]]\nname = \"g\"\nx = 3\n",
            "overrides.gauges",
        ),
        (
            "damping_wavelengths = 1\ngauge_offset = 5",
            "[overrides.tank]\nlength = 50\n",
            "overrides.tank.length",
        ),
        (
            "damping_wavelengths = 1\ngauge_offset = 5\ndamping_rate = 0",
            "",
            "layout.damping_rate",
        ),
        (
            "damping_wavelengths = 1\ngauge_offset = 5\ndamping_rate = [4, -2]",
            "",
            "layout.damping_rate",
        ),
        (
            "damping_wavelengths = 1\ngauge_offset = 5\ndamping_rate = [4, 2, 2]",
            "",
            "layout.damping_rate",
        ),
        (
            "damping_wavelengths = 1\ngauge_offset = 5\ndamping_rate = 4",
            "[overrides.tank]\ndamping_rate = 1.5\n",
            "overrides.tank.damping_rate",
        ),
        (
            "damping_wavelengths = 1\ngauge_offset = [5, 6, 7]",
            "",
            "layout.gauge_offset",
        ),
        (
            "damping_wavelengths = 1\ngauge_offset = [5, -6]",
            "",
            "layout.gauge_offset",
        ),
        (
            "damping_wavelengths = 1\ngauge_offset = 5\ngauge_spacing_wavelengths = [0.25]",
            "",
            "layout.gauge_spacing_wavelengths",
        ),
        (
            "damping_wavelengths = 1\ngauge_offset = 5\ngauges_per_side = 2",
            "",
            "layout.gauges_per_side",
        ),
        (
            "damping_wavelengths = 1\ngauge_offset = 5\ngauges_per_side = 4\n\
             middle_gauge_wavelengths = 0.1",
            "",
            "layout.gauges_per_side",
        ),
        // three gauges half a wavelength apart cannot separate the waves at f0
        (
            "damping_wavelengths = 1\ngauge_offset = 5\ngauges_per_side = 3\n\
             gauge_spacing_wavelengths = 1",
            "",
            "layout.gauges_per_side",
        ),
        (
            "damping_wavelengths = 1\ngauge_offset = 5\nsettle_periods = -1",
            "",
            "layout.settle_periods",
        ),
        (
            "damping_wavelengths = 1\ngauge_offset = 5\nsettle_periods = 2",
            "[overrides.run]\nsettle_time = 5\n",
            "overrides.run.settle_time",
        ),
        (
            "damping_wavelengths = 1\ngauge_offset = 5\nmiddle_gauge_wavelengths = 0.3",
            "",
            "layout.middle_gauge_wavelengths",
        ),
        (
            "damping_wavelengths = 1\ngauge_offset = 5\ngauge_spacing_wavelengths = 1\n\
             middle_gauge_wavelengths = 0.5",
            "",
            "layout.middle_gauge_wavelengths",
        ),
        (
            "damping_wavelengths = 1\ngauge_offset = 5\nmiddle_gauge_wavelengths = -0.1",
            "",
            "layout.middle_gauge_wavelengths",
        ),
        (
            "damping_wavelengths = 1\ngauge_offset = 5\nfoo = 1",
            "",
            "unknown field",
        ),
    ];
    for (layout, extra, key) in bad {
        let e = load(&study_text(layout, extra)).unwrap_err().to_string();
        assert_eq!(e.lines().count(), 1, "{e}");
        assert!(e.contains(key), "{e} (expected {key:?})");
    }
}

/// `--set KEY=VALUE` changes the key in every case after the study's overrides (here the
/// time step through numerics.cfl, 1 % shorter; the settling rate, which resolves only
/// with the layout's settling time in the case; a string through `"..."` and a bare word
/// alike); a setting the study would overwrite, that `[layout]`
/// or `--dx` gives, or that is not KEY=VALUE is refused in one line naming it.
#[test]
fn command_line_settings_reach_every_case_or_are_refused() {
    let base = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../cases/paper-kc10-h0.5.toml"
    );
    let text = format!(
        "[study]\nbase_case = \"{base}\"\n[grid]\nkeulegan_carpenter = [3, 10]\n\
         submergence = [0.5, 1]\n[layout]\ndamping_wavelengths = 1\ngauge_offset = 5\n\
         settle_periods = 1\n[overrides.numerics]\ncfl = 0.2\n"
    );
    let flags = |dx: Option<f64>, set: &[&str]| -> Result<study::StudyFlags, String> {
        let set = set
            .iter()
            .map(|a| study::Setting::parse(a))
            .collect::<Result<_, _>>()
            .map_err(|e| e.to_string())?;
        Ok(study::StudyFlags { dx, set })
    };
    let load = |f: &study::StudyFlags| {
        study::parse(&text, "t.toml", Path::new("/"), f).map_err(|e| e.to_string())
    };
    let plain = load(&flags(None, &[]).unwrap()).unwrap();
    let set =
        load(&flags(None, &["numerics.cfl=0.198", " run.settle_rate = 2.5 "]).unwrap()).unwrap();
    assert_eq!(plain.cases.len(), 4);
    for (p, c) in plain.cases.iter().zip(&set.cases) {
        assert_eq!(p.name, c.name);
        assert_eq!(p.case.tank.length, c.case.tank.length);
        assert_eq!((p.case.numerics.cfl, c.case.numerics.cfl), (0.2, 0.198));
        let ratio = c.case.derived.dt_estimate / p.case.derived.dt_estimate;
        assert!((ratio - 0.99).abs() < 1e-12, "{}: dt ratio {ratio}", c.name);
        assert!(c.text.contains("settle_rate = 2.5"), "{}", c.text);
    }
    let lattice = load(&flags(None, &["numerics.body_layout=lattice"]).unwrap()).unwrap();
    let quoted = load(&flags(None, &["numerics.body_layout=\"lattice\""]).unwrap()).unwrap();
    assert_eq!(lattice.cases[0].text, quoted.cases[0].text);
    assert_ne!(lattice.cases[0].text, plain.cases[0].text);
    assert_eq!(
        study::Setting::parse("a.b=[1, 2]").unwrap().value,
        toml::Value::Array(vec![1.into(), 2.into()])
    );
    let refused: [(Option<f64>, &str, &str); 10] = [
        (
            None,
            "run.settle_time=5",
            "--set run.settle_time: layout.settle_periods sets it",
        ),
        (None, "numerics.cfl", "has no '='"),
        (None, "=0.2", "is not a key"),
        (None, "numerics..cfl=0.2", "is not a key"),
        (
            None,
            "case.name=x",
            "--set case.name: the study sets case.name",
        ),
        (None, "run=1", "--set run: the study sets run.sample_every"),
        (
            None,
            "tank.length=100",
            "--set tank.length: [layout] sizes the tank",
        ),
        (
            None,
            "gauges=[]",
            "--set gauges: [layout] places the gauges",
        ),
        (
            Some(0.3),
            "numerics.dx=0.2",
            "--set numerics.dx: --dx gives numerics.dx",
        ),
        (None, "numerics.cfll=0.2", "numerics.cfll: unknown field"),
    ];
    for (dx, arg, want) in refused {
        let e = flags(dx, &[arg])
            .and_then(|f| load(&f).map(|_| ()))
            .unwrap_err();
        assert_eq!(e.lines().count(), 1, "{e}");
        assert!(e.contains(want), "{arg}: {e} (expected {want:?})");
    }
}

/// A side's reflection from a study case's gauges, as `read_case` collects them from a
/// run's files: a wave train with K_r = 0.04 at f0 and 0.1 at 2 f0 travelling out from
/// the body on each side reads K_r = 0.04 with two gauges where its wavenumber is linear
/// theory's, and with three, or a row of six over half a wavelength (k fitted), where it
/// is 10 % longer; three gauges and the row also read the 0.1 at 2 f0.
#[test]
fn a_sides_reflection_is_read_from_the_layouts_gauges() {
    use dfibsph::study::reflection::{read_case, Target};
    let base = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../cases/paper-kc10-h0.5.toml"
    );
    let text = |middle: &str| {
        format!(
            "[study]\nbase_case = \"{base}\"\n[grid]\nkeulegan_carpenter = [3]\n\
             submergence = [0.5]\n[layout]\ndamping_wavelengths = 1.5\ngauge_offset = 7\n\
             {middle}\n[overrides.run]\nperiods = 10\nanalysis_periods = 4\n"
        )
    };
    let read = |middle: &str| {
        let s = study::parse(
            &text(middle),
            "t.toml",
            Path::new("/"),
            &study::StudyFlags::default(),
        )
        .unwrap();
        s.cases.into_iter().next().unwrap().case
    };
    let variants = [
        ("middle_gauge_wavelengths = 0.1", 3, 0.9),
        (
            "gauges_per_side = 6\ngauge_spacing_wavelengths = 0.5",
            6,
            0.9,
        ),
        ("", 2, 1.0),
    ];
    for (middle, gauges_a_side, k_factor) in variants {
        let case = read(middle);
        let (period, x0) = (case.derived.period, case.bodies[0].center[0]);
        let g = 1.0 / 0.35f64.powi(2);
        let wave = LinearWave::of_period(period, g, 7.0).unwrap();
        let (k, om) = (k_factor * wave.k, wave.omega);
        let k2 = k_factor * LinearWave::of_period(period / 2.0, g, 7.0).unwrap().k;
        // outgoing 0.05 cos(k r - w t) and incoming 0.002 cos(k r + w t + 0.7), r = |x - x0|,
        // and at 2 f0 outgoing 0.02 and incoming 0.002 (K_r = 0.1)
        let eta = |x: f64, t: f64| {
            let r = (x - x0).abs();
            0.05 * (k * r - om * t).cos()
                + 0.002 * (k * r + om * t + 0.7).cos()
                + 0.02 * (k2 * r - 2.0 * om * t).cos()
                + 0.002 * (k2 * r + 2.0 * om * t + 0.3).cos()
        };
        // the run's files: its resolved case and gauges.csv
        let dir = temp(&format!("reflection-{gauges_a_side}"));
        std::fs::write(dir.join("case.resolved.toml"), case.resolved_text()).unwrap();
        let mut csv = std::iter::once("t")
            .chain(case.gauges.iter().map(|g| g.name.as_str()))
            .collect::<Vec<_>>()
            .join(",");
        for j in 0..=2000 {
            let t = j as f64 * 10.0 * period / 2000.0;
            csv += &format!("\n{t}");
            for gauge in &case.gauges {
                csv += &format!(",{}", eta(gauge.x, t));
            }
        }
        std::fs::write(dir.join("gauges.csv"), csv + "\n").unwrap();
        let sides = read_case(&dir).unwrap();
        assert_eq!(sides.len(), 2);
        for (x, side) in sides.iter().zip(["left", "right"]) {
            assert_eq!(x.side, side);
            assert_eq!(x.gauges_x.len(), gauges_a_side);
            // from the inner gauge outwards
            let r: Vec<f64> = x.gauges_x.iter().map(|g| (g - x0).abs()).collect();
            assert!((r[0] - 7.0).abs() < 1e-9 && r.windows(2).all(|w| w[1] > w[0]));
            assert_eq!(x.window_periods, 4);
            assert!(
                (x.kr_forcing - 0.04).abs() < 1e-3,
                "{side}: {}",
                x.kr_forcing
            );
            assert!((x.incident_height - 0.1).abs() < 1e-3);
            // the waves are exact, so the row's scatter (the sampling's alone) gives a
            // standard error far below K_r; two gauges, or three with k fitted, leave
            // too little scatter to measure and K_r alone meets the target
            if gauges_a_side >= 4 {
                assert!(x.kr_forcing_se < 2e-3, "{side}: {}", x.kr_forcing_se);
            } else {
                assert!(x.kr_forcing_se.is_nan(), "{side}: {}", x.kr_forcing_se);
            }
            assert_eq!(x.against_target(), Target::Met);
            // at 2 f0 the inner and outer gauges are a whole wavelength apart: two gauges
            // cannot separate it, three or more can
            if gauges_a_side >= 3 {
                assert!((x.kr_second - 0.1).abs() < 2e-3, "{side}: {}", x.kr_second);
                assert!((x.incident_height_second - 0.04).abs() < 1e-3);
                assert!(!x.second_bound, "{side}: a free wave read as bound");
            } else {
                assert!(x.kr_second.is_nan(), "{}", x.kr_second);
            }
            // the fitted k with three gauges or more; with two the phase lag's, which
            // the incoming wave moves off the truth by up to about 2 K_r / (k s) = 0.05
            let tol = if gauges_a_side >= 3 { 1e-3 } else { 0.06 };
            assert!(
                (x.k_over_linear - k_factor).abs() < tol,
                "{}",
                x.k_over_linear
            );
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}

#[test]
fn study_files_are_told_from_case_files_by_their_tables() {
    let cases = concat!(env!("CARGO_MANIFEST_DIR"), "/../../cases/");
    let read = |f: &str| std::fs::read_to_string(format!("{cases}{f}")).unwrap();
    for f in ["paper-study.toml", "paper-study-coarse.toml"] {
        assert!(study::is_study_text(&read(f)), "{f}");
    }
    for f in ["paper-kc10-h0.5.toml", "dutsch-kc5-quick.toml"] {
        assert!(!study::is_study_text(&read(f)), "{f}");
    }
    assert!(study::is_study_text("[grid]\nsubmergence = [1]\n"));
    // not TOML, or a key named grid that is not a table: left to the case resolver
    assert!(!study::is_study_text("[grid"));
    assert!(!study::is_study_text("grid = 3\n"));
}

fn refused(study_text: &str, expect: &str) {
    let path = tiny("bad", study_text);
    let e = study::load(&path, &study::StudyFlags::default())
        .unwrap_err()
        .to_string();
    assert_eq!(e.lines().count(), 1, "{e}");
    assert!(e.contains(expect), "{e} (expected {expect:?})");
}

#[test]
fn bad_study_files_are_refused_in_one_line() {
    let grid = "[grid]\nkeulegan_carpenter = [1]\nsubmergence = [0.5]\n";
    refused(
        &format!("[study]\nbase_case = \"base.toml\"\nnmae = \"x\"\n{grid}"),
        "unknown field",
    );
    refused(
        &format!("[study]\nbase_case = \"nothere.toml\"\n{grid}"),
        "nothere.toml",
    );
    refused(
        "[study]\nbase_case = \"base.toml\"\n[grid]\nkeulegan_carpenter = [1, 1]\nsubmergence = [0.5]\n",
        "grid.keulegan_carpenter: 1 is listed twice",
    );
    refused(
        "[study]\nbase_case = \"base.toml\"\n[grid]\nkeulegan_carpenter = [-1]\nsubmergence = [0.5]\n",
        "grid.keulegan_carpenter: must be positive",
    );
    refused(
        &format!("[study]\nbase_case = \"base.toml\"\nsamples_per_period = 0\n{grid}"),
        "study.samples_per_period",
    );
    refused(
        &format!("[study]\nbase_case = \"base.toml\"\n{grid}[resolution]\nstudies = []\n"),
        "resolution.studies: must list at least one study directory",
    );
    refused(
        &format!(
            "[study]\nbase_case = \"base.toml\"\n{grid}[resolution]\nstudies = [\"a\", \"a\"]\n"
        ),
        "resolution.studies: a is listed twice",
    );
    refused(
        &format!("[study]\nbase_case = \"base.toml\"\n{grid}[resolution]\nstudy = [\"a\"]\n"),
        "unknown field `study`",
    );
    // an override the case resolver refuses names the case and the key
    refused(
        &format!("[study]\nbase_case = \"base.toml\"\n{grid}[overrides.numerics]\ncfl = 5\n"),
        "study case kc1-h0.5: numerics.cfl",
    );
    refused(
        &format!("[study]\nbase_case = \"base.toml\"\n{grid}[overrides.tank]\nwidth = 5\n"),
        "study case kc1-h0.5: tank.width: unknown field `width`",
    );
    // a value of the wrong type: the key, not a line of the case text the study wrote
    refused(
        &format!("[study]\nbase_case = \"base.toml\"\n{grid}[overrides.numerics]\ncfl = \"x\"\n"),
        "study case kc1-h0.5: numerics.cfl: invalid type: string \"x\"",
    );
    // a submergence that puts the body through the bottom
    refused(
        "[study]\nbase_case = \"base.toml\"\n[grid]\nkeulegan_carpenter = [1]\nsubmergence = [5]\n",
        "study case kc1-h5",
    );
}

#[test]
fn coarse_two_case_study_runs_resumes_and_reports() {
    let path = tiny("run", TINY_STUDY);
    let out = path.parent().unwrap().join("out");
    let s = study::load(&path, &study::StudyFlags::default()).unwrap();
    let events = std::sync::Mutex::new(Vec::new());
    let log = |e: Event| events.lock().unwrap().push(format!("{e:?}"));
    let failed = run_study(&s, &opts(&out), &log).unwrap();
    assert!(failed.is_empty(), "{failed:?}");
    let done = study::write_outputs(&out).unwrap();
    // every file written is named, once: the tables, 3 figures per case, 3 spectra,
    // 3 trends and the report
    let named = |list: &[PathBuf]| -> Vec<String> {
        list.iter()
            .map(|p| p.strip_prefix(&out).unwrap().display().to_string())
            .collect()
    };
    let written = named(&done.written);
    assert_eq!(written.len(), 15, "{written:?} {:?}", done.warnings);
    for f in [
        "study.csv",
        "failures.txt",
        "report.md",
        "figures/cases/kc1-h0.5-forces.png",
        "figures/cases/kc1.5-h0.5-vorticity.png",
        "figures/spectra-eta.png",
        "figures/trend-cl-mean.png",
    ] {
        assert!(written.iter().any(|w| w == f), "{f} not in {written:?}");
    }
    assert!(done.written.iter().all(|p| p.is_file()), "{written:?}");
    assert!(done.kept.is_empty() && done.warnings.is_empty(), "{done:?}");
    let rows = csv_rows(&out);
    assert_eq!(rows.len(), 2);
    assert!(rows.iter().all(|r| r[6] == "ok"), "{rows:?}");
    assert_eq!(rows[0][0], "kc1-h0.5");
    assert_eq!(rows[1][0], "kc1.5-h0.5");

    // figures of the right size, and the report lists all 11 findings
    assert_eq!(
        png_size(&out.join("figures/cases/kc1-h0.5-forces.png")),
        (1100, 500)
    );
    assert_eq!(
        png_size(&out.join("figures/cases/kc1-h0.5-gauges.png")),
        (1100, 500)
    );
    // spectra: panels of 640 x 440 px, one column (H/D) by two rows (KC)
    assert_eq!(png_size(&out.join("figures/spectra-cl.png")), (640, 880));
    assert_eq!(png_size(&out.join("figures/trend-cl-rms.png")), (900, 600));
    let (w, _) = png_size(&out.join("figures/cases/kc1.5-h0.5-vorticity.png"));
    assert_eq!(w, 1800);
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    for k in 1..=11 {
        assert!(
            report.contains(&format!("\n| {k} | ")),
            "finding {k} missing"
        );
    }
    assert!(report.contains("dx = 0.125 D"));

    // interrupt: case 2 loses its summary (killed before the end), case 1 is untouched;
    // case 2 continues from its newest checkpoint (the one written at its end)
    let keep = out.join("runs/kc1-h0.5/summary.json");
    let stamp = std::fs::metadata(&keep).unwrap().modified().unwrap();
    let keep_text = std::fs::read_to_string(&keep).unwrap();
    std::fs::remove_file(out.join("runs/kc1.5-h0.5/summary.json")).unwrap();
    events.lock().unwrap().clear();
    let failed = run_study(&s, &opts(&out), &log).unwrap();
    assert!(failed.is_empty());
    let done = study::write_outputs(&out).unwrap();
    // the figures of the finished case are kept, those of the rerun case redrawn
    assert_eq!(
        named(&done.kept),
        [
            "figures/cases/kc1-h0.5-forces.png",
            "figures/cases/kc1-h0.5-gauges.png",
            "figures/cases/kc1-h0.5-vorticity.png"
        ]
    );
    assert!(named(&done.written).contains(&"figures/cases/kc1.5-h0.5-forces.png".to_string()));
    assert_eq!(done.written.len(), 12);
    let ev = events.lock().unwrap().clone();
    assert_eq!(
        ev.iter().filter(|e| e.starts_with("Started")).count(),
        1,
        "{ev:?}"
    );
    assert!(ev
        .iter()
        .any(|e| e.contains("Kept") && e.contains("kc1-h0.5")));
    assert!(
        ev.iter()
            .any(|e| e.starts_with("Started") && e.contains("resumed_from: Some")),
        "{ev:?}"
    );
    assert_eq!(std::fs::metadata(&keep).unwrap().modified().unwrap(), stamp);
    assert_eq!(std::fs::read_to_string(&keep).unwrap(), keep_text);
    let again = csv_rows(&out);
    assert_eq!(again.len(), 2);
    assert_eq!(again[0], rows[0], "finished case changed");
    assert_eq!(again[1][6], "ok");

    // a study directory kept without its snapshots (and checked out with new times)
    // keeps the vorticity figure it has and redraws the others from the records
    let fig = out.join("figures/cases/kc1-h0.5-vorticity.png");
    let fig_bytes = std::fs::read(&fig).unwrap();
    std::fs::remove_dir_all(out.join("runs/kc1-h0.5/vtk")).unwrap();
    let later = std::fs::metadata(&fig).unwrap().modified().unwrap() + Duration::from_secs(5);
    std::fs::File::options()
        .append(true)
        .open(&keep)
        .unwrap()
        .set_modified(later)
        .unwrap();
    let done = study::write_outputs(&out).unwrap();
    assert!(done.warnings.is_empty(), "{done:?}");
    assert!(named(&done.kept).contains(&"figures/cases/kc1-h0.5-vorticity.png".to_string()));
    assert!(named(&done.written).contains(&"figures/cases/kc1-h0.5-forces.png".to_string()));
    assert_eq!(std::fs::read(&fig).unwrap(), fig_bytes);

    // a changed study (dx) reruns its cases: their finished runs are of other settings
    let s2 = study::load(&path, &study::StudyFlags::dx(Some(0.2))).unwrap();
    assert!(matches!(
        study::run::status(&out, &s2.cases[0]),
        study::run::CaseStatus::OtherSettings
    ));
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
}

#[test]
fn failing_cases_are_reported_and_the_rest_go_on() {
    // an absurdly narrow density band makes KC = 1 stop as unstable; KC = 1.5 is given
    // the same band, so both fail, are recorded, and are kept (not rerun) next time
    let text =
        format!("{TINY_STUDY}[overrides.numerics]\ndensity_ratio_band = [0.999999, 1.000001]\n");
    let path = tiny("fail", &text);
    let out = path.parent().unwrap().join("out");
    let s = study::load(&path, &study::StudyFlags::default()).unwrap();
    let failed = run_study(&s, &opts(&out), &|_| {}).unwrap();
    assert_eq!(failed.len(), 2, "{failed:?}");
    study::write_outputs(&out).unwrap();
    let rows = csv_rows(&out);
    assert!(
        rows.iter().all(|r| r[6].starts_with("failed: unstable")),
        "{rows:?}"
    );
    let failures = std::fs::read_to_string(out.join("failures.txt")).unwrap();
    assert_eq!(failures.lines().count(), 2, "{failures}");
    let events = std::sync::Mutex::new(Vec::new());
    let log = |e: Event| events.lock().unwrap().push(format!("{e:?}"));
    let failed = run_study(&s, &opts(&out), &log).unwrap();
    assert_eq!(failed.len(), 2);
    assert!(events.lock().unwrap().iter().all(|e| e.contains("Kept")));
    std::fs::remove_dir_all(path.parent().unwrap()).ok();
}
