//! Settling before the bodies start (`run.settle_time`, `Solver`): the clock starts at
//! -settle_time, the body rests at its origin until t = 0 and moves as prescribed after,
//! and the relaxation at `run.settle_rate` takes the energy out of the liquid's initial
//! adjustment: at t = 0 the fluid's kinetic energy is a fraction of what the same steps
//! leave without it.

use dfibsph::case;
use dfibsph::particles::Kind;
use dfibsph::solver::Solver;

const CASE: &str = r#"
[case]
name = "settling"
[flow]
reynolds = 100
keulegan_carpenter = 2
froude = 0.5
[numerics]
dx = 0.1
[tank]
length = 6
height = 3
water_depth = 2.5
damping_length = 1
[[bodies]]
diameter = 1
center_x = 3
submergence = 0.5
[run]
end_time = 0.2
settle_time = 0.4
"#;

/// Step to t >= 0 (checking the body at every step before it) and return the solver
/// and the fluid's kinetic energy there.
fn settle(rate: f64) -> (Solver, f64) {
    let text = CASE.replace(
        "settle_time = 0.4",
        &format!("settle_time = 0.4\nsettle_rate = {rate}"),
    );
    let c = case::parse(&text, "settling").unwrap();
    let mut s = Solver::new(&c);
    assert_eq!(s.progress.time, -0.4);
    let origin = s.bodies[0].origin;
    while s.progress.time < 0.0 {
        let b = s.progress.body_samples[0];
        assert_eq!(
            (b.centre, b.velocity.length()),
            (origin, 0.0),
            "t = {}",
            s.progress.time
        );
        s.step().expect("a settling tank stays stable");
    }
    let st = s.state();
    let p = &st.particles;
    let energy = (0..p.len())
        .filter(|&i| p.kind[i] == Kind::Fluid)
        .map(|i| 0.5 * p.mass[i] * p.v[i].length_squared())
        .sum();
    (s, energy)
}

#[test]
fn settling_holds_the_body_until_t_zero_and_relaxes_the_liquid() {
    let (mut s, relaxed) = settle(10.0);
    let (_, free) = settle(1e-9);
    eprintln!("fluid kinetic energy at t = 0: {relaxed:.3e} relaxed at 10, {free:.3e} at 1e-9");
    assert!(
        free > 0.0 && relaxed < 0.3 * free,
        "{relaxed} against {free}"
    );
    // after t = 0 the body follows its prescribed motion
    let t = s.progress.time;
    let want = s.bodies[0].motion.velocity(t);
    assert!(t < 1e-3 && s.progress.body_samples[0].velocity == want);
    s.step().unwrap();
    let t = s.progress.time;
    assert_eq!(
        s.progress.body_samples[0].velocity,
        s.bodies[0].motion.velocity(t)
    );
    assert!(s.progress.body_samples[0].velocity.length() > 0.0);
}
