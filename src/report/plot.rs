//! Log–log line plots as PNG bytes, drawn with `plotters`' bitmap backend.
//!
//! plotters is built without a font feature: its `ttf` feature needs
//! fontconfig and installed system fonts, which a fresh Debian does not have,
//! and without a font plotters cannot draw text at all (its fallback panics
//! when asked to). So no plotters text element is ever used here; the
//! title, tick labels and legend are drawn pixel by pixel from the 8x8
//! glyphs of the `font8x8` crate (printable ASCII), scaled by whole pixels.

use plotters::coord::Shift;
use plotters::prelude::*;

/// One curve: points `(x, y)`, both positive (others are left out).
#[derive(Clone, Debug)]
pub struct Curve {
    /// The legend entry.
    pub label: String,
    /// Points `(x, y)` in data units.
    pub points: Vec<(f64, f64)>,
    /// Index into the palette; curves of one method share it.
    pub colour: usize,
    /// How the line is drawn.
    pub style: LineKind,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
/// How a [`Curve`] is drawn.
pub enum LineKind {
    /// Solid line with a dot at each point.
    Solid,
    /// Dashed line with small dots.
    Dashed,
    /// Dotted horizontal guide line (no markers).
    Guide,
}

/// What to draw.
#[derive(Clone, Debug)]
pub struct LogLogPlot {
    /// Drawn above the plot.
    pub title: String,
    /// The x axis's name.
    pub x_label: String,
    /// The y axis's name.
    pub y_label: String,
    /// The curves, in legend order.
    pub curves: Vec<Curve>,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
}

/// Colour-blind-safe palette (Okabe and Ito 2008), then grey for guides.
pub const PALETTE: [(u8, u8, u8); 8] = [
    (0, 114, 178),
    (213, 94, 0),
    (0, 158, 115),
    (204, 121, 167),
    (230, 159, 0),
    (86, 180, 233),
    (0, 0, 0),
    (120, 120, 120),
];

fn colour(i: usize) -> RGBColor {
    let (r, g, b) = PALETTE[i % PALETTE.len()];
    RGBColor(r, g, b)
}

type Area<'a> = DrawingArea<BitMapBackend<'a>, Shift>;

fn err<E: std::fmt::Debug>(e: E) -> String {
    format!("could not draw the plot: {e:?}")
}

/// Width in pixels of `text` at `scale`.
pub fn text_width(text: &str, scale: i32) -> i32 {
    text.chars().count() as i32 * 8 * scale
}

/// Draw `text` with its top-left corner at `(x, y)`, glyphs 8x8 scaled by
/// `scale`; `vertical` turns it 90 degrees counter-clockwise (reading
/// upwards, the top-left corner then being the glyphs' bottom-left).
fn draw_text(
    area: &Area,
    text: &str,
    (x, y): (i32, i32),
    scale: i32,
    vertical: bool,
    c: &RGBColor,
) -> Result<(), String> {
    for (k, ch) in text.chars().enumerate() {
        let code = ch as usize;
        let glyph = if code < 128 {
            font8x8::legacy::BASIC_LEGACY[code]
        } else {
            font8x8::legacy::BASIC_LEGACY[b'?' as usize]
        };
        for (row, bits) in glyph.iter().enumerate() {
            for col in 0..8 {
                if bits & (1 << col) == 0 {
                    continue;
                }
                let (gx, gy) = (k as i32 * 8 + col, row as i32);
                let (px, py) = if vertical {
                    (x + gy * scale, y - gx * scale)
                } else {
                    (x + gx * scale, y + gy * scale)
                };
                for dy in 0..scale {
                    for dx in 0..scale {
                        area.draw_pixel((px + dx, py + dy), c).map_err(err)?;
                    }
                }
            }
        }
    }
    Ok(())
}

/// The tick values m * 10^k (m = 1..9) in `[lo, hi]`, and which to label:
/// the decades, or also 2 and 5 when fewer than two decades fall inside.
fn log_ticks(lo: f64, hi: f64) -> Vec<(f64, bool)> {
    let mut out = Vec::new();
    let (k0, k1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
    for k in k0..=k1 {
        for m in 1..10 {
            let v = m as f64 * 10f64.powi(k);
            if v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9) {
                out.push((v, m == 1));
            }
        }
    }
    if out.iter().filter(|t| t.1).count() < 2 {
        for t in &mut out {
            let m = (t.0 / 10f64.powf(t.0.log10().floor())).round() as i32;
            t.1 = matches!(m, 1 | 2 | 5);
        }
    }
    out
}

/// A tick label: plain decimals from 0.1 to 1000, else `1e-4` style.
pub fn tick_label(v: f64) -> String {
    if (0.1 * (1.0 - 1e-9)..=1000.0).contains(&v) {
        let s = format!("{v:.2}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        s.to_string()
    } else {
        let e = v.log10().floor() as i32;
        let m = (v / 10f64.powi(e)).round() as i32;
        if m == 1 {
            format!("1e{e}")
        } else {
            format!("{m}e{e}")
        }
    }
}

/// The range of positive values padded by a factor on each side (a decade
/// around a single value).
fn range(values: impl Iterator<Item = f64>, pad: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, 0.0f64);
    for v in values.filter(|v| v.is_finite() && *v > 0.0) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !(hi > 0.0) {
        return (1e-3, 1.0);
    }
    if hi / lo < 1.5 {
        (lo / 3.0, hi * 3.0)
    } else {
        (lo / pad, hi * pad)
    }
}

/// Render the plot to PNG bytes.
pub fn render_png(plot: &LogLogPlot) -> Result<Vec<u8>, String> {
    let (w, h) = (plot.width.max(200), plot.height.max(150));
    let mut buf = vec![255u8; w as usize * h as usize * 3];
    draw(plot, &mut buf, (w, h))?;
    let mut png = Vec::new();
    {
        use image::ImageEncoder;
        image::codecs::png::PngEncoder::new_with_quality(
            &mut png,
            image::codecs::png::CompressionType::Best,
            image::codecs::png::FilterType::Adaptive,
        )
        .write_image(&buf, w, h, image::ExtendedColorType::Rgb8)
        .map_err(|e| format!("could not encode the plot as PNG: {e}"))?;
    }
    Ok(png)
}

fn draw(plot: &LogLogPlot, buf: &mut [u8], (w, h): (u32, u32)) -> Result<(), String> {
    let positive = |p: &&(f64, f64)| p.0 > 0.0 && p.1 > 0.0 && p.0.is_finite() && p.1.is_finite();
    let (x0, x1) = range(
        plot.curves
            .iter()
            .filter(|c| c.style != LineKind::Guide)
            .flat_map(|c| c.points.iter().filter(positive).map(|p| p.0)),
        1.25,
    );
    let (y0, y1) = range(
        plot.curves
            .iter()
            .flat_map(|c| c.points.iter().filter(positive).map(|p| p.1)),
        1.6,
    );
    let root = BitMapBackend::with_buffer(buf, (w, h)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let black = RGBColor(0, 0, 0);
    let grid = RGBColor(225, 225, 225);
    let grid_major = RGBColor(190, 190, 190);
    let (left, bottom, top, right) = (86i32, 56i32, 40i32, 20i32);
    let mut chart = ChartBuilder::on(&root)
        .margin_top(top as u32)
        .margin_right(right as u32)
        .x_label_area_size(bottom as u32)
        .y_label_area_size(left as u32)
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())
        .map_err(err)?;
    // Grid, then the frame.
    let xt = log_ticks(x0, x1);
    let yt = log_ticks(y0, y1);
    for &(v, major) in &xt {
        let s = if major { grid_major } else { grid };
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(v, y0), (v, y1)], s)))
            .map_err(err)?;
    }
    for &(v, major) in &yt {
        let s = if major { grid_major } else { grid };
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(x0, v), (x1, v)], s)))
            .map_err(err)?;
    }
    let (px, py) = chart.plotting_area().get_pixel_range();
    root.draw(&Rectangle::new(
        [(px.start, py.start), (px.end - 1, py.end - 1)],
        black.stroke_width(1),
    ))
    .map_err(err)?;
    // Tick labels.
    for &(v, label) in &xt {
        let (x, _) = chart.backend_coord(&(v, y0));
        root.draw(&PathElement::new(
            vec![(x, py.end - 1), (x, py.end + 4)],
            black,
        ))
        .map_err(err)?;
        if label {
            let t = tick_label(v);
            draw_text(
                &root,
                &t,
                (x - text_width(&t, 1) / 2, py.end + 8),
                1,
                false,
                &black,
            )?;
        }
    }
    for &(v, label) in &yt {
        let (_, y) = chart.backend_coord(&(x0, v));
        root.draw(&PathElement::new(
            vec![(px.start - 5, y), (px.start, y)],
            black,
        ))
        .map_err(err)?;
        if label {
            let t = tick_label(v);
            draw_text(
                &root,
                &t,
                (px.start - 9 - text_width(&t, 1), y - 4),
                1,
                false,
                &black,
            )?;
        }
    }
    // Axis titles and the title.
    let xl = &plot.x_label;
    draw_text(
        &root,
        xl,
        ((px.start + px.end) / 2 - text_width(xl, 1), py.end + 28),
        2,
        false,
        &black,
    )?;
    let yl = &plot.y_label;
    draw_text(
        &root,
        yl,
        (8, (py.start + py.end) / 2 + text_width(yl, 1)),
        2,
        true,
        &black,
    )?;
    // The title at double size if it fits.
    let ts = if text_width(&plot.title, 2) <= w as i32 - 20 {
        2
    } else {
        1
    };
    draw_text(
        &root,
        &plot.title,
        ((w as i32 - text_width(&plot.title, ts)) / 2, 20 - 4 * ts),
        ts,
        false,
        &black,
    )?;
    // The curves.
    for c in &plot.curves {
        let col = if c.style == LineKind::Guide {
            colour(PALETTE.len() - 1)
        } else {
            colour(c.colour)
        };
        let pts: Vec<(f64, f64)> = match c.style {
            // A guide spans the whole width at its (first) value.
            LineKind::Guide => c
                .points
                .iter()
                .filter(positive)
                .take(1)
                .flat_map(|p| [(x0, p.1), (x1, p.1)])
                .collect(),
            _ => c.points.iter().filter(positive).copied().collect(),
        };
        match c.style {
            LineKind::Solid => {
                chart
                    .draw_series(LineSeries::new(pts.clone(), col.stroke_width(2)))
                    .map_err(err)?;
                chart
                    .draw_series(pts.iter().map(|&p| Circle::new(p, 4, col.filled())))
                    .map_err(err)?;
            }
            LineKind::Dashed => {
                chart
                    .draw_series(DashedLineSeries::new(
                        pts.clone(),
                        8,
                        5,
                        col.stroke_width(2),
                    ))
                    .map_err(err)?;
                chart
                    .draw_series(pts.iter().map(|&p| Circle::new(p, 2, col.filled())))
                    .map_err(err)?;
            }
            LineKind::Guide => {
                chart
                    .draw_series(DashedLineSeries::new(pts, 2, 4, col.stroke_width(1)))
                    .map_err(err)?;
            }
        }
    }
    // Legend, in the corner of the frame that hides the least of the
    // curves (points and points along their segments), top right on a tie.
    let rows = plot.curves.len() as i32;
    let lw = plot
        .curves
        .iter()
        .map(|c| text_width(&c.label, 1))
        .max()
        .unwrap_or(0)
        + 44;
    let lh = rows * 16 + 8;
    let mut samples = Vec::new();
    for c in plot.curves.iter().filter(|c| c.style != LineKind::Guide) {
        let pts: Vec<(f64, f64)> = c.points.iter().filter(positive).copied().collect();
        for (k, &p) in pts.iter().enumerate() {
            samples.push(chart.backend_coord(&p));
            if let Some(&q) = pts.get(k + 1) {
                for t in 1..16 {
                    let f = t as f64 / 16.0;
                    let x = (p.0.ln() * (1.0 - f) + q.0.ln() * f).exp();
                    let y = (p.1.ln() * (1.0 - f) + q.1.ln() * f).exp();
                    samples.push(chart.backend_coord(&(x, y)));
                }
            }
        }
    }
    let corners = [
        (px.end - lw - 10, py.start + 10),
        (px.start + 16, py.start + 10),
        (px.end - lw - 10, py.end - lh - 10),
        (px.start + 16, py.end - lh - 10),
    ];
    let hidden = |&(x, y): &(i32, i32)| {
        samples
            .iter()
            .filter(|&&(sx, sy)| {
                sx >= x - 12 && sx <= x + lw + 6 && sy >= y - 12 && sy <= y + lh + 6
            })
            .count()
    };
    let (lx, ly) = corners
        .iter()
        .copied()
        .min_by_key(hidden)
        .unwrap_or(corners[0]);
    root.draw(&Rectangle::new(
        [(lx - 6, ly - 6), (lx + lw, ly + rows * 16 + 2)],
        WHITE.filled(),
    ))
    .map_err(err)?;
    root.draw(&Rectangle::new(
        [(lx - 6, ly - 6), (lx + lw, ly + rows * 16 + 2)],
        grid_major,
    ))
    .map_err(err)?;
    for (i, c) in plot.curves.iter().enumerate() {
        let y = ly + i as i32 * 16 + 4;
        let (col, dash) = match c.style {
            LineKind::Solid => (colour(c.colour), 0),
            LineKind::Dashed => (colour(c.colour), 6),
            LineKind::Guide => (colour(PALETTE.len() - 1), 2),
        };
        if dash == 0 {
            root.draw(&PathElement::new(
                vec![(lx, y), (lx + 28, y)],
                col.stroke_width(2),
            ))
            .map_err(err)?;
            root.draw(&Circle::new((lx + 14, y), 4, col.filled()))
                .map_err(err)?;
        } else {
            let mut x = lx;
            while x < lx + 28 {
                root.draw(&PathElement::new(
                    vec![(x, y), ((x + dash).min(lx + 28), y)],
                    col.stroke_width(2),
                ))
                .map_err(err)?;
                x += dash + 4;
            }
        }
        draw_text(&root, &c.label, (lx + 36, y - 4), 1, false, &black)?;
    }
    root.present().map_err(err)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_and_labels() {
        let t = log_ticks(0.05, 20.0);
        let labelled: Vec<f64> = t.iter().filter(|t| t.1).map(|t| t.0).collect();
        assert_eq!(labelled.len(), 3, "{labelled:?}");
        assert!((labelled[0] - 0.1).abs() < 1e-12);
        // Under two decades: 2 and 5 are labelled too.
        let t = log_ticks(0.15, 0.9);
        let labelled: Vec<String> = t.iter().filter(|t| t.1).map(|t| tick_label(t.0)).collect();
        assert_eq!(labelled, ["0.2", "0.5"]);
        assert_eq!(tick_label(1e-4), "1e-4");
        assert_eq!(tick_label(5e-5), "5e-5");
        assert_eq!(tick_label(30.0), "30");
        assert_eq!(tick_label(0.25), "0.25");
        assert_eq!(tick_label(0.1), "0.1");
        assert_eq!(tick_label(0.01), "1e-2");
    }

    #[test]
    fn renders_a_png_without_fonts() {
        let plot = LogLogPlot {
            title: "relMSE against time".into(),
            x_label: "seconds".into(),
            y_label: "relMSE".into(),
            curves: vec![
                Curve {
                    label: "path relMSE".into(),
                    points: vec![(1.0, 0.1), (2.0, 0.05), (4.0, 0.025)],
                    colour: 0,
                    style: LineKind::Solid,
                },
                Curve {
                    label: "path bias^2".into(),
                    points: vec![(1.0, 1e-3), (2.0, -1.0), (4.0, 1e-3)],
                    colour: 0,
                    style: LineKind::Dashed,
                },
                Curve {
                    label: "reference noise".into(),
                    points: vec![(1.0, 2e-4)],
                    colour: 0,
                    style: LineKind::Guide,
                },
            ],
            width: 400,
            height: 300,
        };
        let png = render_png(&plot).unwrap();
        assert_eq!(&png[1..4], b"PNG");
        let img = image::load_from_memory(&png).unwrap().to_rgb8();
        assert_eq!((img.width(), img.height()), (400, 300));
        // Something other than white was drawn, in the first curve's colour too.
        let (r, g, b) = PALETTE[0];
        assert!(img.pixels().any(|p| p.0 == [r, g, b]));
        // An empty plot still renders.
        let empty = LogLogPlot {
            curves: vec![],
            ..plot
        };
        assert!(render_png(&empty).is_ok());
    }
}
