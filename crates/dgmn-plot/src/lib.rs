//! # dgmn-plot
//!
//! The figures of the toolkit's products, drawn in memory (no file I/O): image panels with
//! titles and score badges ([`tile_grid`]: `dgmn fit`'s `panel.png`, Figure 9), convergence
//! charts ([`convergence_svg`], [`convergence_rgb`]: `convergence.svg/.png`, Figure 8) and
//! the realism panel of a fit ([`realism::realism_panel`]: `realism.png`). Text uses the
//! embedded DejaVu Sans, never a system font. Callers encode and write the results (`dgmn-io`).

pub mod realism;

use ndarray::Array2;
use plotters::prelude::*;
use plotters::style::FontStyle;
use std::sync::Once;

/// A drawing failure, in words.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("cannot draw the figure: {0}")]
pub struct PlotError(pub String);

/// Result alias of this crate.
pub type Result<T, E = PlotError> = std::result::Result<T, E>;

static FONT: Once = Once::new();
static FONT_BYTES: &[u8] = include_bytes!("../../../assets/fonts/DejaVuSans.ttf");

/// Register the embedded DejaVu Sans as plotters' `"sans-serif"` (once).
pub fn ensure_font() {
    FONT.call_once(|| {
        // The embedded file is a valid TrueType font; failure would only
        // mean text is not drawn, never a wrong number.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT_BYTES);
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, FONT_BYTES);
    });
}

pub(crate) fn plot_err(what: &str, e: impl std::fmt::Display) -> PlotError {
    PlotError(format!("{what}: {e}"))
}

/// One image tile of a panel.
#[derive(Debug, Clone)]
pub struct Tile<'a> {
    /// The image (`[0, 1]`, row-major `[y, x]`).
    pub image: &'a Array2<f32>,
    /// Title above the tile.
    pub title: String,
    /// Text printed in the tile's lower right corner (the score), if any.
    pub badge: Option<String>,
}

/// An RGB image: width, height, `3 · w · h` bytes row-major.
#[derive(Debug, Clone)]
pub struct Rgb {
    /// Width in pixels.
    pub width: u32,
    /// Height in pixels.
    pub height: u32,
    /// Pixels, `r g b` per pixel, row-major.
    pub data: Vec<u8>,
}

const TITLE_H: u32 = 34;
const PAD: u32 = 12;

