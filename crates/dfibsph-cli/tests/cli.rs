//! The command line: bad input is one line on stderr with exit status 2 and no panic;
//! a short run writes every output file.

use std::process::Command;

fn dfibsph() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dfibsph"))
}

fn temp(name: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("dfibsph-cli-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The command succeeded; otherwise fail with its stderr.
fn assert_success(out: &std::process::Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn refused(case_text: &str, expect: &str) {
    let dir = temp("bad");
    let path = dir.join("bad.toml");
    std::fs::write(&path, case_text).unwrap();
    for sub in ["check", "run"] {
        let mut cmd = dfibsph();
        cmd.arg(sub).arg(&path);
        if sub == "run" {
            cmd.arg("--out").arg(dir.join("out"));
        }
        let out = cmd.output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{sub}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{sub}: not one line: {err}");
        assert!(err.contains(expect), "{sub}: {err}");
        assert!(
            !err.contains("panicked") && !err.contains("backtrace"),
            "{err}"
        );
    }
}

const GOOD: &str = include_str!("../../../cases/dutsch-kc5-quick.toml");

#[test]
fn bad_inputs_are_refused_with_one_line() {
    refused(
        &GOOD.replace("\ndx = 0.1\n", "\ndx = -1\n"),
        "numerics.dx: must be positive",
    );
    refused(
        &GOOD.replace("\ndx = 0.1\n", "\ndx = 0.1\nspeed = 3\n"),
        "unknown field",
    );
    refused(
        &GOOD.replace("center = [3, 3]", "center = [5.9, 3]"),
        "bodies[0].center",
    );
    refused(
        &GOOD.replace("reynolds = 100", "reynolds = \"high\""),
        "bad.toml:19: flow.reynolds: invalid type",
    );
    refused("not toml at all [", "bad.toml:");
}

/// Hostile inputs from the fuzz corpus (crates/dfibsph/tests/fuzz-corpus): exit 2, one
/// line on stderr, no panic, from both `check` and `run`.
#[test]
fn hostile_inputs_exit_2_with_one_line() {
    let corpus = concat!(env!("CARGO_MANIFEST_DIR"), "/../dfibsph/tests/fuzz-corpus");
    let dir = temp("hostile");
    for name in [
        "binary-garbage.toml",
        "deep-arrays.toml",
        "deep-tables.toml",
        "empty.toml",
        "huge-values.toml",
        "nan-spacing.toml",
        "min-i64-wall-layers.toml",
        "max-i64-points.toml",
        "unicode-key.toml",
        "tiny-spacing.toml",
        "utf8-in-error-span.toml",
    ] {
        let path = std::path::Path::new(corpus).join(name);
        for sub in ["check", "run"] {
            let mut cmd = dfibsph();
            cmd.arg(sub).arg(&path);
            if sub == "run" {
                cmd.arg("--out").arg(dir.join("out"));
            }
            let out = cmd.output().unwrap();
            let err = String::from_utf8_lossy(&out.stderr);
            assert_eq!(out.status.code(), Some(2), "{name} {sub}: {err}");
            assert_eq!(err.trim().lines().count(), 1, "{name} {sub}: {err}");
            assert!(
                err.starts_with("error: ") && !err.contains("panicked"),
                "{name}: {err}"
            );
        }
    }
}

/// An input file or directory that cannot be read is an I/O error: exit status 1 (as the
/// README says), one line naming the file, from every subcommand that reads one.
#[test]
fn missing_input_files_exit_1_with_one_line() {
    let dir = temp("missing");
    let out_dir = dir.join("out");
    let out_dir = out_dir.to_str().unwrap();
    let runs: [&[&str]; 9] = [
        &["check", "/nonexistent/case.toml"],
        &["run", "/nonexistent/case.toml", "--out", out_dir],
        &["bench", "--case", "/nonexistent/case.toml", "--steps", "1"],
        &["study", "/nonexistent/study.toml", "--out", out_dir],
        &["plot", "cycle", "/nonexistent/run"],
        &["plot", "vorticity", "/nonexistent/run"],
        &["plot", "study", "/nonexistent/study-dir"],
        &["gauges", "/nonexistent/run"],
        &["summarise", "/nonexistent/run"],
    ];
    for args in runs {
        let out = dfibsph().args(args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
        assert!(
            err.starts_with("error: /nonexistent/") && err.contains("cannot read"),
            "{args:?}: {err}"
        );
    }
    // a study whose base case file is missing: the same, naming the key
    let study = dir.join("study.toml");
    std::fs::write(
        &study,
        "[study]\nbase_case = \"no-such-base.toml\"\n[grid]\nkeulegan_carpenter = [3]\nsubmergence = [1]\n",
    )
    .unwrap();
    let out = dfibsph()
        .arg("study")
        .arg(&study)
        .args(["--out", out_dir])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("no-such-base.toml: cannot read: study.base_case"),
        "{err}"
    );
    let out = dfibsph().arg("check").arg(&study).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("study.base_case"), "{err}");
    // a file that is read but is not text is bad input (exit 2), not an I/O error
    let garbage = dir.join("garbage.toml");
    std::fs::write(&garbage, b"\xff\xfe[case]\n").unwrap();
    let out = dfibsph().arg("check").arg(&garbage).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("garbage.toml:1: not UTF-8 text"), "{err}");
}

/// The numbers of a fit line of `gauges`: d_min, gauges, then the fit's columns.
fn fit_line(text: &str, d_min: &str, gauges: &str) -> Vec<f64> {
    let line = text
        .lines()
        .find(|l| {
            let mut w = l.split_whitespace();
            w.next() == Some(d_min) && w.next() == Some(gauges)
        })
        .unwrap_or_else(|| panic!("no fit from {d_min} D over {gauges} gauges in:\n{text}"));
    line.split_whitespace()
        .map(|v| v.parse().unwrap())
        .collect()
}

/// What `gauges` with `args` prints for the shipped row of gauges at KC = 10 in the tank
/// twice as long.
fn gauges_of_the_kc10_double_row(args: &[&str]) -> String {
    let row = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/study/tank-check-kc10-double-row"
    );
    let out = dfibsph()
        .arg("gauges")
        .arg(row)
        .args(args)
        .output()
        .unwrap();
    assert_success(&out);
    String::from_utf8(out.stdout).unwrap()
}

