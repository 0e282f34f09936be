//! What the output files hold: the pressure in `probes.csv` and in the VTU snapshots is
//! relative to the ambient state (p - p_b), so a liquid at rest at rho0 reads zero even
//! where the equation of state carries a background pressure; and the series files read
//! back as the typed rows that wrote them.

use dfibsph::case;
use dfibsph::output::vtk::read_vtu;
use dfibsph::records::{read_rows, ProbeRow, PROBE_HEADER};
use dfibsph::runner::{run, RunOptions};

const CELL: &str = r#"
[case]
name = "cell-at-rest"
[flow]
reynolds = 100
keulegan_carpenter = 5
[numerics]
dx = 0.2
[tank]
length = 6
height = 6
periodic_x = true
periodic_y = true
[[bodies]]
diameter = 1
center = [3, 3]
[run]
end_time = 0.05
snapshot_every = 1
snapshot_start = 0
[[line_probes]]
x = 1
y = [0.5, 5.5]
points = 11
phases = [0]
"#;

#[test]
fn pressures_are_written_relative_to_the_background_pressure() {
    let c = case::parse(CELL, "cell").unwrap();
    let pb = c.numerics.background_pressure;
    assert!(
        pb > 1.0,
        "the cell's default background pressure is the suction: {pb}"
    );
    let dir = std::env::temp_dir().join(format!("dfibsph-outputs-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    run(&c, &RunOptions::new(&dir), |_| {}).unwrap();
    // at the first step the liquid is still at rest to within a small part of the
    // dynamic pressure rho U^2 = 1: p is about p_b, written as about 0
    let rows: Vec<ProbeRow> = read_rows(&dir.join("probes.csv"), PROBE_HEADER).unwrap();
    let first: Vec<&ProbeRow> = rows.iter().filter(|r| r.cycle == 0).collect();
    assert_eq!(first.len(), 11);
    for r in first {
        assert!(r.p.abs() < 0.05, "{r:?}");
    }
    // the snapshot at t = 0: p = p_b exactly, written as 0
    let vtu = read_vtu(&dir.join("vtk").join("snapshot_00000.vtu")).unwrap();
    let p = vtu.scalar("pressure").unwrap();
    assert!(!p.is_empty() && p.iter().all(|p| p.abs() < 1e-9 * pb));
    std::fs::remove_dir_all(&dir).unwrap();
}
