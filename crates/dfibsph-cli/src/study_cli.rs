//! The `study`, `plot vorticity` and `plot study` subcommands.

use crate::{bad_input, refuse};
use dfibsph::figures::vorticity::{self, VorticityOptions};
use dfibsph::postprocess::PostError;
use dfibsph::study::{self, Event, StudyOptions};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

/// `dfibsph study STUDY --out DIR`: exit 0 when every case finished, 2 for bad input,
/// 1 for an I/O error of the study directory, 3 when some case failed (the others ran).
pub fn study(
    file: &Path,
    out: PathBuf,
    jobs: usize,
    dx: Option<f64>,
    threads: Option<usize>,
    retry_failed: bool,
    backend: dfibsph::backend::BackendKind,
) -> ExitCode {
    if jobs == 0 {
        return bad_input(&"--jobs: must be at least 1");
    }
    if threads == Some(0) {
        return bad_input(&"--threads: must be at least 1");
    }
    let s = match study::load(file, dx) {
        Ok(s) => s,
        Err(e) => return refuse(&e, e.is_io()),
    };
    let threads = threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    eprintln!(
        "dfibsph {}: study {} ({} cases) -> {}, {jobs} at a time, {threads} thread(s) each",
        env!("CARGO_PKG_VERSION"),
        s.name,
        s.cases.len(),
        out.display()
    );
    let opts = StudyOptions {
        out: out.clone(),
        jobs,
        threads,
        retry_failed,
        backend,
    };
    let failed = match study::run_study(&s, &opts, &report_event) {
        Ok(f) => f,
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    if let Err(code) = regenerate(&out, &study::FigureOptions::default()) {
        return code;
    }
    if failed.is_empty() {
        ExitCode::SUCCESS
    } else {
        eprintln!(
            "{} case(s) failed: {} (see {}/failures.txt)",
            failed.len(),
            failed.join(", "),
            out.display()
        );
        ExitCode::from(3)
    }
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
        } => eprintln!("[{index}/{total}] {case}: started on {threads} thread(s)"),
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