/// `gauges` on the shipped row of gauges at KC = 10 in the tank twice as long (36 a side,
/// 3 to 150 D) gives the damped fits that docs/study/README.md quotes: from 15 D on, k
/// 0.932 and 0.918 of linear theory's, decay rates 0.0059 and 0.0097 per D (standard
/// errors 0.00054 and 0.00074, 0.00087 and 0.00132 widened for the scatter's correlation
/// along the row, rho 0.50 and 0.63), K_r 0.058
/// and 0.010 at the nearest gauge (standard errors 0.011 and 0.007) and 0.285 and 0.136
/// at the farthest, with 2.1 and 3.1 % of the energy left. Linear theory's laminar decay
/// in the case's viscosity, 0.00052 per D, is printed beside them: the fitted rates are
/// 11 and 19 times what viscosity alone takes out.
#[test]
fn gauges_fits_waves_that_decay_along_the_row() {
    let text = gauges_of_the_kc10_double_row(&[]);
    assert!(
        text.contains("no-slip bed): a = 0.00052 per D (0.00049 in the bed's Stokes layer, 0.00002 in the interior)"),
        "{text}"
    );
    let sides: Vec<&str> = text.split("with a decay in space").skip(1).collect();
    assert_eq!(sides.len(), 2, "{text}");
    let wants = [
        [
            15.0, 30.0, 0.932, 0.0059, 0.00054, 0.01992, 0.058, 0.011, 0.285, 0.0208, 0.018, 0.50,
            0.00087,
        ],
        [
            15.0, 30.0, 0.918, 0.00973, 0.00074, 0.02372, 0.010, 0.007, 0.136, 0.0314, 0.013, 0.63,
            0.00132,
        ],
    ];
    for (side, want) in sides.iter().zip(wants) {
        let got = fit_line(side, "15.0", "30");
        assert_eq!(got.len(), 13, "{got:?}");
        for (g, w) in got.iter().zip(want) {
            assert!((g - w).abs() <= 0.0005 * w.abs().max(1.0), "{got:?}");
        }
    }
}

/// `gauges --json` carries the numbers the tables print: on the shipped KC = 10 row, each
/// side's decaying fit from 15 D agrees with its table line to the printed digits, every
/// d_min of the tables has its fit in the JSON, the laminar decay is the table's, and the
/// fits with too few gauges for a standard error (four) give null, not a number.
#[test]
fn gauges_json_holds_what_the_tables_print() {
    let text = gauges_of_the_kc10_double_row(&[]);
    let json: serde_json::Value =
        serde_json::from_str(&gauges_of_the_kc10_double_row(&["--json"])).unwrap();
    let laminar = json["laminar_decay"]["total"].as_f64().unwrap();
    assert!((laminar - 0.00052).abs() < 5e-6, "{laminar}");
    let tables: Vec<&str> = text.split("with a decay in space").skip(1).collect();
    for (name, table) in ["left", "right"].iter().zip(tables) {
        let fits = json["sides"][name]["decaying"].as_array().unwrap();
        let line = fit_line(table, "15.0", "30");
        let fit = fits
            .iter()
            .find(|f| (f["d_min"].as_f64().unwrap() - 15.0).abs() < 0.05)
            .unwrap();
        // each column with the decimals the table prints it to
        let keys = [
            ("k_over_linear", 3),
            ("decay", 5),
            ("decay_se", 5),
            ("incident", 5),
            ("kr_nearest", 3),
            ("kr_nearest_se", 3),
            ("kr_farthest", 3),
            ("residual", 4),
        ];
        for ((key, decimals), printed) in keys.iter().zip(&line[2..10]) {
            let value = fit[key].as_f64().unwrap();
            let half_digit = 0.5001 * 10f64.powi(-decimals);
            assert!(
                (value - printed).abs() <= half_digit,
                "{name} {key}: {value} against {printed}"
            );
        }
        assert_eq!(fit["gauges"].as_u64(), Some(30));
        let shortest = fits.last().unwrap();
        assert_eq!(shortest["gauges"].as_u64(), Some(4), "{shortest}");
        assert!(shortest["decay_se"].is_null(), "{shortest}");
        let free = json["sides"][name]["free"].as_array().unwrap();
        let gauges = json["sides"][name]["gauges"].as_array().unwrap();
        assert_eq!(free.len(), gauges.len() - 2);
        assert_eq!(fits.len(), gauges.len() - 3);
    }
}

