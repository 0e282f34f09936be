//! The tank at rest of the library's `tests/hydrostatic.rs`, on the GPU backend.

#[path = "../../dfibsph/tests/shared/tank_at_rest.rs"]
mod tank_at_rest;

use dfibsph::backend::BackendKind;

/// The same tank on the GPU backend (`tests/gpu.rs` says what it needs). On Mesa's
/// software adapter it ran for 2,257 s, past the suite's budget, so it runs with
/// `cargo test --release -p dfibsph-gpu --test hydrostatic -- --ignored`; measured there: 0.066 %,
/// 0.009 %, 0.852 %, 0.009 %, 0.066 % of rho g L, as on the CPU.
#[test]
#[ignore]
fn tank_at_rest_keeps_hydrostatic_pressure_on_the_gpu() {
    dfibsph_gpu::provide();
    tank_at_rest::tank_at_rest_on(BackendKind::Gpu);
}