/// Lay out `rows` of tiles (all images the same size) upscaled by `scale`
/// (nearest neighbour), with a title above every tile, a badge on it and
/// optional row labels at the left and a caption at the bottom.
///
/// # Errors
/// No tiles, tiles of different sizes, or a drawing failure.
pub fn tile_grid(
    rows: &[Vec<Tile<'_>>],
    row_labels: &[String],
    caption: Option<&str>,
    scale: u32,
) -> Result<Rgb> {
    ensure_font();
    let first = rows
        .iter()
        .flat_map(|r| r.iter())
        .next()
        .ok_or_else(|| plot_err("<panel>", "a panel needs at least one tile"))?;
    let (ih, iw) = first.image.dim();
    for t in rows.iter().flat_map(|r| r.iter()) {
        if t.image.dim() != (ih, iw) {
            return Err(plot_err(
                "<panel>",
                format!(
                    "tiles differ in size: {:?} and {:?}",
                    (ih, iw),
                    t.image.dim()
                ),
            ));
        }
    }
    let scale = scale.max(1);
    let (tw, th) = (iw as u32 * scale, ih as u32 * scale);
    let ncols = rows.iter().map(|r| r.len()).max().unwrap_or(1) as u32;
    let label_w = if row_labels.is_empty() { 0 } else { 70 };
    let caption_h = if caption.is_some() { 30 } else { 0 };
    let width = label_w + PAD + ncols * (tw + PAD);
    let height = rows.len() as u32 * (TITLE_H + th + PAD) + PAD + caption_h;
    let mut data = vec![255u8; (width * height * 3) as usize];
    // blit images
    for (r, row) in rows.iter().enumerate() {
        let y0 = PAD + r as u32 * (TITLE_H + th + PAD) + TITLE_H;
        for (c, tile) in row.iter().enumerate() {
            let x0 = label_w + PAD + c as u32 * (tw + PAD);
            for y in 0..th {
                for x in 0..tw {
                    let v = tile.image[[(y / scale) as usize, (x / scale) as usize]];
                    let g = (v.clamp(0.0, 1.0) * 255.0).round() as u8;
                    let i = (((y0 + y) * width + x0 + x) * 3) as usize;
                    data[i..i + 3].copy_from_slice(&[g, g, g]);
                }
            }
        }
    }
    {
        let root = BitMapBackend::with_buffer(&mut data, (width, height)).into_drawing_area();
        let title_font = ("sans-serif", 20).into_font().color(&BLACK);
        let badge_font = ("sans-serif", 18).into_font().color(&WHITE);
        for (r, row) in rows.iter().enumerate() {
            let y0 = (PAD + r as u32 * (TITLE_H + th + PAD)) as i32;
            if let Some(l) = row_labels.get(r) {
                root.draw(&Text::new(
                    l.clone(),
                    (6, y0 + TITLE_H as i32 + th as i32 / 2 - 10),
                    ("sans-serif", 22).into_font().color(&BLACK),
                ))
                .map_err(|e| plot_err("row label", e))?;
            }
            for (c, tile) in row.iter().enumerate() {
                let x0 = (label_w + PAD + c as u32 * (tw + PAD)) as i32;
                root.draw(&Text::new(
                    tile.title.clone(),
                    (x0 + 2, y0 + 6),
                    title_font.clone(),
                ))
                .map_err(|e| plot_err("title", e))?;
                root.draw(&Rectangle::new(
                    [
                        (x0 - 1, y0 + TITLE_H as i32 - 1),
                        (x0 + tw as i32, y0 + TITLE_H as i32 + th as i32),
                    ],
                    RGBColor(120, 120, 120).stroke_width(1),
                ))
                .map_err(|e| plot_err("frame", e))?;
                if let Some(b) = &tile.badge {
                    let (tw_px, _) = root
                        .estimate_text_size(b, &badge_font)
                        .unwrap_or((11 * b.chars().count() as u32, 18));
                    let bw = tw_px as i32 + 14;
                    let bx = x0 + tw as i32 - bw - 4;
                    let by = y0 + TITLE_H as i32 + th as i32 - 30;
                    root.draw(&Rectangle::new(
                        [(bx, by), (bx + bw, by + 26)],
                        RGBAColor(0, 0, 0, 0.65).filled(),
                    ))
                    .map_err(|e| plot_err("badge", e))?;
                    root.draw(&Text::new(b.clone(), (bx + 7, by + 3), badge_font.clone()))
                        .map_err(|e| plot_err("badge text", e))?;
                }
            }
        }
        if let Some(cap) = caption {
            root.draw(&Text::new(
                cap.to_string(),
                (
                    label_w as i32 + PAD as i32,
                    height as i32 - caption_h as i32 + 4,
                ),
                ("sans-serif", 16).into_font().color(&RGBColor(60, 60, 60)),
            ))
            .map_err(|e| plot_err("caption", e))?;
        }
        root.present().map_err(|e| plot_err("panel", e))?;
    }
    Ok(Rgb {
        width,
        height,
        data,
    })
}

/// One curve of a convergence chart.
#[derive(Debug, Clone)]
pub struct Curve {
    /// Legend label.
    pub label: String,
    /// `(iteration, value)` points.
    pub points: Vec<(f64, f64)>,
}

/// Colours of the curves, in order (colour-blind friendly, Okabe–Ito).
pub const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(240, 228, 66),
];

