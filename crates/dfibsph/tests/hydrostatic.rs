//! A tank at rest (free surface, gravity, no body) stays at rest: after settling, the
//! pressure near the bottom is within 1 % of rho g (L - y), and no particle crosses a wall.

use dfibsph::case;
use dfibsph::particles::Kind;
use dfibsph::probes::line;
use dfibsph::solver::Solver;
use glam::DVec2;

const TANK: &str = r#"
[case]
name = "hydrostatic"
[flow]
reynolds = 100
keulegan_carpenter = 5
froude = 0.35
[numerics]
dx = 0.05
[tank]
length = 2
height = 1.5
water_depth = 1
[run]
end_time = 4
"#;

#[test]
fn tank_at_rest_keeps_hydrostatic_pressure() {
    let c = case::parse(TANK, "hydrostatic").unwrap();
    let g = -c.derived.gravity[1];
    let depth = c.tank.water_depth;
    let mut s = Solver::new(&c);
    while s.time < c.run.end_time {
        s.step().expect("a tank at rest must stay stable");
    }
    // no particle through a wall, none lost
    assert_eq!(s.left_domain, 0);
    let dx = c.numerics.dx;
    for (i, x) in s.particles.x.iter().enumerate() {
        if s.particles.kind[i] == Kind::Fluid {
            assert!(x.x > 0.0 && x.x < c.tank.length && x.y > 0.0, "particle {i} at {x}");
        }
    }
    // pressure near the bottom, interpolated across the tank's middle
    let fields = s.fields();
    for xp in [0.6, 1.0, 1.4] {
        let y = 2.0 * dx;
        let (_, p) = line::interpolate(&fields, s.cells(), &s.scheme.kernel, DVec2::new(xp, y)).unwrap();
        let want = g * (depth - y);
        let err = (p - want).abs() / (g * depth);
        eprintln!("x = {xp}: p = {p:.4}, rho g (L - y) = {want:.4}, error {:.3} % of rho g L", 100.0 * err);
        assert!(err < 0.01, "bottom pressure off by {:.2} % of rho g L", 100.0 * err);
    }
    // and the liquid is (nearly) at rest
    let vmax = s
        .particles
        .v
        .iter()
        .zip(&s.particles.kind)
        .filter(|(_, k)| **k == Kind::Fluid)
        .map(|(v, _)| v.length())
        .fold(0.0, f64::max);
    let wave_speed = (g * depth).sqrt();
    assert!(vmax < 0.02 * wave_speed, "max speed {vmax}");
}
