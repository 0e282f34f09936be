//! The `study`, `plot vorticity` and `plot study` subcommands.

use crate::{bad_input, refuse};
use crate::{out_dir, slurm};
use dfibsph::backend::BackendKind;
use dfibsph::figures::vorticity::{self, VorticityOptions};
use dfibsph::postprocess::PostError;
use dfibsph::study::{self, Event, StudyOptions};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::Ordering;
use std::sync::Mutex;

/// The options of `dfibsph study`.
#[derive(clap::Args, Debug)]
pub struct StudyArgs {
    /// The study file (docs/study-format.md).
    pub study: PathBuf,
    /// The study directory DIR: each case's run in DIR/runs/NAME, and study.csv,
    /// report.md and figures/ beside them.
    #[arg(long, value_name = "DIR")]
    pub out: PathBuf,
    /// Cases run at the same time.
    #[arg(long, default_value_t = 1)]
    pub jobs: usize,
    /// Particle spacing for every case (overrides the study and base case).
    #[arg(long)]
    pub dx: Option<f64>,
    /// Set KEY (a case-file key, such as numerics.cfl) to VALUE in every case, after the
    /// study's overrides; may be given more than once.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// Threads shared among the jobs (default: all cores; with --slurm, 1): each case
    /// gets threads / jobs.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Rerun cases that failed in an earlier invocation.
    #[arg(long)]
    pub retry_failed: bool,
    /// The backend that runs the particle loops: fast, reference, gpu, or auto (the GPU when an adapter can run it, else fast).
    #[arg(long, default_value_t = BackendKind::Fast)]
    pub backend: BackendKind,
    /// Continue the study in DIR: finished cases are kept, unfinished ones continue from
    /// their newest checkpoint.
    #[arg(long, conflicts_with = "force")]
    pub resume: bool,
    /// Clear DIR (a study directory) first and run the study from the start.
    #[arg(long)]
    pub force: bool,
    /// Run only this case of the study (resuming it with --resume); study.csv and the
    /// report are left to --collect.
    #[arg(long, value_name = "NAME", conflicts_with = "slurm")]
    pub case: Option<String>,
    /// Write DIR/slurm/study.sbatch, a Slurm job array with one task per unfinished case,
    /// instead of running the cases here.
    #[arg(long)]
    pub slurm: bool,
    /// With --slurm: submit the job array with sbatch and print its job id.
    #[arg(long, requires = "slurm")]
    pub submit: bool,
    /// Build study.csv, report.md and the figures from the finished cases in DIR (run
    /// nothing).
    #[arg(long, conflicts_with_all = ["slurm", "case", "force"])]
    pub collect: bool,
    /// Print where each case of the study in DIR stands (finished, failed, stopped
    /// partway at the time of its newest checkpoint, or not started) and the work left;
    /// run nothing and change nothing.
    #[arg(long, conflicts_with_all = ["slurm", "case", "force", "collect", "resume"])]
    pub status: bool,
    /// With --slurm: the partition (overrides slurm.partition).
    #[arg(long, requires = "slurm")]
    pub partition: Option<String>,
    /// With --slurm: the account (overrides slurm.account).
    #[arg(long, requires = "slurm")]
    pub account: Option<String>,
    /// With --slurm: the time limit of each task, in Slurm's format (overrides slurm.time).
    #[arg(long, requires = "slurm")]
    pub time: Option<String>,
}

