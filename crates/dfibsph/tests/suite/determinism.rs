//! The same case gives bit-identical results with 1 and 2 threads.

use dfibsph::case;
use dfibsph::solver::Solver;

fn run(threads: usize, steps: usize) -> (Vec<u64>, Vec<u64>) {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../cases/dutsch-kc5-quick.toml"
    ))
    .unwrap();
    let c = case::parse(&text, "quick").unwrap();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| {
        let mut s = Solver::new(&c);
        let mut forces = Vec::new();
        for _ in 0..steps {
            s.step().unwrap();
            let b = s.progress.body_samples[0];
            forces.extend([
                s.progress.time.to_bits(),
                b.f.x.to_bits(),
                b.f.y.to_bits(),
                b.force.f_ib.x.to_bits(),
            ]);
        }
        let p = s.state().particles;
        let mut order: Vec<usize> = (0..p.len()).collect();
        order.sort_by_key(|&i| p.id[i]);
        let state: Vec<u64> = order
            .iter()
            .flat_map(|&i| [p.x[i].x, p.x[i].y, p.v[i].x, p.v[i].y, p.rho[i]].map(f64::to_bits))
            .collect();
        (forces, state)
    })
}

#[test]
fn one_and_two_threads_give_identical_bits() {
    let a = run(1, 120);
    let b = run(2, 120);
    assert_eq!(a.0, b.0, "force series differ");
    assert_eq!(a.1, b.1, "particle states differ");
}
