//! `dfibsph`: the command line. Argument parsing, progress display and exit codes only;
//! the physics lives in the `dfibsph` library.
//!
//! Exit status: 0 done, 1 I/O failure (an input file that cannot be read, an output that
//! cannot be written), 2 bad input (a case, option or checkpoint refused),
//! 3 the run went unstable, 130 / 143 interrupted by SIGINT / SIGTERM (with a checkpoint).

use clap::{Parser, Subcommand};
use dfibsph::backend::BackendKind;
use dfibsph::bench;
use dfibsph::case::{self, Case};
use dfibsph::checkpoint;
use dfibsph::runner::{self, Progress, RunError, RunOptions};
use dfibsph::solver::Solver;
use dfibsph::study::reflection::RowWindow;
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Instant;

mod out_dir;
mod slurm;
mod study_cli;

#[derive(Parser)]
#[command(
    name = "dfibsph",
    version,
    about = "DFIB-SPH: free-surface flow around moving bodies"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a case and write its outputs to DIR.
    Run {
        /// The case file (docs/case-format.md), or a run's case.resolved.toml.
        case: PathBuf,
        /// The run directory DIR: created if missing; one that holds a run already is
        /// refused unless --resume or --force says what to do with it.
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Continue from the newest valid checkpoint in DIR (from the start if it has none).
        #[arg(long, conflicts_with = "force")]
        resume: bool,
        /// Clear DIR (a run directory) first and run from the start.
        #[arg(long)]
        force: bool,
        /// The backend that runs the particle loops: fast, reference, gpu, or auto (the GPU when an adapter can run it, else fast).
        #[arg(long, default_value_t = BackendKind::Fast)]
        backend: BackendKind,
    },
    /// Validate a case (or a study file: every case of it) and print derived quantities
    /// and the cost, with a wall-time estimate from a short timing on this machine.
    Check {
        /// A case file or a study file.
        case: PathBuf,
        /// Threads the estimate is for, as `run --threads` (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// The backend the estimate is for: fast, reference, gpu or auto.
        #[arg(long, default_value_t = BackendKind::Fast)]
        backend: BackendKind,
        /// With a study file: the particle spacing of every case, as `study --dx`.
        #[arg(long)]
        dx: Option<f64>,
        /// With a study file: KEY set to VALUE in every case, as `study --set`.
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
    /// Figures from a finished run.
    Plot {
        #[command(subcommand)]
        what: PlotCommand,
    },
    /// Run a parameter study (one case per KC x H/D grid point) into DIR, resumably, and
    /// write DIR/study.csv, DIR/report.md and DIR/figures/; or write a Slurm job array
    /// for it (--slurm) and collect its results (--collect).
    Study(study_cli::StudyArgs),
    /// The wave field along the gauges on each side of the body of a finished run at a
    /// harmonic of the forcing, and the reflection (Mansard & Funke) from the gauges
    /// beyond each distance from the body, at linear theory's and at the fitted k.
    Gauges {
        /// A finished run's directory (its case.resolved.toml and gauges.csv).
        run: PathBuf,
        /// The harmonic n of the forcing frequency f0 to analyse; at n >= 2 the forcing
        /// wave's bound harmonic is also fitted beside the free waves.
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u32).range(1..))]
        harmonic: u32,
        /// Analyse the last P periods (default: the case's analysis periods).
        #[arg(long, value_name = "P")]
        periods: Option<f64>,
        /// End the window at time T (default: the end of the records): a window that
        /// closes before anything reflected at the layers is back at the gauges measures
        /// the floor of the separation.
        #[arg(long, value_name = "T")]
        until: Option<f64>,
        /// Use only the gauges at most D from the body.
        #[arg(long, value_name = "D")]
        within: Option<f64>,
        /// Print the fits as one JSON object instead of tables (values that could not
        /// be fitted are null).
        #[arg(long)]
        json: bool,
    },
    /// Write the summary.json of finished runs again from their records, by this
    /// version's analysis (after it changed); the runs' own statistics are kept.
    Summarise {
        /// Run directories of finished runs.
        #[arg(required = true)]
        runs: Vec<PathBuf>,
    },
    /// Time a fixed number of steps of the paper's free-surface case (KC = 10, H/D = 0.5).
    Bench {
        /// Particle spacing in diameters.
        #[arg(long, default_value_t = 0.04)]
        dx: f64,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Time steps to time (after one untimed warm-up step).
        #[arg(long, default_value_t = 20)]
        steps: u64,
        /// Time this case file instead of the paper's case (`--dx` is then ignored).
        #[arg(long)]
        case: Option<PathBuf>,
        /// The backend that runs the particle loops: fast, reference, gpu, or auto (the GPU when an adapter can run it, else fast).
        #[arg(long, default_value_t = BackendKind::Fast)]
        backend: BackendKind,
    },
}

