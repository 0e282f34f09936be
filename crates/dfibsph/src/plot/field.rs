//! Scalar fields on a regular grid as colour maps (e.g. vorticity around a body), with a
//! diverging colour map (colorous RED_BLUE: positive red, negative blue, zero white),
//! symmetric limits, a labelled colour bar and overlaid black lines (outlines, surfaces).

use super::{check_size, linear_tick, render, sizes, PlotError, FONT_FAMILY};
use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;

/// One panel: a field of `nx` x `ny` cells covering `x` x `y` (row-major from the
/// lower-left, `values[j * nx + i]`), NaN cells left blank (white).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FieldPanel {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub x: (f64, f64),
    pub y: (f64, f64),
    pub nx: usize,
    pub ny: usize,
    pub values: Vec<f64>,
    /// Colour limits are [-limit, limit]; values beyond saturate.
    pub limit: f64,
    pub colorbar_label: String,
    /// Polylines drawn in black over the field, in data coordinates.
    pub lines: Vec<Vec<(f64, f64)>>,
}

/// The colour of `v` on [-limit, limit] (RED_BLUE, positive red).
pub fn diverging(v: f64, limit: f64) -> RGBColor {
    let t = (0.5 - 0.5 * v / limit).clamp(0.0, 1.0);
    let c = colorous::RED_BLUE.eval_continuous(t);
    RGBColor(c.r, c.g, c.b)
}

fn check(p: &FieldPanel, path: &Path) -> Result<(), PlotError> {
    let path = path.to_path_buf();
    if p.nx == 0 || p.ny == 0 || p.values.len() != p.nx * p.ny {
        return Err(PlotError::LengthMismatch {
            path,
            label: p.title.clone(),
        });
    }
    let range_ok = |r: (f64, f64)| r.0.is_finite() && r.1.is_finite() && r.0 < r.1;
    if !range_ok(p.x) {
        return Err(PlotError::InvalidRange { path, axis: "x" });
    }
    if !range_ok(p.y) {
        return Err(PlotError::InvalidRange { path, axis: "y" });
    }
    if !(p.limit.is_finite() && p.limit > 0.0) {
        return Err(PlotError::InvalidRange {
            path,
            axis: "colour",
        });
    }
    Ok(())
}

/// Draw `panels` in a grid of `cols` columns, each `panel_w` x `panel_h` pixels, as one
/// PNG at `path` (written atomically). Errors, never panics, on bad sizes or panels.
pub fn write_field_grid_png(
    panels: &[FieldPanel],
    cols: usize,
    path: &Path,
    panel_w: u32,
    panel_h: u32,
) -> Result<(), PlotError> {
    let bad_size = || PlotError::BadSize {
        path: path.to_path_buf(),
        width: panel_w,
        height: panel_h,
    };
    if panels.is_empty() {
        return Err(PlotError::NoSeries {
            path: path.to_path_buf(),
        });
    }
    if cols == 0 {
        return Err(bad_size());
    }
    let cols = cols.min(panels.len());
    let rows = panels.len().div_ceil(cols);
    let width = u32::try_from(cols)
        .ok()
        .and_then(|c| c.checked_mul(panel_w));
    let height = u32::try_from(rows)
        .ok()
        .and_then(|r| r.checked_mul(panel_h));
    let (Some(width), Some(height)) = (width, height) else {
        return Err(bad_size());
    };
    check_size(path, width, height, panel_w, panel_h)?;
    for p in panels {
        check(p, path)?;
    }
    render(path, width, height, |root| {
        let areas = root.split_evenly((rows, cols));
        for (p, area) in panels.iter().zip(&areas) {
            draw_panel(area, p)?;
        }
        Ok(())
    })
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &FieldPanel,
) -> Result<(), String> {
    let (w, h) = area.dim_in_pixel();
    let bar_w = (w / 7).max(40);
    let (main, bar) = area.split_horizontally(w - bar_w);
    draw_field(&main, p)?;
    draw_colorbar(&bar, p, w, h)
}

