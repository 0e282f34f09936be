//! `dfibsph study` killed while its second case runs, then resumed: every case ends up
//! in study.csv exactly once, and the case finished before the kill is not rerun.
//! SIGTERM stops every running case with a checkpoint (exit 143) and `--resume`
//! continues them to the bytes of a study never interrupted; a case changed since its
//! checkpoint starts again. An `--out` holding a run is refused without `--resume` or
//! `--force`; `--slurm` writes the job array; bad options are refused in one line; a
//! `[resolution]` quotes other studies' rows at the top of the report.

mod common;

use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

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

    // the same command again is refused: the directory holds a run
    let mut cmd = dfibsph();
    args(&mut cmd);
    let o = cmd.output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains(&out.display().to_string())
            && err.contains("--resume")
            && err.contains("--force"),
        "{err}"
    );

    let mut cmd = dfibsph();
    args(&mut cmd);
    let o = cmd.arg("--resume").output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("kc1-h0.5: finished before, kept"), "{err}");
    // killed before or after its first checkpoint
    assert!(
        err.contains("[1/1] kc1.5-h0.5: started")
            || err.contains("[1/1] kc1.5-h0.5: resumed from its checkpoint"),
        "{err}"
    );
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

/// A fresh directory holding the tiny base case and `study` as study.toml.
fn workdir(name: &str, study: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dfibsph-cli-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(dir.join("base.toml"), BASE).unwrap();
    std::fs::write(dir.join("study.toml"), study).unwrap();
    dir
}

fn study_cmd(dir: &Path, out: &Path, more: &[&str]) -> Command {
    let mut c = dfibsph();
    c.arg("study")
        .arg(dir.join("study.toml"))
        .arg("--out")
        .arg(out)
        .args(more);
    c
}

/// study.csv without its wall_seconds column.
fn table_without_wall_time(out: &Path) -> Vec<String> {
    let csv = std::fs::read_to_string(out.join("study.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    let col = header
        .split(',')
        .position(|c| c == "wall_seconds")
        .unwrap_or_else(|| panic!("no wall_seconds column: {header}"));
    csv.lines()
        .map(|l| {
            let mut cells: Vec<&str> = l.split(',').collect();
            cells.remove(col);
            cells.join(",")
        })
        .collect()
}

/// Spawn `cmd` with stderr read line by line: the child, and a channel of its lines.
fn spawn_lines(mut cmd: Command) -> (Child, std::sync::mpsc::Receiver<String>) {
    let mut child = cmd.stderr(Stdio::piped()).spawn().unwrap();
    let err = BufReader::new(child.stderr.take().unwrap());
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        for line in err.lines() {
            let Ok(line) = line else { break };
            if tx.send(line).is_err() {
                break;
            }
        }
    });
    (child, rx)
}

/// Lines from `rx` up to and including the first for which `until` holds (panics,
/// with the lines so far, if the stream ends first).
fn read_until(
    rx: &std::sync::mpsc::Receiver<String>,
    seen: &mut Vec<String>,
    until: impl Fn(&str) -> bool,
) {
    loop {
        match rx.recv_timeout(Duration::from_secs(120)) {
            Ok(l) => {
                let done = until(&l);
                seen.push(l);
                if done {
                    return;
                }
            }
            Err(_) => panic!("the line never came: {seen:#?}"),
        }
    }
}

const TWO_CASES: &str = r#"
[study]
name = "sigterm"
base_case = "base.toml"
[grid]
keulegan_carpenter = [1, 1.5]
submergence = [0.5]
"#;

