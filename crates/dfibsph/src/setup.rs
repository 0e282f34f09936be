//! Case -> initial particles and bodies: a square lattice of fluid particles with
//! hydrostatic density, layers of dynamic wall particles, and body-fitted particles
//! filling each immersed body (docs/method-notes.md, "Particles").

use crate::body::shape::FillParticle;
use crate::body::{Body, BodyLayout, Circle, Motion, Oscillation, Stationary};
use crate::boundary::damping::{DampingLayer, Strength};
use crate::case::{BodyMotion, Case};
use crate::particles::{Kind, Particles};
use glam::DVec2;

/// Everything `setup` builds from a case.
#[derive(Debug)]
pub struct Initial {
    pub particles: Particles,
    pub bodies: Vec<Body>,
    pub damping: Vec<DampingLayer>,
    /// Rectangle particles may occupy (tank plus its walls); outside it they have left.
    /// Not checked along a periodic axis.
    pub domain: (DVec2, DVec2),
    /// Period along x and y (0 where the axis is not periodic).
    pub period: DVec2,
}

/// The lattice spacing count along a length, rounded to whole spacings.
fn cells_along(length: f64, dx: f64) -> usize {
    (length / dx).round().max(1.0) as usize
}

/// The bodies of a case with their motions.
pub fn bodies(case: &Case) -> Vec<Body> {
    case.bodies
        .iter()
        .map(|b| {
            let motion: Box<dyn Motion> = match b.motion {
                BodyMotion::Oscillate => Box::new(Oscillation {
                    direction: DVec2::from(b.direction),
                    amplitude_velocity: case.derived.velocity_amplitude,
                    omega: case.derived.omega,
                    ramp_time: b.ramp_periods * case.derived.period,
                }),
                BodyMotion::Fixed => Box::new(Stationary),
            };
            Body {
                name: b.name.clone(),
                shape: Box::new(Circle {
                    radius: 0.5 * b.diameter,
                }),
                motion,
                origin: DVec2::from(b.center),
            }
        })
        .collect()
}

/// The time the run starts from: -run.settle_time, so that the liquid settles before the
/// bodies start at t = 0 (`Solver`, docs/method-notes.md, "Settling before the start").
pub fn start_time(case: &Case) -> f64 {
    // 0.0 - 0.0 is +0.0, where -(0.0) would write "-0.0" into the records
    0.0 - case.run.settle_time
}

/// The depth of the liquid the lattice fills below `tank.water_depth` (no
/// `fluid_blocks`): the fluid particles sit at (j + 1/2) dx below it, so the liquid is a
/// whole number of layers deep, `tank.water_depth` itself only where dx divides it.
pub fn filled_water_depth(case: &Case) -> f64 {
    layers_below(case.tank.water_depth, case.numerics.dx)
}

/// The depth of whole layers of `dx` whose particles, at (j + 1/2) dx, lie below `depth`.
pub fn layers_below(depth: f64, dx: f64) -> f64 {
    (depth / dx - 0.5).ceil().max(0.0) * dx
}

/// The depth of the liquid the lattice fills, [`filled_water_depth`], for a case whose
/// liquid fills the tank to `tank.water_depth`; NaN for one with `fluid_blocks` or no
/// liquid, whose depth the blocks set.
pub fn liquid_depth(case: &Case) -> f64 {
    if case.fluid_blocks.is_empty() && case.tank.water_depth > 0.0 {
        filled_water_depth(case)
    } else {
        f64::NAN
    }
}

/// A note when the lattice fills the liquid to a depth other than `tank.water_depth` by
/// more than a millionth of dx (a case with `fluid_blocks` or no liquid has none).
pub fn water_depth_note(case: &Case) -> Option<String> {
    let (dx, depth) = (case.numerics.dx, case.tank.water_depth);
    let filled = liquid_depth(case);
    (filled.is_finite() && (filled - depth).abs() > 1e-6 * dx).then(|| {
        format!(
            "the liquid is {:.0} layers of dx = {dx}, {filled:.4} deep, not tank.water_depth = {depth}: the lattice fills whole layers, and a dx that divides the depth fills it exactly",
            filled / dx
        )
    })
}

