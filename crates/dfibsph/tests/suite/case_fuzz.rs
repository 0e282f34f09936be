//! Fuzzing the case-file loader (proptest over generated TOML, in process): no input makes
//! `case::parse` panic, and every refusal is one line. Four generators:
//!   - documents built from the schema's sections and keys with values of random type
//!     (numbers at the edges of f64 and i64, NaN, inf, strings, arrays, tables),
//!   - mutations of the shipped cases (a value replaced, bytes deleted, inserted or
//!     flipped, lines duplicated or dropped),
//!   - random bytes read as UTF-8 (lossily),
//!   - random text over TOML's punctuation.
//!
//! Accepted cases small enough are also set up (`setup::initial_state`), which must not
//! panic either. The fixed corpus in `tests/fuzz-corpus/` (inputs that found problems)
//! runs first. `PROPTEST_CASES` overrides the number of inputs per generator (default
//! 2000); docs/reliability.md records a longer run.

use dfibsph::case::{self, CaseError};
use proptest::prelude::*;
use proptest::test_runner::{Config, TestRunner};
use std::sync::atomic::{AtomicUsize, Ordering};

const SHIPPED: [&str; 3] = [
    include_str!("../../../../cases/dutsch-kc5-quick.toml"),
    include_str!("../../../../cases/dutsch-kc5.toml"),
    include_str!("../../../../cases/paper-kc10-h0.5.toml"),
];

/// Sections and their keys, as in docs/case-format.md (plus a few unknown ones).
const SCHEMA: &[(&str, bool, &[&str])] = &[
    ("case", false, &["name", "description"]),
    ("flow", false, &["reynolds", "keulegan_carpenter", "froude"]),
    (
        "numerics",
        false,
        &[
            "dx",
            "h_over_dx",
            "delta",
            "cfl",
            "sound_speed_factor",
            "background_pressure",
            "correction_min_eigenvalue",
            "kernel_correction",
            "body_outline_offset",
            "forcing",
            "predictor_body",
            "body_no_slip",
            "no_slip_max_factor",
            "wall_layers",
            "density_ratio_band",
            "min_time_step",
            "max_particles",
            "speed",
        ],
    ),
    (
        "tank",
        false,
        &[
            "length",
            "height",
            "water_depth",
            "lid",
            "damping_length",
            "periodic_x",
            "periodic_y",
        ],
    ),
    ("fluid_blocks", true, &["min", "max"]),
    (
        "bodies",
        true,
        &[
            "name",
            "shape",
            "diameter",
            "center",
            "center_x",
            "submergence",
            "motion",
            "direction",
        ],
    ),
    (
        "run",
        false,
        &[
            "periods",
            "end_time",
            "sample_every",
            "snapshot_every",
            "snapshot_start",
            "analysis_periods",
            "checkpoint_every",
        ],
    ),
    ("gauges", true, &["name", "x"]),
    ("line_probes", true, &["name", "x", "y", "points", "phases"]),
    ("extra", false, &["anything"]),
];

/// Numbers that break naive code: edges of f64 and i64, NaN and infinities, small
/// spacings, and plausible values.
fn number() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("nan".to_string()),
        Just("inf".to_string()),
        Just("-inf".to_string()),
        Just("0".to_string()),
        Just("-0.0".to_string()),
        Just("1e308".to_string()),
        Just("-1e308".to_string()),
        Just("5e-324".to_string()),
        Just("9223372036854775807".to_string()),
        Just("-9223372036854775808".to_string()),
        (-1e3f64..1e3).prop_map(|v| format!("{v:?}")),
        (0.001f64..20.0).prop_map(|v| format!("{v:?}")),
        (-5i64..200).prop_map(|v| v.to_string()),
        any::<i64>().prop_map(|v| v.to_string()),
        any::<f64>().prop_map(|v| format!("{v:?}")),
    ]
}

