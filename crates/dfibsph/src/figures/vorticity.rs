//! Vorticity around the body with the free surface, at chosen phases of the last cycle
//! (the paper's Figs. 4-8), from a run's VTU snapshots.
//!
//! The particles' vorticity (fluid particles only) is interpolated to a regular grid by
//! the Shepard-normalised SPH interpolation  w(x) = sum_j w_j V_j W / sum_j V_j W,
//! V_j = m_j / rho_j = dx^2 / rho_j (`probes::interpolate`). Grid nodes where the kernel
//! sum phi = sum_j V_j W is below [`IN_LIQUID`] (outside the liquid, inside the body) are
//! left blank. In a case with a free surface, the surface is drawn at the top-most level
//! where phi crosses [`IN_LIQUID`] in each grid column; the body is drawn as a circle at the centroid of
//! its particles. Particles near a periodic side are repeated beyond it first.

use super::{read_geometry, RunGeometry};
use crate::kernel::Wendland;
use crate::neighbours::{CellGrid, CellList};
use crate::output::vtk::{read_vtu, PvdSeries};
use crate::plot::{write_field_grid_png, FieldPanel};
use crate::postprocess::{io_err, read_err, PostError};
use glam::DVec2;
use std::path::{Path, PathBuf};

use crate::probes::interpolate::{kernel_sums, IN_LIQUID};
/// Grid nodes per particle spacing.
const NODES_PER_DX: f64 = 2.0;
/// Width of a panel, and of its plotting area without labels and colour bar (pixels).
const PANEL_WIDTH_PX: u32 = 900;
const PLOT_WIDTH_PX: f64 = 640.0;
/// Height of a panel's title and x axis labels (pixels).
const PANEL_OVERHEAD_PX: f64 = 120.0;
/// Most grid nodes along one side.
const MAX_NODES: usize = 800;

/// The fluid particles of one snapshot and the body's centroid.
#[derive(Debug, Clone, Default)]
pub struct Snapshot {
    pub time: f64,
    pub x: Vec<DVec2>,
    pub vorticity: Vec<f64>,
    pub volume: Vec<f64>,
    pub body_centroid: Option<DVec2>,
}

/// Read the fluid particles of a VTU snapshot written by a run (particle spacing `dx`).
pub fn read_snapshot(path: &Path, time: f64, dx: f64) -> Result<Snapshot, PostError> {
    let vtu = read_vtu(path).map_err(|e| io_err(path, e))?;
    let kind = vtu.scalar("kind").map_err(|e| read_err(path, e))?;
    let w = vtu.scalar("vorticity").map_err(|e| read_err(path, e))?;
    let rho = vtu.scalar("density").map_err(|e| read_err(path, e))?;
    let mut s = Snapshot {
        time,
        ..Default::default()
    };
    let (mut body_sum, mut body_n) = (DVec2::ZERO, 0usize);
    for (i, &p) in vtu.points.iter().enumerate() {
        match kind[i] as i32 {
            0 => {
                s.x.push(p);
                s.vorticity.push(w[i]);
                s.volume.push(dx * dx / rho[i]);
            }
            2 => {
                body_sum += p;
                body_n += 1;
            }
            _ => {}
        }
    }
    s.body_centroid = (body_n > 0).then(|| body_sum / body_n as f64);
    Ok(s)
}

/// A field interpolated to the cell centres of a regular grid (row-major from the
/// lower-left), with the kernel sum at each node.
#[derive(Debug, Clone, PartialEq)]
pub struct GridField {
    pub x: (f64, f64),
    pub y: (f64, f64),
    pub nx: usize,
    pub ny: usize,
    /// Interpolated values; NaN where the kernel sum is below [`IN_LIQUID`].
    pub values: Vec<f64>,
    pub support: Vec<f64>,
}

impl GridField {
    /// Centre of cell (i, j).
    pub fn node(&self, i: usize, j: usize) -> DVec2 {
        DVec2::new(
            self.x.0 + (i as f64 + 0.5) * (self.x.1 - self.x.0) / self.nx as f64,
            self.y.0 + (j as f64 + 0.5) * (self.y.1 - self.y.0) / self.ny as f64,
        )
    }
}

