//! The cost of reliability on the paper's case (cases/paper-kc10-h0.5.toml, dx = 0.04,
//! about 179k particles): checkpoint size and write time, the copy of the state kept
//! before each step, and a step for comparison. Slow (a few steps of the full case), so
//! ignored by default; docs/reliability.md gives the numbers measured with
//!     cargo test --release -p dfibsph --test suite checkpoint_cost -- --ignored --nocapture

use dfibsph::case;
use dfibsph::checkpoint::{self, Checkpoint, RunnerState};
use dfibsph::solver::Solver;
use std::time::Instant;

#[test]
#[ignore]
fn paper_case_checkpoint_cost() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../cases/paper-kc10-h0.5.toml"
    );
    let c = case::load(std::path::Path::new(path)).unwrap();
    let mut s = Solver::new(&c);
    s.step().unwrap();
    let t = Instant::now();
    let steps = 3;
    for _ in 0..steps {
        s.step().unwrap();
    }
    let step = t.elapsed().as_secs_f64() / steps as f64;
    let t = Instant::now();
    let copies = 20;
    for _ in 0..copies {
        std::hint::black_box(s.state());
    }
    let copy = t.elapsed().as_secs_f64() / copies as f64;
    let ck = Checkpoint {
        program_version: env!("CARGO_PKG_VERSION").into(),
        case_fingerprint: checkpoint::fingerprint(&c),
        case_name: c.case.name.clone(),
        solver: s.state(),
        runner: RunnerState::default(),
    };
    let dir = std::env::temp_dir().join(format!("dfibsph-ckcost-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let t = Instant::now();
    let (_, bytes) = checkpoint::write(&dir, &ck).unwrap();
    let write = t.elapsed().as_secs_f64();
    let t = Instant::now();
    let back = checkpoint::read(&dir.join(checkpoint::FILE)).unwrap();
    let read = t.elapsed().as_secs_f64();
    assert_eq!(back.solver, ck.solver);
    let t = Instant::now();
    let mut again = Solver::new(&c);
    again.restore(back.solver).unwrap();
    let restore = t.elapsed().as_secs_f64();
    std::fs::remove_dir_all(&dir).unwrap();
    println!(
        "particles {}, threads {}: step {:.3} s; state copy {:.4} s ({:.2} % of a step); checkpoint {} bytes ({:.1} MB), write {:.3} s, read {:.3} s, restore (setup + evaluation) {:.3} s",
        s.len(),
        rayon::current_num_threads(),
        step,
        copy,
        100.0 * copy / step,
        bytes,
        bytes as f64 / 1e6,
        write,
        read,
        restore
    );
}
