//! `dfibsph study` killed while its second case runs, then restarted: every case ends up
//! in study.csv exactly once, and the case finished before the kill is not rerun.

use std::io::{BufRead, BufReader};
use std::process::{Command, Stdio};

const BASE: &str = include_str!("../../dfibsph/tests/data/tiny-study-base.toml");

const STUDY: &str = r#"
[study]
name = "kill"
base_case = "base.toml"
[grid]
keulegan_carpenter = [1, 1.5]
submergence = [0.5]
[overrides.run]
periods = 1
"#;

fn dfibsph() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dfibsph"))
}

#[test]
fn killed_study_restarted_finishes_every_case_once() {
    let dir = std::env::temp_dir().join(format!("dfibsph-cli-kill-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("base.toml"), BASE).unwrap();
    std::fs::write(dir.join("study.toml"), STUDY).unwrap();
    let out = dir.join("out");
    let args = |c: &mut Command| {
        c.arg("study")
            .arg(dir.join("study.toml"))
            .arg("--out")
            .arg(&out)
            .args(["--jobs", "1", "--threads", "1"]);
    };
    let mut cmd = dfibsph();
    args(&mut cmd);
    let mut child = cmd.stderr(Stdio::piped()).spawn().unwrap();
    let stderr = BufReader::new(child.stderr.take().unwrap());
    let mut seen = Vec::new();
    for line in stderr.lines() {
        let line = line.unwrap();
        let second = line.starts_with("[2/2]");
        seen.push(line);
        if second {
            child.kill().unwrap();
            break;
        }
    }
    child.wait().unwrap();
    assert!(seen.iter().any(|l| l.starts_with("[2/2]")), "{seen:?}");
    let first = out.join("runs/kc1-h0.5/summary.json");
    let stamp = std::fs::metadata(&first).unwrap().modified().unwrap();
    assert!(!out.join("runs/kc1.5-h0.5/summary.json").exists());

    let mut cmd = dfibsph();
    args(&mut cmd);
    let o = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("kc1-h0.5: finished before, kept"), "{err}");
    assert!(err.contains("[1/1] kc1.5-h0.5: started"), "{err}");
    assert_eq!(
        std::fs::metadata(&first).unwrap().modified().unwrap(),
        stamp
    );
    let csv = std::fs::read_to_string(out.join("study.csv")).unwrap();
    let names: Vec<&str> = csv
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(names, vec!["kc1-h0.5", "kc1.5-h0.5"], "{csv}");
    assert!(
        csv.lines()
            .skip(1)
            .all(|l| l.split(',').nth(6) == Some("ok")),
        "{csv}"
    );

    // `plot study` names every file it writes, on stdout
    let o = dfibsph()
        .args(["plot", "study"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = String::from_utf8_lossy(&o.stdout);
    let wrote: Vec<&str> = text
        .lines()
        .filter_map(|l| l.strip_prefix("wrote "))
        .collect();
    for f in [
        "study.csv",
        "report.md",
        "figures/spectra-cl.png",
        "figures/trend-cl-rms.png",
    ] {
        let want = out.join(f);
        assert!(
            wrote.iter().any(|w| std::path::Path::new(w) == want),
            "{f}: {text}"
        );
    }
    assert!(
        wrote.iter().all(|w| std::path::Path::new(w).is_file()),
        "{text}"
    );
    assert!(text.contains("kept 6 case figure(s)"), "{text}");

    // the spectra's frequency axis can be set; a bad value is refused in one line
    let o = dfibsph()
        .args(["plot", "study"])
        .arg(&out)
        .args(["--spectrum-max-f", "12"])
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = dfibsph()
        .args(["plot", "study"])
        .arg(&out)
        .args(["--spectrum-max-f", "0"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(
        err.trim(),
        "error: --spectrum-max-f: must be positive, got 0",
        "{err}"
    );

    // a study file that cannot be read: an I/O error, one line, exit 1
    let o = dfibsph()
        .args(["study", "/nonexistent/study.toml", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    let o = dfibsph()
        .args(["plot", "vorticity"])
        .arg(out.join("runs/kc1-h0.5"))
        .args(["--phase", "400"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));
    std::fs::remove_dir_all(&dir).ok();
}