/// Shepard-normalised SPH interpolation of `values` at the particles `x` (volumes
/// `volume`, kernel `kernel`) onto an `nx` x `ny` grid covering `window` = [x0, x1, y0, y1].
pub fn interpolate(
    x: &[DVec2],
    values: &[f64],
    volume: &[f64],
    kernel: &Wendland,
    window: [f64; 4],
    nx: usize,
    ny: usize,
) -> GridField {
    let r = kernel.support();
    let lo = DVec2::new(window[0] - r, window[2] - r);
    let hi = DVec2::new(window[1] + r, window[3] + r);
    // only the particles near the window go into the cell list
    let near: Vec<usize> = (0..x.len())
        .filter(|&i| x[i].cmpge(lo).all() && x[i].cmple(hi).all())
        .collect();
    let pts: Vec<DVec2> = near.iter().map(|&i| x[i]).collect();
    let cells = CellList::build(CellGrid::covering(lo, hi, r), &pts);
    let mut g = GridField {
        x: (window[0], window[1]),
        y: (window[2], window[3]),
        nx,
        ny,
        values: vec![f64::NAN; nx * ny],
        support: vec![0.0; nx * ny],
    };
    for j in 0..ny {
        for i in 0..nx {
            let at = g.node(i, j);
            let s = kernel_sums(&cells, &pts, kernel, at, |k| {
                Some((volume[near[k]], [values[near[k]]]))
            });
            g.support[j * nx + i] = s.phi;
            if let Some([v]) = s.values() {
                g.values[j * nx + i] = v;
            }
        }
    }
    g
}

/// The free surface: in each grid column, the top-most height where the kernel sum
/// crosses [`IN_LIQUID`] (linear between nodes); columns without liquid are skipped.
pub fn surface_line(g: &GridField) -> Vec<(f64, f64)> {
    let mut line = Vec::new();
    for i in 0..g.nx {
        let top = (0..g.ny)
            .rev()
            .find(|&j| g.support[j * g.nx + i] >= IN_LIQUID);
        let Some(j) = top else { continue };
        let p = g.node(i, j);
        let y = if j + 1 < g.ny {
            let (a, b) = (g.support[j * g.nx + i], g.support[(j + 1) * g.nx + i]);
            let dy = g.node(i, j + 1).y - p.y;
            p.y + dy * (a - IN_LIQUID) / (a - b).max(1e-12)
        } else {
            p.y
        };
        line.push((p.x, y));
    }
    line
}

/// A circle as a closed polyline.
pub fn circle(center: DVec2, radius: f64) -> Vec<(f64, f64)> {
    (0..=96)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / 96.0;
            (center.x + radius * a.cos(), center.y + radius * a.sin())
        })
        .collect()
}

/// The lines drawn over a panel: the free surface (only in a case that has one) and the
/// body's outline at `body` (its particles' centroid).
pub fn outlines(geo: &RunGeometry, g: &GridField, body: Option<DVec2>) -> Vec<Vec<(f64, f64)>> {
    let mut lines = Vec::new();
    if geo.free_surface {
        lines.push(surface_line(g));
    }
    if let Some(c) = body {
        lines.push(circle(c, 0.5 * geo.diameter));
    }
    lines
}

/// For each requested phase (degrees), the index of the snapshot of the last cycle
/// (times within one period of the last) whose phase (t mod T)/T is nearest.
pub fn pick_phases(times: &[f64], period: f64, phases_deg: &[f64]) -> Vec<Option<usize>> {
    let last = times.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let cycle: Vec<usize> = (0..times.len())
        .filter(|&k| times[k] > last - period + 1e-9 * period)
        .collect();
    let phase = |t: f64| 360.0 * (t / period).rem_euclid(1.0);
    let dist = |a: f64, b: f64| {
        let d = (a - b).rem_euclid(360.0);
        d.min(360.0 - d)
    };
    phases_deg
        .iter()
        .map(|&want| {
            cycle.iter().copied().min_by(|&a, &b| {
                dist(phase(times[a]), want).total_cmp(&dist(phase(times[b]), want))
            })
        })
        .collect()
}