/// K_r at the fitted k and its standard error, of each side's fits from d_min 12-18 D, as
/// `gauges --within 60` prints them for the run in `docs/study/NAME` (over its analysis
/// window).
fn reflection_12_to_18(name: &str) -> [Vec<(f64, f64)>; 2] {
    let dir = format!("{}/../../docs/study/{name}", env!("CARGO_MANIFEST_DIR"));
    let out = dfibsph()
        .args(["gauges", &dir, "--within", "60"])
        .output()
        .unwrap();
    assert_success(&out);
    let text = String::from_utf8(out.stdout).unwrap();
    let (left, right) = text.split_once("\nright:").expect(&text);
    let fits = |side: &str| -> Vec<(f64, f64)> {
        let table = side.split("with a decay in space").next().unwrap();
        table
            .lines()
            .filter_map(|l| {
                let v: Vec<f64> = l
                    .split_whitespace()
                    .map(|w| w.parse::<f64>())
                    .collect::<Result<_, _>>()
                    .ok()?;
                (v.len() == 10 && (12.0..=18.0).contains(&v[0])).then(|| (v[4], v[5]))
            })
            .collect()
    };
    [fits(left), fits(right)]
}

/// The shipped KC = 10 run in the 3 L tank with the water settled first reads K_r at f0
/// below 5 % on both sides over its last five periods (docs/study/README.md, "What sets
/// the floor at KC = 10": 0.030-0.048 and 0.030-0.043), with standard errors of
/// 0.013-0.033, so not by two of them: the gauges cannot tell it from 5 %. The same tank
/// unsettled reads more than 7 % on each side, beyond two errors in six of the eight fits.
#[test]
fn the_settled_kc10_tank_reads_below_5_percent_but_within_two_errors_of_it() {
    for (side, k) in ["left", "right"]
        .iter()
        .zip(reflection_12_to_18("tank-check-kc10-settled"))
    {
        assert_eq!(k.len(), 4, "{side}: {k:?}");
        for &(r, se) in &k {
            assert!((0.02..=0.05).contains(&r), "{side}: {k:?}");
            assert!(
                (0.01..=0.035).contains(&se) && r + 2.0 * se > 0.05,
                "{side}: {k:?}"
            );
        }
    }
    let unsettled = reflection_12_to_18("tank-check-kc10-double-row-wide-layers");
    for (side, k) in ["left", "right"].iter().zip(&unsettled) {
        assert!(k.iter().all(|&(r, _)| r > 0.07), "unsettled {side}: {k:?}");
    }
    let beyond = unsettled
        .iter()
        .flatten()
        .filter(|(r, se)| r - 2.0 * se > 0.05);
    assert_eq!(beyond.count(), 6, "{unsettled:?}");
}

/// The study file's KC = 7 and 10 cases run in their own tanks at dx = 0.2 D (every H/D
/// at KC = 7 and 10, and H/D = 0.5 with the layers at 4 omega)
/// read, from their rows of 12 gauges a side over the last five periods, what
/// docs/study/README.md quotes ("The study's tank at KC = 7 and 10", "Scatter that
/// neighbouring gauges share"): per side K_r at f0 with k fitted, its standard error,
/// k over linear theory's, the error widened for scatter correlated along the row, and
/// that correlation, and of the waves that decay along the row the widened error and
/// its correlation, as `dfibsph gauges` prints them.
#[test]
fn the_study_tanks_at_kc7_and_10_read_their_rows_of_twelve() {
    let runs = [
        (
            "paper-study-layout-dx0.2/runs/kc10-h0.5",
            [
                [0.057, 0.022, 0.983, 0.024, 0.09, 0.017, 0.00],
                [0.033, 0.024, 0.932, 0.068, 0.80, 0.118, 0.95],
            ],
        ),
        (
            "tank-check-kc10-layers-4omega",
            [
                [0.110, 0.026, 0.953, 0.058, 0.66, 0.020, 0.37],
                [0.038, 0.027, 0.939, 0.053, 0.59, 0.014, 0.03],
            ],
        ),
        (
            "paper-study-layout-dx0.2/runs/kc7-h0.5",
            [
                [0.031, 0.016, 0.939, 0.019, 0.16, 0.023, 0.22],
                [0.031, 0.014, 0.943, 0.024, 0.44, 0.039, 0.66],
            ],
        ),
        (
            "paper-study-layout-dx0.2/runs/kc7-h0.75",
            [
                [0.026, 0.012, 0.991, 0.014, 0.13, 0.018, 0.23],
                [0.022, 0.016, 0.923, 0.031, 0.51, 0.060, 0.81],
            ],
        ),
        (
            "paper-study-layout-dx0.2/runs/kc7-h1",
            [
                [0.010, 0.017, 0.947, 0.026, 0.37, 0.033, 0.49],
                [0.032, 0.012, 0.924, 0.012, 0.00, 0.013, 0.03],
            ],
        ),
        (
            "paper-study-layout-dx0.2/runs/kc7-h1.5",
            [
                [0.043, 0.012, 0.932, 0.016, 0.25, 0.018, 0.33],
                [0.054, 0.014, 0.900, 0.025, 0.53, 0.018, 0.31],
            ],
        ),
        (
            "paper-study-layout-dx0.2/runs/kc7-h2",
            [
                [0.019, 0.014, 0.929, 0.028, 0.54, 0.016, 0.22],
                [0.088, 0.008, 0.909, 0.010, 0.18, 0.012, 0.29],
            ],
        ),
        (
            "paper-study-layout-dx0.2/runs/kc10-h0.75",
            [
                [0.027, 0.028, 0.971, 0.034, 0.17, 0.026, 0.13],
                [0.085, 0.034, 0.925, 0.130, 0.95, 0.014, 0.09],
            ],
        ),
        (
            "paper-study-layout-dx0.2/runs/kc10-h1",
            [
                [0.130, 0.026, 0.923, 0.090, 0.95, 0.024, 0.65],
                [0.067, 0.023, 0.963, 0.025, 0.07, 0.018, 0.00],
            ],
        ),
        (
            "paper-study-layout-dx0.2/runs/kc10-h1.5",
            [
                [0.017, 0.025, 0.943, 0.111, 0.93, 0.017, 0.25],
                [0.098, 0.022, 0.974, 0.067, 0.95, 0.067, 0.95],
            ],
        ),
        (
            "paper-study-layout-dx0.2/runs/kc10-h2",
            [
                [0.064, 0.015, 0.931, 0.020, 0.26, 0.019, 0.25],
                [0.027, 0.013, 0.950, 0.025, 0.53, 0.009, 0.01],
            ],
        ),
    ];
    for (case, wants) in runs {
        let run = format!("{}/../../docs/study/{case}", env!("CARGO_MANIFEST_DIR"));
        let out = dfibsph().args(["gauges", &run]).output().unwrap();
        assert_success(&out);
        let text = String::from_utf8(out.stdout).unwrap();
        let (left, right) = text.split_once("\nright:").expect(&text);
        for (side, want) in [left, right].into_iter().zip(wants) {
            let (constant, decaying) = side.split_once("with a decay in space").expect(side);
            // d_min, gauges, K_r (k_lin), residual, K_r (k fitted), se, k/k_lin, residual,
            // se corr., rho
            let got = fit_line(constant, "12.0", "12");
            assert_eq!(got.len(), 10, "{case}: {got:?}");
            // d_min, gauges, k/k_lin, a, a se, |I|, K_r nearest, se, K_r farthest,
            // residual, se corr., rho, a se corr.
            let damped = fit_line(decaying, "12.0", "12");
            assert_eq!(damped.len(), 13, "{case}: {damped:?}");
            let picked = [
                got[4], got[5], got[6], got[8], got[9], damped[10], damped[11],
            ];
            let tols = [5e-4, 5e-4, 5e-4, 5e-4, 5e-3, 5e-4, 5e-3];
            for ((g, w), tol) in picked.iter().zip(want).zip(tols) {
                assert!((g - w).abs() <= tol, "{case}: {got:?} {damped:?}");
            }
        }
    }
}

