//! Each GPU kernel against its CPU function, on small particle sets: the corrected
//! gradient of a linear field, the Laplacian of a quadratic field, and the whole pair
//! loop of the rates against the reference backend for every scheme option.
//! They need a GPU adapter with f64 shaders; Mesa's lavapipe (`mesa-vulkan-drivers`)
//! is one, and `.ci/run` installs it.

use super::*;
use dfibsph::backend::host::HostBackend;
use dfibsph::backend::reference::ReferenceEvaluator;
use dfibsph::backend::testing::{body, particles, setting};
use dfibsph::equations::correction::CorrectionMode;
use dfibsph::equations::momentum::BodyNoSlip;

fn open(s: Setting) -> GpuBackend {
    GpuBackend::open(s).unwrap_or_else(|e| {
        panic!("{e}: the GPU tests need an adapter (Mesa's lavapipe: mesa-vulkan-drivers)")
    })
}

/// The state after an upload, whose level-n rates are the rates of the state.
fn rates_on(b: &mut dyn Backend, p: &Particles, bodies: &[BodyKinematics]) -> Particles {
    b.reserve(p.len(), bodies.len()).unwrap();
    b.upload(p.clone(), bodies, true);
    let mut out = b.download();
    let order = out.id_order();
    out.permute(&order);
    out
}

/// A regular lattice of fluid particles at rest density, velocity `v(x)`.
fn lattice(n: usize, dx: f64, v: impl Fn(DVec2) -> DVec2) -> Particles {
    let mut p = Particles::default();
    for iy in 0..n {
        for ix in 0..n {
            let x = DVec2::new(ix as f64, iy as f64) * dx;
            p.push(Kind::Fluid, x, v(x), dx * dx, 1.0);
        }
    }
    p
}

/// Slots at least a support (2.4 dx) from every edge of an n x n lattice.
fn interior(p: &Particles, n: usize, dx: f64) -> Vec<usize> {
    let (lo, hi) = (2.5 * dx, (n as f64 - 3.5) * dx);
    (0..p.len())
        .filter(|&i| p.x[i].min_element() > lo && p.x[i].max_element() < hi)
        .collect()
}

#[test]
fn corrected_gradient_of_a_linear_field_is_exact() {
    let (n, dx) = (24, 0.04);
    let mut p = particles(n, dx);
    let grad = DVec2::new(0.02, -0.03);
    for i in 0..p.len() {
        p.kind[i] = Kind::Fluid;
        p.rho[i] = 1.0 + grad.dot(p.x[i]);
    }
    let s = setting(dx, n, CorrectionMode::All, BodyNoSlip::Plain, DVec2::ZERO);
    let mut g = open(s);
    rates_on(&mut g, &p, &[]);
    let got = g.density_gradients();
    let inner = interior(&p, n, dx);
    assert!(inner.len() > 200);
    for i in inner {
        assert!(
            (got[i] - grad).length() < 1e-9 * grad.length(),
            "{i}: {}",
            got[i]
        );
    }
}

#[test]
fn laplacian_of_a_quadratic_field() {
    // u = (x^2 + y^2, x y - 3 y^2): nabla^2 u = (4, -6); with p = 0 and no gravity the
    // acceleration is the viscous term alone, nu nabla^2 u (Eq. 7)
    let (n, dx) = (30, 0.04);
    let p = lattice(n, dx, |x| {
        let c = x - DVec2::splat(0.6);
        DVec2::new(c.x * c.x + c.y * c.y, c.x * c.y - 3.0 * c.y * c.y)
    });
    let mut s = setting(dx, n, CorrectionMode::All, BodyNoSlip::Plain, DVec2::ZERO);
    s.scheme.gravity = DVec2::ZERO;
    let nu = s.scheme.nu;
    let want = nu * DVec2::new(4.0, -6.0);
    let got = rates_on(&mut open(s), &p, &[]);
    let cpu = rates_on(
        &mut HostBackend::new(s, ReferenceEvaluator::new(&s)),
        &p,
        &[],
    );
    for i in interior(&p, n, dx) {
        // the same tolerance as the CPU term's test (`momentum::tests`)
        assert!(
            (got.acc[i] - want).length() < 0.02 * want.length(),
            "{i}: {}",
            got.acc[i]
        );
        assert!((got.acc[i] - cpu.acc[i]).length() < 1e-12 * want.length());
    }
}

/// Largest difference of two sets of rates, relative to the largest rate.
fn worst(a: &Particles, b: &Particles) -> (f64, f64) {
    let scale_a = a.acc.iter().map(|v| v.length()).fold(0.0, f64::max);
    let scale_d = a.drho.iter().map(|v| v.abs()).fold(0.0, f64::max);
    let da = (0..a.len())
        .map(|i| (a.acc[i] - b.acc[i]).length())
        .fold(0.0, f64::max);
    let dd = (0..a.len())
        .map(|i| (a.drho[i] - b.drho[i]).abs())
        .fold(0.0, f64::max);
    (da / scale_a, dd / scale_d)
}