/// The phase of time `t` in degrees, 360 (t mod T)/T.
pub fn phase_deg(t: f64, period: f64) -> f64 {
    360.0 * (t / period).rem_euclid(1.0)
}

/// The angle between two phases, in degrees (0 to 180).
fn phase_distance(a: f64, b: f64) -> f64 {
    let d = (a - b).rem_euclid(360.0);
    d.min(360.0 - d)
}

/// The snapshot drawn for a requested phase.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PhasePick {
    /// The phase asked for (degrees).
    pub want_deg: f64,
    /// Index of the snapshot in the series, its time and its phase (degrees).
    pub index: usize,
    pub time: f64,
    pub phase_deg: f64,
}

/// Relative slack on half the snapshot spacing: snapshots fall on the first step at or
/// after their nominal time, so their phases are late by up to one time step.
const SPACING_SLACK: f64 = 0.02;

/// For each requested phase (degrees), the snapshot of the last cycle nearest to it
/// ([`pick_phases`]). The snapshots are `spacing_deg` apart in phase (the run's
/// `snapshot_every` as a phase; NaN if unknown: the smallest gap between the last
/// cycle's snapshots is taken, as it is when that is larger). A phase whose nearest
/// snapshot is farther than half that spacing has no snapshot of its own in the last
/// cycle and is refused rather than drawn from another phase.
pub fn choose_snapshots(
    times: &[f64],
    period: f64,
    spacing_deg: f64,
    phases_deg: &[f64],
) -> Result<Vec<PhasePick>, PostError> {
    let picks = pick_phases(times, period, phases_deg);
    let last = times.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let mut cycle: Vec<f64> = times
        .iter()
        .filter(|&&t| t > last - period + 1e-9 * period)
        .map(|&t| phase_deg(t, period))
        .collect();
    cycle.sort_by(f64::total_cmp);
    cycle.dedup();
    let smallest_gap = match cycle.len() {
        0 | 1 => 360.0,
        n => (0..n)
            .map(|k| {
                let next = if k + 1 < n {
                    cycle[k + 1]
                } else {
                    cycle[0] + 360.0
                };
                next - cycle[k]
            })
            .fold(f64::INFINITY, f64::min),
    };
    let spacing = if spacing_deg.is_finite() && spacing_deg > 0.0 {
        spacing_deg.min(360.0).max(smallest_gap)
    } else {
        smallest_gap
    };
    let half = 0.5 * spacing;
    phases_deg
        .iter()
        .zip(picks)
        .map(|(&want, pick)| {
            let k = pick.ok_or(PostError::NoSnapshots)?;
            let phase = phase_deg(times[k], period);
            let off = phase_distance(phase, want);
            if off > half * (1.0 + SPACING_SLACK) {
                return Err(PostError::PhaseNotInLastCycle {
                    want,
                    nearest: phase,
                    half_spacing: half,
                });
            }
            Ok(PhasePick {
                want_deg: want,
                index: k,
                time: times[k],
                phase_deg: phase,
            })
        })
        .collect()
}

/// The default window: the body's path with 2.5 D around it (at least 4 D either side of
/// its mean position), from 2.5 D below the body up to 1 D above the still-water level
/// with a free surface, 2.5 D above the body without one; kept inside the tank, and a
/// tank side at most twice the window's is shown whole (a periodic cell: the whole cell).
pub fn default_window(g: &RunGeometry) -> [f64; 4] {
    let d = g.diameter;
    let c = g.body_center;
    let half = (4.0 * d).max(g.amplitude.abs() + 2.5 * d);
    let top = if g.free_surface {
        g.water_depth.max(c[1]) + d
    } else {
        c[1] + 2.5 * d
    };
    // the liquid's extent: [0, length] x [0, height] (no top without a free surface)
    let y_extent = if g.free_surface {
        f64::INFINITY
    } else {
        g.tank_height
    };
    let fit = |lo: f64, hi: f64, extent: f64| -> (f64, f64) {
        if !(extent.is_finite() && extent > 0.0) {
            return (lo.max(0.0), hi);
        }
        if extent <= 2.0 * (hi - lo) {
            (0.0, extent)
        } else {
            let (lo, hi) = (lo.max(0.0), hi.min(extent));
            (lo, hi)
        }
    };
    let (x0, x1) = fit(c[0] - half, c[0] + half, g.tank_length);
    let (y0, y1) = fit(c[1] - 2.5 * d, top, y_extent);
    [x0, x1, y0, y1]
}