/// `gauges` on the shipped row of gauges at KC = 3 (20 a side) gives the fits that
/// docs/study/README.md quotes: from 2 D on the left, K_r 0.035 at the fitted k 0.906
/// of linear theory's with 0.23 % of the energy left (standard error 0.008), 0.070 at
/// linear theory's k; at
/// 2 f0 the bound wave's fit. A side without three gauges is refused with one line.
#[test]
fn gauges_fits_a_row_and_refuses_a_side_without_three() {
    let row = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/study/reflection-gauge-profile-kc3"
    );
    let out = dfibsph().args(["gauges", row]).output().unwrap();
    assert_success(&out);
    let text = String::from_utf8(out.stdout).unwrap();
    let left = fit_line(&text, "2.0", "20");
    assert_eq!(left.len(), 10, "{left:?}");
    // the standard error of K_r at the fitted k
    assert!((left[5] - 0.008).abs() <= 0.0005, "{left:?}");
    let left = [&left[..5], &left[6..]].concat();
    let want = [2.0, 20.0, 0.070, 0.0216, 0.035, 0.906, 0.0023];
    for (got, want) in left.iter().zip(want) {
        assert!((got - want).abs() < 1e-9 + 1e-6 * want, "{left:?}");
    }
    let out = dfibsph()
        .args(["gauges", row, "--harmonic", "2"])
        .output()
        .unwrap();
    assert_success(&out);
    let text = String::from_utf8(out.stdout).unwrap();
    let (_, bound) = text
        .split_once("with the bound wave at 2 k_1")
        .expect(&text);
    // the three-wave fit from 2 D: k/k_lin, |I|, |R|, |B|, residual, |B| alone, residual
    assert_eq!(fit_line(bound, "2.0", "20").len(), 9, "{text}");

    // the study case's three gauges a side, the right ones moved to the left
    let run = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/study/paper-study-dx0.2/runs/kc3-h0.5"
    );
    let dir = temp("gauges-one-side");
    let case = std::fs::read_to_string(format!("{run}/case.resolved.toml")).unwrap();
    let mut moved = Vec::new();
    let mut right = false;
    for line in case.lines() {
        if right && line.starts_with("x = ") {
            moved.push("x = 1.0".to_string());
        } else {
            moved.push(line.to_string());
        }
        right = line.starts_with("name = \"right_");
    }
    std::fs::write(dir.join("case.resolved.toml"), moved.join("\n")).unwrap();
    std::fs::copy(format!("{run}/gauges.csv"), dir.join("gauges.csv")).unwrap();
    let out = dfibsph().arg("gauges").arg(&dir).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("fewer than three gauges on the right"),
        "{err}"
    );
    let out = dfibsph()
        .args(["gauges", run, "--harmonic", "0"])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
}

