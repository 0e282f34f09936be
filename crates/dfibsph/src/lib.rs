//! dfibsph: DFIB-SPH (Moballa et al. 2019) — weakly compressible delta-SPH for a viscous
//! liquid with a free surface, and a direct-forcing immersed boundary for moving bodies.
//!
//! Modules follow the method, in the order data flows through a run:
//! `case` (TOML -> Case) -> `setup` (initial particles, bodies) -> `solver` (Beeman steps,
//! via `integrate`, `scheme` (the `equations`), `body`, `boundary`) -> `probes` and
//! `output` -> `analysis`.

pub mod analysis;
pub mod backend;
pub mod bench;
pub mod body;
pub mod boundary;
pub mod case;
pub mod checkpoint;
pub mod equations;
pub mod figures;
pub mod integrate;
pub mod kernel;
pub mod lanes;
pub mod neighbours;
pub mod output;
pub mod particles;
pub mod plot;
pub mod postprocess;
pub mod probes;
pub mod records;
pub mod runner;
pub mod scheme;
pub mod setup;
pub mod solver;
pub mod study;
pub mod summary;
