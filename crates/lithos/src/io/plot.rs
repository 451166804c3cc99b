//! PNG line plots (plotters, with an embedded DejaVu Sans font: no system fonts needed).

use std::path::Path;
use std::sync::Once;

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        // DejaVu Sans, free licence (assets/DejaVuSans-LICENSE.txt)
        let bytes: &'static [u8] = include_bytes!("../../assets/DejaVuSans.ttf");
        let _ =
            plotters::style::register_font("sans-serif", plotters::style::FontStyle::Normal, bytes);
    });
}

/// One curve: label and points.
pub struct Curve<'a> {
    pub label: &'a str,
    pub points: Vec<(f64, f64)>,
}

/// The extent of finite points: `[x0, x1, y0, y1]` (infinite while empty).
fn bounds(points: impl Iterator<Item = (f64, f64)>) -> [f64; 4] {
    let mut b = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    for (x, y) in points.filter(|(x, y)| x.is_finite() && y.is_finite()) {
        b = [b[0].min(x), b[1].max(x), b[2].min(y), b[3].max(y)];
    }
    b
}

type Area<'a> =
    plotters::drawing::DrawingArea<plotters::prelude::BitMapBackend<'a>, plotters::coord::Shift>;

/// A white `size` PNG drawn by `draw`, written to a temporary name that keeps the .png
/// extension (the encoder goes by it), then renamed to `path`.
fn write_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&Area) -> Result<(), String>,
) -> Result<(), String> {
    use plotters::prelude::*;
    register_font();
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".tmp.{name}"));
    {
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        draw(&root)?;
        root.present().map_err(|e| e.to_string())?;
    }
    std::fs::rename(&tmp, path).map_err(|e| e.to_string())
}

/// Draws the curves into a PNG at `path` (written to a temporary name, then renamed).
pub fn line_plot(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    curves: &[Curve],
) -> Result<(), String> {
    use plotters::prelude::*;
    let [mut x0, mut x1, mut y0, mut y1] =
        bounds(curves.iter().flat_map(|c| c.points.iter().copied()));
    // no finite point, or a single value: give the axes some extent
    if !x0.is_finite() || !x1.is_finite() {
        (x0, x1) = (0.0, 1.0);
    }
    if !y0.is_finite() || !y1.is_finite() {
        (y0, y1) = (0.0, 1.0);
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    if y1 <= y0 {
        y0 -= 1.0;
        y1 += 1.0;
    }
    let pad = 0.05 * (y1 - y0);
    write_png(path, (900, 560), |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 22))
            .margin(12)
            .x_label_area_size(45)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
            .map_err(|e| e.to_string())?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .x_label_formatter(&|v| format!("{v:.2e}"))
            .y_label_formatter(&|v| format!("{v:.2e}"))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(|e| e.to_string())?;
        for (k, c) in curves.iter().enumerate() {
            let color = Palette99::pick(k).to_rgba();
            chart
                .draw_series(LineSeries::new(
                    c.points.iter().cloned(),
                    color.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?
                .label(c.label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(|e| e.to_string())?;
        Ok(())
    })
}

/// A picture of a specimen: discs (or sphere sections) filled by `values` on a linear scale
/// from blue (smallest) through white to red (largest), and black crosses at `marks` (broken
/// bonds).
/// Coordinates in metres; the picture keeps the aspect ratio.
pub fn specimen_image(
    path: &Path,
    title: &str,
    centres: &[[f64; 2]],
    radii: &[f64],
    values: &[f64],
    marks: &[[f64; 2]],
) -> Result<(), String> {
    use plotters::prelude::*;
    let corners = centres
        .iter()
        .zip(radii)
        .flat_map(|(c, r)| [(c[0] - r, c[1] - r), (c[0] + r, c[1] + r)]);
    let [x0, x1, y0, y1] = bounds(corners);
    if !(x1 > x0 && y1 > y0) {
        return Err("nothing to draw".into());
    }
    let (vmin, vmax) = values
        .iter()
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let span = (vmax - vmin).max(f64::MIN_POSITIVE);
    let colour = |v: f64| {
        // blue (low) - white - red (high)
        let t = ((v - vmin) / span).clamp(0.0, 1.0);
        let (r, g, b) = if t < 0.5 {
            let s = 2.0 * t;
            (s, s, 1.0)
        } else {
            let s = 2.0 * (1.0 - t);
            (1.0, s, s)
        };
        RGBColor((255.0 * r) as u8, (255.0 * g) as u8, (255.0 * b) as u8)
    };
    let px_w = 800u32;
    let px_h = ((px_w as f64) * (y1 - y0) / (x1 - x0)).clamp(200.0, 1600.0) as u32 + 60;
    write_png(path, (px_w, px_h), |root| {
        let caption = format!("{title}; range {vmin:.3e} .. {vmax:.3e}");
        let mut chart = ChartBuilder::on(root)
            .caption(caption, ("sans-serif", 16))
            .margin(10)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| e.to_string())?;
        let scale = (px_w as f64 - 20.0) / (x1 - x0);
        chart
            .draw_series(centres.iter().zip(radii).zip(values).map(|((c, r), v)| {
                let px = ((r * scale) as i32).max(1);
                Circle::new((c[0], c[1]), px, colour(*v).filled())
            }))
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(
                marks
                    .iter()
                    .map(|m| Cross::new((m[0], m[1]), 3, BLACK.stroke_width(1))),
            )
            .map_err(|e| e.to_string())?;
        Ok(())
    })
}