/// `gauges --until T --within D` fits what the records cut by hand give: gauges.csv
/// up to t = T and, in it and in case.resolved.toml, only the gauges at most D from the
/// body (the row at KC = 7 in the tank twice as long, 2 periods ending at the last sample
/// up to t = 29, the 18 gauges a side within 60 D). Every line but the first, which names
/// the directory, is the same. A window past the records' end, a distance that is not positive and a
/// distance that leaves fewer than three gauges on a side are refused with one line.
#[test]
fn gauges_until_and_within_fit_the_records_cut_by_hand() {
    let row = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/study/tank-check-kc7-double-row"
    );
    let far = |name: &str| {
        let n = name.trim_matches('"');
        n.strip_prefix("left_")
            .or(n.strip_prefix("right_"))
            .and_then(|d| d.parse::<u32>().ok())
            .is_some_and(|d| d > 60)
    };
    let dir = temp("gauges-cut");
    let case = std::fs::read_to_string(format!("{row}/case.resolved.toml")).unwrap();
    let mut tables: Vec<&str> = case.split("[[gauges]]").collect();
    tables.retain(|t| {
        !t.lines()
            .any(|l| l.strip_prefix("name = ").is_some_and(far))
    });
    std::fs::write(dir.join("case.resolved.toml"), tables.join("[[gauges]]")).unwrap();
    let csv = std::fs::read_to_string(format!("{row}/gauges.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let keep: Vec<usize> = (0..header.len()).filter(|&i| !far(header[i])).collect();
    let pick = |cells: Vec<&str>| keep.iter().map(|&i| cells[i]).collect::<Vec<_>>().join(",");
    let mut cut = vec![pick(header.clone())];
    let mut until = String::new();
    for line in lines {
        let cells: Vec<&str> = line.split(',').collect();
        if cells[0].parse::<f64>().unwrap() <= 29.0 {
            until = cells[0].to_string();
            cut.push(pick(cells));
        }
    }
    std::fs::write(dir.join("gauges.csv"), cut.join("\n") + "\n").unwrap();
    let by_hand = dfibsph()
        .arg("gauges")
        .arg(&dir)
        .args(["--periods", "2"])
        .output()
        .unwrap();
    assert_success(&by_hand);
    let args = ["--periods", "2", "--until", &until, "--within", "60"];
    let by_options = dfibsph().args(["gauges", row]).args(args).output().unwrap();
    assert_success(&by_options);
    let body = |o: &std::process::Output| {
        let text = String::from_utf8(o.stdout.clone()).unwrap();
        let rest = text.split_once('\n').unwrap().1.to_string();
        let first = |d: &str| rest.lines().any(|l| l.split_whitespace().next() == Some(d));
        assert!(first("60.0") && !first("65.0"), "{text}");
        rest
    };
    assert_eq!(body(&by_hand), body(&by_options));
    for (args, why) in [
        (["--until", "70.5"], "until: 70.5 is not within the records"),
        (["--within", "0"], "within: must be a positive distance"),
        (
            ["--within", "5"],
            "fewer than three gauges on the left of the body within 5",
        ),
    ] {
        let out = dfibsph().args(["gauges", row]).args(args).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        assert!(err.contains(why), "{err}");
    }
}

/// `summarise` on a committed grid case writes its summary.json again, the same bytes
/// (the committed one was written by this analysis): the lift peak of kc7-h1 read below
/// the sound of the water column, at 1.94 f0 where the sound's 17.5 f0 was the largest.
/// A run whose forces.csv is not a run's is refused with one line, its summary untouched.
#[test]
fn summarise_writes_a_runs_summary_again() {
    let run = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../docs/study/paper-study-dx0.2/runs/kc7-h1"
    );
    let dir = temp("summarise");
    for f in [
        "case.resolved.toml",
        "summary.json",
        "forces.csv",
        "gauges.csv",
        "probes.csv",
    ] {
        std::fs::copy(format!("{run}/{f}"), dir.join(f)).unwrap();
    }
    let out = dfibsph().arg("summarise").arg(&dir).output().unwrap();
    assert_success(&out);
    let committed = std::fs::read_to_string(format!("{run}/summary.json")).unwrap();
    let again = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    assert_eq!(committed, again);
    let s = dfibsph::summary::read(&dir.join("summary.json")).unwrap();
    let peak = s.bodies[0].cl_peak_f_over_f0.unwrap();
    assert!((peak - 1.94).abs() < 0.01, "{peak}");

    std::fs::write(dir.join("forces.csv"), "t,cd\n0,1\n").unwrap();
    let out = dfibsph().arg("summarise").arg(&dir).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("forces.csv"), "{err}");
    assert_eq!(
        std::fs::read_to_string(dir.join("summary.json")).unwrap(),
        again
    );
}

#[test]
fn check_prints_derived_quantities() {
    let out = dfibsph()
        .args([
            "check",
            concat!(env!("CARGO_MANIFEST_DIR"), "/../../cases/dutsch-kc5.toml"),
            "--threads",
            "2",
        ])
        .output()
        .unwrap();
    assert_success(&out);
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(
        s.contains("particles: fluid") && s.contains("c0 = 10.0000") && s.contains("steps ~"),
        "{s}"
    );
    // the wall-time estimate, from a timing on this machine with the threads asked for
    let est = s
        .lines()
        .find(|l| l.starts_with("estimated wall time: "))
        .unwrap_or_else(|| panic!("no estimate: {s}"));
    assert!(
        est.contains(" on 2 threads (measured ") && est.ends_with("particle-steps/s here)"),
        "{est}"
    );
    // under a day: no warning
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("warning:"), "{err}");
}