#[derive(Subcommand)]
enum PlotCommand {
    /// C_d over one limit cycle (the analysed cycles folded onto one period), optionally
    /// against a reference curve of (t/T, F_x/(rho U^2 D)).
    Cycle {
        /// A finished run's directory (its case.resolved.toml and forces.csv).
        run: PathBuf,
        /// A CSV of (t/T, F_x/(rho U^2 D)) to draw beside the run's cycle.
        #[arg(long)]
        reference: Option<PathBuf>,
        /// Label of the reference curve.
        #[arg(long, default_value = "reference")]
        reference_label: String,
        /// Output PNG (default RUN/cd-cycle.png).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Vorticity around the body with the free surface at phases of the last cycle.
    Vorticity {
        /// A finished run's directory (its snapshots in vtk/).
        run: PathBuf,
        /// Phases in degrees, comma-separated.
        #[arg(long, value_delimiter = ',', default_values_t = [0.0, 90.0, 180.0, 270.0])]
        phase: Vec<f64>,
        /// Output PNG (default RUN/vorticity.png).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Window x0,x1,y0,y1 (also as four separate numbers; default: the body's path
        /// and, with a free surface, up to above it, or the whole cell without one).
        #[arg(long, allow_hyphen_values = true, value_name = "X0,X1,Y0,Y1")]
        window: Option<String>,
    },
    /// Regenerate study.csv, the figures and report.md of a study directory.
    Study {
        dir: PathBuf,
        /// Draw the spectra up to this f/f0 (default: the highest peak the report names,
        /// at least 5).
        #[arg(long)]
        spectrum_max_f: Option<f64>,
    },
}

const BENCH_CASE: &str = include_str!("../../../cases/paper-kc10-h0.5.toml");

/// Let a closed output pipe (`dfibsph check CASE | head`) end the program quietly, as it
/// does any Unix filter, instead of the panic (with backtrace) that Rust's print macros
/// raise on a broken pipe. Rust starts programs with SIGPIPE ignored.
fn default_sigpipe() {
    // SAFETY: resets one signal's disposition to the default before any thread starts.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// `--window X0 X1 Y0 Y1` (four separate numbers) as `--window X0,X1,Y0,Y1`, the form
/// the option takes: both are accepted.
fn join_window_values(mut args: Vec<std::ffi::OsString>) -> Vec<std::ffi::OsString> {
    let number = |a: &std::ffi::OsString| a.to_str().is_some_and(|s| s.parse::<f64>().is_ok());
    let mut k = 0;
    while k < args.len() {
        if args[k] == "--window" && args.len() > k + 4 && args[k + 1..k + 5].iter().all(number) {
            let joined: Vec<String> = args
                .drain(k + 1..k + 5)
                .map(|a| a.to_string_lossy().into_owned())
                .collect();
            args.insert(k + 1, joined.join(",").into());
        }
        k += 1;
    }
    args
}

fn main() -> ExitCode {
    default_sigpipe();
    #[cfg(feature = "gpu")]
    dfibsph_gpu::provide();
    let cli = Cli::parse_from(join_window_values(std::env::args_os().collect()));
    match cli.command {
        Command::Run {
            case: case_path,
            out,
            threads,
            resume,
            force,
            backend,
        } => {
            if let Err(code) = set_threads(threads) {
                return code;
            }
            let case = match case::load(&case_path) {
                Ok(c) => c,
                Err(e) => return case_refused(&e),
            };
            if let Err(code) = out_dir::check(&out, &out_dir::RUN, resume, force) {
                return code;
            }
            let stop = match install_stop_handlers(true) {
                Ok(s) => s,
                Err(e) => {
                    eprintln!("error: cannot install signal handlers: {e}");
                    return ExitCode::from(1);
                }
            };
            run(&case, &case_path, out, resume, stop, backend)
        }
        Command::Check {
            case,
            threads,
            backend,
            dx,
            set,
        } => {
            if let Err(code) = set_threads(threads) {
                return code;
            }
            check(&case, backend, dx, &set)
        }
        Command::Plot { what } => match what {
            PlotCommand::Cycle {
                run,
                reference,
                reference_label,
                out,
            } => plot_cycle(&run, reference.as_deref(), &reference_label, out),
            PlotCommand::Vorticity {
                run,
                phase,
                out,
                window,
            } => study_cli::plot_vorticity(&run, phase, out, window),
            PlotCommand::Study {
                dir,
                spectrum_max_f,
            } => study_cli::plot_study(&dir, spectrum_max_f),
        },
        Command::Study(args) => study_cli::study(args),
        Command::Gauges {
            run,
            harmonic,
            periods,
            until,
            within,
            json,
        } => gauge_rows(
            &run,
            harmonic as usize,
            RowWindow {
                periods,
                until,
                within,
            },
            json,
        ),
        Command::Summarise { runs } => summarise_again(&runs),
        Command::Bench {
            dx,
            threads,
            steps,
            case,
            backend,
        } => {
            if let Err(code) = set_threads(threads) {
                return code;
            }
            bench(dx, steps, case.as_deref(), backend)
        }
    }
}

/// `auto` made definite, saying on stderr which backend was chosen (and the adapter
/// of `gpu`).
pub(crate) fn announce(backend: BackendKind) -> BackendKind {
    let (kind, note) = backend.resolve();
    if let Some(n) = note {
        eprintln!("{n}");
    }
    kind
}

pub(crate) fn bad_input(e: &dyn std::fmt::Display) -> ExitCode {
    eprintln!("error: {e}");
    ExitCode::from(2)
}

/// One line on stderr; exit status 1 for an I/O error (`io`), else 2 (bad input).
pub(crate) fn refuse(e: &dyn std::fmt::Display, io: bool) -> ExitCode {
    if io {
        eprintln!("error: {e}");
        ExitCode::from(1)
    } else {
        bad_input(e)
    }
}

/// A case that could not be loaded: exit 1 if the file could not be read, else 2.
fn case_refused(e: &case::CaseError) -> ExitCode {
    refuse(e, e.is_io())
}

fn set_threads(threads: Option<usize>) -> Result<(), ExitCode> {
    if let Some(n) = threads {
        if n == 0 {
            return Err(bad_input(&"--threads: must be at least 1"));
        }
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build_global()
            .map_err(|e| bad_input(&format!("--threads: {e}")))?;
    }
    Ok(())
}

/// SIGINT and SIGTERM set the stop flag to the exit status they ask for (130, 143): the
/// run stops after its step with a checkpoint. A second signal exits at once; with
/// `second_term_exits` false, only a second SIGINT does (a batch system may send SIGTERM
/// to every process of a job, and a job script passes it on too: the checkpoint must not
/// be cut short by the copy).
pub(crate) fn install_stop_handlers(second_term_exits: bool) -> std::io::Result<Arc<AtomicUsize>> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    use signal_hook::flag;
    let stop = Arc::new(AtomicUsize::new(0));
    let raised = Arc::new(AtomicBool::new(false));
    for (sig, code) in [(SIGINT, 130), (SIGTERM, 143)] {
        // handlers run in the order registered: exit if a signal came before
        if sig == SIGINT || second_term_exits {
            flag::register_conditional_shutdown(sig, code as i32, Arc::clone(&raised))?;
        }
        flag::register(sig, Arc::clone(&raised))?;
        flag::register_usize(sig, Arc::clone(&stop), code)?;
    }
    Ok(stop)
}

/// The checkpoint to resume from, with a note on stderr of what was chosen or skipped.
fn resume_point(case: &Case, out: &Path) -> Result<Option<checkpoint::Checkpoint>, ExitCode> {
    match checkpoint::find_latest(out, case) {
        Ok(Some(f)) => {
            for s in &f.skipped {
                eprintln!("warning: {s}; using the other checkpoint");
            }
            eprintln!(
                "resuming from {} at step {}, t = {:.6}",
                f.path.display(),
                f.checkpoint.solver.progress.step,
                f.checkpoint.solver.progress.time
            );
            Ok(Some(f.checkpoint))
        }
        Ok(None) => {
            eprintln!("no checkpoint in {}: starting from t = 0", out.display());
            Ok(None)
        }
        Err(e) => Err(bad_input(&e)),
    }
}

fn run(
    case: &Case,
    case_path: &Path,
    out: PathBuf,
    resume: bool,
    stop: Arc<AtomicUsize>,
    backend: BackendKind,
) -> ExitCode {
    let backend = announce(backend);
    let start = match resume {
        true => match resume_point(case, &out) {
            Ok(s) => s,
            Err(code) => return code,
        },
        false => None,
    };
    let terminal = std::io::stderr().is_terminal();
    let bar = terminal.then(|| {
        let b = ProgressBar::new(1000);
        b.set_style(
            ProgressStyle::with_template("{bar:30} {percent:>3}% {msg}").expect("valid template"),
        );
        b
    });
    let mut last_log = Instant::now();
    eprintln!(
        "dfibsph {}: case {} -> {}",
        env!("CARGO_PKG_VERSION"),
        case.case.name,
        out.display()
    );
    if let Some(n) = dfibsph::setup::water_depth_note(case) {
        eprintln!("note: {n}");
    }
    if case.run.settle_time > 0.0 {
        eprintln!(
            "settling: from t = -{} to 0 the bodies rest and every fluid velocity relaxes at {} per unit time (run.settle_time, run.settle_rate)",
            case.run.settle_time, case.run.settle_rate
        );
    }
    let describe = |p: &Progress| {
        format!(
            "t = {:.4}/{:.4}  step {}  dt = {:.3e}  {:.3e} particle-steps/s  ETA {}",
            p.time,
            p.end_time,
            p.step,
            p.dt,
            p.particle_steps_per_second,
            format_seconds(p.eta_seconds())
        )
    };
    let mut opts = RunOptions::new(&out);
    opts.stop = Some(Arc::clone(&stop));
    opts.backend = backend;
    let mut left_reported = 0;
    let result = runner::run_from(case, &opts, start, |p| {
        if p.left_domain > left_reported {
            let note = format!(
                "note: t = {:.4}: {} particle(s) have left the tank so far (removed; counted in summary.json as left_domain)",
                p.time, p.left_domain
            );
            match &bar {
                Some(b) => b.println(note),
                None => eprintln!("{note}"),
            }
            left_reported = p.left_domain;
        }
        match &bar {
            Some(b) => {
                let done = (p.time - p.start_time) / (p.end_time - p.start_time);
                b.set_position((1000.0 * done) as u64);
                b.set_message(describe(p));
            }
            None => {
                if last_log.elapsed().as_secs_f64() >= 10.0 {
                    eprintln!("{}", describe(p));
                    last_log = Instant::now();
                }
            }
        }
    });
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    match result {
        Ok(s) => {
            eprintln!(
                "done: {} steps, {:.1} s wall, {:.3e} particle-steps/s",
                s.steps, s.wall_seconds, s.particle_steps_per_second
            );
            for b in &s.bodies {
                eprintln!(
                    "{}: c_d = {:.4}, c_i = {:.4} (F_ib alone: c_d = {:.4}, c_i = {:.4}; least squares: c_d = {:.4}, c_i = {:.4}; at the instants: c_d = {:.4}, c_i = {:.4}), C_l rms = {:.4}, C_l mean = {:.4}",
                    b.name, b.morison.c_d, b.morison.c_i, b.morison_ib.c_d, b.morison_ib.c_i,
                    b.morison_least_squares.c_d, b.morison_least_squares.c_i,
                    b.morison_at_instants.c_d, b.morison_at_instants.c_i, b.cl_rms, b.cl_mean
                );
                match &b.morison_standard_error {
                    Some(e) => eprintln!(
                        "{}: standard error over the {} analysed periods: first harmonics c_d {:.4}, c_i {:.4}; least squares c_d {:.4}, c_i {:.4}; at the instants c_d {:.4}, c_i {:.4}",
                        b.name, b.morison_per_period.len(),
                        e.first_harmonics.c_d, e.first_harmonics.c_i, e.least_squares.c_d,
                        e.least_squares.c_i, e.at_instants.c_d, e.at_instants.c_i
                    ),
                    None => eprintln!(
                        "{}: standard error not available: it needs at least 2 analysed periods, the analysis window holds {}",
                        b.name, b.morison_per_period.len()
                    ),
                }
            }
            for g in &s.gauges {
                eprintln!("{}: elevation rms = {:.5}", g.name, g.eta_rms);
            }
            ExitCode::SUCCESS
        }
        Err(RunError::Unstable(e)) => {
            eprintln!("error: {e}; outputs up to the last good sample are in {}, the unstable state in vtk/unstable.vtu, the state of the step before in vtk/last_good.vtu and {}", out.display(), checkpoint::FILE);
            ExitCode::from(3)
        }
        Err(e @ RunError::Interrupted { .. }) => {
            let code = stop.load(Ordering::SeqCst);
            let signal = if code == 143 { "SIGTERM" } else { "SIGINT" };
            eprintln!(
                "{signal}: {e}; resume with: dfibsph run {} --out {} --resume",
                case_path.display(),
                out.display()
            );
            ExitCode::from(code.clamp(1, 255) as u8)
        }
        Err(RunError::Checkpoint(e)) => bad_input(&e),
        Err(RunError::Backend(e)) => bad_input(&e),
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::from(1)
        }
    }
}

