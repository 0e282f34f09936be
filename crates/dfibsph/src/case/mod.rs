//! Case files: TOML -> a validated, fully resolved `Case` (every default filled in,
//! every derived value computed). Errors are one line naming the key and the reason.
//! The format is documented key by key in `docs/case-format.md`.
//!
//! Units are non-dimensional: the first body's diameter D, the oscillation velocity
//! amplitude U = 1 and the reference density rho0 = 1 (docs/method-notes.md, "Units").

mod input;
mod key_path;
mod resolve;

pub use input::CaseInput;
pub use resolve::{
    memory_warning, BodyMotion, Case, GaugeSpec, LineProbeSpec, ResolvedBody, ResolvedNumerics,
    ResolvedRun, ResolvedTank, BYTES_PER_PARTICLE, DEFAULT_DENSITY_RATIO_BAND,
    DEFAULT_KERNEL_CORRECTION, DEFAULT_SETTLE_RATE,
};

use std::path::Path;

/// Why a case was refused: the key (dotted path) and the reason, shown as one line.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CaseError {
    #[error("{file}: cannot read: {reason}")]
    Io { file: String, reason: String },
    #[error("{file}:{line}: {reason}")]
    Syntax {
        file: String,
        line: usize,
        reason: String,
    },
    #[error("{key}: {reason}")]
    Invalid { key: String, reason: String },
}

impl CaseError {
    /// Whether the file could not be read at all (missing, no permission, a directory):
    /// an I/O error, where every other refusal is bad input.
    pub fn is_io(&self) -> bool {
        matches!(self, CaseError::Io { .. })
    }

    pub fn invalid(key: impl Into<String>, reason: impl Into<String>) -> Self {
        CaseError::Invalid {
            key: key.into(),
            reason: reason.into(),
        }
    }
}

/// Read, parse, validate and resolve a case file.
pub fn load(path: &Path) -> Result<Case, CaseError> {
    let text = read_text(path)?;
    parse(&text, &path.display().to_string())
}

/// The text of an input file. A file that cannot be read is [`CaseError::Io`]; one that
/// is read but is not UTF-8 text is a [`CaseError::Syntax`] at the line of the first
/// bad byte (bad input, like any other malformed file).
pub fn read_text(path: &Path) -> Result<String, CaseError> {
    let file = path.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| CaseError::Io {
        file: file.clone(),
        reason: e.to_string(),
    })?;
    String::from_utf8(bytes).map_err(|e| {
        let good = e.utf8_error().valid_up_to();
        let line = e.as_bytes()[..good].iter().filter(|&&b| b == b'\n').count() + 1;
        CaseError::Syntax {
            file,
            line,
            reason: format!("not UTF-8 text (invalid byte at offset {good})"),
        }
    })
}

/// The resolved case a run wrote (`case.resolved.toml`), read back as the `Case` that
/// wrote it.
pub fn read_resolved(path: &Path) -> Result<Case, CaseError> {
    let (text, file) = (read_text(path)?, path.display().to_string());
    toml::from_str(&text).map_err(|e| syntax_error(&e, &text, &file))
}

/// Parse, validate and resolve case text; `file` names it in messages.
pub fn parse(text: &str, file: &str) -> Result<Case, CaseError> {
    let input: CaseInput = toml::from_str(text).map_err(|e| syntax_error(&e, text, file))?;
    input.resolve()
}

/// Parse, validate and resolve case text that the program wrote (a study's case, its
/// base case merged with the overrides): its line numbers are not the user's, so a
/// refusal names the key alone.
pub(crate) fn parse_generated(text: &str) -> Result<Case, CaseError> {
    let input: CaseInput = toml::from_str(text).map_err(|e| {
        let key = e.span().and_then(|s| key_path::key_path_at(text, s.start));
        CaseError::invalid(key.unwrap_or_else(|| "case".into()), first_line(&e))
    })?;
    input.resolve()
}

/// A TOML error as one line: file, line number, the key there (when the text is TOML
/// and the error is at a key or value) and toml's own message (its first line).
pub(crate) fn syntax_error(e: &toml::de::Error, text: &str, file: &str) -> CaseError {
    let span = e.span();
    let line = span
        .as_ref()
        .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1)
        .unwrap_or(0);
    let reason = match span.and_then(|s| key_path::key_path_at(text, s.start)) {
        Some(key) => format!("{key}: {}", first_line(e)),
        None => first_line(e),
    };
    CaseError::Syntax {
        file: file.to_string(),
        line,
        reason,
    }
}

fn first_line(e: &toml::de::Error) -> String {
    e.message()
        .lines()
        .next()
        .unwrap_or("invalid TOML")
        .trim()
        .to_string()
}

#[cfg(test)]
mod tests;
