//! `dfibsph study --slurm`: a Slurm job array with one task per unfinished case.
//!
//! Each task runs `dfibsph study STUDY --out DIR --case NAME --resume --threads T` (the
//! binary named by its absolute path) in the background of the batch shell. SIGTERM,
//! sent to the shell `signal_seconds` before the time limit (`--signal=B:TERM@S`), is
//! passed on to the case, which stops after its step with a checkpoint; the shell then
//! requeues the task when the job is still running (when Slurm itself ends the job, by
//! `scancel` or `scontrol requeue`, Slurm does what it was asked). A requeued task
//! continues from the checkpoint. Per-cluster settings come from the study file's
//! `[slurm]` table or the flags; nothing is assumed about the cluster.

use std::path::{Path, PathBuf};
use toml::{Table, Value};

/// Seconds before the time limit at which a task is told to checkpoint (at most half
/// the time limit when that is shorter).
pub const DEFAULT_SIGNAL_SECONDS: u64 = 300;

/// The per-cluster settings, checked.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Config {
    pub partition: Option<String>,
    pub account: Option<String>,
    /// The time limit as written (Slurm's format), with its seconds.
    pub time: Option<(String, u64)>,
    /// `--signal=B:TERM@signal_seconds`.
    pub signal_seconds: u64,
    /// `#SBATCH` options added as they are, e.g. `--mem=4G`.
    pub sbatch: Vec<String>,
    /// Shell lines run before the case (module loads, environment).
    pub setup: Vec<String>,
    pub job_name: Option<String>,
}

/// What the command line gives (each overrides the `[slurm]` key of the same name).
#[derive(Debug, Clone, Default)]
pub struct Flags {
    pub partition: Option<String>,
    pub account: Option<String>,
    pub time: Option<String>,
}

const KEYS: [&str; 7] = [
    "partition",
    "account",
    "time",
    "signal_seconds",
    "sbatch",
    "setup",
    "job_name",
];

/// Options the script sets itself, refused in `slurm.sbatch`.
const OWN_OPTIONS: [&str; 8] = [
    "--array",
    "--cpus-per-task",
    "--ntasks",
    "--requeue",
    "--signal",
    "--output",
    "--error",
    "--open-mode",
];

