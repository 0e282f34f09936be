//! The dam break of `cases/dam-break.toml` (a water column a x 2a in a tank 4a long,
//! g = a = 1) with the default numerics: the default stability guard lets it run
//! through the impact on the far wall and the overturning wave to t sqrt(g/a) = 6, and
//! the surge front on the floor follows Martin & Moyce (1952, Fig. 3; both columns,
//! `cases/validation/martin_moyce_1952_surge_front.csv`), up to an offset of the time
//! origin, until it reaches the wall.
//!
//! The test runs at dx = a/25 (a/50 in the shipped case) to stay within the suite's time;
//! `cargo test --release -p dfibsph --test suite dam_break -- --ignored` runs the shipped resolution and
//! prints the comparison that docs/validation.md quotes.

use dfibsph::case;
use dfibsph::probes::front::leading_edge;
use dfibsph::solver::Solver;
use std::path::Path;

fn root() -> &'static Path {
    Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
}

/// Martin & Moyce's points (T = t sqrt(2g/a), Z = x/a) before the front meets the wall.
fn martin_moyce(wall: f64) -> Vec<(f64, f64)> {
    let text =
        std::fs::read_to_string(root().join("cases/validation/martin_moyce_1952_surge_front.csv"))
            .unwrap();
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with('T'))
        .map(|l| {
            let v: Vec<f64> = l.split(',').map(|x| x.trim().parse().unwrap()).collect();
            (v[0], v[1])
        })
        .filter(|&(_, z)| z < wall)
        .collect()
}

/// Run the shipped case at spacing `dx` to its end; the surge front at every step.
/// Prints the largest and smallest rho/rho0 of any particle over the run.
fn run(dx: f64) -> (case::Case, Vec<(f64, f64)>) {
    let text = std::fs::read_to_string(root().join("cases/dam-break.toml")).unwrap();
    let text = text.replace("dx = 0.02", &format!("dx = {dx}"));
    let c = case::parse(&text, "dam-break").unwrap();
    let mut s = Solver::new(&c);
    let mut front = Vec::new();
    let (mut high, mut low) = ((1.0f64, 0.0), (1.0f64, 0.0));
    while s.progress.time < c.run.end_time {
        if let Err(e) = s.step() {
            panic!("the dam break must run through the impact: {e}");
        }
        let t = s.progress.time;
        let p = &s.observe().particles;
        front.push((t, leading_edge(&p.x, &p.kind, dx).unwrap()));
        for &rho in &p.rho {
            if rho > high.0 {
                high = (rho, t);
            }
            if rho < low.0 {
                low = (rho, t);
            }
        }
    }
    println!(
        "rho/rho0 over the run: largest {:.4} at t = {:.3}, smallest {:.4} at t = {:.3}",
        high.0, high.1, low.0, low.1
    );
    (c, front)
}

/// The front at time t (linear between steps).
fn front_at(front: &[(f64, f64)], t: f64) -> f64 {
    let k = front
        .partition_point(|&(ti, _)| ti < t)
        .clamp(1, front.len() - 1);
    let ((t0, z0), (t1, z1)) = (front[k - 1], front[k]);
    z0 + (z1 - z0) * (t - t0) / (t1 - t0)
}

/// The comparison at Martin & Moyce's instants with their time origin moved by `shift`
/// (their T = ours + shift): (T, Z measured, Z computed), and the rms and largest
/// relative difference.
fn compare(front: &[(f64, f64)], wall: f64, shift: f64) -> (Vec<(f64, f64, f64)>, f64, f64) {
    let rows: Vec<(f64, f64, f64)> = martin_moyce(wall)
        .into_iter()
        .map(|(big_t, z)| (big_t, z, front_at(front, (big_t - shift) / 2f64.sqrt())))
        .collect();
    let rel: Vec<f64> = rows.iter().map(|(_, z, zc)| (zc - z) / z).collect();
    let rms = (rel.iter().map(|r| r * r).sum::<f64>() / rel.len() as f64).sqrt();
    let max = rel.iter().fold(0.0f64, |m, r| m.max(r.abs()));
    (rows, rms, max)
}

/// The shift of Martin & Moyce's time origin (in T, steps of 0.005 over [-0.5, 1]) that
/// brings their front nearest ours, by the rms relative difference.
fn best_shift(front: &[(f64, f64)], wall: f64) -> f64 {
    (-100..=200)
        .map(|k| k as f64 * 0.005)
        .min_by(|a, b| {
            compare(front, wall, *a)
                .1
                .total_cmp(&compare(front, wall, *b).1)
        })
        .unwrap()
}

fn table(rows: &[(f64, f64, f64)], rms: f64, max: f64) {
    for (big_t, z, zc) in rows {
        println!("{big_t:.3} {z:.3} {zc:.3} {:+.1} %", 100.0 * (zc - z) / z);
    }
    println!("rms {:.1} %, largest {:.1} %", 100.0 * rms, 100.0 * max);
}

/// Run at `dx` to the end and compare. At Martin & Moyce's instants the computed front
/// runs ahead of theirs by 12-20 % (a/25 and a/50 alike), and by nearly the same time
/// from the first point to the last: an offset of the time origin, which the simulation
/// sets at an instantaneous release of the column and the experiment at the start of a
/// release that took time. So the check is on the front's course with the experiment's
/// time origin fitted: the fitted shift must be a delay (0 < shift < MAX_SHIFT), and the
/// fronts must then agree within SHIFTED_TOLERANCE at every point.
fn report(dx: f64) {
    let (c, front) = run(dx);
    assert!(front.last().unwrap().0 >= c.run.end_time - 1e-9);
    let wall = c.tank.length;
    println!(
        "dx = a/{:.0}: T, Z (Martin & Moyce), Z (computed), difference",
        1.0 / dx
    );
    let (rows, rms, max) = compare(&front, wall, 0.0);
    table(&rows, rms, max);
    let shift = best_shift(&front, wall);
    let (rows, rms, max) = compare(&front, wall, shift);
    println!("with Martin & Moyce's time origin moved by T = {shift:.3}:");
    table(&rows, rms, max);
    assert!(rows.len() >= 8, "{rows:?}");
    assert!(shift > 0.0 && shift < MAX_SHIFT, "time shift {shift}");
    assert!(
        max < SHIFTED_TOLERANCE,
        "surge front off Martin & Moyce by {:.1} % with the time origin moved by {shift}",
        100.0 * max
    );
}

/// The largest delay of the experiment's release accepted, in T = t sqrt(2g/a).
const MAX_SHIFT: f64 = 0.5;
/// Largest relative difference of the front from Martin & Moyce's points, once their
/// time origin is fitted.
const SHIFTED_TOLERANCE: f64 = 0.05;

#[test]
fn dam_break_runs_through_the_impact_and_follows_martin_and_moyce() {
    report(0.04);
}

#[test]
#[ignore = "the shipped resolution, a/50: several minutes"]
fn dam_break_at_the_shipped_resolution() {
    report(0.02);
}
