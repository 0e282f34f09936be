//! The GPU backend against the CPU backend, on small cases: the validation case's
//! in-line force and Morison coefficients, a tank at rest, the same run twice on the
//! same adapter, and checkpoints carried between backends (and, with `--ignored`, the library's
//! tank at rest). They need a GPU adapter
//! with f64 shaders; Mesa's lavapipe (`mesa-vulkan-drivers`, installed by `.ci/run`)
//! is one, and runs these at about 3e4 particle-steps/s.

#[path = "../../dfibsph/tests/suite/tank_at_rest.rs"]
mod tank_at_rest;

use dfibsph::backend::BackendKind;
use dfibsph::case::{self, Case};
use dfibsph::runner::{run, RunOptions};
use dfibsph::solver::Solver;

fn quick_text() -> String {
    std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../cases/dutsch-kc5-quick.toml"
    ))
    .unwrap()
}

/// The validation case at spacing `dx` (D).
fn dutsch(dx: f64) -> Case {
    let text = dfibsph::bench::with_spacing(&quick_text(), dx).unwrap();
    let mut c = case::parse(&text, "dutsch-kc5-quick").unwrap();
    c.run.snapshot_every = 0.0;
    c
}

fn solver(c: &Case, kind: BackendKind) -> Solver {
    dfibsph_gpu::provide();
    Solver::with_backend(c, kind).unwrap_or_else(|e| {
        panic!("{e}: the GPU tests need an adapter (Mesa's lavapipe: mesa-vulkan-drivers)")
    })
}

/// Positions, velocities and densities in id order, as bits.
fn bits(s: &Solver) -> Vec<u64> {
    let mut p = s.state().particles;
    let order = p.id_order();
    p.permute(&order);
    (0..p.len())
        .flat_map(|i| [p.x[i].x, p.x[i].y, p.v[i].x, p.v[i].y, p.rho[i]].map(f64::to_bits))
        .collect()
}

fn steps(s: &mut Solver, n: usize) {
    for _ in 0..n {
        s.step().expect("a stable step");
    }
}

/// The same run twice on the same adapter gives the same bits; a run resumed from its
/// saved state on the same backend continues bit for bit.
#[test]
fn same_adapter_same_bits_and_resume() {
    let c = dutsch(0.25);
    let mut a = solver(&c, BackendKind::Gpu);
    let mut b = solver(&c, BackendKind::Gpu);
    steps(&mut a, 20);
    steps(&mut b, 10);
    let saved = b.state();
    let mut resumed = solver(&c, BackendKind::Gpu);
    resumed.restore(saved).unwrap();
    steps(&mut resumed, 10);
    steps(&mut b, 10);
    assert_eq!(bits(&a), bits(&b));
    assert_eq!(bits(&a), bits(&resumed));
    assert_eq!(a.progress.time.to_bits(), resumed.progress.time.to_bits());
}

/// Largest difference of positions between two states, in particle spacings.
fn drift(a: &Solver, b: &Solver, dx: f64) -> f64 {
    let (mut p, mut q) = (a.state().particles, b.state().particles);
    let (op, oq) = (p.id_order(), q.id_order());
    p.permute(&op);
    q.permute(&oq);
    assert_eq!(p.id, q.id);
    (0..p.len())
        .map(|i| (p.x[i] - q.x[i]).length() / dx)
        .fold(0.0, f64::max)
}

/// A state saved on the CPU continues on the GPU and the other way round, and the two
/// continuations agree with the CPU's own to rounding.
#[test]
fn checkpoints_move_between_backends() {
    let c = dutsch(0.25);
    let mut cpu = solver(&c, BackendKind::Fast);
    steps(&mut cpu, 10);
    let mut gpu = solver(&c, BackendKind::Gpu);
    gpu.restore(cpu.state()).unwrap();
    steps(&mut gpu, 10);
    let mut back = solver(&c, BackendKind::Fast);
    back.restore(gpu.state()).unwrap();
    steps(&mut back, 10);
    steps(&mut cpu, 20);
    assert_eq!(back.progress.step, cpu.progress.step);
    let d = drift(&cpu, &back, c.numerics.dx);
    assert!(d < 1e-6, "positions differ by {d:e} dx");
    assert_eq!(back.counts(), cpu.counts());
}