/// The particles of `s` with their periodic images: copies shifted by the cell's length
/// (height) of those within `margin` of a periodic side, so that the interpolation near
/// that side sees the liquid beyond it, as the run did.
pub fn with_periodic_images(s: &Snapshot, g: &RunGeometry, margin: f64) -> Snapshot {
    let mut out = s.clone();
    for (axis, &periodic) in g.periodic.iter().enumerate() {
        let extent = if axis == 0 {
            g.tank_length
        } else {
            g.tank_height
        };
        if !(periodic && extent.is_finite() && extent > 0.0) {
            continue;
        }
        let n = out.x.len();
        for i in 0..n {
            let p = out.x[i];
            let c = if axis == 0 { p.x } else { p.y };
            let shift = if c < margin {
                extent
            } else if c > extent - margin {
                -extent
            } else {
                continue;
            };
            let mut q = p;
            if axis == 0 {
                q.x += shift;
            } else {
                q.y += shift;
            }
            out.x.push(q);
            out.vorticity.push(out.vorticity[i]);
            out.volume.push(out.volume[i]);
        }
    }
    out
}

/// Options of [`plot_vorticity`].
#[derive(Debug, Clone)]
pub struct VorticityOptions {
    pub phases_deg: Vec<f64>,
    pub window: Option<[f64; 4]>,
    pub out: PathBuf,
    /// Leave out the phases without a snapshot of their own in the last cycle (a run
    /// shorter than a period) instead of refusing; an error only if none is left.
    pub skip_missing_phases: bool,
}

