//! A tank at rest (free surface, gravity, no body) stays at rest: after settling, the
//! pressure near the bottom is within 1 % of rho g L of rho g (L - y),
//! and no particle crosses a wall.
//! Re = 10 damps the sloshing that the initial adjustment of the wall layers starts, and
//! the pressure is averaged over the last time unit, so the test sees the settled state.
//! The tank runs with the paper's corrected kernel gradient (Eq. 8, `kernel_correction
//! = "all"`): with the default plain gradients the pressure near the bottom reads 5.6 %
//! of rho g L high, because the plain SPH gradient of a linear field on a lattice at
//! h = 1.2 dx is 0.964 of the exact one, so the pressure that holds the liquid up is
//! higher by about that factor (docs/method-notes.md, "Kernel gradient correction").
//! The depth is 40 particle spacings: the pressure's deficit is a resolution effect of
//! the free surface (at y = 0.2 L it was 1.9 % of rho g L with 20 spacings, 0.4-0.5 %
//! with 40), so at 20 spacings the bottom pressure missed the 1 % by up to 0.8 %.

use dfibsph::backend::BackendKind;
use dfibsph::case;
use dfibsph::particles::Kind;
use dfibsph::probes::line;
use dfibsph::solver::Solver;
use glam::DVec2;

const TANK: &str = r#"
[case]
name = "hydrostatic"
[flow]
reynolds = 10
keulegan_carpenter = 5
froude = 0.35
[numerics]
dx = 0.025
kernel_correction = "all"
[tank]
length = 2
height = 1.5
water_depth = 1
[run]
end_time = 4
"#;

pub fn tank_at_rest_on(backend: BackendKind) {
    let c = case::parse(TANK, "hydrostatic").unwrap();
    let g = -c.derived.gravity[1];
    let depth = c.tank.water_depth;
    let mut s = Solver::with_backend(&c, backend).unwrap();
    let dx = c.numerics.dx;
    let probes = [0.2, 0.6, 1.0, 1.4, 1.8].map(|xp| DVec2::new(xp, 2.0 * dx));
    let (mut sum, mut n) = ([0.0; 5], 0);
    while s.progress.time < c.run.end_time {
        s.step().expect("a tank at rest must stay stable");
        if s.progress.time > c.run.end_time - 1.0 && s.progress.step.is_multiple_of(10) {
            let seen = s.observe();
            let fields = seen.fields();
            for (k, at) in probes.iter().enumerate() {
                sum[k] += line::interpolate(&fields, &seen.cells, &seen.kernel, *at)
                    .unwrap()
                    .1;
            }
            n += 1;
        }
    }
    // no particle through a wall, none lost
    assert_eq!(s.progress.left_domain, 0);
    let end = s.state();
    for (i, x) in end.particles.x.iter().enumerate() {
        if end.particles.kind[i] == Kind::Fluid {
            assert!(
                x.x > 0.0 && x.x < c.tank.length && x.y > 0.0,
                "particle {i} at {x}"
            );
        }
    }
    // pressure near the bottom, interpolated across the tank's middle
    let mut worst: f64 = 0.0;
    for (k, at) in probes.iter().enumerate() {
        let p = sum[k] / n as f64;
        let want = g * (depth - at.y);
        let err = (p - want).abs() / (g * depth);
        eprintln!(
            "x = {}: p = {p:.4}, rho g (L - y) = {want:.4}, error {:.3} % of rho g L",
            at.x,
            100.0 * err
        );
        worst = worst.max(err);
    }
    // Measured at dx = 0.025 L, y = 2 dx: +0.85 % mid-tank, within 0.07 % at x = 0.2 ...
    // 0.8 and 1.2 ... 1.8 (docs/validation.md, "Hydrostatic tank").
    assert!(
        worst < 0.01,
        "bottom pressure off by {:.2} % of rho g L",
        100.0 * worst
    );
    // and the liquid is (nearly) at rest
    let vmax = end
        .particles
        .v
        .iter()
        .zip(&end.particles.kind)
        .filter(|(_, k)| **k == Kind::Fluid)
        .map(|(v, _)| v.length())
        .fold(0.0, f64::max);
    let wave_speed = (g * depth).sqrt();
    assert!(vmax < 0.02 * wave_speed, "max speed {vmax}");
}
