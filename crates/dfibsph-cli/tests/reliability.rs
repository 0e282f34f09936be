//! Runs that survive: kill -9 at random moments and `--resume` gives the bytes of a run
//! never interrupted (with 1 and 2 threads); SIGINT / SIGTERM stop with a checkpoint
//! and exit 130 / 143; an unstable run exits 3 with its report and the state of the step
//! before; corrupted, truncated and foreign checkpoints are refused (exit 2), falling
//! back to the previous checkpoint where it is good.
//!
//! `DFIBSPH_KILL_SEEDS=N` sets the number of random kill schedules per thread count
//! (default 3); docs/reliability.md gives a run with more.

mod common;

use dfibsph::checkpoint;
use std::io::{BufRead, BufReader};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Output, Stdio};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// A small free-surface case (about 1900 particles, about 550 steps): forces, two
/// gauges, a line probe at six phases, snapshots and a checkpoint every 0.04.
const CASE: &str = r#"
[case]
name = "tiny-free-surface"

[flow]
reynolds = 100
keulegan_carpenter = 2
froude = 0.5

[numerics]
dx = 0.1

[tank]
length = 6
height = 3
water_depth = 2.5
damping_length = 1

[[bodies]]
name = "cylinder"
diameter = 1
center_x = 3
submergence = 0.5

[run]
end_time = 0.4
analysis_periods = 0.15
sample_every = 0.01
snapshot_every = 0.15
snapshot_start = 0
checkpoint_every = 0.04

[[gauges]]
name = "g2"
x = 2

[[gauges]]
name = "g3"
x = 3

[[line_probes]]
name = "above"
x = 3
y = [2.0, 2.9]
points = 10
phases = [0, 18, 36, 54, 72, 90]
"#;

fn dfibsph() -> Command {
    Command::new(env!("CARGO_BIN_EXE_dfibsph"))
}