/// A case that would take more than a day is warned about, on a line starting
/// `warning:`; a case this large is timed on a coarser copy, so check stays quick.
#[test]
fn check_warns_of_a_case_longer_than_a_day() {
    let dir = temp("long");
    let path = dir.join("long.toml");
    let text = include_str!("../../../cases/paper-kc10-h0.5.toml");
    assert!(text.contains("\nperiods = 10\n"));
    std::fs::write(
        &path,
        text.replace("\nperiods = 10\n", "\nperiods = 10000\n"),
    )
    .unwrap();
    let out = dfibsph()
        .arg("check")
        .arg(&path)
        .args(["--threads", "1"])
        .output()
        .unwrap();
    assert_success(&out);
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(
        s.lines().any(|l| l.starts_with("estimated wall time: ")
            && l.contains(" days on 1 thread (measured ")
            && l.contains(", timing a copy at dx = 0.")),
        "{s}"
    );
    let err = String::from_utf8_lossy(&out.stderr);
    let warning: Vec<&str> = err.lines().filter(|l| l.starts_with("warning: ")).collect();
    assert_eq!(warning.len(), 1, "{err}");
    assert!(
        warning[0].contains("long.toml will take about") && warning[0].contains("more than a day"),
        "{err}"
    );
}

/// `check STUDY` lists every case of the study with its particles and cost, the total
/// and the estimate, instead of refusing the study's tables as unknown case keys.
#[test]
fn check_takes_a_study_file() {
    let out = dfibsph()
        .args([
            "check",
            concat!(
                env!("CARGO_MANIFEST_DIR"),
                "/../../cases/paper-study-coarse.toml"
            ),
            "--threads",
            "1",
        ])
        .output()
        .unwrap();
    assert_success(&out);
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(
        s.starts_with("study: paper-free-surface-study-coarse"),
        "{s}"
    );
    let mut total = 0.0;
    for kc in ["3", "7", "10"] {
        for h in ["0.5", "0.75", "1", "1.5", "2"] {
            let name = format!("kc{kc}-h{h} ");
            let row: Vec<&str> = s
                .lines()
                .find(|l| l.starts_with(&name))
                .unwrap_or_else(|| panic!("no row {name}: {s}"))
                .split_whitespace()
                .collect();
            // case, KC, H/D, particles, dt, steps, particle-steps, wall time (number, unit)
            assert_eq!(row.len(), 9, "{row:?}");
            assert_eq!((row[1], row[2]), (kc, h));
            let particles: f64 = row[3].parse().unwrap();
            let steps: f64 = row[5].parse().unwrap();
            let cost: f64 = row[6].parse().unwrap();
            assert!(particles > 1000.0 && steps > 1000.0, "{row:?}");
            assert!((cost / (particles * steps) - 1.0).abs() < 1e-3, "{row:?}");
            total += cost;
        }
    }
    let line = s
        .lines()
        .find(|l| l.starts_with("total: 15 cases, particle-steps ~ "))
        .unwrap_or_else(|| panic!("{s}"));
    let t: f64 = line["total: 15 cases, particle-steps ~ ".len()..]
        .split(';')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!((t / total - 1.0).abs() < 1e-3, "{t} vs {total}");
    assert!(
        s.lines().any(
            |l| l.starts_with("estimated wall time: ") && l.contains(" on 1 thread (measured ")
        ),
        "{s}"
    );
}

/// `check STUDY --dx DX` costs the study at that spacing, and `--set KEY=VALUE` with that
/// key changed, as `study` would run it; a case file, which sets its own keys, refuses
/// both flags in one line.
#[test]
fn check_takes_the_spacing_and_settings_of_a_study() {
    let study = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../cases/paper-study-coarse.toml"
    );
    let kc3 = |more: &[&str]| -> (f64, f64) {
        let mut cmd = dfibsph();
        cmd.args(["check", study, "--threads", "1"]).args(more);
        let out = cmd.output().unwrap();
        assert_success(&out);
        let s = String::from_utf8_lossy(&out.stdout).into_owned();
        let row: Vec<f64> = s
            .lines()
            .find(|l| l.starts_with("kc3-h0.5 "))
            .unwrap_or_else(|| panic!("{s}"))
            .split_whitespace()
            .skip(3)
            .take(2)
            .map(|v| v.parse().unwrap())
            .collect();
        (row[0], row[1])
    };
    // the study's own dx = 0.2 against 0.25: particles fall about as dx^-2 and the
    // time step grows as dx
    let ((n, dt), (n_coarse, dt_coarse)) = (kc3(&[]), kc3(&["--dx", "0.25"]));
    let ratio = n_coarse / n;
    assert!((ratio - 0.64).abs() < 0.03, "{n} -> {n_coarse}");
    assert!((dt_coarse / dt - 1.25).abs() < 1e-3, "{dt} -> {dt_coarse}");
    // --set numerics.cfl: the same particles, the time step in proportion
    let (n_set, dt_set) = kc3(&["--set", "numerics.cfl=0.1"]);
    assert_eq!(n_set, n);
    assert!((dt_set / dt - 0.5).abs() < 1e-3, "{dt} -> {dt_set}");
    let out = dfibsph()
        .args(["check", study, "--dx=-0.1"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.trim(), "error: --dx: must be positive, got -0.1");
    let case = concat!(env!("CARGO_MANIFEST_DIR"), "/../../cases/dutsch-kc5.toml");
    for (flag, value) in [("--dx", "0.1"), ("--set", "numerics.cfl=0.1")] {
        let out = dfibsph()
            .args(["check", case, flag, value])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        let want = format!("error: {flag}: only a study file");
        assert!(err.starts_with(&want), "{err}");
    }
}

