//! Figures: training curves, the confusion matrix, and input/truth/prediction
//! triptychs.

use crate::PerceptionError;
use crate::eval::ConfusionMatrix;
use doorstep_core::{AerialClass, LabelMap, RgbImage};
use plotters::prelude::*;
use std::path::Path;

/// Size of a curve plot (pixels).
const CURVE_SIZE_PX: (u32, u32) = (900, 540);
/// Side of one confusion-matrix cell (pixels).
const CELL_PX: i32 = 72;
/// Room for the class names left of and above the matrix (pixels).
const MARGIN_PX: i32 = 120;
/// Opacity of the mask drawn over the image in overlays.
pub const OVERLAY_ALPHA: f32 = 0.5;

/// One named line of a curve plot: `(x, y)` points.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub name: String,
    /// Points, in x order.
    pub points: Vec<(f64, f64)>,
}

fn plot_err(path: &Path, e: impl std::fmt::Display) -> PerceptionError {
    PerceptionError::Plot {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Draws line series against a shared x axis into a PNG.
pub fn plot_curves(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<(), PerceptionError> {
    let pts = series.iter().flat_map(|s| s.points.iter());
    let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for &(x, y) in pts.filter(|(x, y)| x.is_finite() && y.is_finite()) {
        x0 = x0.min(x);
        x1 = x1.max(x);
        y0 = y0.min(y);
        y1 = y1.max(y);
    }
    if x0 > x1 {
        (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
    }
    if x1 - x0 < 1e-9 {
        x1 = x0 + 1.0;
    }
    let pad = ((y1 - y0) * 0.05).max(1e-3);
    let root = BitMapBackend::new(path, CURVE_SIZE_PX).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 24))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(60)
        .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
        .map_err(|e| plot_err(path, e))?;
    chart
        .configure_mesh()
        .x_desc(x_label)
        .y_desc(y_label)
        .draw()
        .map_err(|e| plot_err(path, e))?;
    for (i, s) in series.iter().enumerate() {
        let color = Palette99::pick(i).to_rgba();
        chart
            .draw_series(LineSeries::new(
                s.points.iter().copied(),
                color.stroke_width(2),
            ))
            .map_err(|e| plot_err(path, e))?
            .label(s.name.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], color));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .draw()
        .map_err(|e| plot_err(path, e))?;
    root.present().map_err(|e| plot_err(path, e))
}

/// Draws the row-normalised confusion matrix (rows: truth, columns: prediction).
pub fn plot_confusion(path: &Path, m: &ConfusionMatrix) -> Result<(), PerceptionError> {
    let n = AerialClass::COUNT as i32;
    let side = (MARGIN_PX + n * CELL_PX + 20) as u32;
    let root = BitMapBackend::new(path, (side, side + 30)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| plot_err(path, e))?;
    let rows = m.normalised_rows();
    let font = ("sans-serif", 15).into_font();
    root.draw(&Text::new(
        "confusion (row = truth, column = prediction)",
        (10, 8),
        ("sans-serif", 18).into_font(),
    ))
    .map_err(|e| plot_err(path, e))?;
    for (t, row) in rows.iter().enumerate() {
        let y = 30 + MARGIN_PX + t as i32 * CELL_PX;
        let name = AerialClass::ALL[t].name();
        root.draw(&Text::new(name, (8, y + CELL_PX / 2 - 8), font.clone()))
            .map_err(|e| plot_err(path, e))?;
        for (p, &v) in row.iter().enumerate() {
            let x = MARGIN_PX + p as i32 * CELL_PX;
            let shade = (255.0 * (1.0 - v)).round() as u8;
            let fill = RGBColor(shade, shade, 255);
            root.draw(&Rectangle::new(
                [(x, y), (x + CELL_PX - 2, y + CELL_PX - 2)],
                fill.filled(),
            ))
            .map_err(|e| plot_err(path, e))?;
            let ink = if v > 0.5 { WHITE } else { BLACK };
            root.draw(&Text::new(
                format!("{v:.2}"),
                (x + 16, y + CELL_PX / 2 - 8),
                font.clone().color(&ink),
            ))
            .map_err(|e| plot_err(path, e))?;
        }
    }
    for p in 0..AerialClass::COUNT {
        let x = MARGIN_PX + p as i32 * CELL_PX + 4;
        root.draw(&Text::new(
            AerialClass::ALL[p].name(),
            (x, 30 + MARGIN_PX - 24),
            ("sans-serif", 13).into_font(),
        ))
        .map_err(|e| plot_err(path, e))?;
    }
    root.present().map_err(|e| plot_err(path, e))
}

/// Input, ground truth and prediction side by side (masks as colours).
pub fn triptych(image: &RgbImage, truth: &LabelMap, prediction: &LabelMap) -> RgbImage {
    let (w, h) = (image.width(), image.height());
    let mut out = RgbImage::new(3 * w, h);
    let parts = [image.clone(), truth.to_rgb(), prediction.to_rgb()];
    for (i, part) in parts.iter().enumerate() {
        for (u, v, p) in part.enumerate_pixels() {
            if u < w && v < h {
                out.put_pixel(i as u32 * w + u, v, *p);
            }
        }
    }
    out
}

/// Saves an RGB image as PNG.
pub fn save_png(img: &RgbImage, path: &Path) -> Result<(), PerceptionError> {
    img.save(path).map_err(|e| PerceptionError::Image {
        path: path.to_path_buf(),
        message: e.to_string(),
    })
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;

    #[test]
    fn triptych_places_the_three_panels() {
        let img = RgbImage::from_pixel(4, 3, image::Rgb([1, 2, 3]));
        let t = LabelMap::filled(4, 3, AerialClass::Roof);
        let p = LabelMap::filled(4, 3, AerialClass::Grass);
        let out = triptych(&img, &t, &p);
        assert_eq!(out.dimensions(), (12, 3));
        assert_eq!(out.get_pixel(0, 0).0, [1, 2, 3]);
        assert_eq!(out.get_pixel(5, 1).0, AerialClass::Roof.color());
        assert_eq!(out.get_pixel(11, 2).0, AerialClass::Grass.color());
    }

    #[test]
    fn plots_are_written() {
        let dir = std::env::temp_dir().join(format!("doorstep-plots-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let s = Series {
            name: "loss".into(),
            points: (0..10)
                .map(|i| (i as f64, 1.0 / (1.0 + i as f64)))
                .collect(),
        };
        plot_curves(&dir.join("c.png"), "t", "step", "loss", &[s]).unwrap();
        let mut m = ConfusionMatrix::default();
        m.add(AerialClass::Roof, AerialClass::Paved);
        m.add(AerialClass::Roof, AerialClass::Roof);
        plot_confusion(&dir.join("m.png"), &m).unwrap();
        for f in ["c.png", "m.png"] {
            let img = image::open(dir.join(f)).unwrap();
            assert!(img.width() > 100);
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
