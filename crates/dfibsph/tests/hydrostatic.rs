//! A tank at rest stays at rest, on the default backend (`shared/tank_at_rest.rs` says
//! what is checked and why).

#[path = "shared/tank_at_rest.rs"]
mod tank_at_rest;

use dfibsph::backend::BackendKind;

#[test]
fn tank_at_rest_keeps_hydrostatic_pressure() {
    tank_at_rest::tank_at_rest_on(BackendKind::Fast);
}
