//! A tank at rest stays at rest, on the default backend (`tank_at_rest.rs` says
//! what is checked and why).

use dfibsph::backend::BackendKind;

#[test]
fn tank_at_rest_keeps_hydrostatic_pressure() {
    crate::tank_at_rest::tank_at_rest_on(BackendKind::Fast);
}