pub(crate) fn format_seconds(s: f64) -> String {
    if !s.is_finite() {
        return "-".into();
    }
    let s = s.round() as u64;
    format!("{}:{:02}:{:02}", s / 3600, (s / 60) % 60, s % 60)
}

/// `dfibsph check FILE`: a case file, or a study file (told apart by its tables), which
/// alone takes `--dx` and `--set`.
fn check(path: &Path, backend: BackendKind, dx: Option<f64>, set: &[String]) -> ExitCode {
    let backend = announce(backend);
    let text = match case::read_text(path) {
        Ok(t) => t,
        Err(e) => return case_refused(&e),
    };
    let file = path.display().to_string();
    if dfibsph::study::is_study_text(&text) {
        let dir = path.parent().map(Path::to_path_buf).unwrap_or_default();
        let flags = match study_cli::study_flags(dx, set) {
            Ok(f) => f,
            Err(e) => return refuse(&e, false),
        };
        return match dfibsph::study::parse(&text, &file, &dir, &flags) {
            Ok(s) => {
                check_study(&s, backend);
                ExitCode::SUCCESS
            }
            Err(e) => refuse(&e, e.is_io()),
        };
    }
    if dx.is_some() {
        return bad_input(&"--dx: only a study file takes it; a case file sets numerics.dx");
    }
    if !set.is_empty() {
        return bad_input(&"--set: only a study file takes it; a case file sets its keys itself");
    }
    let c = match case::parse(&text, &file) {
        Ok(c) => c,
        Err(e) => return case_refused(&e),
    };
    let particle_steps = print_check(&c);
    match estimate(&c, &text, &file, backend) {
        Ok(e) => print_estimate(&file, &e, particle_steps, None),
        Err(e) => eprintln!("warning: no wall-time estimate: {e}"),
    }
    ExitCode::SUCCESS
}