/// A fresh directory holding `case.toml` (the case text given).
fn workdir(name: &str, case: &str) -> (PathBuf, PathBuf) {
    let d = std::env::temp_dir().join(format!("dfibsph-rel-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let case_path = d.join("case.toml");
    std::fs::write(&case_path, case).unwrap();
    (d, case_path)
}

fn run_cmd(case: &Path, out: &Path, threads: usize, resume: bool) -> Command {
    let mut c = dfibsph();
    c.arg("run").arg(case).arg("--out").arg(out);
    c.args(["--threads", &threads.to_string()]);
    if resume {
        c.arg("--resume");
    }
    c
}

fn run_to_end(case: &Path, out: &Path, threads: usize, resume: bool) -> Output {
    let o = run_cmd(case, out, threads, resume).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    o
}

/// The outputs compared byte for byte (`common::run_outputs`).
fn outputs(out: &Path) -> Outputs {
    common::run_outputs(out)
}

fn assert_same_outputs(want: &[(String, Vec<u8>)], got: &[(String, Vec<u8>)], what: &str) {
    let names = |v: &[(String, Vec<u8>)]| v.iter().map(|(n, _)| n.clone()).collect::<Vec<_>>();
    assert_eq!(names(want), names(got), "{what}: files differ");
    for ((n, a), (_, b)) in want.iter().zip(got) {
        assert!(a == b, "{what}: {n} differs");
    }
}

/// Nothing in `out` is half-written: every checkpoint decodes, every VTU/PVD is closed,
/// summary.json is closed, and every CSV is whole up to the mark the newest checkpoint
/// recorded for it (a kill during an append may leave part of a line after that mark;
/// a resume cuts it away, and the readers take whole lines only).
fn assert_whole(out: &Path) {
    let mut marks = None;
    for name in [checkpoint::PREV_FILE, checkpoint::FILE] {
        let p = out.join(name);
        if p.exists() {
            let ck = checkpoint::read(&p).unwrap_or_else(|e| panic!("{e}"));
            marks = Some(ck.runner.series);
        }
    }
    let mark_of = |name: &str| {
        marks.map(|m| match name {
            "forces.csv" => m.forces.bytes,
            "gauges.csv" => m.gauges.bytes,
            _ => m.probes.bytes,
        })
    };
    for dir in [out.to_path_buf(), out.join("vtk")] {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in entries {
            let path = e.unwrap().path();
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            if name.contains(".tmp") || path.is_dir() {
                continue; // temporaries are removed by the next run
            }
            let bytes = std::fs::read(&path).unwrap();
            let ok = if name.ends_with(".csv") {
                // without a checkpoint a resume starts afresh: the header must be whole
                let header = bytes
                    .iter()
                    .position(|&b| b == b'\n')
                    .map_or(usize::MAX, |i| i + 1);
                let cut = mark_of(&name).map_or(header, |m| m as usize);
                bytes.len() >= cut && bytes[..cut].ends_with(b"\n")
            } else if name.ends_with(".toml") {
                bytes.ends_with(b"\n")
            } else if name.ends_with(".vtu") || name.ends_with(".pvd") {
                bytes.ends_with(b"</VTKFile>\n")
            } else if name.ends_with(".json") {
                bytes.ends_with(b"}")
            } else {
                true
            };
            assert!(ok, "{} is not whole", path.display());
        }
    }
}

/// Output files by name, with their bytes.
type Outputs = Vec<(String, Vec<u8>)>;

/// The uninterrupted run (1 thread), computed once, with its wall time.
fn reference() -> &'static (Outputs, Duration) {
    static REF: OnceLock<(Outputs, Duration)> = OnceLock::new();
    REF.get_or_init(|| {
        let (d, case) = workdir("reference", CASE);
        let t = Instant::now();
        run_to_end(&case, &d.join("out"), 1, false);
        let wall = t.elapsed();
        let v = outputs(&d.join("out"));
        assert_whole(&d.join("out"));
        (v, wall)
    })
}

/// xorshift64*: a small deterministic generator for the kill delays.
struct Rng(u64);

impl Rng {
    fn next_f64(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// Kill the child with SIGKILL if it is still running; whether it was.
fn kill9(child: &mut Child) -> bool {
    let running = child.try_wait().unwrap().is_none();
    if running {
        child.kill().unwrap(); // SIGKILL on Unix
    }
    child.wait().unwrap();
    running
}

fn kill_and_resume(threads: usize) {
    let (want, wall) = reference();
    let seeds: u64 = std::env::var("DFIBSPH_KILL_SEEDS")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(3);
    let mut kills = 0;
    for seed in 1..=seeds {
        let mut rng = Rng(0x9e37_79b9_7f4a_7c15 ^ (seed * 7919 + threads as u64));
        let (d, case) = workdir(&format!("kill-{threads}-{seed}"), CASE);
        let out = d.join("out");
        // up to three kills, each at a random moment of what is left of the run (a
        // resumed leg has less to do: its window shrinks), then run to the end
        for leg in 0..3 {
            let mut child = run_cmd(&case, &out, threads, true)
                .stderr(Stdio::null())
                .spawn()
                .unwrap();
            let delay = wall.mul_f64((0.05 + 0.6 * rng.next_f64()) * 0.6f64.powi(leg));
            std::thread::sleep(delay);
            if !kill9(&mut child) {
                break;
            }
            kills += 1;
            assert_whole(&out);
        }
        run_to_end(&case, &out, threads, true);
        assert_same_outputs(
            want,
            &outputs(&out),
            &format!("seed {seed}, {threads} threads"),
        );
        assert_whole(&out);
        let _ = std::fs::remove_dir_all(&d);
    }
    eprintln!("kill -9 survived: {kills} kills over {seeds} seeds with {threads} thread(s)");
    assert!(kills > 0, "no run was killed while running");
}

#[test]
fn kill9_at_random_moments_then_resume_matches_uninterrupted_1_thread() {
    kill_and_resume(1);
}

#[test]
fn kill9_at_random_moments_then_resume_matches_uninterrupted_2_threads() {
    kill_and_resume(2);
}

/// Spawn a run and wait for its first line on stderr (printed after the signal
/// handlers are installed); the rest of stderr is read by the returned thread.
fn spawn_running(case: &Path, out: &Path) -> (Child, std::thread::JoinHandle<String>) {
    let mut child = run_cmd(case, out, 1, false)
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut err = BufReader::new(child.stderr.take().unwrap());
    let mut first = String::new();
    err.read_line(&mut first).unwrap();
    assert!(first.contains("dfibsph"), "{first}");
    let rest = std::thread::spawn(move || {
        let mut s = String::new();
        for line in err.lines() {
            s.push_str(&line.unwrap());
            s.push('\n');
        }
        s
    });
    (child, rest)
}

/// Spawn a run, wait `frac` of the reference wall time, then send it `sig`, `times` times
/// in a row; its exit status and stderr. The reference wall time was measured under
/// whatever load the test suite had at that moment: if the run has already finished
/// when the signal is due (the machine is less loaded now), start it again with half
/// the wait, up to three times.
fn run_and_signal(
    case: &Path,
    out: &Path,
    wall: Duration,
    frac: f64,
    sig: i32,
    times: usize,
) -> (std::process::ExitStatus, String) {
    let mut frac = frac;
    for _ in 0..3 {
        let _ = std::fs::remove_dir_all(out);
        let (mut child, rest) = spawn_running(case, out);
        std::thread::sleep(wall.mul_f64(frac));
        if child.try_wait().unwrap().is_none() {
            for _ in 0..times {
                assert_eq!(unsafe { libc::kill(child.id() as i32, sig) }, 0);
            }
            let status = child.wait().unwrap();
            return (status, rest.join().unwrap());
        }
        let _ = rest.join();
        frac *= 0.5;
    }
    panic!("the run ended before the signal was due, three times");
}

fn signal_stops_with_checkpoint(sig: i32, code: i32, name: &str) {
    let (want, wall) = reference();
    let (d, case) = workdir(&format!("signal-{name}"), CASE);
    let out = d.join("out");
    let (status, err) = run_and_signal(&case, &out, *wall, 0.4, sig, 1);
    assert_eq!(status.code(), Some(code), "{err}");
    assert!(err.contains(name) && err.contains("--resume"), "{err}");
    let ck = checkpoint::read(&out.join(checkpoint::FILE)).unwrap();
    assert!(
        ck.solver.progress.time < 0.4,
        "stopped at the end: t = {}",
        ck.solver.progress.time
    );
    assert_whole(&out);
    run_to_end(&case, &out, 2, true);
    assert_same_outputs(want, &outputs(&out), name);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn sigint_stops_with_a_checkpoint_exit_130_and_resumes_identically() {
    signal_stops_with_checkpoint(libc::SIGINT, 130, "SIGINT");
}

#[test]
fn sigterm_stops_with_a_checkpoint_exit_143_and_resumes_identically() {
    signal_stops_with_checkpoint(libc::SIGTERM, 143, "SIGTERM");
}

#[test]
fn a_second_sigint_exits_at_once_with_130_and_leaves_whole_files() {
    let (_, wall) = reference();
    let (d, case) = workdir("double-sigint", CASE);
    let out = d.join("out");
    let (status, err) = run_and_signal(&case, &out, *wall, 0.3, libc::SIGINT, 2);
    assert_eq!(status.code(), Some(130), "{err}");
    assert_whole(&out);
    let _ = std::fs::remove_dir_all(&d);
}

/// Parse "at step N" out of an instability message.
fn failed_step(msg: &str) -> u64 {
    let k = msg.find("at step ").expect("names the step") + "at step ".len();
    msg[k..]
        .split(|c: char| !c.is_ascii_digit())
        .next()
        .unwrap()
        .parse()
        .unwrap()
}

#[test]
fn a_time_step_too_large_ends_with_status_3_and_the_state_of_the_step_before() {
    // cfl = 1 is accepted (the range is 0.001 ... 1) but unstable for this case with the
    // corrected gradient everywhere but the body; the density band [0.8, 1.25] stops it
    let unstable = "dx = 0.1\ncfl = 1.0\nkernel_correction = \"outside-bodies\"\n\
                    density_ratio_band = [0.8, 1.25]";
    let (d, case) = workdir("unstable", &CASE.replace("dx = 0.1", unstable));
    let out = d.join("out");
    let o = run_cmd(&case, &out, 2, false).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    let msg = err.lines().last().unwrap();
    assert!(
        msg.contains("unstable at step")
            && msg.contains("particle")
            && msg.contains("density ratio"),
        "{msg}"
    );
    for f in [
        "vtk/unstable.vtu",
        "vtk/last_good.vtu",
        "forces.csv",
        "gauges.csv",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let ck = checkpoint::read(&out.join(checkpoint::FILE)).unwrap();
    assert_eq!(ck.solver.progress.step + 1, failed_step(msg), "{msg}");
    assert_whole(&out);
    // resuming the checkpoint of the step before fails again, the same way
    let o = run_cmd(&case, &out, 1, true).output().unwrap();
    let again = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{again}");
    assert_eq!(again.lines().last().unwrap(), msg);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_time_step_below_the_floor_ends_with_status_3_naming_the_particle() {
    let case_text = CASE.replace("dx = 0.1", "dx = 0.1\nmin_time_step = 0.01");
    let (d, case) = workdir("dt-floor", &case_text);
    let out = d.join("out");
    let o = run_cmd(&case, &out, 1, false).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(3), "{err}");
    let msg = err.lines().last().unwrap();
    assert!(
        msg.contains("numerics.min_time_step") && msg.contains("particle"),
        "{msg}"
    );
    assert!(out.join("vtk/last_good.vtu").is_file() && out.join(checkpoint::FILE).is_file());
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn corrupted_truncated_and_foreign_checkpoints_are_refused() {
    let (want, _) = reference();
    let (d, case) = workdir("corrupt", CASE);
    let out = d.join("out");
    run_to_end(&case, &out, 1, false);
    let (newest, prev) = (out.join(checkpoint::FILE), out.join(checkpoint::PREV_FILE));
    let good_prev = std::fs::read(&prev).unwrap();
    // a flipped byte in the newest: refused with a warning, the previous one is used
    let mut bytes = std::fs::read(&newest).unwrap();
    let k = bytes.len() / 2;
    bytes[k] ^= 0x01;
    std::fs::write(&newest, &bytes).unwrap();
    let o = run_to_end(&case, &out, 2, true);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("corrupted checkpoint") && err.contains("prev"),
        "{err}"
    );
    assert_same_outputs(want, &outputs(&out), "fallback to the previous checkpoint");
    // both bad (one truncated, one corrupted): exit 2, one line, nothing loaded
    let whole = std::fs::read(&newest).unwrap();
    std::fs::write(&newest, &whole[..whole.len() - 100]).unwrap();
    let mut p = good_prev.clone();
    p[40] ^= 0x80;
    std::fs::write(&prev, &p).unwrap();
    let o = run_cmd(&case, &out, 1, true).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(
        err.contains("truncated") && err.contains("corrupted"),
        "{err}"
    );
    // a whole checkpoint of another case: refused, exit 2
    std::fs::write(&newest, &whole).unwrap();
    let (_, other) = workdir(
        "corrupt-other",
        &CASE.replace("reynolds = 100", "reynolds = 101"),
    );
    let o = run_cmd(&other, &out, 1, true).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert_eq!(err.trim().lines().count(), 1, "{err}");
    assert!(err.contains("different case"), "{err}");
    assert!(!err.contains("panicked"), "{err}");
    let _ = std::fs::remove_dir_all(&d);
}

/// A run that lets the liquid settle first (`run.settle_time`) starts its clock at
/// -settle_time, holds the body at rest until t = 0, records from t = 0 on, and an
/// interruption while it settles leaves a checkpoint (t < 0) from which `--resume`
/// gives the bytes of a run never interrupted.
#[test]
fn a_run_interrupted_while_settling_resumes_identically_and_records_from_t_zero() {
    use dfibsph::runner::{self, RunError, RunOptions};
    use std::sync::atomic::{AtomicUsize, Ordering};
    use std::sync::Arc;
    let text = CASE.replace(
        "checkpoint_every = 0.04",
        "checkpoint_every = 0.04\nsettle_time = 0.1\nsettle_rate = 4",
    );
    let case = dfibsph::case::parse(&text, "settling").unwrap();
    let (d, _) = workdir("settling", &text);
    let whole = d.join("whole");
    runner::run(&case, &RunOptions::new(&whole), |_| {}).unwrap();
    let forces = std::fs::read_to_string(whole.join("forces.csv")).unwrap();
    let first_row = forces.lines().nth(1).unwrap();
    let first_t: f64 = first_row.split(',').nth(1).unwrap().parse().unwrap();
    let dt = case.derived.dt_estimate;
    assert!(
        (0.0..1.5 * dt).contains(&first_t),
        "first record at t = {first_t}"
    );

    let parted = d.join("parted");
    let stop = Arc::new(AtomicUsize::new(0));
    let mut opts = RunOptions::new(&parted);
    opts.stop = Some(Arc::clone(&stop));
    opts.progress_seconds = 0.0;
    let halfway = -0.5 * case.run.settle_time;
    let stopped = runner::run(&case, &opts, |p| {
        if p.time > halfway {
            stop.store(130, Ordering::SeqCst);
        }
    });
    let Err(RunError::Interrupted { time, .. }) = stopped else {
        panic!("the run was not interrupted: {stopped:?}");
    };
    assert!(time < 0.0, "interrupted at t = {time}, after settling");
    let ck = checkpoint::read(&parted.join(checkpoint::FILE)).unwrap();
    assert!(ck.solver.progress.time < 0.0);
    for b in &ck.solver.progress.body_samples {
        assert_eq!(b.velocity.length(), 0.0, "a body moved while settling");
    }
    let mut opts = RunOptions::new(&parted);
    opts.resume = true;
    runner::run(&case, &opts, |_| {}).unwrap();
    assert_same_outputs(&outputs(&whole), &outputs(&parted), "settling");
    let _ = std::fs::remove_dir_all(&d);
}

/// A finished run is lengthened by `--resume` with its case's end put later: the
/// records continue from the final checkpoint to the bytes of a run of the longer case
/// from the start (the snapshot the shorter run wrote at its end stays in the series).
/// Any other change to the case, or an earlier end, is still refused (exit 2).
#[test]
fn a_finished_run_lengthened_with_resume_matches_a_run_of_the_longer_case() {
    let (d, short) = workdir("lengthen", CASE);
    let longer_text = CASE.replace("end_time = 0.4", "end_time = 0.6");
    let longer = d.join("longer.toml");
    std::fs::write(&longer, &longer_text).unwrap();
    let (whole, lengthened) = (d.join("whole"), d.join("lengthened"));
    run_to_end(&longer, &whole, 2, false);
    run_to_end(&short, &lengthened, 1, false);
    let o = run_to_end(&longer, &lengthened, 2, true);
    let said = String::from_utf8_lossy(&o.stderr);
    assert!(said.contains("resuming from"), "{said}");
    let records = |out: &Path| -> Outputs {
        outputs(out)
            .into_iter()
            .filter(|(n, _)| !n.starts_with("vtk/"))
            .collect()
    };
    assert_same_outputs(&records(&whole), &records(&lengthened), "lengthened");
    let pvd = std::fs::read_to_string(lengthened.join("vtk/particles.pvd")).unwrap();
    let whole_pvd = std::fs::read_to_string(whole.join("vtk/particles.pvd")).unwrap();
    assert_eq!(
        pvd.matches("<DataSet").count(),
        whole_pvd.matches("<DataSet").count() + 1,
        "the shorter run's last snapshot"
    );

    // a refused resume leaves the directory as it was: one shorter run serves both
    let out = d.join("refused");
    run_to_end(&short, &out, 2, false);
    for (what, text) in [
        (
            "an earlier end",
            CASE.replace("end_time = 0.4", "end_time = 0.3"),
        ),
        (
            "another key",
            longer_text.replace("froude = 0.5", "froude = 0.45"),
        ),
    ] {
        let other = d.join("other.toml");
        std::fs::write(&other, text).unwrap();
        let o = run_cmd(&other, &out, 2, true).output().unwrap();
        let said = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{what}: {said}");
        assert!(said.contains("different case"), "{what}: {said}");
    }
    let _ = std::fs::remove_dir_all(&d);
}