/// Check the `[slurm]` table and the flags; errors are one line naming the key or flag.
pub fn config(table: Option<&Table>, flags: &Flags) -> Result<Config, String> {
    let empty = Table::new();
    let t = table.unwrap_or(&empty);
    if let Some(k) = t.keys().find(|k| !KEYS.contains(&k.as_str())) {
        return Err(format!(
            "slurm.{k}: unknown key (known: {})",
            KEYS.join(", ")
        ));
    }
    let string = |key: &str| -> Result<Option<String>, String> {
        match t.get(key) {
            None => Ok(None),
            Some(Value::String(s)) => Ok(Some(s.clone())),
            Some(v) => Err(format!("slurm.{key}: must be a string, got {v}")),
        }
    };
    let lines = |key: &str| -> Result<Vec<String>, String> {
        match t.get(key) {
            None => Ok(Vec::new()),
            Some(Value::Array(a)) => a
                .iter()
                .map(|v| match v {
                    Value::String(s) if !s.contains(['\n', '\r']) => Ok(s.clone()),
                    Value::String(_) => Err(format!("slurm.{key}: one line per string")),
                    v => Err(format!("slurm.{key}: must be a list of strings, got {v}")),
                })
                .collect(),
            Some(v) => Err(format!("slurm.{key}: must be a list of strings, got {v}")),
        }
    };
    let name = |key: &str, v: Option<String>| -> Result<Option<String>, String> {
        match v {
            Some(s) if s.is_empty() || !s.chars().all(name_char) => Err(format!(
                "{key}: must be a name of letters, digits and - _ . , only, got {s:?}"
            )),
            v => Ok(v),
        }
    };
    let partition = match &flags.partition {
        Some(p) => name("--partition", Some(p.clone()))?,
        None => name("slurm.partition", string("partition")?)?,
    };
    let account = match &flags.account {
        Some(a) => name("--account", Some(a.clone()))?,
        None => name("slurm.account", string("account")?)?,
    };
    let job_name = name("slurm.job_name", string("job_name")?)?;
    let time = match (&flags.time, t.get("time")) {
        (Some(s), _) => Some(("--time", s.clone())),
        (None, None) => None,
        (None, Some(Value::String(s))) => Some(("slurm.time", s.clone())),
        (None, Some(Value::Integer(m))) => Some(("slurm.time", m.to_string())),
        (None, Some(v)) => {
            return Err(format!(
                "slurm.time: must be a Slurm time limit such as \"2:00:00\" or minutes, got {v}"
            ))
        }
    };
    let time = match time {
        None => None,
        Some((key, s)) => match parse_time(&s) {
            Some(0) | None => {
                return Err(format!(
                    "{key}: must be a Slurm time limit (minutes, M:S, H:M:S, D-H, D-H:M or D-H:M:S) of at least a minute, got {s:?}"
                ))
            }
            Some(secs) => Some((s, secs)),
        },
    };
    let signal_seconds = match t.get("signal_seconds") {
        None => match &time {
            Some((_, secs)) => DEFAULT_SIGNAL_SECONDS.min(secs / 2).max(1),
            None => DEFAULT_SIGNAL_SECONDS,
        },
        Some(Value::Integer(n)) if (1..=65535).contains(n) => *n as u64,
        Some(v) => {
            return Err(format!(
                "slurm.signal_seconds: must be a whole number of seconds from 1 to 65535, got {v}"
            ))
        }
    };
    if let Some((s, secs)) = &time {
        if signal_seconds >= *secs {
            return Err(format!(
                "slurm.signal_seconds: {signal_seconds} s is not less than the time limit {s} ({secs} s)"
            ));
        }
    }
    let sbatch = lines("sbatch")?;
    for l in &sbatch {
        let opt = l.split(['=', ' ']).next().unwrap_or_default();
        if !l.starts_with('-') {
            return Err(format!(
                "slurm.sbatch: {l:?} is not an sbatch option (write e.g. \"--mem=4G\")"
            ));
        }
        if OWN_OPTIONS.contains(&opt) {
            return Err(format!(
                "slurm.sbatch: {opt} is set by dfibsph (from --threads and the cases), not here"
            ));
        }
    }
    Ok(Config {
        partition,
        account,
        time,
        signal_seconds,
        sbatch,
        setup: lines("setup")?,
        job_name,
    })
}

fn name_char(c: char) -> bool {
    c.is_ascii_alphanumeric() || "-_.,".contains(c)
}

/// Seconds of a Slurm time limit: `M`, `M:S`, `H:M:S`, `D-H`, `D-H:M`, `D-H:M:S`.
pub fn parse_time(s: &str) -> Option<u64> {
    let num = |p: &str| -> Option<u64> {
        (!p.is_empty() && p.bytes().all(|b| b.is_ascii_digit()))
            .then(|| p.parse().ok())
            .flatten()
    };
    let (days, rest) = match s.split_once('-') {
        Some((d, r)) => (Some(num(d)?), r),
        None => (None, s),
    };
    let parts: Vec<u64> = rest.split(':').map(num).collect::<Option<_>>()?;
    let secs = match (days, &parts[..]) {
        (None, &[m]) => m * 60,
        (None, &[m, s]) => m * 60 + s,
        (None, &[h, m, s]) => h * 3600 + m * 60 + s,
        (Some(d), &[h]) => d * 86400 + h * 3600,
        (Some(d), &[h, m]) => d * 86400 + h * 3600 + m * 60,
        (Some(d), &[h, m, s]) => d * 86400 + h * 3600 + m * 60 + s,
        _ => return None,
    };
    Some(secs)
}

/// A word for the shell: as it is when it holds only safe characters, else in single
/// quotes.
pub fn shell_quote(s: &str) -> String {
    let safe = |c: char| c.is_ascii_alphanumeric() || "_./=:,@%+-".contains(c);
    if !s.is_empty() && s.chars().all(safe) {
        s.to_string()
    } else {
        format!("'{}'", s.replace('\'', r"'\''"))
    }
}