/// Time `case` for a fraction of a second on the current pool.
fn estimate(
    case: &Case,
    text: &str,
    file: &str,
    backend: BackendKind,
) -> Result<bench::Estimate, bench::EstimateError> {
    let opts = bench::EstimateOptions {
        backend,
        ..Default::default()
    };
    bench::estimate_rate(case, text, file, &opts)
}

/// The estimate line, and a warning when it is more than a day. `timed` names the case
/// timed when it is not the one estimated (a study).
fn print_estimate(what: &str, e: &bench::Estimate, particle_steps: f64, timed: Option<&str>) {
    let seconds = e.seconds(particle_steps);
    let threads = e.timing.threads;
    let place = match e.backend {
        BackendKind::Gpu => "the GPU".to_string(),
        _ => format!("{threads} thread{}", if threads == 1 { "" } else { "s" }),
    };
    let mut on = String::new();
    if let Some(name) = timed {
        on += &format!(" on {name}");
    }
    if e.coarsened {
        on += &format!(
            ", timing a copy at dx = {} with {} particles",
            e.dx, e.timing.particles
        );
    }
    println!(
        "estimated wall time: {} on {place} (measured {:.2e} particle-steps/s here{on})",
        bench::format_duration(seconds),
        e.timing.rate(),
    );
    if seconds > 86400.0 {
        eprintln!(
            "warning: {what} will take about {} on {place}, more than a day: \
             a larger numerics.dx, fewer periods or more threads shorten it",
            bench::format_duration(seconds),
        );
    }
}