/// `dfibsph study STUDY --out DIR`: exit 0 when every case finished, 2 for bad input,
/// 1 for an I/O error of the study directory, 3 when some case failed (the others ran)
/// or, with --collect, has not finished; 130 / 143 when stopped by SIGINT / SIGTERM.
pub fn study(a: StudyArgs) -> ExitCode {
    if a.jobs == 0 {
        return bad_input(&"--jobs: must be at least 1");
    }
    if a.threads == Some(0) {
        return bad_input(&"--threads: must be at least 1");
    }
    let flags = match study_flags(a.dx, &a.set) {
        Ok(f) => f,
        Err(e) => return refuse(&e, false),
    };
    let s = match study::load(&a.study, &flags) {
        Ok(s) => s,
        Err(e) => return refuse(&e, e.is_io()),
    };
    if a.status {
        return print_status(&s, &a.out);
    }
    let flags = slurm::Flags {
        partition: a.partition.clone(),
        account: a.account.clone(),
        time: a.time.clone(),
    };
    let cluster = match slurm::config(s.slurm.as_ref(), &flags) {
        Ok(c) => c,
        Err(e) => return bad_input(&format!("{}: {e}", a.study.display())),
    };
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let threads = a
        .threads
        .unwrap_or(if a.slurm || a.collect { 1 } else { cores });
    let opts = StudyOptions {
        jobs: a.jobs,
        threads,
        retry_failed: a.retry_failed,
        backend: if a.slurm || a.collect {
            a.backend
        } else {
            crate::announce(a.backend)
        },
        resume: a.resume,
        only: a.case.clone(),
        ..StudyOptions::new(&a.out)
    };
    if a.collect {
        return collect(&s, &opts);
    }
    if let Err(code) = out_dir::check(&a.out, &out_dir::STUDY, a.resume, a.force) {
        return code;
    }
    if a.slurm {
        return write_slurm(&s, &a, &opts, &cluster);
    }
    let stop = match crate::install_stop_handlers(false) {
        Ok(s) => s,
        Err(e) => {
            eprintln!("error: cannot install signal handlers: {e}");
            return ExitCode::from(1);
        }
    };
    let opts = StudyOptions {
        stop: Some(stop.clone()),
        ..opts
    };
    let plan = match study::plan(&s, &opts) {
        Ok(p) => p,
        Err(e) => return refuse(&e, e.is_io()),
    };
    let why = match (a.threads, plan.jobs) {
        (Some(t), 1) => format!("--threads {t}"),
        (Some(t), j) => format!("--threads {t} / {j} at a time"),
        (None, 1) => format!("{cores} core(s) available"),
        (None, j) => format!("{cores} core(s) available / {j} at a time"),
    };
    let unused = threads.saturating_sub(plan.jobs * plan.threads_per_case);
    let unused = match unused {
        0 => String::new(),
        n => format!("; {n} left unused"),
    };
    let what = match &a.case {
        Some(c) => format!("case {c} of {} cases", s.cases.len()),
        None => format!("{} cases, {} to run", s.cases.len(), plan.to_run.len()),
    };
    eprintln!(
        "dfibsph {}: study {} ({what}) -> {}, {} at a time on {} thread(s) each ({why}{unused})",
        env!("CARGO_PKG_VERSION"),
        s.name,
        a.out.display(),
        plan.jobs,
        plan.threads_per_case,
    );
    let stopped = Mutex::new(Vec::new());
    let on_event = |e: Event| {
        if let Event::Interrupted { case, time, .. } = &e {
            if let Ok(mut v) = stopped.lock() {
                v.push(format!("{case} (t = {time:.6})"));
            }
        }
        report_event(e);
    };
    let failed = match study::run_study(&s, &opts, &on_event) {
        Ok(f) => f,
        Err(e) => return refuse(&e, e.is_io()),
    };
    let code = stop.load(Ordering::SeqCst);
    if code != 0 {
        let signal = if code == 143 { "SIGTERM" } else { "SIGINT" };
        let stopped = stopped.into_inner().unwrap_or_default();
        let running = match stopped.len() {
            0 => "no case was running".to_string(),
            n => format!(
                "{n} running case(s) stopped with a checkpoint: {}",
                stopped.join(", ")
            ),
        };
        eprintln!("{signal}: {running}; continue with: {}", resume_command());
        return ExitCode::from(code.clamp(1, 255) as u8);
    }
    if let Some(c) = &a.case {
        let ok = !failed.contains(c);
        eprintln!(
            "case {c} {}; when every case has finished: {}",
            if ok { "finished" } else { "failed" },
            slurm::collect_command("dfibsph", &a.study, &a.out, &case_flags(&a))
        );
        return if ok {
            ExitCode::SUCCESS
        } else {
            ExitCode::from(3)
        };
    }
    if let Err(code) = regenerate_for(&a.out, &s) {
        return code;
    }
    if failed.is_empty() {
        ExitCode::SUCCESS
    } else {
        eprintln!(
            "{} case(s) failed: {} (see {}/failures.txt)",
            failed.len(),
            failed.join(", "),
            a.out.display()
        );
        ExitCode::from(3)
    }
}

