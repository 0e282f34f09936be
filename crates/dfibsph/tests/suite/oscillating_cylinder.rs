//! A coarse run of the validation case (cases/dutsch-kc5-quick.toml: dx = 0.1 D, 2
//! periods, 6 D x 6 D periodic cell) checks the Morison coefficients of the in-line force
//! against Dütsch, Durst, Becker & Lienhart (1998), J. Fluid Mech. 360, 249-271:
//! c_d = 2.10, c_i = 1.45 (cases/validation/REFERENCES.md).
//!
//! At dx = 0.1 D the Stokes layer (thickness sqrt(2 nu / omega) = 0.13 D) spans about one
//! particle, so the coarse run is not expected to match: measured here, with the default
//! background pressure (the potential-flow suction, 2.13 rho U^2) and the default
//! quadratic no-slip continuation on the body, c_d = 2.222 and c_i = 1.348
//! (docs/validation.md gives the finer runs). The band below is what this resolution
//! supports: c_d within +-15 % and c_i within -12 % ... +10 % of the reference. It fails
//! if the force bookkeeping breaks (c_i moves by 1 without the inside fluid's inertia,
//! see `morison_ib`), if the flow is wrong, if the pressure behind the body goes negative
//! again (`background_pressure = 0` gave c_d = 2.776: +32 %), or if the body's no-slip
//! falls back to the linear continuation (`body_no_slip = "extrapolated"` gave
//! c_i = 1.201: -17 %) or to plain body velocities (`"plain"`: c_d = 1.627, c_i = 1.073).
use dfibsph::case;
use dfibsph::runner::{run, RunOptions};

/// The coarse variant of the validation case, `cases/dutsch-kc5-quick.toml`.
fn quick_case() -> case::Case {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../cases/dutsch-kc5-quick.toml"
    );
    case::load(std::path::Path::new(path)).unwrap()
}

#[test]
fn coarse_oscillating_cylinder_morison_coefficients() {
    let mut c = quick_case();
    c.run.snapshot_every = 0.0;
    let out = std::env::temp_dir().join(format!("dfibsph-cyl-{}", std::process::id()));
    let s = run(&c, &RunOptions::new(&out), |_| {}).unwrap();
    let b = &s.bodies[0];
    eprintln!(
        "c_d = {:.4}, c_i = {:.4}; from F_ib: c_i = {:.4}",
        b.morison.c_d, b.morison.c_i, b.morison_ib.c_i
    );
    let (cd_ref, ci_ref) = (2.10, 1.45);
    assert!(
        b.morison.c_d > 0.85 * cd_ref && b.morison.c_d < 1.15 * cd_ref,
        "c_d = {}",
        b.morison.c_d
    );
    assert!(
        b.morison.c_i > 0.88 * ci_ref && b.morison.c_i < 1.1 * ci_ref,
        "c_i = {}",
        b.morison.c_i
    );
    // F_ib carries the inertia of the fluid inside the body: M_in / (rho pi D^2/4) more,
    // which is 1 for the body's own particles and grows as fluid particles are captured
    let extra = b.morison_ib.c_i - b.morison.c_i;
    let m_in_end = b.inside_mass / (std::f64::consts::PI / 4.0);
    assert!(
        extra > 0.98 && extra < m_in_end + 0.02,
        "{extra} (M_in at the end {m_in_end})"
    );
    // symmetric attached vortices at KC = 5: no mean transverse force
    assert!(b.cl_mean.abs() < 0.05);
    // the run's sampling leaves the analysis window a sample short of whole periods;
    // the per-period fits still count each period, here the one analysed, whose fit
    // is the whole window's
    assert_eq!(b.morison_per_period.len() as f64, c.run.analysis_periods);
    let p = &b.morison_per_period[0];
    assert!(
        (p.fits.first_harmonics.c_d - b.morison.c_d).abs() < 1e-9,
        "{p:?}"
    );
    assert!((p.fits.at_instants.c_i - b.morison_at_instants.c_i).abs() < 1e-9);
    std::fs::remove_dir_all(&out).ok();
}

/// Every predictor treatment of the body particles (`numerics.predictor_body`) ends a
/// step with them moved rigidly with the body (Eq. 24) and at its velocity; the rigid
/// one changes only the predicted state, so the fluid's result differs, by little.
#[test]
fn predictor_body_treatments_end_the_step_on_the_body() {
    use dfibsph::body::forcing::PredictorBody;
    use dfibsph::particles::Kind;
    use dfibsph::solver::Solver;
    let base = quick_case();
    let after_steps = |pb: PredictorBody| {
        let mut c = base.clone();
        c.numerics.predictor_body = pb;
        let mut s = Solver::new(&c);
        let by_id = |p: &dfibsph::particles::Particles| {
            let mut x = vec![glam::DVec2::ZERO; p.len()];
            for i in 0..p.len() {
                x[p.id[i] as usize] = p.x[i];
            }
            x
        };
        let x0 = by_id(&s.state().particles);
        for _ in 0..20 {
            s.step().unwrap();
        }
        let b = &s.bodies[0];
        let (shift, u_s) = (
            b.centre(s.progress.time) - b.centre(0.0),
            b.motion.velocity(s.progress.time),
        );
        let p = &s.state().particles;
        for i in 0..p.len() {
            if p.kind[i] == Kind::Body {
                let want = x0[p.id[i] as usize] + shift;
                assert!(
                    (p.x[i] - want).length() < 1e-12,
                    "{pb:?}: body particle {i}"
                );
                assert!((p.v[i] - u_s).length() < 1e-12, "{pb:?}: body particle {i}");
            }
        }
        by_id(p)
    };
    let paper = after_steps(PredictorBody::Paper);
    let rigid = after_steps(PredictorBody::Rigid);
    let moved = paper
        .iter()
        .zip(&rigid)
        .map(|(a, b)| (*a - *b).length())
        .fold(0.0, f64::max);
    assert!(moved > 0.0 && moved < 1e-3, "largest difference {moved}");
}
