//! Case files: TOML -> a validated, fully resolved `Case` (every default filled in,
//! every derived value computed). Errors are one line naming the key and the reason.
//! The format is documented key by key in `docs/case-format.md`.
//!
//! Units are non-dimensional: the first body's diameter D, the oscillation velocity
//! amplitude U = 1 and the reference density rho0 = 1 (docs/method-notes.md, "Units").

mod input;
mod resolve;

pub use input::CaseInput;
pub use resolve::{
    memory_warning, BodyMotion, Case, GaugeSpec, LineProbeSpec, ResolvedBody, ResolvedNumerics,
    ResolvedRun, ResolvedTank, BYTES_PER_PARTICLE, DEFAULT_DENSITY_RATIO_BAND,
    DEFAULT_KERNEL_CORRECTION,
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
    pub fn invalid(key: impl Into<String>, reason: impl Into<String>) -> Self {
        CaseError::Invalid {
            key: key.into(),
            reason: reason.into(),
        }
    }
}

/// Read, parse, validate and resolve a case file.
pub fn load(path: &Path) -> Result<Case, CaseError> {
    let (text, file) = read_text(path)?;
    parse(&text, &file)
}

/// The text of a file and its name for messages.
fn read_text(path: &Path) -> Result<(String, String), CaseError> {
    let file = path.display().to_string();
    match std::fs::read_to_string(path) {
        Ok(text) => Ok((text, file)),
        Err(e) => Err(CaseError::Io {
            file,
            reason: e.to_string(),
        }),
    }
}

/// The resolved case a run wrote (`case.resolved.toml`), read back as the `Case` that
/// wrote it.
pub fn read_resolved(path: &Path) -> Result<Case, CaseError> {
    let (text, file) = read_text(path)?;
    toml::from_str(&text).map_err(|e| syntax_error(&e, &text, &file))
}

/// Parse, validate and resolve case text; `file` names it in messages.
pub fn parse(text: &str, file: &str) -> Result<Case, CaseError> {
    let input: CaseInput = toml::from_str(text).map_err(|e| syntax_error(&e, text, file))?;
    input.resolve()
}

/// A TOML error as one line: file, line number and toml's own message (its first line).
pub(crate) fn syntax_error(e: &toml::de::Error, text: &str, file: &str) -> CaseError {
    let line = e
        .span()
        .map(|s| text[..s.start.min(text.len())].matches('\n').count() + 1)
        .unwrap_or(0);
    let reason = e
        .message()
        .lines()
        .next()
        .unwrap_or("invalid TOML")
        .trim()
        .to_string();
    CaseError::Syntax {
        file: file.to_string(),
        line,
        reason,
    }
}

#[cfg(test)]
mod tests;