/// `--dx` and each `--set` as the study reads them.
pub fn study_flags(
    dx: Option<f64>,
    set: &[String],
) -> Result<study::StudyFlags, study::StudyError> {
    let set = set
        .iter()
        .map(|arg| study::Setting::parse(arg))
        .collect::<Result<_, _>>()?;
    Ok(study::StudyFlags { dx, set })
}

/// The options that change the study's cases (`--dx`, each `--set`), as words for a
/// command that must expand the same cases (a Slurm task, `--collect`).
fn case_flags(a: &StudyArgs) -> Vec<String> {
    let mut words = Vec::new();
    if let Some(dx) = a.dx {
        words.extend(["--dx".to_string(), dx.to_string()]);
    }
    for setting in &a.set {
        words.extend(["--set".to_string(), setting.clone()]);
    }
    words
}

/// This command as typed, with `--resume` (and without `--force`): what continues it.
fn resume_command() -> String {
    let mut words = vec!["dfibsph".to_string()];
    let mut resume = false;
    for a in std::env::args_os().skip(1) {
        let a = a.to_string_lossy().into_owned();
        resume |= a == "--resume";
        if a != "--force" {
            words.push(slurm::shell_quote(&a));
        }
    }
    if !resume {
        words.push("--resume".into());
    }
    words.join(" ")
}

/// `--status`: a line per case and the work left, on stdout.
fn print_status(s: &study::Study, out: &Path) -> ExitCode {
    use study::progress::Stand;
    if !out.join("study.json").is_file() {
        return bad_input(&format!(
            "--out {}: not a study directory (no study.json): no case has run there",
            out.display()
        ));
    }
    let cases = study::progress::progress(out, s);
    let count = |f: fn(&Stand) -> bool| cases.iter().filter(|c| f(&c.stand)).count();
    println!(
        "study {} in {}: {} cases, {} finished, {} partway, {} not started, {} failed, {} of other settings",
        s.name,
        out.display(),
        cases.len(),
        count(|x| matches!(x, Stand::Finished { .. })),
        count(|x| matches!(x, Stand::Partway { .. })),
        count(|x| matches!(x, Stand::NotStarted)),
        count(|x| matches!(x, Stand::Failed(_))),
        count(|x| matches!(x, Stand::OtherSettings)),
    );
    let width = cases.iter().map(|c| c.name.len()).max().unwrap_or(4).max(4);
    println!("{:width$}  {:>8}  state", "case", "wall s");
    for c in &cases {
        let (wall, state) = match &c.stand {
            Stand::Finished { wall_seconds } => (*wall_seconds, "finished".to_string()),
            Stand::Failed(reason) => (f64::NAN, format!("failed: {reason}")),
            Stand::Partway {
                time: Some(t),
                wall_seconds,
            } => (
                *wall_seconds,
                format!(
                    "partway: checkpoint at t = {t:.4} of {} ({:.0} %)",
                    c.end_time,
                    100.0 * c.fraction_done(*t)
                ),
            ),
            Stand::Partway { time: None, .. } => {
                (f64::NAN, "started, no checkpoint yet".to_string())
            }
            Stand::NotStarted => (f64::NAN, "not started".to_string()),
            Stand::OtherSettings => (
                f64::NAN,
                "finished with other settings (running the case sets it aside)".to_string(),
            ),
        };
        let wall = study::table::fmt_seconds(wall);
        println!("{:width$}  {wall:>8}  {state}", c.name);
    }
    let left: f64 = cases.iter().map(|c| c.remaining_particle_steps).sum();
    let mut rates: Vec<f64> = cases
        .iter()
        .map(|c| c.particle_steps_per_second)
        .filter(|r| r.is_finite() && *r > 0.0)
        .collect();
    rates.sort_by(f64::total_cmp);
    let mut line = format!("left: about {left:.2e} particle-steps");
    if let Some(&rate) = rates.get(rates.len() / 2) {
        line += &format!(
            ", {} at {rate:.2e} particle-steps/s (the median speed of the finished cases)",
            crate::format_seconds(left / rate)
        );
    }
    println!("{line}");
    ExitCode::SUCCESS
}