/// Whether a path can stand in an `#SBATCH` line (which is not shell-quoted).
pub fn check_sbatch_path(flag: &str, p: &Path) -> Result<(), String> {
    let s = p.to_string_lossy();
    match s
        .chars()
        .find(|c| c.is_whitespace() || c.is_control() || "%'\"\\$`".contains(*c))
    {
        Some(c) => Err(format!(
            "{flag}: {s}: the Slurm script cannot name a path holding {c:?}; choose another"
        )),
        None => Ok(()),
    }
}

/// What the job script runs.
#[derive(Debug, Clone)]
pub struct Job<'a> {
    /// The dfibsph binary, absolute.
    pub bin: &'a Path,
    /// The study file, absolute.
    pub study_file: &'a Path,
    /// The study directory, absolute.
    pub out: &'a Path,
    pub study_name: &'a str,
    /// The cases, one array task each, in this order.
    pub cases: &'a [String],
    /// Threads of each task (`--cpus-per-task`, `--threads`).
    pub threads: usize,
    /// More options for each task's `dfibsph study` (`--dx`, `--backend`, ...).
    pub extra_args: &'a [String],
    /// The command that collects the study when the array has ended ([`collect_command`]).
    pub collect: &'a str,
}

/// The command that collects the study in `out`, run as `bin`, with the options that
/// change its cases (`--dx`, `--set`; `case_flags`, as words), so that they are compared
/// with the settings they ran with.
pub fn collect_command(bin: &str, study: &Path, out: &Path, case_flags: &[String]) -> String {
    let flags: String = case_flags
        .iter()
        .map(|w| format!(" {}", shell_quote(w)))
        .collect();
    format!(
        "{} study {}{flags} --out {} --collect",
        shell_quote(bin),
        shell_quote(&study.to_string_lossy()),
        shell_quote(&out.to_string_lossy())
    )
}

/// The script's path in the study directory.
pub fn script_path(out: &Path) -> PathBuf {
    out.join("slurm").join("study.sbatch")
}

/// The logs' directory in the study directory (one `NAME.log` per case, appended to by
/// every run of its task, and Slurm's own `JOB_TASK.out`).
pub fn log_dir(out: &Path) -> PathBuf {
    out.join("slurm").join("logs")
}