fn string() -> impl Strategy<Value = String> {
    prop_oneof![
        Just("\"circle\"".to_string()),
        Just("\"oscillate\"".to_string()),
        Just("\"fixed\"".to_string()),
        Just("\"none\"".to_string()),
        Just("\"volume\"".to_string()),
        ".{0,12}".prop_map(|s| format!("{s:?}")),
    ]
}

/// A value of random type.
fn value() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        4 => number(),
        2 => string(),
        1 => any::<bool>().prop_map(|b| b.to_string()),
    ];
    leaf.prop_recursive(3, 12, 4, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..4).prop_map(|v| format!("[{}]", v.join(", "))),
            prop::collection::vec(("[a-z]{1,3}", inner), 0..3).prop_map(|kv| {
                let body: Vec<String> = kv.iter().map(|(k, v)| format!("{k} = {v}")).collect();
                format!("{{ {} }}", body.join(", "))
            }),
        ]
    })
}

/// A document of sections from the schema, each with some of its keys.
fn schema_document() -> impl Strategy<Value = String> {
    let section = (
        0..SCHEMA.len(),
        prop::collection::vec((any::<prop::sample::Index>(), value()), 0..8),
    );
    prop::collection::vec(section, 0..10).prop_map(|sections| {
        let mut doc = String::new();
        for (s, keys) in sections {
            let (name, array, names) = SCHEMA[s];
            match array {
                true => doc.push_str(&format!("[[{name}]]\n")),
                false => doc.push_str(&format!("[{name}]\n")),
            }
            for (k, v) in keys {
                doc.push_str(&format!("{} = {v}\n", names[k.index(names.len())]));
            }
        }
        doc
    })
}

/// One edit of a text.
#[derive(Debug, Clone)]
enum Edit {
    /// Replace the value on a `key = value` line.
    Value(prop::sample::Index, String),
    Delete(prop::sample::Index, usize),
    Insert(prop::sample::Index, String),
    FlipByte(prop::sample::Index, u8),
    DuplicateLine(prop::sample::Index),
    DropLine(prop::sample::Index),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        4 => (any::<prop::sample::Index>(), value()).prop_map(|(i, v)| Edit::Value(i, v)),
        1 => (any::<prop::sample::Index>(), 1usize..20).prop_map(|(i, n)| Edit::Delete(i, n)),
        1 => (any::<prop::sample::Index>(), "[\\[\\]={}\",.#\n a-z0-9\u{e9}\u{1f600}]{1,6}")
            .prop_map(|(i, s)| Edit::Insert(i, s)),
        1 => (any::<prop::sample::Index>(), any::<u8>()).prop_map(|(i, b)| Edit::FlipByte(i, b)),
        1 => any::<prop::sample::Index>().prop_map(Edit::DuplicateLine),
        1 => any::<prop::sample::Index>().prop_map(Edit::DropLine),
    ]
}

/// The nearest char boundary at or below `k`.
fn floor_boundary(s: &str, mut k: usize) -> usize {
    k = k.min(s.len());
    while !s.is_char_boundary(k) {
        k -= 1;
    }
    k
}

fn apply(text: &str, e: &Edit) -> String {
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    match e {
        Edit::Value(i, v) => {
            let with_values: Vec<usize> = (0..lines.len())
                .filter(|&n| lines[n].contains(" = ") && !lines[n].starts_with('#'))
                .collect();
            if let Some(&n) = with_values.get(i.index(with_values.len().max(1))) {
                let key = lines[n].split(" = ").next().unwrap_or("").to_string();
                lines[n] = format!("{key} = {v}");
            }
        }
        Edit::Delete(i, len) => {
            let a = floor_boundary(text, i.index(text.len().max(1)));
            let b = floor_boundary(text, a + len);
            return format!("{}{}", &text[..a], &text[b..]);
        }
        Edit::Insert(i, s) => {
            let a = floor_boundary(text, i.index(text.len().max(1)));
            return format!("{}{s}{}", &text[..a], &text[a..]);
        }
        Edit::FlipByte(i, b) => {
            let mut bytes = text.as_bytes().to_vec();
            if !bytes.is_empty() {
                let k = i.index(bytes.len());
                bytes[k] ^= b | 1;
            }
            return String::from_utf8_lossy(&bytes).into_owned();
        }
        Edit::DuplicateLine(i) if !lines.is_empty() => {
            let n = i.index(lines.len());
            lines.insert(n, lines[n].clone());
        }
        Edit::DropLine(i) if !lines.is_empty() => {
            lines.remove(i.index(lines.len()));
        }
        _ => {}
    }
    lines.join("\n")
}