/// `dfibsph check STUDY`: every case with its particles and cost, the total, and the
/// wall-time estimate (from timing the largest case) for running them one at a time.
fn check_study(s: &dfibsph::study::Study, backend: BackendKind) {
    println!(
        "study: {} ({}): {} cases",
        s.name,
        s.description,
        s.cases.len()
    );
    let counts: Vec<usize> = s
        .cases
        .iter()
        .map(|c| dfibsph::setup::initial_state(&c.case).particles.len())
        .collect();
    let costs: Vec<f64> = s
        .cases
        .iter()
        .zip(&counts)
        .map(|(c, &n)| c.case.derived.steps_estimate * n as f64)
        .collect();
    let total: f64 = costs.iter().sum();
    // the largest case is timed (the first of equals)
    let Some(big) = (0..counts.len()).reduce(|a, k| if counts[k] > counts[a] { k } else { a })
    else {
        return;
    };
    let sc = &s.cases[big];
    let timed = estimate(&sc.case, &sc.text, &sc.name, backend);
    println!(
        "{:<16} {:>6} {:>6} {:>10} {:>10} {:>10} {:>14} {:>10}",
        "case", "KC", "H/D", "particles", "dt", "steps", "particle-steps", "wall time"
    );
    for ((c, &n), &cost) in s.cases.iter().zip(&counts).zip(&costs) {
        let d = &c.case.derived;
        let wall = match &timed {
            Ok(e) => bench::format_duration(e.seconds(cost)),
            Err(_) => "-".into(),
        };
        println!(
            "{:<16} {:>6} {:>6} {:>10} {:>10.3e} {:>10.0} {:>14.3e} {:>10}",
            c.name,
            c.keulegan_carpenter,
            c.submergence,
            n,
            d.dt_estimate,
            d.steps_estimate,
            cost,
            wall
        );
    }
    println!(
        "total: {} cases, particle-steps ~ {total:.3e}; the largest case has {} particles, memory ~ {:.2} GiB",
        s.cases.len(),
        counts[big],
        counts[big] as f64 * case::BYTES_PER_PARTICLE / (1024.0f64.powi(3))
    );
    // the cases share their depth and dx: one note for all
    if let Some(n) = s
        .cases
        .iter()
        .find_map(|c| dfibsph::setup::water_depth_note(&c.case))
    {
        println!("note: {n}");
    }
    match timed {
        Ok(e) => print_estimate(
            &format!("the study ({} cases, one at a time)", s.cases.len()),
            &e,
            total,
            Some(&sc.name),
        ),
        Err(e) => eprintln!("warning: no wall-time estimate: {e}"),
    }
}