/// `--collect`: study.csv, report.md and the figures from the finished cases in DIR.
fn collect(s: &study::Study, opts: &StudyOptions) -> ExitCode {
    let out = &opts.out;
    if !out.join("study.json").is_file() {
        return bad_input(&format!(
            "--out {}: not a study directory (no study.json): nothing to collect",
            out.display()
        ));
    }
    let plan = match study::plan(s, opts) {
        Ok(p) => p,
        Err(e) => return refuse(&e, e.is_io()),
    };
    if let Err(code) = regenerate_for(out, s) {
        return code;
    }
    let mut code = ExitCode::SUCCESS;
    let unfinished: Vec<&str> = plan
        .to_run
        .iter()
        .filter(|c| !plan.other_settings.contains(c))
        .map(String::as_str)
        .collect();
    if !unfinished.is_empty() {
        eprintln!(
            "warning: {} case(s) have not finished: {}",
            unfinished.len(),
            unfinished.join(", ")
        );
        code = ExitCode::from(3);
    }
    if !plan.other_settings.is_empty() {
        eprintln!(
            "warning: {} case(s) finished with other settings than this study file and these options give (the report shows them as they ran; pass the options the study ran with, such as --dx or --set): {}",
            plan.other_settings.len(),
            plan.other_settings.join(", ")
        );
        code = ExitCode::from(3);
    }
    if !plan.failed.is_empty() {
        eprintln!(
            "{} case(s) failed: {} (see {}/failures.txt)",
            plan.failed.len(),
            plan.failed.join(", "),
            out.display()
        );
        code = ExitCode::from(3);
    }
    code
}

/// `--slurm [--submit]`: the job script for the unfinished cases, and its submission.
fn write_slurm(
    s: &study::Study,
    a: &StudyArgs,
    opts: &StudyOptions,
    cluster: &slurm::Config,
) -> ExitCode {
    let absolute = |flag: &str, p: &Path| -> Result<PathBuf, ExitCode> {
        std::path::absolute(p).map_err(|e| refuse(&format!("{flag} {}: {e}", p.display()), true))
    };
    let (study_file, out) = match (absolute("STUDY", &a.study), absolute("--out", &a.out)) {
        (Ok(f), Ok(o)) => (f, o),
        (Err(c), _) | (_, Err(c)) => return c,
    };
    if let Err(e) = slurm::check_sbatch_path("--out", &out) {
        return bad_input(&e);
    }
    let bin = match std::env::current_exe() {
        Ok(b) => b,
        Err(e) => return refuse(&format!("cannot find this program's path: {e}"), true),
    };
    let plan = match study::plan(s, opts) {
        Ok(p) => p,
        Err(e) => return refuse(&e, e.is_io()),
    };
    let flags = case_flags(a);
    let collect = slurm::collect_command("dfibsph", &study_file, &out, &flags);
    let path = slurm::script_path(&out);
    if plan.to_run.is_empty() {
        let _ = std::fs::remove_file(&path);
        eprintln!(
            "every case of the study is finished{}: nothing to submit; collect with: {}",
            if plan.failed.is_empty() {
                ""
            } else {
                " or failed (--retry-failed reruns those)"
            },
            collect
        );
        return ExitCode::SUCCESS;
    }
    let mut extra = flags.clone();
    if a.backend != BackendKind::Fast {
        extra.extend(["--backend".to_string(), a.backend.to_string()]);
    }
    if a.retry_failed {
        extra.push("--retry-failed".into());
    }
    let job = slurm::Job {
        bin: &bin,
        study_file: &study_file,
        out: &out,
        study_name: &s.name,
        cases: &plan.to_run,
        threads: opts.threads,
        extra_args: &extra,
        collect: &slurm::collect_command(&bin.to_string_lossy(), &study_file, &out, &flags),
    };
    let text = slurm::script(&job, cluster);
    let logs = slurm::log_dir(&out);
    if let Err(e) = std::fs::create_dir_all(&logs) {
        return refuse(&format!("{}: cannot create: {e}", logs.display()), true);
    }
    if let Err(e) = dfibsph::output::atomic::write_bytes_atomic(&path, text.as_bytes()) {
        return refuse(&format!("{}: {e}", path.display()), true);
    }
    eprintln!(
        "dfibsph {}: study {} ({} cases, {} to run) -> {}, a Slurm job array of {} task(s) on {} thread(s) each (--cpus-per-task)",
        env!("CARGO_PKG_VERSION"),
        s.name,
        s.cases.len(),
        plan.to_run.len(),
        out.display(),
        plan.to_run.len(),
        opts.threads
    );
    println!("wrote {}", path.display());
    if !a.submit {
        eprintln!(
            "submit with: sbatch {}; when the array has ended: {}",
            slurm::shell_quote(&path.to_string_lossy()),
            collect
        );
        return ExitCode::SUCCESS;
    }
    let o = match std::process::Command::new("sbatch")
        .arg("--parsable")
        .arg(&path)
        .output()
    {
        Ok(o) => o,
        Err(e) => return refuse(&format!("--submit: cannot run sbatch: {e}"), true),
    };
    if !o.status.success() {
        let err = String::from_utf8_lossy(&o.stderr);
        return refuse(
            &format!(
                "--submit: sbatch failed ({}): {}",
                o.status,
                err.trim().replace('\n', "; ")
            ),
            true,
        );
    }
    let id = String::from_utf8_lossy(&o.stdout);
    let id = id.trim().split(';').next().unwrap_or_default();
    println!("submitted job {id}");
    eprintln!(
        "job array {id}: {} task(s); when it has ended: {}",
        plan.to_run.len(),
        collect
    );
    ExitCode::SUCCESS
}

