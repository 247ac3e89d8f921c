//! Scatter plots with labelled points: one point per setting of the trade-off study
//! (`sleepy-sph study`, speed-up against error).

use super::IoError;
use super::plot::{padded_range, register_font, tick};
use super::preview::{PreviewImage, write_png};
use plotters::prelude::*;
use std::path::Path;

/// One point of a [`plot_scatter`] chart.
#[derive(Debug, Clone, PartialEq)]
pub struct ScatterPoint {
    /// Text written beside the point.
    pub label: String,
    /// Position along x.
    pub x: f64,
    /// Position along y.
    pub y: f64,
    /// Drawn larger and in red (e.g. a preset), others in blue.
    pub highlight: bool,
}

/// Size of a scatter plot, pixels.
const SIZE: (u32, u32) = (900, 560);

/// Draws `points` (non-finite ones left out) with their labels into a PNG at `path`, written
/// atomically. Text is set in the bundled font, as in [`super::plot_statistics`].
pub fn plot_scatter(
    path: impl AsRef<Path>,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    points: &[ScatterPoint],
) -> Result<(), IoError> {
    let path = path.as_ref();
    let plot_err = |message: String| IoError::Plot {
        path: path.to_path_buf(),
        message,
    };
    register_font().map_err(plot_err)?;
    let img = draw(title, x_desc, y_desc, points).map_err(plot_err)?;
    write_png(path, &img)
}

fn draw(
    title: &str,
    x_desc: &str,
    y_desc: &str,
    points: &[ScatterPoint],
) -> Result<PreviewImage, String> {
    let (w, h) = SIZE;
    let mut buf = vec![0u8; 3 * w as usize * h as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let finite: Vec<&ScatterPoint> = points
            .iter()
            .filter(|p| p.x.is_finite() && p.y.is_finite())
            .collect();
        // room right of the rightmost point for its label
        let (x0, x1) = padded_range(finite.iter().map(|p| p.x));
        let x = (x0, x1 + 0.15 * (x1 - x0));
        // room above the highest point for its label
        let (y0, y1) = padded_range(finite.iter().map(|p| p.y).chain([0.0]));
        let y = (y0, y1 + 0.08 * (y1 - y0));
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 22))
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(80)
            .build_cartesian_2d(x.0..x.1, y.0..y.1)
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(x_desc)
            .y_desc(y_desc)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .bold_line_style(RGBColor(205, 205, 205))
            .light_line_style(RGBColor(238, 238, 238))
            .label_style(("sans-serif", 14))
            .axis_desc_style(("sans-serif", 16))
            .draw()
            .map_err(|e| e.to_string())?;
        let blue = RGBColor(20, 80, 230);
        let red = RGBColor(220, 30, 30);
        for p in &finite {
            let (color, size) = if p.highlight { (red, 7) } else { (blue, 5) };
            let font = ("sans-serif", 13).into_font().color(&color);
            let marker = EmptyElement::at((p.x, p.y))
                + Circle::new((0, 0), size, color.filled())
                + Text::new(p.label.clone(), (size + 3, -(size + 12)), font);
            chart
                .draw_series(std::iter::once(marker))
                .map_err(|e| e.to_string())?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(PreviewImage::from_raw(w, h, buf))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn writes_a_png_and_skips_non_finite_points() {
        let dir = std::env::temp_dir().join(format!("sleepy_scatter_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("s.png");
        let pts = [
            ("a", 1.0, 0.5, false),
            ("b", 2.0, 1.5, true),
            ("nan", f64::NAN, 1.0, false),
        ]
        .map(|(l, x, y, h)| ScatterPoint {
            label: l.to_string(),
            x,
            y,
            highlight: h,
        });
        plot_scatter(&path, "t", "x", "y", &pts).unwrap();
        let bytes = std::fs::read(&path).unwrap();
        assert_eq!(&bytes[1..4], b"PNG");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
