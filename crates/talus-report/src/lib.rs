//! talus-report: plots of tool outputs as SVG and PNG, with no system font dependency.
//!
//! What it does: grids of line charts (one panel per quantity, several series per panel, an
//! optional shaded band such as mean +- SD), written as SVG and PNG. Fonts come from the
//! embedded DejaVu Sans, registered once. What it does not do: compute anything it plots.

use std::path::Path;
use std::sync::Once;

use plotters::prelude::*;
use plotters::style::FontStyle;

/// One line (and optional band) of a panel.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// Abscissae.
    pub x: Vec<f64>,
    /// Ordinates.
    pub y: Vec<f64>,
    /// Optional band (lower, upper) around the line, same length as `x`.
    pub band: Option<(Vec<f64>, Vec<f64>)>,
}

/// One chart of a grid.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Title above the chart.
    pub title: String,
    /// X axis label.
    pub x_label: String,
    /// Y axis label.
    pub y_label: String,
    /// The lines.
    pub series: Vec<Series>,
}

/// Why a plot could not be written.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// Drawing or writing failed.
    #[error("{path}: cannot draw the plot: {message}")]
    Draw {
        /// Output file.
        path: String,
        /// What failed.
        message: String,
    },
}

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        // The embedded font is a valid TTF; registration only fails on malformed data.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
];

fn range(panel: &Panel) -> ((f64, f64), (f64, f64)) {
    let (mut x0, mut x1, mut y0, mut y1) = (
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    );
    for s in &panel.series {
        for (&x, &y) in s.x.iter().zip(&s.y) {
            if x.is_finite() && y.is_finite() {
                x0 = x0.min(x);
                x1 = x1.max(x);
                y0 = y0.min(y);
                y1 = y1.max(y);
            }
        }
        if let Some((lo, hi)) = &s.band {
            for v in lo.iter().chain(hi).filter(|v| v.is_finite()) {
                y0 = y0.min(*v);
                y1 = y1.max(*v);
            }
        }
    }
    if !x0.is_finite() {
        return ((0.0, 1.0), (-1.0, 1.0));
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    let pad = ((y1 - y0) * 0.08).max(1e-9);
    ((x0, x1), (y0 - pad, y1 + pad))
}

fn draw<DB: DrawingBackend>(
    root: DrawingArea<DB, plotters::coord::Shift>,
    panels: &[Panel],
    cols: usize,
) -> Result<(), String>
where
    DB::ErrorType: 'static,
{
    root.fill(&WHITE).map_err(|e| e.to_string())?;
    let rows = panels.len().div_ceil(cols.max(1));
    let areas = root.split_evenly((rows.max(1), cols.max(1)));
    for (panel, area) in panels.iter().zip(areas) {
        let ((x0, x1), (y0, y1)) = range(panel);
        let mut chart = ChartBuilder::on(&area)
            .caption(&panel.title, ("sans-serif", 16))
            .margin(8)
            .x_label_area_size(34)
            .y_label_area_size(52)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(&panel.x_label)
            .y_desc(&panel.y_label)
            .label_style(("sans-serif", 11))
            .draw()
            .map_err(|e| e.to_string())?;
        for (i, s) in panel.series.iter().enumerate() {
            let color = COLORS[i % COLORS.len()];
            if let Some((lo, hi)) = &s.band {
                let mut poly: Vec<(f64, f64)> = s.x.iter().zip(hi).map(|(x, y)| (*x, *y)).collect();
                poly.extend(s.x.iter().zip(lo).rev().map(|(x, y)| (*x, *y)));
                chart
                    .draw_series(std::iter::once(Polygon::new(poly, color.mix(0.2).filled())))
                    .map_err(|e| e.to_string())?;
            }
            chart
                .draw_series(LineSeries::new(
                    s.x.iter()
                        .zip(&s.y)
                        .filter(|(x, y)| x.is_finite() && y.is_finite())
                        .map(|(x, y)| (*x, *y)),
                    color.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?
                .label(s.label.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 16, y)], color.stroke_width(2))
                });
        }
        if panel.series.len() > 1 {
            chart
                .configure_series_labels()
                .background_style(WHITE.mix(0.85))
                .border_style(BLACK.mix(0.3))
                .label_font(("sans-serif", 11))
                .draw()
                .map_err(|e| e.to_string())?;
        }
    }
    root.present().map_err(|e| e.to_string())
}

/// The pixel size of a grid of `n` panels, `cols` per row (each about 420 x 300).
fn grid_size(n: usize, cols: usize) -> (u32, u32) {
    let rows = n.div_ceil(cols).max(1);
    ((420 * cols) as u32, (300 * rows) as u32)
}