/// Vorticity at the requested phases of the last cycle of the run in `run_dir`, as one
/// PNG (2 columns). Returns the snapshot drawn for each phase ([`choose_snapshots`]:
/// a phase without a snapshot of its own in the last cycle is refused).
pub fn plot_vorticity(
    run_dir: &Path,
    opts: &VorticityOptions,
) -> Result<Vec<PhasePick>, PostError> {
    let geo = read_geometry(run_dir)?;
    let pvd_path = run_dir.join("vtk").join("particles.pvd");
    let pvd = PvdSeries::load(&pvd_path).map_err(|e| io_err(&pvd_path, e))?;
    let times: Vec<f64> = pvd.entries().iter().map(|e| e.0).collect();
    if times.is_empty() || opts.phases_deg.is_empty() {
        return Err(read_err(&pvd_path, "no snapshots (or no phases) to plot"));
    }
    let window = opts.window.unwrap_or_else(|| default_window(&geo));
    if !(window[0] < window[1] && window[2] < window[3]) {
        return Err(read_err(&opts.out, format!("bad window {window:?}")));
    }
    let spacing = geo.dx / NODES_PER_DX;
    let nx = (((window[1] - window[0]) / spacing).ceil() as usize).clamp(8, MAX_NODES);
    let ny = (((window[3] - window[2]) / spacing).ceil() as usize).clamp(8, MAX_NODES);
    let kernel = Wendland::new(geo.h);
    let spacing = 360.0 * geo.snapshot_every / geo.period;
    let picks = if opts.skip_missing_phases {
        let each: Vec<_> = opts
            .phases_deg
            .iter()
            .map(|&p| choose_snapshots(&times, geo.period, spacing, &[p]))
            .collect();
        if each.iter().all(Result::is_err) {
            return each
                .into_iter()
                .next()
                .expect("phases are not empty")
                .map(|_| vec![]);
        }
        each.into_iter().filter_map(Result::ok).flatten().collect()
    } else {
        choose_snapshots(&times, geo.period, spacing, &opts.phases_deg)?
    };
    let mut fields = Vec::new();
    for pick in &picks {
        let path = run_dir.join("vtk").join(&pvd.entries()[pick.index].1);
        let s = read_snapshot(&path, pick.time, geo.dx)?;
        let all = with_periodic_images(&s, &geo, kernel.support());
        let g = interpolate(&all.x, &all.vorticity, &all.volume, &kernel, window, nx, ny);
        fields.push((pick.want_deg, s, g));
    }
    let limit = symmetric_limit(fields.iter().flat_map(|f| f.2.values.iter().copied()));
    let panels: Vec<FieldPanel> = fields
        .into_iter()
        .map(|(want, s, g)| {
            let phase = phase_deg(s.time, geo.period);
            let lines = outlines(&geo, &g, s.body_centroid);
            FieldPanel {
                title: format!(
                    "{}: phase {want:.0}° (t/T = {:.3}, at {phase:.0}°)",
                    geo.name,
                    s.time / geo.period
                ),
                x_label: "x/D".into(),
                y_label: "y/D".into(),
                x: g.x,
                y: g.y,
                nx: g.nx,
                ny: g.ny,
                values: g.values,
                limit,
                colorbar_label: "vorticity ωD/U".into(),
                lines,
            }
        })
        .collect();
    let cols = if panels.len() >= 2 { 2 } else { 1 };
    // panel height for about equal scales on x and y (a round body looks round)
    let aspect = (window[3] - window[2]) / (window[1] - window[0]);
    let ph = (PLOT_WIDTH_PX * aspect + PANEL_OVERHEAD_PX).clamp(300.0, 1400.0) as u32;
    write_field_grid_png(&panels, cols, &opts.out, PANEL_WIDTH_PX, ph)?;
    Ok(picks)
}