/// Print the case's derived quantities; returns its particle-steps.
fn print_check(c: &Case) -> f64 {
    let init = dfibsph::setup::initial_state(c);
    let p = &init.particles;
    use dfibsph::particles::Kind;
    let (fluid, wall, body) = (
        p.count(Kind::Fluid),
        p.count(Kind::Wall),
        p.count(Kind::Body),
    );
    let d = &c.derived;
    let steps = d.steps_estimate;
    println!("case: {} ({})", c.case.name, c.case.description);
    println!(
        "particles: fluid {fluid}, wall {wall}, body {body}, total {}",
        p.len()
    );
    println!(
        "dx = {}, h = {:.5}, c0 = {:.4}, nu = {:.5}, g = {:.4}",
        c.numerics.dx, d.h, d.c0, d.nu, -d.gravity[1]
    );
    println!(
        "period T = {:.4}, end time = {:.4} ({:.2} periods)",
        d.period, c.run.end_time, c.run.periods
    );
    if let Some(f) = dfibsph::summary::column_sound_frequency(c) {
        let [lo, hi] = dfibsph::summary::peak_band(c);
        println!(
            "sound in the water column: c0/(4 L) = {f:.4} ({:.2} f0); spectral peaks read at {lo}-{hi:.2} f0",
            f * d.period
        );
    }
    println!(
        "dt estimate = {:.4e} (viscous limit {:.4e}), steps ~ {:.0}",
        d.dt_estimate, d.dt_viscous, steps
    );
    if !init.bodies.is_empty() {
        match c.numerics.body_no_slip {
            dfibsph::equations::momentum::BodyNoSlip::Extrapolated => println!(
                "no-slip on bodies: continued linearly through the outline (beta <= {})",
                c.numerics.no_slip_max_factor
            ),
            dfibsph::equations::momentum::BodyNoSlip::Quadratic => println!(
                "no-slip on bodies: continued quadratically through the outline, wall \
                 curvature from the momentum balance (beta <= {})",
                c.numerics.no_slip_max_factor
            ),
            dfibsph::equations::momentum::BodyNoSlip::Plain => {
                println!("no-slip on bodies: plain body velocities (Eq. 7 as written)")
            }
        }
    }
    if !d.free_surface {
        println!(
            "background pressure = {:.4} (potential-flow suction on the body: {:.4})",
            c.numerics.background_pressure, d.suction_estimate
        );
        if c.numerics.background_pressure < d.suction_estimate {
            println!(
                "note: numerics.background_pressure is below the suction estimate; negative pressure behind the body opens voids there (docs/validation.md)"
            );
        }
    }
    let particle_steps = steps * p.len() as f64;
    println!(
        "particle-steps ~ {particle_steps:.3e}, memory ~ {:.2} GiB",
        p.len() as f64 * case::BYTES_PER_PARTICLE / (1024.0f64.powi(3))
    );
    if let Some(w) = case::memory_warning(c) {
        println!("warning: {w}");
    }
    if let Some(n) = dfibsph::setup::water_depth_note(c) {
        println!("note: {n}");
    }
    particle_steps
}

fn bench(dx: f64, steps: u64, file: Option<&std::path::Path>, backend: BackendKind) -> ExitCode {
    let backend = announce(backend);
    let (case, what) = match file {
        Some(f) => (case::load(f), format!("case {}", f.display())),
        None => {
            let text = BENCH_CASE.replace("dx = 0.04", &format!("dx = {dx}"));
            (
                case::parse(&text, "bench case"),
                format!("paper case KC = 10, H/D = 0.5, dx = {dx}"),
            )
        }
    };
    let case = match case {
        Ok(c) => c,
        Err(e) => return case_refused(&e),
    };
    let mut solver = match Solver::with_backend(&case, backend) {
        Ok(s) => s,
        Err(e) => return bad_input(&e),
    };
    let n = solver.len();
    println!(
        "bench: {what}: {n} particles, backend {backend}, {} threads, {steps} steps",
        rayon::current_num_threads()
    );
    let timing = match bench::time_steps(&mut solver, steps, None) {
        Ok(t) => t,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(3);
        }
    };
    println!("bytes per particle: {:.0}", solver.bytes_per_particle());
    if let Some(t) = solver.traffic_per_step() {
        println!("host-device bytes per step: {t:.0}");
    }
    match timing.profile.total().is_zero() {
        true => println!("profile: not timed (the device runs the kernels asynchronously)"),
        false => println!("profile: {}", timing.profile.shares()),
    }
    println!("wall seconds: {:.3}", timing.wall_seconds);
    println!("particle-steps/s: {:.0}", timing.rate());
    ExitCode::SUCCESS
}

