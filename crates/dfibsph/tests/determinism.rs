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
            let b = s.state.body_samples[0];
            forces.extend([
                s.state.time.to_bits(),
                b.f.x.to_bits(),
                b.f.y.to_bits(),
                b.force.f_ib.x.to_bits(),
            ]);
        }
        let order = s.state.particles.id_order();
        let state: Vec<u64> = order
            .iter()
            .flat_map(|&i| {
                let i = i as usize;
                let p = &s.state.particles;
                [p.x[i].x, p.x[i].y, p.v[i].x, p.v[i].y, p.rho[i]].map(f64::to_bits)
            })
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