/// Colour limit: the 99th percentile of |value| over the finite values (so a few spikes
/// at the body edge do not wash the map out); 1 if there are none.
pub fn symmetric_limit(values: impl Iterator<Item = f64>) -> f64 {
    let mut a: Vec<f64> = values.filter(|v| v.is_finite()).map(f64::abs).collect();
    if a.is_empty() {
        return 1.0;
    }
    let k = ((a.len() - 1) as f64 * 0.99) as usize;
    let (_, v, _) = a.select_nth_unstable_by(k, f64::total_cmp);
    if *v > 0.0 {
        *v
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::equations::correction::{correction_pass, CorrectionMode};
    use crate::equations::testing::Lattice;

    #[test]
    fn solid_body_rotation_interpolates_to_two_omega_inside_and_blank_outside() {
        let omega = 1.5;
        let mut lat = Lattice::new(30, 0.05, 0.2);
        for i in 0..lat.x.len() {
            let p = lat.x[i];
            lat.v[i] = omega * DVec2::new(-p.y, p.x);
        }
        let mut corr = Vec::new();
        correction_pass(&lat.fields(), &lat.nl, 0.6, CorrectionMode::All, &mut corr);
        let w = crate::equations::vorticity::vorticity(&lat.fields(), &lat.nl, &corr);
        let vol: Vec<f64> = (0..lat.x.len()).map(|i| lat.mass[i] / lat.rho[i]).collect();
        let (lo, hi) = lat
            .x
            .iter()
            .fold((DVec2::INFINITY, DVec2::NEG_INFINITY), |(a, b), p| {
                (a.min(*p), b.max(*p))
            });
        // a window reaching a quarter of the block beyond its top
        let win = [lo.x, hi.x, lo.y, hi.y + 0.25 * (hi.y - lo.y)];
        let g = interpolate(&lat.x, &w, &vol, &lat.kernel, win, 30, 30);
        let inner = |p: DVec2| {
            let m = 3.0 * lat.kernel.support();
            p.x > lo.x + m && p.x < hi.x - m && p.y > lo.y + m && p.y < hi.y - m
        };
        let mut checked = 0;
        for j in 0..g.ny {
            for i in 0..g.nx {
                let p = g.node(i, j);
                let v = g.values[j * g.nx + i];
                if inner(p) {
                    assert!((v - 2.0 * omega).abs() < 1e-6, "{p}: {v}");
                    checked += 1;
                }
                if p.y > hi.y + lat.kernel.support() {
                    assert!(v.is_nan(), "{p}: {v} outside the liquid");
                }
            }
        }
        assert!(checked > 50, "{checked}");
        // the surface line lies at the top of the block, within one support
        let m = 3.0 * lat.kernel.support();
        let s: Vec<_> = surface_line(&g)
            .into_iter()
            .filter(|(x, _)| *x > lo.x + m && *x < hi.x - m)
            .collect();
        assert!(s.len() > 5, "{s:?}");
        for (x, y) in s {
            assert!(
                (y - hi.y).abs() < lat.kernel.support(),
                "{x}: {y} vs {}",
                hi.y
            );
        }
    }

    #[test]
    fn phases_pick_the_nearest_snapshot_of_the_last_cycle() {
        let period = 4.0;
        // snapshots every T/4 over two cycles, slightly late (first step after the time)
        let times: Vec<f64> = (0..=8).map(|k| k as f64 + 0.01).collect();
        let p = pick_phases(&times, period, &[0.0, 90.0, 180.0, 270.0, 350.0]);
        let t: Vec<f64> = p.iter().map(|k| times[k.unwrap()]).collect();
        assert_eq!(t, vec![8.01, 5.01, 6.01, 7.01, 8.01]);
        assert!(pick_phases(&[], period, &[0.0])[0].is_none());
    }

    #[test]
    fn a_phase_between_snapshots_takes_the_nearest_and_one_without_its_own_is_refused() {
        let period = 4.0;
        // snapshots every T/4 over the last cycle, a little late
        let times: Vec<f64> = (4..=8).map(|k| k as f64 + 0.01).collect();
        let p = choose_snapshots(&times, period, 90.0, &[45.0, 50.0, 330.0]).unwrap();
        let drawn: Vec<(f64, f64)> = p.iter().map(|p| (p.want_deg, p.time)).collect();
        // 45 degrees lies 44.1 from the snapshot at 0.9 degrees and 45.9 from 90.9
        assert_eq!(drawn, vec![(45.0, 8.01), (50.0, 5.01), (330.0, 8.01)]);
        assert!((p[0].phase_deg - 0.9).abs() < 1e-9, "{p:?}");
        // without the spacing from the case, the smallest gap between snapshots is used
        let q = choose_snapshots(&times, period, f64::NAN, &[45.0]).unwrap();
        assert_eq!(q[0].time, 8.01);
        // the last cycle has snapshots at 0 and 90 degrees only: 180 and 270 are refused
        let short = [8.0, 9.0];
        let e = choose_snapshots(&short, period, 90.0, &[90.0, 180.0]).unwrap_err();
        assert!(
            matches!(e, PostError::PhaseNotInLastCycle { want, .. } if want == 180.0),
            "{e}"
        );
        let msg = e.to_string();
        assert!(
            msg.starts_with("phase 180°:") && msg.contains("at 90.0°") && msg.contains("(45.0°)"),
            "{msg}"
        );
        assert!(choose_snapshots(&short, period, 90.0, &[0.0, 90.0, 130.0]).is_ok());
        assert!(matches!(
            choose_snapshots(&[], period, 90.0, &[0.0]),
            Err(PostError::NoSnapshots)
        ));
    }

    fn geometry(free_surface: bool) -> RunGeometry {
        RunGeometry {
            name: "g".into(),
            period: 5.0,
            dx: 0.1,
            h: 0.12,
            periods: 2.0,
            analysis_periods: 1.0,
            body_center: [3.0, 3.0],
            diameter: 1.0,
            water_depth: 6.0,
            liquid_depth: 6.0,
            gravity: 0.0,
            tank_length: 6.0,
            damping_length: 0.0,
            tank_height: 6.0,
            periodic: [true, true],
            free_surface,
            amplitude: 0.8,
            snapshot_every: 1.25,
            nu: 0.01,
        }
    }

    #[test]
    fn the_default_window_shows_a_periodic_cell_whole_and_a_tank_around_the_body() {
        // the 6 D periodic cell of the validation case: all of it, nothing beyond
        assert_eq!(default_window(&geometry(false)), [0.0, 6.0, 0.0, 6.0]);
        // a free-surface tank 40 D long, still water 7 D deep, KC = 10 (amplitude 1.59 D):
        // the body's path and 2.5 D around it, up to 1 D above the still water
        let mut g = geometry(true);
        g.periodic = [false, false];
        g.tank_length = 40.0;
        g.tank_height = 10.0;
        g.water_depth = 7.0;
        g.body_center = [20.0, 6.0];
        g.amplitude = 10.0 / std::f64::consts::TAU;
        let w = default_window(&g);
        let half = g.amplitude + 2.5;
        assert_eq!(w, [20.0 - half, 20.0 + half, 3.5, 8.0]);
        // a body near the bottom of a long closed tank without a free surface: the window
        // stops at the tank's bottom and its top is 2.5 D above the body
        let mut g = geometry(false);
        g.periodic = [false, false];
        g.tank_length = 30.0;
        g.tank_height = 20.0;
        g.body_center = [15.0, 1.5];
        assert_eq!(default_window(&g), [11.0, 19.0, 0.0, 4.0]);
    }

    #[test]
    fn periodic_images_fill_the_kernel_support_at_the_sides_of_a_cell() {
        // a 1 x 1 periodic cell of particles, spacing 0.05: without images the kernel sum
        // falls below IN_LIQUID at the sides; with them it is whole everywhere
        let dx = 0.05;
        let n = 20;
        let mut s = Snapshot::default();
        for j in 0..n {
            for i in 0..n {
                s.x.push(DVec2::new((i as f64 + 0.5) * dx, (j as f64 + 0.5) * dx));
                s.vorticity.push(1.0);
                s.volume.push(dx * dx);
            }
        }
        let mut g = geometry(false);
        g.tank_length = 1.0;
        g.tank_height = 1.0;
        let kernel = Wendland::new(1.2 * dx);
        let win = [0.0, 1.0, 0.0, 1.0];
        let bare = interpolate(&s.x, &s.vorticity, &s.volume, &kernel, win, 40, 40);
        assert!(bare.values.iter().any(|v| v.is_nan()));
        let all = with_periodic_images(&s, &g, kernel.support());
        assert!(all.x.len() > s.x.len());
        let full = interpolate(&all.x, &all.vorticity, &all.volume, &kernel, win, 40, 40);
        let off = full
            .values
            .iter()
            .filter(|v| v.is_nan() || (*v - 1.0).abs() >= 1e-9);
        assert_eq!(off.count(), 0, "nodes not at the field's value");
        // without a free surface only the body is outlined (no line along the cell's top)
        let centre = DVec2::new(0.5, 0.5);
        let body = Some(centre);
        assert_eq!(outlines(&g, &full, body), vec![circle(centre, 0.5)]);
        g.free_surface = true;
        let lines = outlines(&g, &full, body);
        assert_eq!(lines.len(), 2);
        assert_eq!(lines[0], surface_line(&full));
        g.free_surface = false;
        // not periodic: nothing added
        g.periodic = [false, false];
        assert_eq!(
            with_periodic_images(&s, &g, kernel.support()).x.len(),
            s.x.len()
        );
    }

    #[test]
    fn limit_ignores_the_top_percent() {
        let mut v: Vec<f64> = (0..1000).map(|k| (k % 10) as f64 - 5.0).collect();
        v.push(1e6);
        v.push(f64::NAN);
        let l = symmetric_limit(v.into_iter());
        assert!((4.0..=5.0).contains(&l), "{l}");
        assert_eq!(symmetric_limit(std::iter::empty()), 1.0);
    }
}
