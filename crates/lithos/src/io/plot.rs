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

/// An axis label: plain decimals between 1e-3 and 1e5 (callers scale to MPa, mm, kN), a
/// mantissa and exponent beyond.
fn tick(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if (1e-3..1e5).contains(&a) {
        let digits = (3 - a.log10().floor() as i32).clamp(0, 6) as usize;
        let s = format!("{v:.digits$}");
        if s.contains('.') {
            s.trim_end_matches('0').trim_end_matches('.').to_string()
        } else {
            s
        }
    } else {
        format!("{v:.2e}")
    }
}

/// The corner of the plot the curves leave emptiest, for the legend: the one whose quarter
/// box (40 % wide, 30 % high) holds the fewest points.
fn emptiest_corner(curves: &[Curve], b: [f64; 4]) -> plotters::chart::SeriesLabelPosition {
    use plotters::chart::SeriesLabelPosition as P;
    let (w, h) = (
        (b[1] - b[0]).max(f64::MIN_POSITIVE),
        (b[3] - b[2]).max(f64::MIN_POSITIVE),
    );
    let corners = [
        (P::UpperRight, 1.0, 1.0),
        (P::UpperLeft, 0.0, 1.0),
        (P::LowerRight, 1.0, 0.0),
        (P::LowerLeft, 0.0, 0.0),
    ];
    let count = |cx: f64, cy: f64| {
        curves
            .iter()
            .flat_map(|c| c.points.iter())
            .filter(|(x, y)| {
                let (u, v) = ((x - b[0]) / w, (y - b[2]) / h);
                (u - cx).abs() <= 0.4 && (v - cy).abs() <= 0.3
            })
            .count()
    };
    corners
        .into_iter()
        .min_by_key(|(_, cx, cy)| count(*cx, *cy))
        .map(|c| c.0)
        .unwrap_or(P::UpperRight)
}

/// Why a picture was not drawn.
#[derive(Debug, thiserror::Error)]
pub enum PlotError {
    /// The drawing library's error (generic over its back end: kept as its message).
    #[error("drawing failed: {0}")]
    Draw(String),
    #[error("nothing to draw")]
    Empty,
    #[error("cannot write the picture: {0}")]
    Io(#[from] std::io::Error),
}

fn draw_err(e: impl std::fmt::Display) -> PlotError {
    PlotError::Draw(e.to_string())
}

type Area<'a> =
    plotters::drawing::DrawingArea<plotters::prelude::BitMapBackend<'a>, plotters::coord::Shift>;

/// A white `size` PNG drawn by `draw`, written to a temporary name that keeps the .png
/// extension (the encoder goes by it), then renamed to `path`.
fn write_png(
    path: &Path,
    size: (u32, u32),
    draw: impl FnOnce(&Area) -> Result<(), PlotError>,
) -> Result<(), PlotError> {
    use plotters::prelude::*;
    if !super::writes_files() {
        return Ok(());
    }
    register_font();
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = path.with_file_name(format!(".tmp.{name}"));
    {
        let root = BitMapBackend::new(&tmp, size).into_drawing_area();
        root.fill(&WHITE).map_err(draw_err)?;
        draw(&root)?;
        root.present().map_err(draw_err)?;
    }
    Ok(std::fs::rename(&tmp, path)?)
}

/// Draws the curves into a PNG at `path` (written to a temporary name, then renamed).
pub fn line_plot(
    path: &Path,
    title: &str,
    x_label: &str,
    y_label: &str,
    curves: &[Curve],
) -> Result<(), PlotError> {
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
            .map_err(draw_err)?;
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(y_label)
            .x_label_formatter(&|v| tick(*v))
            .y_label_formatter(&|v| tick(*v))
            .label_style(("sans-serif", 14))
            .draw()
            .map_err(draw_err)?;
        for (k, c) in curves.iter().enumerate() {
            let color = Palette99::pick(k).to_rgba();
            chart
                .draw_series(LineSeries::new(
                    c.points.iter().cloned(),
                    color.stroke_width(2),
                ))
                .map_err(draw_err)?
                .label(c.label)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(emptiest_corner(curves, [x0, x1, y0, y1]))
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .draw()
            .map_err(draw_err)?;
        Ok(())
    })
}

/// A picture of a specimen: discs (or sphere sections) filled by `values` on a linear scale
/// from blue (smallest) through white to red (largest), with a colour bar labelled in the
/// values' unit `unit`, and black crosses at `marks` (broken bonds).
/// Coordinates in metres; the picture keeps the aspect ratio.
pub fn specimen_image(
    path: &Path,
    title: &str,
    centres: &[[f64; 2]],
    radii: &[f64],
    values: &[f64],
    unit: &str,
    marks: &[[f64; 2]],
) -> Result<(), PlotError> {
    field_image(path, title, &[], centres, radii, values, unit, marks)
}

