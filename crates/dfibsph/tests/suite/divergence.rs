//! The divergence guard at the library level: a particle that leaves the tank is removed
//! and counted, not an error; a non-finite position is an instability naming the
//! particle (not an escape); a time step below the floor stops before the step.

use dfibsph::case;
use dfibsph::particles::Particles;
use dfibsph::solver::Solver;
use glam::DVec2;

const CASE: &str = r#"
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
[[bodies]]
diameter = 1
center_x = 3
submergence = 0.5
[run]
end_time = 0.1
"#;

fn solver(extra: &str) -> Solver {
    let c = case::parse(
        &CASE.replace("dx = 0.1", &format!("dx = 0.1\n{extra}")),
        "t",
    )
    .unwrap();
    Solver::new(&c)
}

/// Change the particle with the given id in the solver's state.
fn edit_particle(s: &mut Solver, id: u32, edit: impl FnOnce(&mut Particles, usize)) {
    let mut st = s.state();
    let i = st.particles.id.iter().position(|&i| i == id).unwrap();
    edit(&mut st.particles, i);
    s.restore(st).unwrap();
}

#[test]
fn a_particle_leaving_the_tank_is_removed_and_counted() {
    let mut s = solver("");
    let n = s.len();
    edit_particle(&mut s, 10, |p, i| {
        p.x[i] = DVec2::new(-40.0, 80.0);
        p.v[i] = DVec2::new(-50.0, 50.0);
    });
    for _ in 0..3 {
        s.step().expect("an escaped particle is not an instability");
    }
    assert_eq!(s.progress.left_domain, 1);
    assert_eq!(s.len(), n - 1);
    assert!(!s.state().particles.id.contains(&10));
}

#[test]
fn a_non_finite_position_is_an_instability_naming_the_particle() {
    let mut s = solver("");
    edit_particle(&mut s, 10, |p, i| p.v[i] = DVec2::new(f64::NAN, 0.0));
    let e = s.step().unwrap_err();
    assert_eq!(e.id, 10, "{e}");
    assert!(e.quantity.contains("not finite"), "{e}");
    assert_eq!(s.progress.left_domain, 0, "counted as escaped: {e}");
}

#[test]
fn a_time_step_below_the_floor_stops_before_the_step() {
    let mut s = solver("min_time_step = 1.0");
    let before = s.state();
    let e = s.step().unwrap_err();
    assert!(e.quantity.contains("numerics.min_time_step"), "{e}");
    assert_eq!(e.step, 0);
    assert_eq!(s.state(), before, "the state changed");
}

#[test]
fn restore_of_a_saved_state_continues_bit_identically() {
    let mut a = solver("");
    for _ in 0..5 {
        a.step().unwrap();
    }
    let saved = a.state();
    let mut b = solver("");
    b.restore(saved).unwrap();
    for _ in 0..5 {
        a.step().unwrap();
        b.step().unwrap();
    }
    assert_eq!(a.state(), b.state());
    let mut bad = a.state();
    bad.particles.rho.pop();
    assert!(b.restore(bad).is_err());
}