/// One panel of a convergence figure.
#[derive(Debug, Clone)]
pub struct ConvergencePanel {
    /// Panel title.
    pub title: String,
    /// The curves.
    pub curves: Vec<Curve>,
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, plotters::coord::Shift>,
    panel: &ConvergencePanel,
    x_label: &str,
    y_label: &str,
) -> Result<()> {
    let pts = panel.curves.iter().flat_map(|c| c.points.iter());
    let (mut x1, mut ylo, mut yhi) = (1.0f64, f64::INFINITY, f64::NEG_INFINITY);
    for &(x, y) in pts {
        if y.is_finite() {
            ylo = ylo.min(y);
            yhi = yhi.max(y);
        }
        x1 = x1.max(x);
    }
    if !ylo.is_finite() {
        ylo = 0.0;
        yhi = 1.0;
    }
    let span = (yhi - ylo).max(1e-6 * yhi.abs().max(1e-12));
    let (ylo, yhi) = (ylo - 0.05 * span, yhi + 0.05 * span);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 20))
        .margin(10)
        .x_label_area_size(40)
        .y_label_area_size(70)
        .build_cartesian_2d(0f64..x1, ylo..yhi)
        .map_err(|e| plot_err("chart", e))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .label_style(("sans-serif", 14))
        .axis_desc_style(("sans-serif", 15))
        .x_labels(8)
        .y_labels(6)
        .x_label_formatter(&|v| format!("{v:.0}"))
        .y_label_formatter(&|v| format!("{v:.4}"))
        .bold_line_style(RGBColor(225, 225, 225))
        .light_line_style(WHITE)
        .draw()
        .map_err(|e| plot_err("mesh", e))?;
    for (i, c) in panel.curves.iter().enumerate() {
        let col = PALETTE[i % PALETTE.len()];
        chart
            .draw_series(LineSeries::new(
                c.points.iter().copied().filter(|p| p.1.is_finite()),
                col.stroke_width(2),
            ))
            .map_err(|e| plot_err("series", e))?
            .label(c.label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], col.stroke_width(3)));
    }
    if panel.curves.len() > 1 || panel.curves.iter().any(|c| !c.label.is_empty()) {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(180, 180, 180))
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|e| plot_err("legend", e))?;
    }
    Ok(())
}

/// Draw convergence panels (`cols` per row) as an SVG document.
///
/// # Errors
/// No panels or a drawing failure.
pub fn convergence_svg(
    panels: &[ConvergencePanel],
    cols: usize,
    panel_size: (u32, u32),
    x_label: &str,
    y_label: &str,
) -> Result<String> {
    ensure_font();
    let (rows, cols, size) = grid(panels, cols, panel_size)?;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err("fill", e))?;
        for (area, p) in root.split_evenly((rows, cols)).iter().zip(panels) {
            draw_panel(area, p, x_label, y_label)?;
        }
        root.present().map_err(|e| plot_err("svg", e))?;
    }
    Ok(out)
}

/// Draw convergence panels (`cols` per row) as an RGB image.
///
/// # Errors
/// No panels or a drawing failure.
pub fn convergence_rgb(
    panels: &[ConvergencePanel],
    cols: usize,
    panel_size: (u32, u32),
    x_label: &str,
    y_label: &str,
) -> Result<Rgb> {
    ensure_font();
    let (rows, cols, (width, height)) = grid(panels, cols, panel_size)?;
    let mut data = vec![255u8; (width * height * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut data, (width, height)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err("fill", e))?;
        for (area, p) in root.split_evenly((rows, cols)).iter().zip(panels) {
            draw_panel(area, p, x_label, y_label)?;
        }
        root.present().map_err(|e| plot_err("png", e))?;
    }
    Ok(Rgb {
        width,
        height,
        data,
    })
}

fn grid(
    panels: &[ConvergencePanel],
    cols: usize,
    panel_size: (u32, u32),
) -> Result<(usize, usize, (u32, u32))> {
    if panels.is_empty() {
        return Err(plot_err("figure", "a figure needs at least one panel"));
    }
    let cols = cols.clamp(1, panels.len());
    let rows = panels.len().div_ceil(cols);
    Ok((
        rows,
        cols,
        (panel_size.0 * cols as u32, panel_size.1 * rows as u32),
    ))
}