/// `specimen_image` over filled polygons (finite elements, each with its value, drawn first
/// on the same colour scale): the particles and the elements of a coupled body on one
/// picture.
#[allow(clippy::too_many_arguments)]
pub fn field_image(
    path: &Path,
    title: &str,
    polygons: &[(Vec<[f64; 2]>, f64)],
    centres: &[[f64; 2]],
    radii: &[f64],
    values: &[f64],
    unit: &str,
    marks: &[[f64; 2]],
) -> Result<(), PlotError> {
    use plotters::prelude::*;
    let corners = centres
        .iter()
        .zip(radii)
        .flat_map(|(c, r)| [(c[0] - r, c[1] - r), (c[0] + r, c[1] + r)])
        .chain(
            polygons
                .iter()
                .flat_map(|(v, _)| v.iter().map(|p| (p[0], p[1]))),
        );
    let [x0, x1, y0, y1] = bounds(corners);
    if !(x1 > x0 && y1 > y0) {
        return Err(PlotError::Empty);
    }
    let (vmin, vmax) = values
        .iter()
        .chain(polygons.iter().map(|(_, v)| v))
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
    let bar_w = 110u32;
    let px_h = ((px_w as f64) * (y1 - y0) / (x1 - x0)).clamp(200.0, 1600.0) as u32 + 60;
    write_png(path, (px_w + bar_w, px_h), |whole| {
        let (root, bar) = whole.split_horizontally(px_w);
        // the colour bar: the scale from the smallest value (bottom) to the largest (top)
        let (_, bh) = bar.dim_in_pixel();
        let (top, bottom) = (40i32, bh as i32 - 30);
        let steps = 100;
        for k in 0..steps {
            let t0 = k as f64 / steps as f64;
            let ya = bottom - ((bottom - top) as f64 * (k + 1) as f64 / steps as f64) as i32;
            let yb = bottom - ((bottom - top) as f64 * t0) as i32;
            bar.draw(&Rectangle::new(
                [(10, ya), (30, yb)],
                colour(vmin + t0 * span).filled(),
            ))
            .map_err(draw_err)?;
        }
        bar.draw(&Rectangle::new(
            [(10, top), (30, bottom)],
            BLACK.stroke_width(1),
        ))
        .map_err(draw_err)?;
        for (t, y) in [(0.0, bottom), (0.5, (top + bottom) / 2), (1.0, top)] {
            bar.draw(&Text::new(
                tick(vmin + t * span),
                (34, y - 7),
                ("sans-serif", 13),
            ))
            .map_err(draw_err)?;
        }
        bar.draw(&Text::new(unit.to_string(), (8, 14), ("sans-serif", 14)))
            .map_err(draw_err)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 16))
            .margin(10)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(draw_err)?;
        let scale = (px_w as f64 - 20.0) / (x1 - x0);
        chart
            .draw_series(polygons.iter().map(|(v, value)| {
                Polygon::new(
                    v.iter().map(|p| (p[0], p[1])).collect::<Vec<_>>(),
                    colour(*value).filled(),
                )
            }))
            .map_err(draw_err)?;
        chart
            .draw_series(centres.iter().zip(radii).zip(values).map(|((c, r), v)| {
                let px = ((r * scale) as i32).max(1);
                Circle::new((c[0], c[1]), px, colour(*v).filled())
            }))
            .map_err(draw_err)?;
        chart
            .draw_series(
                marks
                    .iter()
                    .map(|m| Cross::new((m[0], m[1]), 3, BLACK.stroke_width(1))),
            )
            .map_err(draw_err)?;
        Ok(())
    })
}

/// A rose diagram of crack orientations: `counts[k]` in the bin [k w, (k + 1) w) degrees of
/// an angle measured from the vertical (the loading axis), counter-clockwise, drawn as wedges
/// of radius proportional to the count. Orientations are axial data: each wedge is drawn
/// again half a turn on; `quadrants` also mirrors it about the axis (3D inclinations, 0-90).
pub fn rose_plot(
    path: &Path,
    title: &str,
    counts: &[f64],
    bin_deg: f64,
    quadrants: bool,
) -> Result<(), PlotError> {
    use plotters::prelude::*;
    let top = counts.iter().cloned().fold(0.0, f64::max);
    if top <= 0.0 {
        return Err(PlotError::Empty);
    }
    let point = |deg: f64, r: f64| {
        let a = deg.to_radians();
        (-a.sin() * r, a.cos() * r)
    };
    write_png(path, (640, 680), |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .build_cartesian_2d(-1.1..1.1, -1.1..1.1)
            .map_err(draw_err)?;
        // rings at a quarter, half, three quarters and all of the largest count
        for f in [0.25, 0.5, 0.75, 1.0] {
            let ring: Vec<(f64, f64)> = (0..=72).map(|k| point(5.0 * k as f64, f)).collect();
            chart
                .draw_series(std::iter::once(PathElement::new(ring, BLACK.mix(0.3))))
                .map_err(draw_err)?;
        }
        chart
            .draw_series(std::iter::once(PathElement::new(
                vec![(0.0, -1.05), (0.0, 1.05)],
                BLACK.mix(0.5),
            )))
            .map_err(draw_err)?;
        let mut wedges = vec![];
        for (k, &c) in counts.iter().enumerate() {
            let r = c / top;
            let (a, b) = (k as f64 * bin_deg, (k + 1) as f64 * bin_deg);
            let mut copies = vec![(a, b), (a + 180.0, b + 180.0)];
            if quadrants {
                copies.extend([(-b, -a), (180.0 - b, 180.0 - a)]);
            }
            for (a, b) in copies {
                let mut w = vec![(0.0, 0.0)];
                w.extend((0..=8).map(|s| point(a + (b - a) * s as f64 / 8.0, r)));
                wedges.push(w);
            }
        }
        chart
            .draw_series(
                wedges
                    .into_iter()
                    .map(|w| Polygon::new(w, RGBColor(200, 60, 40).mix(0.8).filled())),
            )
            .map_err(draw_err)?;
        chart
            .draw_series(std::iter::once(Text::new(
                format!("outer ring: {top} breaks; vertical = loading axis"),
                (-1.05, -1.05),
                ("sans-serif", 14),
            )))
            .map_err(draw_err)?;
        Ok(())
    })
}