#[test]
fn sigterm_checkpoints_every_running_case_and_resume_matches_an_uninterrupted_study() {
    let dir = workdir("sigterm", TWO_CASES);
    let (want, out) = (dir.join("want"), dir.join("out"));
    let two = ["--jobs", "2", "--threads", "2"];
    let o = study_cmd(&dir, &want, &two).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));

    // both cases running, each with a checkpoint: SIGTERM
    let (mut child, rx) = spawn_lines(study_cmd(&dir, &out, &two));
    let mut seen = Vec::new();
    read_until(&rx, &mut seen, |l| l.starts_with("dfibsph "));
    assert!(
        seen[0].contains("(2 cases, 2 to run)")
            && seen[0].contains("2 at a time on 1 thread(s) each (--threads 2 / 2 at a time)"),
        "{seen:?}"
    );
    let runs = ["kc1-h0.5", "kc1.5-h0.5"].map(|c| out.join("runs").join(c));
    let t0 = Instant::now();
    while !runs.iter().all(|r| r.join("checkpoint.bin").exists()) {
        assert!(t0.elapsed() < Duration::from_secs(120), "no checkpoints");
        assert!(child.try_wait().unwrap().is_none(), "the study ended first");
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(unsafe { libc::kill(child.id() as i32, libc::SIGTERM) }, 0);
    let status = child.wait().unwrap();
    let err: Vec<String> = seen.into_iter().chain(rx.iter()).collect();
    let err = err.join("\n");
    assert_eq!(status.code(), Some(143), "{err}");
    let last = err.lines().last().unwrap();
    assert!(
        last.starts_with("SIGTERM: 2 running case(s) stopped with a checkpoint: ")
            && last.contains("kc1-h0.5 (t = ")
            && last.contains("kc1.5-h0.5 (t = ")
            && last.ends_with(&format!(
                "continue with: dfibsph study {} --out {} --jobs 2 --threads 2 --resume",
                dir.join("study.toml").display(),
                out.display()
            )),
        "{err}"
    );
    let mut stopped_at = Vec::new();
    for r in &runs {
        assert!(!r.join("summary.json").exists(), "{err}");
        let ck = dfibsph::checkpoint::read(&r.join("checkpoint.bin")).unwrap();
        assert!(ck.solver.progress.time > 0.0);
        stopped_at.push(ck.solver.progress.time);
    }

    // --status names each stopped case with the time of its checkpoint, and changes nothing
    let status = |out: &std::path::Path| {
        let o = study_cmd(&dir, out, &["--status"]).output().unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        String::from_utf8(o.stdout).unwrap()
    };
    let before = std::fs::read(runs[0].join("checkpoint.bin")).unwrap();
    let text = status(&out);
    assert!(
        text.lines()
            .next()
            .unwrap()
            .contains("2 cases, 0 finished, 2 partway"),
        "{text}"
    );
    for (c, t) in ["kc1-h0.5", "kc1.5-h0.5"].iter().zip(&stopped_at) {
        assert!(
            text.lines().any(|l| l.starts_with(&format!("{c} "))
                && l.contains(&format!("partway: checkpoint at t = {t:.4} of "))),
            "{c}: {text}"
        );
    }
    assert!(
        text.lines().last().unwrap().starts_with("left: about "),
        "{text}"
    );
    assert_eq!(
        std::fs::read(runs[0].join("checkpoint.bin")).unwrap(),
        before
    );
    let done = status(&want);
    assert!(
        done.lines()
            .next()
            .unwrap()
            .contains("2 cases, 2 finished, 0 partway"),
        "{done}"
    );
    assert!(done.contains("left: about 0.00e0 particle-steps"), "{done}");

    // --resume continues both from their checkpoints, to the same bytes; a damaged
    // newest checkpoint is passed over, with a warning, for the one before it
    let newest = runs[0].join("checkpoint.bin");
    let mut bytes = std::fs::read(&newest).unwrap();
    let k = bytes.len() / 2;
    bytes[k] ^= 0x10;
    std::fs::write(&newest, bytes).unwrap();
    assert!(runs[0].join("checkpoint.prev.bin").exists());
    let o = study_cmd(&dir, &out, &two)
        .arg("--resume")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.lines().any(|l| l.starts_with("warning: kc1-h0.5: ")
            && l.contains("checksum mismatch")
            && l.ends_with("using the other checkpoint")),
        "{err}"
    );
    for c in ["kc1-h0.5", "kc1.5-h0.5"] {
        assert!(
            err.lines()
                .any(|l| l.contains(&format!("{c}: resumed from its checkpoint at step"))),
            "{err}"
        );
        let (a, b) = (
            common::run_outputs(&want.join("runs").join(c)),
            common::run_outputs(&out.join("runs").join(c)),
        );
        assert_eq!(a.len(), b.len(), "{c}");
        for ((n, x), (_, y)) in a.iter().zip(&b) {
            assert!(x == y, "{c}: {n} differs from the uninterrupted study");
        }
    }
    let o = study_cmd(&dir, &out, &["--collect"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_eq!(
        table_without_wall_time(&out),
        table_without_wall_time(&want)
    );
    // a [resolution] listing the uninterrupted study quotes its rows at the top of the
    // report, naming a directory it cannot read; without it the quote goes again
    let with_resolution = format!("{TWO_CASES}[resolution]\nstudies = [\"want\", \"missing\"]\n");
    std::fs::write(dir.join("study.toml"), with_resolution).unwrap();
    let o = study_cmd(&dir, &out, &["--collect"]).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.lines()
            .any(|l| l.starts_with("warning: resolution study ") && l.contains("missing")),
        "{err}"
    );
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    let top = report.split("## Results").next().unwrap();
    assert!(top.contains("## Resolution"), "{report}");
    assert_eq!(top.matches(" | want |\n").count(), 2, "{top}");
    assert_eq!(top.matches(" | this study |\n").count(), 2, "{top}");
    assert!(out.join("resolution.json").is_file());
    std::fs::write(dir.join("study.toml"), TWO_CASES).unwrap();
    let o = study_cmd(&dir, &out, &["--collect"]).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!out.join("resolution.json").exists());
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    assert!(!report.contains("## Resolution"), "{report}");
    // collected with another spacing, the finished cases are named as of other settings
    let o = study_cmd(&dir, &out, &["--collect", "--dx", "0.25"])
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    assert!(
        err.contains("2 case(s) finished with other settings")
            && err.contains("kc1-h0.5, kc1.5-h0.5")
            && !err.contains("have not finished"),
        "{err}"
    );

    // a case changed since its checkpoint starts again, and says so
    let mut child_cmd = study_cmd(&dir, &want, &["--case", "kc1.5-h0.5", "--resume"]);
    let s = want.join("runs/kc1.5-h0.5/summary.json");
    std::fs::remove_file(&s).unwrap();
    let changed = TWO_CASES.replace("[grid]", "samples_per_period = 100\n[grid]");
    std::fs::write(dir.join("study.toml"), changed).unwrap();
    child_cmd.arg("--threads").arg("1");
    let (mut child, rx) = spawn_lines(child_cmd);
    let mut seen = Vec::new();
    read_until(&rx, &mut seen, |l| l.starts_with("[1/1]"));
    let _ = unsafe { libc::kill(child.id() as i32, libc::SIGINT) };
    let status = child.wait().unwrap();
    let text = seen.join("\n");
    assert!(
        text.contains("kc1.5-h0.5: not resumed (the case changed since its checkpoint was written): starting it again from t = 0")
            && text.contains("[1/1] kc1.5-h0.5: started on 1 thread(s)")
            && text.contains("(case kc1.5-h0.5 of 2 cases)"),
        "{text}"
    );
    assert_eq!(status.code(), Some(130), "{text}");
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn out_dirs_holding_runs_are_refused_and_slurm_arrays_are_written() {
    let dir = workdir("outdir", TWO_CASES);
    let out = dir.join("out");
    let one_line = |o: &std::process::Output, code: i32, want: &[&str]| {
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(code), "{err}");
        assert_eq!(err.trim().lines().count(), 1, "{err}");
        for w in want {
            assert!(err.contains(w), "{w:?} not in {err}");
        }
    };
    // a study directory: refused without --resume or --force
    std::fs::create_dir_all(out.join("runs/kc1-h0.5")).unwrap();
    std::fs::write(out.join("runs/kc1-h0.5/forces.csv"), "old").unwrap();
    let o = study_cmd(&dir, &out, &[]).output().unwrap();
    one_line(&o, 2, &[&out.display().to_string(), "--resume", "--force"]);
    // another kind of directory is never cleared
    let other = dir.join("other");
    std::fs::create_dir_all(&other).unwrap();
    std::fs::write(other.join("notes.txt"), "mine").unwrap();
    let o = study_cmd(&dir, &other, &["--force"]).output().unwrap();
    one_line(&o, 2, &["not a study's"]);
    assert!(other.join("notes.txt").exists());
    let o = study_cmd(&dir, &out, &["--resume", "--force"])
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(2));

    // --slurm --force: cleared, then the job array of every case
    let o = study_cmd(
        &dir,
        &out,
        &[
            "--slurm",
            "--force",
            "--threads",
            "3",
            "--dx",
            "0.2",
            "--set",
            "numerics.cfl=0.198",
        ],
    )
    .output()
    .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!out.join("runs").exists());
    let script = std::fs::read_to_string(out.join("slurm/study.sbatch")).unwrap();
    let bin = std::path::absolute(env!("CARGO_BIN_EXE_dfibsph")).unwrap();
    let study = std::path::absolute(dir.join("study.toml")).unwrap();
    let abs_out = std::path::absolute(&out).unwrap();
    for want in [
        "#SBATCH --array=0-1\n".to_string(),
        "#SBATCH --cpus-per-task=3\n".into(),
        "#SBATCH --requeue\n".into(),
        "#SBATCH --signal=B:TERM@300\n".into(),
        "cases=(kc1-h0.5 kc1.5-h0.5)\n".into(),
        format!(
            "{} study {} --out {} --case \"$case\" --resume --threads 3 --dx 0.2 --set numerics.cfl=0.198 &\n",
            bin.display(),
            study.display(),
            abs_out.display()
        ),
        format!(
            "{} study {} --dx 0.2 --set numerics.cfl=0.198 --out {} --collect\n",
            bin.display(),
            study.display(),
            abs_out.display()
        ),
    ] {
        assert!(script.contains(&want), "{want:?} not in\n{script}");
    }
    assert!(!script.contains("--partition"), "{script}");
    assert!(out.join("slurm/logs").is_dir());
    // a directory holding only the job script is not a run
    let o = study_cmd(
        &dir,
        &out,
        &["--slurm", "--partition", "short", "--time", "1:00:00"],
    )
    .output()
    .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let script = std::fs::read_to_string(out.join("slurm/study.sbatch")).unwrap();
    assert!(
        script.contains("#SBATCH --partition=short\n")
            && script.contains("#SBATCH --time=1:00:00\n")
            && script.contains("#SBATCH --cpus-per-task=1\n"),
        "{script}"
    );

    // bad input: one line naming the field or flag, exit 2
    let o = study_cmd(&dir, &out, &["--case", "kc9-h9", "--resume"])
        .output()
        .unwrap();
    one_line(&o, 2, &["--case", "kc9-h9", "kc1-h0.5, kc1.5-h0.5"]);
    let o = study_cmd(&dir, &out, &["--collect"]).output().unwrap();
    one_line(&o, 2, &["no study.json"]);
    let o = study_cmd(&dir, &out, &["--slurm", "--time", "soon"])
        .output()
        .unwrap();
    one_line(&o, 2, &["--time: must be a Slurm time limit"]);
    let o = study_cmd(&dir, &out, &["--slurm", "--set", "numerics.cfl"])
        .output()
        .unwrap();
    one_line(&o, 2, &["--set", "has no '='"]);
    let o = study_cmd(&dir, &out, &["--submit"]).output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    std::fs::write(
        dir.join("study.toml"),
        format!("{TWO_CASES}[slurm]\npartion = \"debug\"\n"),
    )
    .unwrap();
    let o = study_cmd(&dir, &out, &["--slurm"]).output().unwrap();
    one_line(&o, 2, &["slurm.partion: unknown key"]);
    std::fs::remove_dir_all(&dir).ok();
}