fn draw_field<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &FieldPanel,
) -> Result<(), String> {
    let (w, h) = area.dim_in_pixel();
    let sz = sizes(w, h);
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let mut chart = ChartBuilder::on(area)
        .margin((sz.label * 0.8) as u32)
        .caption(&p.title, (FONT_FAMILY, sz.title))
        .x_label_area_size((sz.label * 2.0 + sz.desc * 1.6) as u32)
        .y_label_area_size((sz.label * 3.0 + sz.desc * 1.6) as u32)
        .build_cartesian_2d(p.x.0..p.x.1, p.y.0..p.y.1)
        .map_err(|e| e.to_string())?;
    let x_tick = |v: &f64| linear_tick(*v, p.x.1 - p.x.0);
    let y_tick = |v: &f64| linear_tick(*v, p.y.1 - p.y.0);
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(p.x_label.as_str())
        .y_desc(p.y_label.as_str())
        .x_label_formatter(&x_tick)
        .y_label_formatter(&y_tick)
        .label_style((FONT_FAMILY, sz.label))
        .axis_desc_style((FONT_FAMILY, sz.desc))
        .draw()
        .map_err(err)?;
    let (cw, ch) = ((p.x.1 - p.x.0) / p.nx as f64, (p.y.1 - p.y.0) / p.ny as f64);
    let cells = (0..p.ny).flat_map(|j| (0..p.nx).map(move |i| (i, j)));
    let filled = cells.filter_map(|(i, j)| {
        let v = p.values[j * p.nx + i];
        v.is_finite().then(|| {
            let x0 = p.x.0 + i as f64 * cw;
            let y0 = p.y.0 + j as f64 * ch;
            Rectangle::new(
                [(x0, y0), (x0 + cw, y0 + ch)],
                diverging(v, p.limit).filled(),
            )
        })
    });
    chart.draw_series(filled).map_err(err)?;
    let line = BLACK.stroke_width(sz.line);
    for l in &p.lines {
        let inside: Vec<(f64, f64)> = l
            .iter()
            .map(|&(x, y)| (x.clamp(p.x.0, p.x.1), y.clamp(p.y.0, p.y.1)))
            .collect();
        chart
            .draw_series(std::iter::once(PathElement::new(inside, line)))
            .map_err(err)?;
    }
    Ok(())
}

fn draw_colorbar<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &FieldPanel,
    panel_w: u32,
    panel_h: u32,
) -> Result<(), String> {
    let sz = sizes(panel_w, panel_h);
    let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
    let lim = p.limit;
    let mut chart = ChartBuilder::on(area)
        .margin_top((sz.title * 2.0) as u32)
        .margin_bottom((sz.label * 3.0 + sz.desc * 1.6) as u32)
        .margin_right((sz.label * 0.5) as u32)
        .y_label_area_size((sz.label * 3.0 + sz.desc * 1.6) as u32)
        .build_cartesian_2d(0.0..1.0, -lim..lim)
        .map_err(|e| e.to_string())?;
    let tick = |v: &f64| linear_tick(*v, 2.0 * lim);
    chart
        .configure_mesh()
        .disable_mesh()
        .disable_x_axis()
        .y_labels(5)
        .y_label_formatter(&tick)
        .y_desc(p.colorbar_label.as_str())
        .label_style((FONT_FAMILY, sz.label))
        .axis_desc_style((FONT_FAMILY, sz.desc))
        .draw()
        .map_err(err)?;
    let n = 100;
    let step = 2.0 * lim / n as f64;
    let bands = (0..n).map(|k| {
        let y0 = -lim + k as f64 * step;
        Rectangle::new(
            [(0.0, y0), (1.0, y0 + step)],
            diverging(y0 + 0.5 * step, lim).filled(),
        )
    });
    chart.draw_series(bands).map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn field_grid_png_has_the_requested_size_and_colours() {
        let dir = std::env::temp_dir().join(format!("dfibsph-field-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (nx, ny) = (40, 20);
        let values: Vec<f64> = (0..nx * ny)
            .map(|k| {
                let (i, j) = (k % nx, k / nx);
                if j > 15 {
                    f64::NAN
                } else {
                    (i as f64 - 20.0) / 5.0
                }
            })
            .collect();
        let panel = FieldPanel {
            title: "phase 0".into(),
            x_label: "x/D".into(),
            y_label: "y/D".into(),
            x: (0.0, 4.0),
            y: (0.0, 2.0),
            nx,
            ny,
            values,
            limit: 2.0,
            colorbar_label: "vorticity".into(),
            lines: vec![vec![(0.0, 1.6), (4.0, 1.6)]],
        };
        let path = dir.join("f.png");
        let panels = vec![panel.clone(); 4];
        write_field_grid_png(&panels, 2, &path, 500, 320).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        let mut r = png::Decoder::new(std::io::Cursor::new(bytes))
            .read_info()
            .unwrap();
        let mut buf = vec![0; r.output_buffer_size().unwrap()];
        let info = r.next_frame(&mut buf).unwrap();
        assert_eq!((info.width, info.height), (1000, 640));
        let has = |c: RGBColor| {
            buf.chunks_exact(3)
                .any(|p| (p[0], p[1], p[2]) == (c.0, c.1, c.2))
        };
        assert!(has(diverging(2.0, 2.0)), "no saturated red");
        assert!(has(diverging(-2.0, 2.0)), "no saturated blue");

        let mut bad = panel.clone();
        bad.values.pop();
        assert!(write_field_grid_png(&[bad], 1, &path, 500, 320).is_err());
        let mut bad = panel;
        bad.limit = 0.0;
        assert!(write_field_grid_png(&[bad], 1, &path, 500, 320).is_err());
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn diverging_map_is_white_at_zero_and_symmetric() {
        let z = diverging(0.0, 1.0);
        assert!(z.0 > 230 && z.1 > 230 && z.2 > 230, "{z:?}");
        let (r, b) = (diverging(1.0, 1.0), diverging(-1.0, 1.0));
        assert!(r.0 > r.2 && b.2 > b.0);
    }
}