fn mutated_case() -> impl Strategy<Value = String> {
    (0..SHIPPED.len(), prop::collection::vec(edit(), 1..5)).prop_map(|(c, edits)| {
        edits
            .iter()
            .fold(SHIPPED[c].to_string(), |text, e| apply(&text, e))
    })
}

/// The property: no panic, and a refusal is one line; an accepted small case also sets
/// up without panicking. `accepted` counts the accepted inputs.
fn check_input(text: &str, accepted: &AtomicUsize) -> Result<(), TestCaseError> {
    let parsed = std::panic::catch_unwind(|| case::parse(text, "fuzz.toml"));
    let result = parsed.map_err(|_| TestCaseError::fail(format!("panicked on {text:?}")))?;
    match result {
        Err(e) => one_line(&e, text),
        Ok(c) => {
            accepted.fetch_add(1, Ordering::Relaxed);
            if c.derived.particles_estimate <= 20_000 {
                let set_up = std::panic::catch_unwind(|| dfibsph::setup::initial_state(&c));
                prop_assert!(set_up.is_ok(), "setup panicked on {text:?}");
            }
            Ok(())
        }
    }
}

fn one_line(e: &CaseError, text: &str) -> Result<(), TestCaseError> {
    let msg = e.to_string();
    prop_assert!(
        !msg.contains('\n') && !msg.trim().is_empty(),
        "not one line: {msg:?} for {text:?}"
    );
    Ok(())
}

fn cases() -> u32 {
    std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|s| s.parse().ok())
        .unwrap_or(2000)
}

fn fuzz<S: Strategy<Value = String>>(name: &str, strategy: S) {
    // panics are caught and reported by `check_input`; keep the hook quiet meanwhile
    let mut runner = TestRunner::new(Config {
        cases: cases(),
        failure_persistence: None,
        ..Config::default()
    });
    let (tried, accepted) = (AtomicUsize::new(0), AtomicUsize::new(0));
    let result = runner.run(&strategy, |text| {
        tried.fetch_add(1, Ordering::Relaxed);
        check_input(&text, &accepted)
    });
    eprintln!(
        "{name}: {} inputs tried, {} accepted",
        tried.into_inner(),
        accepted.into_inner()
    );
    if let Err(e) = result {
        panic!("{name}: {e}");
    }
}

#[test]
fn fixed_corpus_never_panics_and_refusals_are_one_line() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fuzz-corpus");
    let mut n = 0;
    for e in std::fs::read_dir(dir).unwrap() {
        let path = e.unwrap().path();
        let bytes = std::fs::read(&path).unwrap();
        let text = String::from_utf8_lossy(&bytes);
        check_input(&text, &AtomicUsize::new(0))
            .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        n += 1;
    }
    assert!(n >= 10, "corpus has {n} files");
}

#[test]
fn generated_schema_documents() {
    fuzz("schema documents", schema_document());
}

#[test]
fn mutated_shipped_cases() {
    fuzz("mutated cases", mutated_case());
}

#[test]
fn random_bytes() {
    let bytes = prop::collection::vec(any::<u8>(), 0..400)
        .prop_map(|b| String::from_utf8_lossy(&b).into_owned());
    fuzz("random bytes", bytes);
}

#[test]
fn random_toml_punctuation() {
    fuzz(
        "random punctuation",
        "[\\[\\]\\{\\}=\",.'#\n a-z0-9_\\-+:\u{e9}\u{1f600}\t\r\\\\]{0,200}",
    );
}
