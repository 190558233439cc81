//! Figures of the droplet studies, drawn by `dgmn-plot` (the product's figure crate) and
//! written here: image panels with labels and scores (Figure 9) and convergence charts
//! (Figure 8).

use crate::{ExpError, Result};
pub use dgmn_plot::{ConvergencePanel, Curve, PALETTE, Rgb, Tile, ensure_font};
use std::path::Path;

fn plot_err(e: dgmn_plot::PlotError) -> ExpError {
    ExpError::Plot {
        path: "<figure>".into(),
        message: e.to_string(),
    }
}

/// Lay out `rows` of tiles (see [`dgmn_plot::tile_grid`]).
///
/// # Errors
/// No tiles, tiles of different sizes, or a drawing failure.
pub fn tile_grid(
    rows: &[Vec<Tile<'_>>],
    row_labels: &[String],
    caption: Option<&str>,
    scale: u32,
) -> Result<Rgb> {
    dgmn_plot::tile_grid(rows, row_labels, caption, scale).map_err(plot_err)
}

/// Write convergence panels (`cols` per row) as SVG (by extension `.svg`) or PNG (`.png`).
///
/// # Errors
/// No panels, an unknown extension, or a drawing/writing failure.
pub fn convergence_figure(
    path: &Path,
    panels: &[ConvergencePanel],
    cols: usize,
    panel_size: (u32, u32),
    x_label: &str,
    y_label: &str,
) -> Result<()> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    let io = |e: dgmn_io::IoError| ExpError::Plot {
        path: path.to_path_buf(),
        message: e.to_string(),
    };
    match ext.as_str() {
        "svg" => {
            let svg = dgmn_plot::convergence_svg(panels, cols, panel_size, x_label, y_label)
                .map_err(plot_err)?;
            dgmn_io::write_atomic(path, svg.as_bytes()).map_err(io)
        }
        "png" => {
            let rgb = dgmn_plot::convergence_rgb(panels, cols, panel_size, x_label, y_label)
                .map_err(plot_err)?;
            dgmn_io::write_rgb_png(path, rgb.width, rgb.height, &rgb.data).map_err(io)
        }
        other => Err(ExpError::Plot {
            path: path.to_path_buf(),
            message: format!("unsupported figure extension {other:?} (use .svg or .png)"),
        }),
    }
}
