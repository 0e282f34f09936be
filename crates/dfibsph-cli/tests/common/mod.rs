//! What the command-line tests share.

use std::path::Path;

/// The outputs of a run compared byte for byte: the CSVs, the PVD, every snapshot and
/// summary.json without its two timing fields.
pub fn run_outputs(out: &Path) -> Vec<(String, Vec<u8>)> {
    let mut names: Vec<String> = [
        "forces.csv",
        "gauges.csv",
        "probes.csv",
        "vtk/particles.pvd",
    ]
    .map(String::from)
    .to_vec();
    let mut snaps: Vec<String> = std::fs::read_dir(out.join("vtk"))
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("snapshot_"))
        .map(|n| format!("vtk/{n}"))
        .collect();
    snaps.sort();
    assert!(!snaps.is_empty(), "{}: no snapshots", out.display());
    names.extend(snaps);
    let mut v: Vec<(String, Vec<u8>)> = names
        .into_iter()
        .map(|n| {
            let bytes = std::fs::read(out.join(&n)).unwrap_or_else(|e| panic!("{n}: {e}"));
            (n, bytes)
        })
        .collect();
    let summary = std::fs::read_to_string(out.join("summary.json")).unwrap();
    let kept: Vec<&str> = summary
        .lines()
        .filter(|l| !l.contains("\"wall_seconds\"") && !l.contains("\"particle_steps_per_second\""))
        .collect();
    v.push(("summary.json".into(), kept.join("\n").into_bytes()));
    v
}