fn report_event(e: Event) {
    match e {
        Event::Kept { case, failed } => {
            let what = if failed {
                "failed before, kept (use --retry-failed to rerun)"
            } else {
                "finished before, kept"
            };
            eprintln!("{case}: {what}");
        }
        Event::Started {
            case,
            index,
            total,
            threads,
            resumed_from,
        } => match resumed_from {
            Some((step, time)) => eprintln!(
                "[{index}/{total}] {case}: resumed from its checkpoint at step {step}, t = {time:.6}, on {threads} thread(s)"
            ),
            None => eprintln!("[{index}/{total}] {case}: started on {threads} thread(s)"),
        },
        Event::CheckpointSkipped { case, reason } => {
            eprintln!("warning: {case}: {reason}; using the other checkpoint")
        }
        Event::Restarted { case, reason } => {
            eprintln!("{case}: not resumed ({reason}): starting it again from t = 0")
        }
        Event::Interrupted {
            case,
            step,
            time,
            checkpoint,
        } => eprintln!(
            "{case}: stopped at step {step}, t = {time:.6}; checkpoint written to {}",
            checkpoint.display()
        ),
        Event::Finished { case, wall_seconds } => {
            eprintln!("{case}: finished in {wall_seconds:.1} s")
        }
        Event::Failed { case, reason } => eprintln!("{case}: FAILED: {reason}"),
        Event::SetAside { case, to } => eprintln!(
            "{case}: an earlier finished run with other settings or another version was moved to {}",
            to.display()
        ),
    }
}

/// `regenerate` with the study file at hand: first keep the rows of its `[resolution]`
/// directories in OUT for the report (a directory that cannot be read is a warning).
fn regenerate_for(out: &Path, s: &study::Study) -> Result<(), ExitCode> {
    let problems =
        study::resolution::write(out, &s.resolution).map_err(|e| refuse(&e, e.is_io()))?;
    for p in problems {
        eprintln!("warning: {p}");
    }
    regenerate(out, &study::FigureOptions::default())
}

/// Rewrite study.csv, the figures and report.md, printing each file written (stdout);
/// figure problems are warnings.
fn regenerate(out: &Path, figures: &study::FigureOptions) -> Result<(), ExitCode> {
    match study::write_outputs_with(out, figures) {
        Ok(done) => {
            for w in &done.warnings {
                eprintln!("warning: {w}");
            }
            for f in &done.written {
                println!("wrote {}", f.display());
            }
            if !done.kept.is_empty() {
                println!(
                    "kept {} case figure(s) newer than their runs' summary.json",
                    done.kept.len()
                );
            }
            Ok(())
        }
        Err(e) => {
            eprintln!("error: {e}");
            Err(ExitCode::from(1))
        }
    }
}