/// In-line force samples (t, F_x) of a run's forces.csv.
fn inline_force(dir: &std::path::Path) -> Vec<(f64, f64)> {
    let text = std::fs::read_to_string(dir.join("forces.csv")).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let (t, fx) = (col("t"), col("fx"));
    lines
        .map(|l| {
            let v: Vec<&str> = l.split(',').collect();
            (v[t].parse().unwrap(), v[fx].parse().unwrap())
        })
        .collect()
}

/// `f` linearly interpolated at time `t`.
fn at(f: &[(f64, f64)], t: f64) -> f64 {
    let k = f.partition_point(|s| s.0 < t).clamp(1, f.len() - 1);
    let ((t0, f0), (t1, f1)) = (f[k - 1], f[k]);
    f0 + (f1 - f0) * (t - t0) / (t1 - t0)
}

/// The validation case (cases/dutsch-kc5-quick.toml, here at dx = 0.2 D to fit the
/// suite on a software adapter): the GPU's in-line force within 1 % of its peak (rms
/// over the analysed period) of the CPU's, and c_d, c_i within 1 %. At this spacing the
/// flow stays symmetric (C_l = 0) and differences at rounding do not grow: measured,
/// the in-line force differs by 1.3e-8 of its peak (rms), so a bound of 1e-6 of the
/// peak also holds, and catches any term the two backends compute differently. (At
/// dx = 0.1 D the case turns rounding into per cents within two periods:
/// docs/backends.md.)
#[test]
fn validation_case_agrees_with_the_cpu() {
    let c = dutsch(0.2);
    let base = std::env::temp_dir().join(format!("dfibsph-gpu-{}", std::process::id()));
    let mut runs = Vec::new();
    for kind in [BackendKind::Fast, BackendKind::Gpu] {
        let out = base.join(kind.name());
        let mut o = RunOptions::new(&out);
        o.backend = kind;
        let s = run(&c, &o, |_| {}).unwrap_or_else(|e| panic!("{kind}: {e}"));
        runs.push((s.bodies[0].morison.clone(), inline_force(&out)));
    }
    let ((cpu, f_cpu), (gpu, f_gpu)) = (&runs[0], &runs[1]);
    let start = c.run.end_time - c.run.analysis_periods * c.derived.period;
    let window: Vec<(f64, f64)> = f_cpu.iter().copied().filter(|s| s.0 >= start).collect();
    let peak = window.iter().map(|s| s.1.abs()).fold(0.0, f64::max);
    let rms = (window
        .iter()
        .map(|s| (at(f_gpu, s.0) - s.1).powi(2))
        .sum::<f64>()
        / window.len() as f64)
        .sqrt();
    eprintln!(
        "CPU c_d {:.4} c_i {:.4}; GPU c_d {:.4} c_i {:.4}; rms difference {:.3} % of the peak",
        cpu.c_d,
        cpu.c_i,
        gpu.c_d,
        gpu.c_i,
        100.0 * rms / peak
    );
    assert!(rms < 0.01 * peak, "rms {rms}, peak {peak}");
    assert!(rms < 1e-6 * peak, "rms {rms}, peak {peak}");
    assert!((gpu.c_d / cpu.c_d - 1.0).abs() < 0.01);
    assert!((gpu.c_i / cpu.c_i - 1.0).abs() < 0.01);
    let _ = std::fs::remove_dir_all(&base);
}

/// The same tank on the GPU backend (what the tests here need is said at the top). On Mesa's
/// software adapter it ran for 2,257 s, past the suite's budget, so it runs with
/// `cargo test --release -p dfibsph-gpu --test gpu -- --ignored`; measured there: 0.066 %,
/// 0.009 %, 0.852 %, 0.009 %, 0.066 % of rho g L, as on the CPU.
#[test]
#[ignore]
fn tank_at_rest_keeps_hydrostatic_pressure_on_the_gpu() {
    dfibsph_gpu::provide();
    tank_at_rest::tank_at_rest_on(BackendKind::Gpu);
}