#[test]
fn short_run_writes_every_output() {
    let dir = temp("run");
    let case = dir.join("short.toml");
    std::fs::write(
        &case,
        GOOD.replace("periods = 2", "end_time = 0.3")
            .replace("analysis_periods = 1", "analysis_periods = 0.05")
            .replace(
                "snapshot_every = 1.25",
                "snapshot_every = 0.1\nsnapshot_start = 0",
            ),
    )
    .unwrap();
    let out_dir = dir.join("out");
    let out = dfibsph()
        .arg("run")
        .arg(&case)
        .arg("--out")
        .arg(&out_dir)
        .args(["--threads", "2"])
        .output()
        .unwrap();
    assert_success(&out);
    for f in [
        "case.resolved.toml",
        "forces.csv",
        "gauges.csv",
        "probes.csv",
        "summary.json",
        "vtk/particles.pvd",
        "vtk/snapshot_00000.vtu",
    ] {
        assert!(out_dir.join(f).is_file(), "{f} missing");
    }
    let forces = std::fs::read_to_string(out_dir.join("forces.csv")).unwrap();
    assert!(forces.starts_with("body,t,x,y,u,v,ax,ay,fx_ib,fy_ib,fx,fy,cd,cl\n"));
    assert!(forces.lines().count() > 20);
    let summary = std::fs::read_to_string(out_dir.join("summary.json")).unwrap();
    assert!(summary.contains("\"particle_steps_per_second\""));
    // the cycle plot against the Dütsch curve; this run covers a twentieth of a period,
    // so the comparison at the curve's phases is refused in one line, not a failure
    let png = dir.join("cd.png");
    let out = dfibsph()
        .args(["plot", "cycle"])
        .arg(&out_dir)
        .arg("--reference")
        .arg(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../cases/validation/dutsch1998_kc5_re100_inline_force.csv"
        ))
        .arg("--out")
        .arg(&png)
        .output()
        .unwrap();
    assert_success(&out);
    assert!(png.is_file());
    let s = String::from_utf8_lossy(&out.stdout);
    assert!(
        s.contains("no comparison with reference: no sample of the run within"),
        "{s}"
    );
    // vorticity: the window in the documented form x0,x1,y0,y1 (negative numbers too)
    // and as four numbers; each phase drawn is named on stdout
    let vort = |extra: &[&str]| {
        dfibsph()
            .args(["plot", "vorticity"])
            .arg(&out_dir)
            .arg("--out")
            .arg(dir.join("v.png"))
            .args(extra)
            .output()
            .unwrap()
    };
    for w in [
        &["--window", "-0.5,6.5,-0.5,6.5"][..],
        &["--window", "1", "5", "1", "5"],
        &["--window=0.5,5.5,0.5,5.5"],
    ] {
        let _ = std::fs::remove_file(dir.join("v.png"));
        let out = vort(&[w, &["--phase", "4"]].concat());
        assert_success(&out);
        assert!(dir.join("v.png").is_file(), "{w:?}");
        let s = String::from_utf8_lossy(&out.stdout);
        // snapshots every 0.1 = 7.2 degrees: 4 degrees draws the one at t = 0.1
        assert_eq!(s.lines().count(), 1, "{w:?}: {s}");
        assert!(
            s.starts_with("phase 4°: drew the snapshot at t = 0.10") && s.contains(", phase 7."),
            "{w:?}: {s}"
        );
    }
    for (args, expect) in [
        (&["--window", "1,2,3"][..], "--window: need four numbers"),
        (
            &["--window", "5,1,0,1"],
            "--window: need x0 < x1 and y0 < y1",
        ),
        // the run covers 0 to 21.6 degrees of its period: 90 degrees has no snapshot
        (
            &["--phase", "90"],
            "--phase: phase 90°: the nearest snapshot",
        ),
    ] {
        let out = vort(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(2), "{args:?}: {err}");
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
        assert!(
            err.starts_with(&format!("error: {expect}")),
            "{args:?}: {err}"
        );
    }
    // a reference curve that cannot be read is an I/O error: exit 1, one line
    let out = dfibsph()
        .args(["plot", "cycle"])
        .arg(&out_dir)
        .args(["--reference", "/nonexistent/curve.csv", "--out"])
        .arg(dir.join("cd2.png"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{err}");
    assert!(
        err.trim().lines().count() == 1 && err.contains("/nonexistent/curve.csv: cannot read"),
        "{err}"
    );
    // no temporary files left behind
    for e in std::fs::read_dir(&out_dir).unwrap() {
        assert!(!e.unwrap().file_name().to_string_lossy().contains(".tmp"));
    }
    // the same --out again: refused in one line and left as it was, unless --force
    // clears the run's files (a stale snapshot too) and runs it again
    let rerun = |extra: &[&str]| {
        dfibsph()
            .arg("run")
            .arg(&case)
            .arg("--out")
            .arg(&out_dir)
            .args(["--threads", "2"])
            .args(extra)
            .output()
            .unwrap()
    };
    let out = rerun(&[]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("holds a run already") && err.contains("--resume") && err.contains("--force"),
        "{err}"
    );
    assert_eq!(
        std::fs::read_to_string(out_dir.join("forces.csv")).unwrap(),
        forces
    );
    let stale = out_dir.join("vtk/snapshot_99999.vtu");
    std::fs::write(&stale, "old").unwrap();
    assert_success(&rerun(&["--force"]));
    assert!(!stale.exists());
    assert_eq!(
        std::fs::read_to_string(out_dir.join("forces.csv")).unwrap(),
        forces
    );
}

#[test]
fn bench_prints_particle_steps_per_second_last() {
    let out = dfibsph()
        .args(["bench", "--dx", "0.2", "--steps", "3", "--threads", "1"])
        .output()
        .unwrap();
    assert_success(&out);
    let s = String::from_utf8_lossy(&out.stdout);
    let last = s.trim().lines().last().unwrap();
    assert!(last.starts_with("particle-steps/s: "), "{last}");
    let v: f64 = last["particle-steps/s: ".len()..].parse().unwrap();
    assert!(v > 0.0);
}

/// A closed output pipe (`dfibsph check CASE | head -1`) ends the program quietly, with
/// SIGPIPE as any Unix filter, not with a panic and its backtrace.
#[test]
fn closed_stdout_pipe_is_not_a_panic() {
    use std::os::unix::process::ExitStatusExt;
    use std::process::Stdio;
    let case = concat!(env!("CARGO_MANIFEST_DIR"), "/../../cases/dutsch-kc5.toml");
    let mut child = dfibsph()
        .arg("check")
        .arg(case)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // close the read end before the program has printed (it needs milliseconds to start)
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
    assert!(
        out.status.success() || out.status.signal() == Some(libc::SIGPIPE),
        "{:?}: {err}",
        out.status
    );
}

/// `bench` times a given case on either backend and ends with its rate; an unknown
/// backend is refused with exit status 2, naming the choices.
#[test]
fn bench_takes_a_case_and_a_backend() {
    let case = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../cases/dutsch-kc5-quick.toml"
    );
    for backend in ["fast", "reference"] {
        let out = dfibsph()
            .args([
                "bench",
                "--case",
                case,
                "--steps",
                "2",
                "--backend",
                backend,
            ])
            .output()
            .unwrap();
        assert_success(&out);
        let text = String::from_utf8_lossy(&out.stdout);
        assert!(text.contains(&format!("backend {backend}")), "{text}");
        let last = text.trim().lines().last().unwrap();
        let rate: f64 = last
            .strip_prefix("particle-steps/s: ")
            .unwrap_or_else(|| panic!("last line: {last}"))
            .parse()
            .unwrap();
        assert!(rate > 0.0, "{last}");
    }
    let out = dfibsph()
        .args(["bench", "--case", case, "--backend", "cuda"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    assert!(err.contains("fast, reference, gpu, auto"), "{err}");
}

/// With no GPU adapter (the Vulkan loader pointed at no driver), `--backend gpu` exits
/// with status 2 and one line naming the APIs tried, and `auto` falls back to `fast`
/// saying so.
#[test]
fn no_gpu_adapter_is_one_line_and_auto_falls_back() {
    let case = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../cases/dutsch-kc5-quick.toml"
    );
    let no_driver = |backend: &str| {
        dfibsph()
            .env("VK_ICD_FILENAMES", "/nonexistent.json")
            .env("VK_DRIVER_FILES", "/nonexistent.json")
            .args([
                "bench",
                "--case",
                case,
                "--steps",
                "1",
                "--backend",
                backend,
            ])
            .output()
            .unwrap()
    };
    let out = no_driver("gpu");
    let err = String::from_utf8_lossy(&out.stderr);
    assert_eq!(out.status.code(), Some(2), "{err}");
    let line = err
        .lines()
        .find(|l| l.starts_with("error:"))
        .unwrap_or_else(|| panic!("{err}"));
    assert!(
        line.contains("no GPU adapter found") && line.contains("Vulkan"),
        "{line}"
    );
    let out = no_driver("auto");
    assert_success(&out);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("backend auto: fast (no GPU adapter found"),
        "{err}"
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("backend fast"));
}