/// `dfibsph plot study DIR`.
pub fn plot_study(dir: &Path, spectrum_max_f: Option<f64>) -> ExitCode {
    if let Some(f) = spectrum_max_f.filter(|f| !(f.is_finite() && *f > 0.0)) {
        return bad_input(&format!("--spectrum-max-f: must be positive, got {f}"));
    }
    if let Err(e) = std::fs::read_dir(dir) {
        return refuse(&format!("{}: cannot read: {e}", dir.display()), true);
    }
    if !dir.join("study.json").exists() {
        return bad_input(&format!(
            "{}: not a study directory (no study.json)",
            dir.display()
        ));
    }
    let figures = study::FigureOptions { spectrum_max_f };
    match regenerate(dir, &figures) {
        Ok(()) => ExitCode::SUCCESS,
        Err(code) => code,
    }
}

/// `dfibsph plot vorticity RUN`.
pub fn plot_vorticity(
    run: &Path,
    phases: Vec<f64>,
    out: Option<PathBuf>,
    window: Option<String>,
) -> ExitCode {
    if let Some(p) = phases
        .iter()
        .find(|p| !(p.is_finite() && (0.0..360.0).contains(*p)))
    {
        return bad_input(&format!("--phase: {p} is not in [0, 360)"));
    }
    let window = match window.as_deref().map(parse_window).transpose() {
        Ok(w) => w,
        Err(e) => return bad_input(&format!("--window: {e}")),
    };
    let opts = VorticityOptions {
        phases_deg: phases,
        window,
        out: out.unwrap_or_else(|| run.join("vorticity.png")),
        skip_missing_phases: false,
    };
    match vorticity::plot_vorticity(run, &opts) {
        Ok(picks) => {
            for p in &picks {
                println!(
                    "phase {}°: drew the snapshot at t = {:.4}, phase {:.1}°",
                    p.want_deg, p.time, p.phase_deg
                );
            }
            eprintln!("wrote {}", opts.out.display());
            ExitCode::SUCCESS
        }
        Err(e @ PostError::PhaseNotInLastCycle { .. }) => bad_input(&format!("--phase: {e}")),
        Err(e) => refuse(&e, e.is_io()),
    }
}

/// `x0,x1,y0,y1`: four finite numbers with x0 < x1 and y0 < y1.
fn parse_window(text: &str) -> Result<[f64; 4], String> {
    let v: Vec<f64> = text
        .split(',')
        .map(|p| p.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("need four numbers x0,x1,y0,y1, got {text:?}"))?;
    match v[..] {
        [_, _, _, _] if !v.iter().all(|x| x.is_finite()) => {
            Err(format!("need finite numbers, got {text:?}"))
        }
        [x0, x1, y0, y1] if x0 < x1 && y0 < y1 => Ok([x0, x1, y0, y1]),
        [_, _, _, _] => Err(format!("need x0 < x1 and y0 < y1, got {text:?}")),
        _ => Err(format!("need four numbers x0,x1,y0,y1, got {text:?}")),
    }
}

#[cfg(test)]
mod tests {
    use super::parse_window;

    #[test]
    fn windows_are_four_increasing_pairs() {
        assert_eq!(parse_window("-1,7, 0,6.5"), Ok([-1.0, 7.0, 0.0, 6.5]));
        for (bad, why) in [
            ("1,2,3", "need four numbers"),
            ("1,2,3,4,5", "need four numbers"),
            ("a,2,3,4", "need four numbers"),
            ("", "need four numbers"),
            ("2,1,0,1", "need x0 < x1 and y0 < y1"),
            ("0,1,1,1", "need x0 < x1 and y0 < y1"),
            ("0,inf,0,1", "need finite numbers"),
        ] {
            let e = parse_window(bad).unwrap_err();
            assert!(
                e.starts_with(why) && e.ends_with(&format!("{bad:?}")),
                "{bad}: {e}"
            );
        }
    }
}