/// Hydrostatic density at height y under a free surface at y_s (rho0 = 1):
/// rho = 1 + g (y_s - y) / c0^2, and 1 where there is no gravity or above y_s.
pub fn hydrostatic_density(y: f64, y_surface: f64, g: f64, c0: f64) -> f64 {
    1.0 + g * (y_surface - y).max(0.0) / (c0 * c0)
}

/// The particles that fill a body at t = 0, as offsets from its origin.
fn body_fill(body: &Body, case: &Case, nx: usize, ny: usize) -> Vec<FillParticle> {
    let dx = case.numerics.dx;
    match case.numerics.body_layout {
        BodyLayout::Fitted => body.shape.fill(dx, case.numerics.body_outline_offset),
        BodyLayout::Lattice => (0..ny)
            .flat_map(|j| (0..nx).map(move |i| (i, j)))
            .map(|(i, j)| DVec2::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx) - body.origin)
            .filter(|local| body.shape.volume_of_solid(*local) > 0.0)
            .map(|offset| FillParticle {
                offset,
                area: dx * dx,
            })
            .collect(),
    }
}

/// Build the initial particle set.
pub fn initial_state(case: &Case) -> Initial {
    let dx = case.numerics.dx;
    let (length, height) = (case.tank.length, case.tank.height);
    let (nx, ny) = (cells_along(length, dx), cells_along(height, dx));
    let g = -case.derived.gravity[1];
    let c0 = case.derived.c0;
    let mass = dx * dx;
    let bodies = bodies(case);
    let fills: Vec<Vec<FillParticle>> = bodies.iter().map(|b| body_fill(b, case, nx, ny)).collect();
    let mut p = Particles::default();

    // fluid: lattice points in the liquid, outside every body and clear of its particles
    let surface_at = |x: DVec2| -> Option<f64> {
        if case.fluid_blocks.is_empty() {
            (x.y < case.tank.water_depth).then_some(case.tank.water_depth)
        } else {
            case.fluid_blocks
                .iter()
                .find(|b| x.x >= b.min[0] && x.x < b.max[0] && x.y >= b.min[1] && x.y < b.max[1])
                .map(|b| b.max[1])
        }
    };
    let clear_of_bodies = |x: DVec2| -> bool {
        bodies.iter().zip(&fills).all(|(b, fill)| {
            let local = x - b.origin;
            let reach = b.shape.bounding_radius() + dx;
            if local.length_squared() > reach * reach {
                return true;
            }
            b.shape.volume_of_solid(local) == 0.0
                && fill
                    .iter()
                    .all(|f| (b.origin + f.offset - x).length() >= 0.75 * dx)
        })
    };
    for j in 0..ny {
        for i in 0..nx {
            let x = DVec2::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx);
            if let Some(ys) = surface_at(x) {
                if clear_of_bodies(x) {
                    let rho = hydrostatic_density(x.y, ys, g, c0);
                    p.push(Kind::Fluid, x, DVec2::ZERO, mass, rho);
                }
            }
        }
    }

    // body-fitted particles, moving with the body from t = 0
    let ys = case.tank.water_depth;
    for (body, fill) in bodies.iter().zip(&fills) {
        let u0 = body.velocity(start_time(case));
        for f in fill {
            let x = body.origin + f.offset;
            let rho = hydrostatic_density(x.y, ys, g, c0);
            p.push(Kind::Body, x, u0, f.area, rho);
        }
    }

    // dynamic wall particles: bottom (with corners), sides, optional lid
    let layers = case.numerics.wall_layers;
    let wall_rho = |y: f64| hydrostatic_density(y, ys, g, c0);
    let (px, py) = (case.tank.periodic_x, case.tank.periodic_y);
    // horizontal walls run under the side walls (corners) unless x is periodic
    let corner = if px { 0 } else { layers };
    for k in 0..layers {
        if py {
            break;
        }
        let y = -(k as f64 + 0.5) * dx;
        for i in 0..nx + 2 * corner {
            let x = (i as f64 + 0.5) * dx - corner as f64 * dx;
            p.push(Kind::Wall, DVec2::new(x, y), DVec2::ZERO, mass, wall_rho(y));
        }
    }
    for k in 0..layers {
        if px {
            break;
        }
        for j in 0..ny {
            let y = (j as f64 + 0.5) * dx;
            for x in [-(k as f64 + 0.5) * dx, length + (k as f64 + 0.5) * dx] {
                p.push(Kind::Wall, DVec2::new(x, y), DVec2::ZERO, mass, wall_rho(y));
            }
        }
    }
    if case.tank.lid {
        for k in 0..layers {
            let y = height + (k as f64 + 0.5) * dx;
            for i in 0..nx + 2 * corner {
                let x = (i as f64 + 0.5) * dx - corner as f64 * dx;
                p.push(Kind::Wall, DVec2::new(x, y), DVec2::ZERO, mass, wall_rho(y));
            }
        }
    }
    for i in 0..p.len() {
        p.p[i] = crate::equations::eos::pressure(c0, p.rho[i]) + case.numerics.background_pressure;
    }

    let lz = case.tank.damping_length;
    let mut damping = Vec::new();
    let strength = match case.tank.damping_rate {
        Some(r) => Strength::Rate(r),
        None => Strength::PerStep,
    };
    if lz > 0.0 {
        damping.extend(DampingLayer::pair(0, length, lz, strength));
        // a cell periodic in y as well gets the frame on all four sides (tank.damping_length)
        if case.tank.periodic_y {
            damping.extend(DampingLayer::pair(1, height, lz, strength));
        }
    }
    let band = (layers as f64 + 1.0) * dx;
    let top = if case.tank.lid {
        height + band
    } else {
        height + band.max(0.5 * height)
    };
    Initial {
        particles: p,
        bodies,
        damping,
        domain: (DVec2::new(-band, -band), DVec2::new(length + band, top)),
        period: DVec2::new(
            if px { nx as f64 * dx } else { 0.0 },
            if py { ny as f64 * dx } else { 0.0 },
        ),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A tank 7 deep at spacing `dx`.
    fn tank(dx: f64) -> Case {
        crate::case::parse(
            &format!(
                "[flow]\nreynolds = 100\nkeulegan_carpenter = 10\nfroude = 0.35\n\
                 [numerics]\ndx = {dx}\n[tank]\nlength = 12\nheight = 10\nwater_depth = 7\n\
                 [[bodies]]\nname = \"cyl\"\ndiameter = 1\ncenter_x = 6\nsubmergence = 0.5\n"
            ),
            "t",
        )
        .unwrap()
    }

    /// The liquid is as deep as its highest fluid particle plus half a layer: 7 where dx
    /// divides 7 (0.2, 0.14), 58 layers of 0.12 (6.96) and 42 of 0.167 (7.014) where not.
    #[test]
    fn the_lattice_fills_whole_layers_below_the_water_depth() {
        for (dx, want) in [(0.2, 7.0), (0.14, 7.0), (0.12, 6.96), (0.167, 7.014)] {
            let case = tank(dx);
            let filled = filled_water_depth(&case);
            assert!((filled - want).abs() < 1e-9, "dx {dx}: {filled}");
            let init = initial_state(&case);
            let fluid = init.particles.kind.iter().zip(&init.particles.x);
            let top = fluid
                .filter(|(k, _)| **k == Kind::Fluid)
                .map(|(_, x)| x.y)
                .fold(f64::MIN, f64::max);
            assert!((top + 0.5 * dx - filled).abs() < 1e-9, "dx {dx}: top {top}");
            assert_eq!(water_depth_note(&case).is_some(), want != 7.0, "dx {dx}");
        }
        assert_eq!(liquid_depth(&tank(0.12)), filled_water_depth(&tank(0.12)));
        let blocks = crate::case::parse(
            "[flow]\nreynolds = 100\nkeulegan_carpenter = 10\nfroude = 0.35\n\
             [numerics]\ndx = 0.2\n[tank]\nlength = 12\nheight = 10\n\
             [[fluid_blocks]]\nmin = [0, 0]\nmax = [12, 9.5]\n\
             [[bodies]]\nname = \"cyl\"\ndiameter = 1\ncenter = [6, 8]\n",
            "t",
        )
        .unwrap();
        assert!(!blocks.fluid_blocks.is_empty());
        assert!(liquid_depth(&blocks).is_nan());
        let note = water_depth_note(&tank(0.12)).unwrap();
        assert!(
            note.contains("58 layers") && note.contains("6.9600"),
            "{note}"
        );
    }
}
