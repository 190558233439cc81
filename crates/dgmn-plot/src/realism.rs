//! The realism panel: real | synthetic | residual above the noise level functions and the edge
//! profiles of both images, with the report's numbers as a caption.

use crate::{PALETTE, Result, Rgb, Tile, ensure_font, plot_err, tile_grid};
use ndarray::Array2;
use plotters::prelude::*;

/// One series of a chart: points, drawn as a line or as markers.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// `(x, y)` points.
    pub points: Vec<(f64, f64)>,
    /// Line (true) or circle markers (false).
    pub line: bool,
    /// Index into [`PALETTE`].
    pub colour: usize,
}

/// What the realism panel shows.
#[derive(Debug, Clone)]
pub struct RealismPanel<'a> {
    /// The photograph.
    pub real: &'a Array2<f32>,
    /// The synthetic image.
    pub synthetic: &'a Array2<f32>,
    /// The droplet contrast: the residual tile maps `synthetic − real = ±contrast` to
    /// black/white.
    pub contrast: f32,
    /// Series of the noise-level chart (σ against intensity).
    pub nlf: Vec<Series>,
    /// Series of the edge-profile chart (normalised level against offset).
    pub edge: Vec<Series>,
    /// Caption lines.
    pub caption: Vec<String>,
}

fn chart<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<()> {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for &(x, y) in series.iter().flat_map(|s| s.points.iter()) {
        if x.is_finite() && y.is_finite() {
            x0 = x0.min(x);
            x1 = x1.max(x);
            y0 = y0.min(y);
            y1 = y1.max(y);
        }
    }
    if !x0.is_finite() {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    let (dx, dy) = ((x1 - x0).max(1e-9), (y1 - y0).max(1e-9));
    let (x0, x1) = (x0 - 0.03 * dx, x1 + 0.03 * dx);
    let (y0, y1) = (
        (y0 - 0.08 * dy).min(if y0 >= 0.0 { 0.0 } else { y0 }),
        y1 + 0.12 * dy,
    );
    let mut c = ChartBuilder::on(area)
        .caption(title, ("sans-serif", 18))
        .margin(10)
        .x_label_area_size(38)
        .y_label_area_size(62)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| plot_err("chart", e))?;
    c.configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 14))
        .x_labels(7)
        .y_labels(6)
        .y_label_formatter(&|v| {
            if dy < 0.1 {
                format!("{v:.3}")
            } else {
                format!("{v:.2}")
            }
        })
        .bold_line_style(RGBColor(225, 225, 225))
        .light_line_style(WHITE)
        .draw()
        .map_err(|e| plot_err("mesh", e))?;
    for s in series {
        let col = PALETTE[s.colour % PALETTE.len()];
        let pts = s
            .points
            .iter()
            .copied()
            .filter(|p| p.0.is_finite() && p.1.is_finite());
        if s.line {
            c.draw_series(LineSeries::new(pts, col.stroke_width(2)))
                .map_err(|e| plot_err("line", e))?
                .label(s.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(3))
                });
        } else {
            c.draw_series(pts.map(|p| Circle::new(p, 4, col.filled())))
                .map_err(|e| plot_err("markers", e))?
                .label(s.label.clone())
                .legend(move |(x, y)| Circle::new((x + 9, y), 4, col.filled()));
        }
    }
    c.configure_series_labels()
        .position(SeriesLabelPosition::LowerRight)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(180, 180, 180))
        .label_font(("sans-serif", 13))
        .draw()
        .map_err(|e| plot_err("legend", e))?;
    Ok(())
}

/// Draw the realism panel.
///
/// # Errors
/// Images of different sizes or a drawing failure.
pub fn realism_panel(p: &RealismPanel<'_>) -> Result<Rgb> {
    ensure_font();
    if p.real.dim() != p.synthetic.dim() {
        return Err(plot_err(
            "realism panel",
            format!(
                "images differ in size: {:?} and {:?}",
                p.real.dim(),
                p.synthetic.dim()
            ),
        ));
    }
    let k = if p.contrast > 0.0 {
        0.5 / p.contrast
    } else {
        0.5
    };
    let residual = ndarray::Zip::from(p.synthetic)
        .and(p.real)
        .map_collect(|&s, &r| (0.5 + k * (s - r)).clamp(0.0, 1.0));
    let scale = if p.real.ncols() <= 320 { 2 } else { 1 };
    let tiles = vec![vec![
        Tile {
            image: p.real,
            title: "real".into(),
            badge: None,
        },
        Tile {
            image: p.synthetic,
            title: "synthetic".into(),
            badge: None,
        },
        Tile {
            image: &residual,
            title: "synthetic − real (white = +contrast)".into(),
            badge: None,
        },
    ]];
    let top = tile_grid(&tiles, &[], None, scale)?;
    let chart_h = 360u32;
    let cap_h = 22 * p.caption.len() as u32 + 12;
    let (width, height) = (top.width, top.height + chart_h + cap_h);
    let mut data = vec![255u8; (width * height * 3) as usize];
    for y in 0..top.height {
        let src = (y * top.width * 3) as usize;
        let dst = (y * width * 3) as usize;
        data[dst..dst + (top.width * 3) as usize]
            .copy_from_slice(&top.data[src..src + (top.width * 3) as usize]);
    }
    {
        let root = BitMapBackend::with_buffer(&mut data, (width, height)).into_drawing_area();
        let (_, rest) = root.split_vertically(top.height);
        let (charts, cap) = rest.split_vertically(chart_h);
        let halves = charts.split_evenly((1, 2));
        chart(
            &halves[0],
            "noise level function",
            "local intensity",
            "noise σ",
            &p.nlf,
        )?;
        chart(
            &halves[1],
            "edge profile across the outline (median)",
            "offset from the outline, px (− inside)",
            "level (0 droplet, 1 backlight)",
            &p.edge,
        )?;
        for (i, line) in p.caption.iter().enumerate() {
            cap.draw(&Text::new(
                line.clone(),
                (14, 6 + 22 * i as i32),
                ("sans-serif", 16).into_font().color(&RGBColor(40, 40, 40)),
            ))
            .map_err(|e| plot_err("caption", e))?;
        }
        root.present().map_err(|e| plot_err("realism panel", e))?;
    }
    Ok(Rgb {
        width,
        height,
        data,
    })
}
