//! Parameter studies: the paper's free-surface study (Sec. 3.2) and others like it.
//!
//! [`spec`] reads a study file and expands it into one resolved case per (KC, H/D) grid
//! point; [`run`] runs them N at a time, resumably; [`table`] reads the finished cases
//! back into rows and writes `study.csv`; [`reflection`] measures the reflection from the
//! damping layers at the gauge pairs; [`resolution`] keeps the same cases at other
//! spacings from other study directories; [`findings`] checks the paper's eleven
//! findings against the rows; [`report`] draws the figures and writes `report.md`.
//! The study file format is in `docs/study-format.md`.

pub mod findings;
pub mod progress;
pub mod reflection;
pub mod report;
pub mod resolution;
pub mod run;
pub mod spec;
pub mod table;

pub use report::{write_outputs, write_outputs_with, FigureOptions, Outputs};
pub use run::{plan, run_study, Event, Plan, StudyOptions};
pub use spec::{is_study_text, load, parse, Setting, Study, StudyCase, StudyError, StudyFlags};