/// `from` and everything under it copied to `to`.
fn copy_tree(from: &std::path::Path, to: &std::path::Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_tree(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).unwrap();
        }
    }
}

/// Collecting a copy of the shipped `docs/study/paper-study-layout-dx0.2` gives its
/// report.md byte for byte, the reflection pooled per KC included (docs/study/README.md,
/// "One tank's K_r from all its sides"): the archive is what the present version writes
/// from its cases' records.
#[test]
fn the_shipped_layout_study_collects_to_its_own_report() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../..");
    let shipped = std::path::PathBuf::from(format!("{root}/docs/study/paper-study-layout-dx0.2"));
    let out = temp("layout-collect").join("study");
    copy_tree(&shipped, &out);
    let o = dfibsph()
        .args([
            "study",
            &format!("{root}/cases/paper-study.toml"),
            "--dx",
            "0.2",
            "--out",
        ])
        .arg(&out)
        .arg("--collect")
        .output()
        .unwrap();
    // 3: written, with a warning naming the cases not finished yet
    let err = String::from_utf8_lossy(&o.stderr);
    let partial =
        o.status.code() == Some(3) && err.lines().all(|l| l.contains("have not finished"));
    assert!(o.status.success() || partial, "{err}");
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(report.contains("Pooled per KC"), "{report}");
    assert_eq!(
        report,
        std::fs::read_to_string(shipped.join("report.md")).unwrap()
    );
    let _ = std::fs::remove_dir_all(out);
}