/// The job script.
pub fn script(job: &Job, cfg: &Config) -> String {
    let q = |p: &Path| shell_quote(&p.to_string_lossy());
    let logs = log_dir(job.out);
    let job_name = cfg.job_name.clone().unwrap_or_else(|| {
        let name: String = job
            .study_name
            .chars()
            .map(|c| if name_char(c) { c } else { '_' })
            .collect();
        format!("dfibsph-{name}")
    });
    let mut s = String::new();
    s += "#!/bin/bash\n";
    s += &format!(
        "# Written by dfibsph {}: study {}, one array task per case not finished when it was\n",
        env!("CARGO_PKG_VERSION"),
        job.study_name
    );
    s += "# written. Each task resumes its case from its newest checkpoint; SIGTERM before the\n";
    s += "# time limit makes it checkpoint and requeue itself. When the array has ended:\n";
    s += &format!("#   {}\n", job.collect);
    s += &format!("#SBATCH --job-name={job_name}\n");
    s += &format!("#SBATCH --array=0-{}\n", job.cases.len().saturating_sub(1));
    s += "#SBATCH --ntasks=1\n";
    s += &format!("#SBATCH --cpus-per-task={}\n", job.threads);
    s += "#SBATCH --requeue\n";
    s += &format!("#SBATCH --signal=B:TERM@{}\n", cfg.signal_seconds);
    s += "#SBATCH --open-mode=append\n";
    s += &format!("#SBATCH --output={}/%A_%a.out\n", logs.display());
    if let Some(p) = &cfg.partition {
        s += &format!("#SBATCH --partition={p}\n");
    }
    if let Some(a) = &cfg.account {
        s += &format!("#SBATCH --account={a}\n");
    }
    if let Some((t, _)) = &cfg.time {
        s += &format!("#SBATCH --time={t}\n");
    }
    for l in &cfg.sbatch {
        s += &format!("#SBATCH {l}\n");
    }
    s += "\n";
    let names: Vec<String> = job.cases.iter().map(|c| shell_quote(c)).collect();
    s += "# the case of this array task, and its log (appended to by every run of the task)\n";
    s += &format!("cases=({})\n", names.join(" "));
    s += "case=${cases[$SLURM_ARRAY_TASK_ID]}\n";
    s += &format!("exec >>{}/\"$case.log\" 2>&1\n", q(&logs));
    s += "echo \"slurm task ${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID} (run $((${SLURM_RESTART_COUNT:-0} + 1))) on $(hostname): case $case\"\n";
    if !cfg.setup.is_empty() {
        s += "# setup (slurm.setup)\n";
    }
    for l in &cfg.setup {
        s += l;
        s += "\n";
    }
    let mut cmd = vec![
        q(job.bin),
        "study".into(),
        q(job.study_file),
        "--out".into(),
        q(job.out),
        "--case".into(),
        "\"$case\"".into(),
        "--resume".into(),
        "--threads".into(),
        job.threads.to_string(),
    ];
    cmd.extend(job.extra_args.iter().map(|a| shell_quote(a)));
    s += &format!("{} &\n", cmd.join(" "));
    s += r#"pid=$!
stopping=0
# SIGTERM (the warning before the time limit, or Slurm ending the job): the case stops
# after its step with a checkpoint
trap 'stopping=1; kill -TERM "$pid" 2>/dev/null' TERM
rc=0
wait "$pid" || rc=$?
while [ "$stopping" = 1 ] && kill -0 "$pid" 2>/dev/null; do rc=0; wait "$pid" || rc=$?; done
if [ "$stopping" = 1 ]; then wait "$pid" 2>/dev/null; r=$?; [ "$r" != 127 ] && rc=$r; fi
if [ "$rc" = 143 ] || [ "$rc" = 130 ]; then
    state=$(scontrol show job "$SLURM_JOB_ID" 2>/dev/null | sed -n 's/.*JobState=\([A-Z_]*\).*/\1/p')
    if [ "$state" = RUNNING ]; then
        echo "checkpointed before the time limit: requeueing ${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}"
        scontrol requeue "${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}"
    fi
fi
exit "$rc"
"#;
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn table(text: &str) -> Table {
        toml::from_str(text).unwrap()
    }

    #[test]
    fn time_limits_in_slurm_formats() {
        for (t, secs) in [
            ("90", 5400),
            ("5:30", 330),
            ("2:00:00", 7200),
            ("1-0", 86400),
            ("1-2:30", 95400),
            ("0-0:10:05", 605),
        ] {
            assert_eq!(parse_time(t), Some(secs), "{t}");
        }
        for bad in ["", "1:2:3:4", "a", "1-", "-1", "1.5", "1-2-3", "1:"] {
            assert_eq!(parse_time(bad), None, "{bad}");
        }
    }

    #[test]
    fn bad_slurm_tables_are_refused_naming_the_key() {
        for (text, want) in [
            ("partion = 'x'", "slurm.partion: unknown key"),
            ("partition = 3", "slurm.partition: must be a string"),
            ("partition = 'a b'", "slurm.partition: must be a name"),
            ("time = 'soon'", "slurm.time: must be a Slurm time limit"),
            ("time = 1.5", "slurm.time: must be a Slurm time limit"),
            (
                "signal_seconds = 0",
                "slurm.signal_seconds: must be a whole",
            ),
            (
                "time = 5\nsignal_seconds = 300",
                "slurm.signal_seconds: 300 s",
            ),
            ("setup = 'module load x'", "slurm.setup: must be a list"),
            ("setup = [\"a\\nb\"]", "slurm.setup: one line"),
            ("sbatch = ['mem=4G']", "slurm.sbatch: \"mem=4G\" is not"),
            ("sbatch = ['--array=1-3']", "slurm.sbatch: --array is set"),
        ] {
            let e = config(Some(&table(text)), &Flags::default()).unwrap_err();
            assert!(e.starts_with(want), "{text}: {e}");
            assert_eq!(e.lines().count(), 1);
        }
        let flags = Flags {
            time: Some("x".into()),
            ..Default::default()
        };
        let e = config(None, &flags).unwrap_err();
        assert!(e.starts_with("--time: "), "{e}");
    }

    #[test]
    fn flags_override_the_table_and_defaults_fit_the_limit() {
        let t = table("partition = 'long'\naccount = 'proj'\ntime = '0:08:00'\nsbatch = ['--mem=2G']\nsetup = ['module load gcc']");
        let c = config(Some(&t), &Flags::default()).unwrap();
        assert_eq!(c.partition.as_deref(), Some("long"));
        assert_eq!(c.time, Some(("0:08:00".into(), 480)));
        assert_eq!(c.signal_seconds, 240);
        let flags = Flags {
            partition: Some("debug".into()),
            time: Some("2:00:00".into()),
            ..Default::default()
        };
        let c = config(Some(&t), &flags).unwrap();
        assert_eq!(c.partition.as_deref(), Some("debug"));
        assert_eq!(c.signal_seconds, DEFAULT_SIGNAL_SECONDS);
        let cases = ["kc1-h0.5".to_string(), "kc2-h0.5".to_string()];
        let job = Job {
            bin: Path::new("/opt/dfibsph"),
            study_file: Path::new("/s/study.toml"),
            out: Path::new("/s/out"),
            study_name: "my study",
            cases: &cases,
            threads: 4,
            extra_args: &["--dx".into(), "0.2".into()],
            collect: "/opt/dfibsph study /s/study.toml --dx 0.2 --out /s/out --collect",
        };
        let s = script(&job, &c);
        for want in [
            "#SBATCH --job-name=dfibsph-my_study\n",
            "#SBATCH --array=0-1\n",
            "#SBATCH --cpus-per-task=4\n",
            "#SBATCH --requeue\n",
            "#SBATCH --signal=B:TERM@300\n",
            "#SBATCH --partition=debug\n",
            "#SBATCH --account=proj\n",
            "#SBATCH --time=2:00:00\n",
            "#SBATCH --mem=2G\n",
            "# setup (slurm.setup)\nmodule load gcc\n",
            "cases=(kc1-h0.5 kc2-h0.5)\n",
            "/opt/dfibsph study /s/study.toml --out /s/out --case \"$case\" --resume --threads 4 --dx 0.2 &\n",
        ] {
            assert!(s.contains(want), "{want:?} not in\n{s}");
        }
    }

    /// The collect command a finished `--case` prints carries the spacing and settings
    /// the case ran with, so that collecting it does not compare the case with the study
    /// file's own.
    #[test]
    fn the_collect_command_keeps_the_spacing_and_settings() {
        let (study, out) = (
            Path::new("cases/paper-study.toml"),
            Path::new("runs/my out"),
        );
        assert_eq!(
            collect_command("dfibsph", study, out, &["--dx".into(), "0.2".into()]),
            "dfibsph study cases/paper-study.toml --dx 0.2 --out 'runs/my out' --collect"
        );
        assert_eq!(
            collect_command(
                "dfibsph",
                study,
                out,
                &["--set".into(), "output.format=\"vtk xml\"".into()]
            ),
            "dfibsph study cases/paper-study.toml --set 'output.format=\"vtk xml\"' --out 'runs/my out' --collect"
        );
        assert_eq!(
            collect_command("dfibsph", study, out, &[]),
            "dfibsph study cases/paper-study.toml --out 'runs/my out' --collect"
        );
    }

    #[test]
    fn words_are_quoted_for_the_shell() {
        assert_eq!(shell_quote("/a/b-c.toml"), "/a/b-c.toml");
        assert_eq!(shell_quote("a b"), "'a b'");
        assert_eq!(shell_quote("it's"), r"'it'\''s'");
        assert_eq!(shell_quote(""), "''");
        assert!(check_sbatch_path("--out", Path::new("/a b")).is_err());
        assert!(check_sbatch_path("--out", Path::new("/a/b_c-1.d")).is_ok());
    }
}