/// The three Morison fits of each analysed period, and their standard errors.
fn print_period_fits(periods: &[dfibsph::analysis::PeriodFits]) {
    println!(
        "period start | first harmonics c_d c_i | least squares c_d c_i | at the instants c_d c_i"
    );
    for p in periods {
        let [h, l, i] = p.fits;
        println!(
            "{:12.3} | {:.3} {:.3} | {:.3} {:.3} | {:.3} {:.3}",
            p.start, h.cd, h.ci, l.cd, l.ci, i.cd, i.ci
        );
    }
    match dfibsph::analysis::standard_error_over_periods(periods) {
        Some([h, l, i]) => println!(
            "standard error |   {:.3} {:.3} |   {:.3} {:.3} |   {:.3} {:.3}",
            h.cd, h.ci, l.cd, l.ci, i.cd, i.ci
        ),
        None => println!("standard error: not available (fewer than 2 whole periods)"),
    }
}

/// The first of `files` that `run` lacks, as the one-line I/O error (exit status 1).
fn require_run_files(run: &Path, files: &[&str]) -> Result<(), ExitCode> {
    match files.iter().map(|f| run.join(f)).find(|p| !p.is_file()) {
        Some(missing) => {
            eprintln!(
                "error: {}: cannot read: no such file (not a finished run)",
                missing.display()
            );
            Err(ExitCode::from(1))
        }
        None => Ok(()),
    }
}

/// `summarise`: each run's summary.json rewritten (atomically) from its records.
fn summarise_again(runs: &[PathBuf]) -> ExitCode {
    for run in runs {
        let files = [
            "case.resolved.toml",
            "summary.json",
            "forces.csv",
            "gauges.csv",
            "probes.csv",
        ];
        if let Err(code) = require_run_files(run, &files) {
            return code;
        }
        let summary = match dfibsph::summary::resummarise(run) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(2);
            }
        };
        let path = run.join("summary.json");
        if let Err(e) = dfibsph::summary::write(&path, &summary) {
            eprintln!("error: {}: cannot write: {e}", path.display());
            return ExitCode::from(1);
        }
        println!("{}: summary written again", path.display());
    }
    ExitCode::SUCCESS
}

/// `dfibsph gauges`: print each side's gauges and fits.
fn gauge_rows(run: &Path, harmonic: usize, span: RowWindow, json: bool) -> ExitCode {
    use dfibsph::study::reflection::read_gauge_rows;
    if let Err(code) = require_run_files(run, &["case.resolved.toml", "gauges.csv"]) {
        return code;
    }
    let rows = match read_gauge_rows(run, harmonic, span) {
        Ok(r) => r,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(2);
        }
    };
    if json {
        println!("{:#}", rows.to_json());
        return ExitCode::SUCCESS;
    }
    println!(
        "{}: {} f0, window t = {:.3}-{:.3} ({} periods), linear wavelength {:.2} D",
        run.display(),
        rows.harmonic,
        rows.window.0,
        rows.window.1,
        rows.periods,
        rows.wavelength
    );
    let laminar = rows.laminar_decay;
    println!(
        "laminar decay of that wave (linear theory, no-slip bed): a = {:.5} per D ({:.5} in the bed's Stokes layer, {:.5} in the interior)",
        laminar.total(),
        laminar.bed,
        laminar.interior
    );
    for (side, fits) in &rows.sides {
        println!("\n{side}: distance from the body (D), |Z|, phase (deg)");
        for g in &fits.gauges {
            let z = g.amplitude;
            println!(
                "  {:5.1}  {:.5}  {:7.1}",
                g.distance,
                z.norm(),
                z.arg().to_degrees()
            );
        }
        println!(
            "  d_min  gauges  K_r (k_lin)  residual  K_r (k fitted)     se  k/k_lin  residual  se corr.    rho"
        );
        for f in &fits.free {
            println!(
                "  {:5.1}  {:6}  {:11.3}  {:8.4}  {:14.3}  {:5.3}  {:7.3}  {:8.4}  {:8.3}  {:5.2}",
                f.d_min,
                f.gauges,
                f.kr_linear,
                f.residual_linear,
                f.kr_fitted,
                f.kr_fitted_se,
                f.k_over_linear,
                f.residual_fitted,
                f.kr_fitted_correlated.se,
                f.kr_fitted_correlated.correlation
            );
        }
        println!("  with a decay in space (I e^-(a+ik)x + R e^(a+ik)x, x from the nearest gauge used):\n  d_min  gauges  k/k_lin  a (1/D)   a se     |I|      K_r nearest     se  K_r farthest  residual  se corr.    rho  a se corr.");
        for f in &fits.damped {
            println!(
                "  {:5.1}  {:6}  {:7.3}  {:8.5}  {:7.5}  {:.5}  {:11.3}  {:5.3}  {:12.3}  {:8.4}  {:8.3}  {:5.2}  {:10.5}",
                f.d_min,
                f.gauges,
                f.k_over_linear,
                f.decay,
                f.decay_se,
                f.incident,
                f.kr_nearest,
                f.kr_nearest_se,
                f.kr_farthest,
                f.residual,
                f.kr_nearest_correlated.se,
                f.kr_nearest_correlated.correlation,
                f.decay_correlated.se
            );
        }
        let Some(kb) = rows.k_bound_over_linear else {
            continue;
        };
        println!(
            "  with the bound wave at {} k_1 = {kb:.3} k_lin:\n  d_min  gauges  k/k_lin  |I|      |R|      |B|      residual  bound alone: |B|  residual",
            rows.harmonic
        );
        for b in &fits.with_bound {
            println!(
                "  {:5.1}  {:6}  {:7.3}  {:.5}  {:.5}  {:.5}  {:8.4}  {:17.5}  {:8.4}",
                b.d_min,
                b.gauges,
                b.k_over_linear,
                b.incident,
                b.reflected,
                b.bound,
                b.residual,
                b.bound_alone,
                b.residual_alone
            );
        }
    }
    ExitCode::SUCCESS
}