#[test]
fn rates_agree_with_the_reference_backend() {
    let (n, dx) = (30, 0.04);
    let p = particles(n, dx);
    let bodies = body(n, dx);
    for period in [DVec2::ZERO, DVec2::new(n as f64 * dx, 0.0)] {
        for mode in [
            CorrectionMode::None,
            CorrectionMode::OutsideBodies,
            CorrectionMode::AwayFromBodies,
            CorrectionMode::All,
        ] {
            for slip in [
                BodyNoSlip::Plain,
                BodyNoSlip::Extrapolated,
                BodyNoSlip::Quadratic,
            ] {
                let s = setting(dx, n, mode, slip, period);
                let got = rates_on(&mut open(s), &p, &bodies);
                let cpu = rates_on(
                    &mut HostBackend::new(s, ReferenceEvaluator::new(&s)),
                    &p,
                    &bodies,
                );
                let (da, dd) = worst(&cpu, &got);
                assert!(
                    da < 1e-11 && dd < 1e-11,
                    "{mode:?} {slip:?} period {period}: acc {da:e}, drho {dd:e}"
                );
            }
        }
    }
}

/// A state too large for the adapter is refused with one line that names the particle
/// count and the memory asked for, before anything is allocated.
#[test]
fn a_state_too_large_is_refused_with_its_size() {
    let s = setting(
        0.04,
        10,
        CorrectionMode::None,
        BodyNoSlip::Plain,
        DVec2::ZERO,
    );
    let mut g = open(s);
    // the correction matrices take 96 bytes a particle, the largest array
    let n = (g.gpu.max_binding() / 96 + 1) as usize;
    let e = g.reserve(n, 1).unwrap_err();
    assert!(
        e.starts_with(&format!("out of GPU memory: {n} particles ask for ")),
        "{e}"
    );
    assert!(e.contains("MiB") && !e.contains('\n'), "{e}");
    // and a state that fits is still taken afterwards
    g.reserve(1000, 1).unwrap();
    assert!(g
        .reserve(1000, 17)
        .unwrap_err()
        .contains("at most 16 bodies"));
}

/// The elementwise stages after a step (`after_step`): damping layers
/// (`boundary::damping`, per step and as a rate, through the series for exp), the removal of
/// particles that left the domain, the volume of solid and the capture of fluid inside a
/// body, against the host backend's.
#[test]
fn after_step_agrees_with_the_host_backend() {
    let (n, dx) = (30, 0.04);
    let mut p = particles(n, dx);
    // two particles out of the domain (removed), one inside the body's outline (captured)
    p.x[100] = DVec2::new(-0.5, 0.3);
    p.x[400] = DVec2::new(0.3, 5.0);
    let bodies = body(n, dx);
    let s = setting(dx, n, CorrectionMode::None, BodyNoSlip::Plain, DVec2::ZERO);
    let length = n as f64 * dx;
    use dfibsph::boundary::damping::{DampingLayer, Strength};
    // the paper's layer on x, a rate layer on y (steep: r dt up to 3, so exp_neg halves)
    let mut layers = DampingLayer::pair(0, length, 0.3 * length, Strength::PerStep).to_vec();
    layers.extend(DampingLayer::pair(
        1,
        length,
        0.3 * length,
        Strength::Rate(3e3),
    ));
    let dt = 1e-3;
    let mut cpu = HostBackend::new(s, ReferenceEvaluator::new(&s));
    let mut gpu = open(s);
    let after = |b: &mut dyn Backend| {
        b.reserve(p.len(), 1).unwrap();
        b.upload(p.clone(), &bodies, true);
        let counts = b.after_step(&layers, dt, &bodies, Forcing::Volume);
        let mut q = b.download();
        let mut order: Vec<u32> = (0..q.len() as u32).collect();
        order.sort_by_key(|&k| q.id[k as usize]);
        q.permute(&order);
        (counts, b.counts(), q)
    };
    let (c_cpu, k_cpu, q_cpu) = after(&mut cpu);
    let (c_gpu, k_gpu, q_gpu) = after(&mut gpu);
    assert_eq!(c_cpu, c_gpu);
    assert_eq!(c_cpu.0, 2);
    assert!(c_cpu.1 > 0, "no fluid captured");
    assert_eq!(k_cpu, k_gpu);
    assert_eq!(q_cpu.id, q_gpu.id);
    assert_eq!(q_cpu.kind, q_gpu.kind);
    assert_eq!(q_cpu.owner, q_gpu.owner);
    assert_eq!(q_cpu.eta, q_gpu.eta);
    let damped = (0..q_cpu.len())
        .filter(|&i| q_cpu.v[i] != p.v[q_cpu.id[i] as usize])
        .count();
    assert!(damped > 100, "{damped} damped");
    for i in 0..q_cpu.len() {
        assert!((q_cpu.v[i] - q_gpu.v[i]).length() < 1e-14, "{i}");
        assert_eq!(q_cpu.x[i], q_gpu.x[i]);
    }
}