/// Renders a grid of panels (`cols` per row) as SVG text and PNG bytes, both carrying talus'
/// signature ([`talus_text::signature`]: an XML comment before the `<svg>` element, a PNG
/// `tEXt` chunk `Software`), without writing anything. Each panel is about 420 x 300 pixels.
///
/// # Errors
/// [`ReportError::Draw`] (with `what` as the path) when drawing or encoding fails.
pub fn render_grid(
    panels: &[Panel],
    cols: usize,
    what: &str,
) -> Result<(String, Vec<u8>), ReportError> {
    register_font();
    let cols = cols.max(1);
    let size = grid_size(panels.len(), cols);
    let err = |message: String| ReportError::Draw {
        path: what.to_string(),
        message,
    };
    let mut svg = String::new();
    {
        let backend = SVGBackend::with_string(&mut svg, size);
        draw(backend.into_drawing_area(), panels, cols).map_err(err)?;
    }
    let mut rgb = vec![0u8; size.0 as usize * size.1 as usize * 3];
    {
        let backend = BitMapBackend::with_buffer(&mut rgb, size);
        draw(backend.into_drawing_area(), panels, cols).map_err(err)?;
    }
    let mut png = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut png, size.0, size.1);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        // Line plots on white compress well with adaptive filtering: about the size of the
        // files plotters' own encoder writes.
        enc.set_compression(png::Compression::Best);
        enc.set_adaptive_filter(png::AdaptiveFilterType::Adaptive);
        enc.add_text_chunk("Software".into(), talus_text::signature::signature())
            .map_err(|e| err(e.to_string()))?;
        let mut w = enc.write_header().map_err(|e| err(e.to_string()))?;
        w.write_image_data(&rgb).map_err(|e| err(e.to_string()))?;
        w.finish().map_err(|e| err(e.to_string()))?;
    }
    Ok((talus_text::signature::sign_xml(&svg), png))
}

/// Writes a grid of panels (`cols` per row) as SVG at `svg` and PNG at `png` (either may be
/// None), as [`render_grid`] renders them (each file written directly; the CLI stages outputs itself).
///
/// # Errors
/// [`ReportError::Draw`] naming the file when drawing or writing fails.
pub fn plot_grid(
    panels: &[Panel],
    cols: usize,
    svg: Option<&Path>,
    png: Option<&Path>,
) -> Result<(), ReportError> {
    let what = svg
        .or(png)
        .map(|p| p.display().to_string())
        .unwrap_or_default();
    let (svg_text, png_bytes) = render_grid(panels, cols, &what)?;
    let write = |p: &Path, bytes: &[u8]| {
        std::fs::write(p, bytes).map_err(|e| ReportError::Draw {
            path: p.display().to_string(),
            message: e.to_string(),
        })
    };
    if let Some(p) = svg {
        write(p, svg_text.as_bytes())?;
    }
    if let Some(p) = png {
        write(p, &png_bytes)?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_svg_and_png_with_text() {
        let dir = std::env::temp_dir().join(format!("talus_report_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let x: Vec<f64> = (0..50).map(|i| i as f64 * 2.0).collect();
        let y: Vec<f64> = x.iter().map(|v| (v / 15.0).sin()).collect();
        let band = (
            y.iter().map(|v| v - 0.2).collect(),
            y.iter().map(|v| v + 0.2).collect(),
        );
        let panels = vec![
            Panel {
                title: "ankle ± SD".into(),
                x_label: "% stance".into(),
                y_label: "deg".into(),
                series: vec![
                    Series {
                        label: "mean".into(),
                        x: x.clone(),
                        y: y.clone(),
                        band: Some(band),
                    },
                    Series {
                        label: "other".into(),
                        x: x.clone(),
                        y: y.iter().map(|v| v * 0.5).collect(),
                        band: None,
                    },
                ],
            },
            Panel {
                title: "empty".into(),
                x_label: "".into(),
                y_label: "".into(),
                series: vec![],
            },
        ];
        let svg = dir.join("p.svg");
        let png = dir.join("p.png");
        plot_grid(&panels, 2, Some(&svg), Some(&png)).unwrap();
        let s = std::fs::read_to_string(&svg).unwrap();
        assert!(
            s.contains("ankle ± SD") && s.contains("% stance"),
            "titles and labels are drawn"
        );
        let bytes = std::fs::read(&png).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        assert!(bytes.len() > 5000, "a real image, not an empty one");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