fn plot_cycle(
    run: &std::path::Path,
    reference: Option<&std::path::Path>,
    label: &str,
    out: Option<PathBuf>,
) -> ExitCode {
    use dfibsph::postprocess;
    let result = (|| -> Result<PathBuf, postprocess::PostError> {
        let (period, name, cycles) = postprocess::run_info(run)?;
        let forces = postprocess::read_forces(&run.join("forces.csv"), None)?;
        let curve = reference.map(postprocess::read_curve).transpose()?;
        let out = out.unwrap_or_else(|| run.join("cd-cycle.png"));
        let [h, l, i] = postprocess::morison_fits(&forces, period, cycles);
        println!(
            "Morison fits of the run over its last {cycles} periods: first harmonics c_d {:.3}, c_i {:.3}; least squares c_d {:.3}, c_i {:.3}; at the instants c_d {:.3}, c_i {:.3}",
            h.cd, h.ci, l.cd, l.ci, i.cd, i.ci
        );
        print_period_fits(&postprocess::morison_fits_per_period(
            &forces, period, cycles,
        ));
        if let Some((x, y)) = &curve {
            match postprocess::compare_cycle(&forces, period, cycles, x, y) {
                Ok(c) => println!(
                    "against {label} at its {} phases: rms difference {:.3} ({:.1} % of its peak |C| {:.3}), largest {:.3}; Morison fit at those phases: run c_d {:.3}, c_i {:.3}; {label} c_d {:.3}, c_i {:.3}",
                    c.phases,
                    c.rms,
                    100.0 * c.rms / c.reference_peak,
                    c.reference_peak,
                    c.max_abs,
                    c.run.cd,
                    c.run.ci,
                    c.reference.cd,
                    c.reference.ci
                ),
                Err(e) => println!("no comparison with {label}: {e}"),
            }
        }
        let reference = curve
            .as_ref()
            .map(|(x, y)| (x.as_slice(), y.as_slice(), label));
        postprocess::plot_cycle(
            &forces,
            period,
            cycles,
            reference,
            &format!("{name}: in-line force over one cycle"),
            &out,
        )?;
        Ok(out)
    })();
    match result {
        Ok(out) => {
            eprintln!("wrote {}", out.display());
            ExitCode::SUCCESS
        }
        Err(e) => refuse(&e, e.is_io()),
    }
}

#[cfg(test)]
mod tests {
    use super::join_window_values;

    fn args(a: &[&str]) -> Vec<std::ffi::OsString> {
        a.iter().map(Into::into).collect()
    }

    #[test]
    fn four_separate_window_numbers_are_joined() {
        let run = ["dfibsph", "plot", "vorticity", "RUN"];
        let with = |w: &[&str]| join_window_values(args(&[&run[..], w].concat()));
        assert_eq!(
            with(&["--window", "-1", "7", "0", "6.5"]),
            args(&[&run[..], &["--window", "-1,7,0,6.5"]].concat())
        );
        // the comma form, and anything that is not four numbers, pass through as they are
        for w in [&["--window", "-1,7,0,6"][..], &["--window", "1", "2", "3"]] {
            assert_eq!(with(w), args(&[&run[..], w].concat()));
        }
        let before = args(&[
            "dfibsph",
            "plot",
            "vorticity",
            "--window",
            "0",
            "6",
            "0",
            "6",
            "RUN",
        ]);
        assert_eq!(
            join_window_values(before),
            args(&["dfibsph", "plot", "vorticity", "--window", "0,6,0,6", "RUN"])
        );
    }
}
