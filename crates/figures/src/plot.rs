//! Plots in the paper's style (axes with units, legend, open/closed symbols, error bars from the
//! spread over runs), drawn with `plotters` into an in-memory RGB image. No files here.
//!
//! Text uses the vendored DejaVu Sans (`assets/DejaVuSans.ttf`, license beside it), registered
//! once: plotters' bitmap backend has no font of its own.

use std::sync::Once;

use image::RgbImage;
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::{Error, Result};

static FONT: Once = Once::new();
const FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

fn register_font() {
    FONT.call_once(|| {
        // The bytes are a valid TTF compiled in; a failure would be a broken asset.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT_BYTES);
    });
}

/// Marker shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    /// Circle (○ / ●).
    Circle,
    /// Square (□ / ■).
    Square,
    /// Triangle (△ / ▲).
    Triangle,
}

/// One curve: points, optional error bars, a style and a legend label.
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend label.
    pub label: String,
    /// x values.
    pub x: Vec<f64>,
    /// y values (NaN: no point).
    pub y: Vec<f64>,
    /// Half-heights of the error bars (empty, or one per point; NaN: none).
    pub y_err: Vec<f64>,
    /// Index into the palette.
    pub color: usize,
    /// Marker shape.
    pub marker: Marker,
    /// Closed (filled) or open symbol.
    pub filled: bool,
    /// Join the points with a line.
    pub line: bool,
}

impl Series {
    /// A series with markers and a thin line.
    pub fn new(label: &str, x: Vec<f64>, y: Vec<f64>, color: usize, marker: Marker, filled: bool) -> Series {
        Series { label: label.to_owned(), x, y, y_err: Vec::new(), color, marker, filled, line: true }
    }

    /// With error bars.
    pub fn with_err(mut self, y_err: Vec<f64>) -> Series {
        self.y_err = y_err;
        self
    }

    /// Without the joining line.
    pub fn points_only(mut self) -> Series {
        self.line = false;
        self
    }
}

/// One set of axes.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    /// Title above the axes.
    pub title: String,
    /// x axis label with units.
    pub x_label: String,
    /// y axis label with units.
    pub y_label: String,
    /// Logarithmic x axis.
    pub x_log: bool,
    /// Logarithmic y axis.
    pub y_log: bool,
    /// Fixed y range (otherwise from the data).
    pub y_range: Option<(f64, f64)>,
    /// Dotted vertical lines at these x.
    pub v_lines: Vec<f64>,
    /// Dotted horizontal lines at these y.
    pub h_lines: Vec<f64>,
    /// The curves.
    pub series: Vec<Series>,
    /// A line under the title, e.g. what the preset leaves out of this panel (empty: none).
    pub note: String,
}

/// What a figure's PNG shows.
#[derive(Debug, Clone)]
pub enum Plot {
    /// Panels in a grid of `columns` columns.
    Panels {
        /// Figure title.
        title: String,
        /// Columns of the grid.
        columns: usize,
        /// The panels, row by row.
        panels: Vec<Panel>,
    },
    /// Images side by side, each with a caption.
    Images {
        /// Figure title.
        title: String,
        /// (caption, image).
        images: Vec<(String, RgbImage)>,
    },
    /// A table of text.
    Table {
        /// Figure title.
        title: String,
        /// Column headers.
        header: Vec<String>,
        /// Rows.
        rows: Vec<Vec<String>>,
    },
    /// Vector fields side by side: one blue arrow per cell, centred on it, scaled so that the
    /// 90th percentile of the speeds spans 0.9 of a cell; arrows longer than 1.5 cells (sparse
    /// cells) are cut to that length and drawn red. The caption gives the speed of one cell.
    Quiver {
        /// Figure title.
        title: String,
        /// The fields.
        fields: Vec<VectorField>,
    },
}

/// A vector field on a grid of cells, drawn as one arrow per cell ([`Plot::Quiver`]).
#[derive(Debug, Clone, PartialEq)]
pub struct VectorField {
    /// Panel title.
    pub title: String,
    /// Horizontal axis label.
    pub x_label: String,
    /// Vertical axis label.
    pub y_label: String,
    /// Cell centres along the horizontal axis (columns).
    pub x: Vec<f64>,
    /// Cell centres along the vertical axis (rows).
    pub y: Vec<f64>,
    /// Horizontal components, row-major (rows × columns); NaN: no arrow.
    pub u: Vec<f64>,
    /// Vertical components, row-major.
    pub v: Vec<f64>,
    /// Units of the components, for the scale note.
    pub units: String,
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(0, 0, 0),
    RGBColor(200, 30, 30),
    RGBColor(30, 80, 200),
    RGBColor(20, 140, 40),
    RGBColor(150, 60, 170),
    RGBColor(220, 130, 0),
];

fn color(i: usize) -> RGBColor {
    PALETTE[i % PALETTE.len()]
}

fn plot_err(figure: &str, e: impl std::fmt::Display) -> Error {
    Error::Plot { figure: figure.to_owned(), message: e.to_string() }
}

/// Draw `plot` into an RGB image.
pub fn render(plot: &Plot, figure: &str) -> Result<RgbImage> {
    register_font();
    let (w, h) = size(plot);
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| plot_err(figure, e))?;
        match plot {
            Plot::Panels { title, columns, panels } => draw_panels(&root, title, *columns, panels, figure)?,
            Plot::Images { title, images } => draw_images(&root, title, images, figure)?,
            Plot::Table { title, header, rows } => draw_table(&root, title, header, rows, figure)?,
            Plot::Quiver { title, fields } => draw_quiver(&root, title, fields, figure)?,
        }
        root.present().map_err(|e| plot_err(figure, e))?;
    }
    RgbImage::from_raw(w, h, buf).ok_or_else(|| plot_err(figure, "buffer size"))
}

/// Width of a thumbnail of a contact sheet, pixels (heights follow each figure's aspect).
pub const THUMB_WIDTH: u32 = 320;

/// A contact sheet: every `(caption, image)` as a thumbnail [`THUMB_WIDTH`] wide (aspect kept),
/// `columns` to a row, the caption under each, the title on top.
pub fn contact_sheet(title: &str, items: &[(String, RgbImage)], columns: usize) -> Result<RgbImage> {
    register_font();
    let sheet = "contact sheet";
    let c = columns.max(1);
    let thumbs: Vec<(&str, RgbImage)> = items
        .iter()
        .map(|(caption, img)| {
            let h = (u64::from(img.height()) * u64::from(THUMB_WIDTH) / u64::from(img.width().max(1))).max(1) as u32;
            (caption.as_str(), image::imageops::resize(img, THUMB_WIDTH, h, image::imageops::FilterType::Triangle))
        })
        .collect();
    let (gap, caption_h, title_h) = (16u32, 22u32, 40u32);
    let row_heights: Vec<u32> =
        thumbs.chunks(c).map(|row| row.iter().map(|(_, t)| t.height()).max().unwrap_or(0) + caption_h + gap).collect();
    let w = gap + c as u32 * (THUMB_WIDTH + gap);
    let h = title_h + row_heights.iter().sum::<u32>();
    let mut buf = vec![255u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.titled(title, ("sans-serif", 22)).map_err(|e| plot_err(sheet, e))?;
        let font = ("sans-serif", 14).into_font().color(&BLACK);
        let mut y = title_h;
        for (row, &rh) in thumbs.chunks(c).zip(&row_heights) {
            for (k, (caption, thumb)) in row.iter().enumerate() {
                let x = gap + k as u32 * (THUMB_WIDTH + gap);
                root.draw_text(caption, &font, (x as i32, y as i32)).map_err(|e| plot_err(sheet, e))?;
                let frame = [
                    (x as i32 - 1, (y + caption_h) as i32 - 1),
                    ((x + THUMB_WIDTH) as i32, (y + caption_h + thumb.height()) as i32),
                ];
                root.draw(&Rectangle::new(frame, RGBColor(180, 180, 180))).map_err(|e| plot_err(sheet, e))?;
                for (px, py, pixel) in thumb.enumerate_pixels() {
                    let [r, g, b] = pixel.0;
                    root.draw_pixel(((x + px) as i32, (y + caption_h + py) as i32), &RGBColor(r, g, b))
                        .map_err(|e| plot_err(sheet, e))?;
                }
            }
            y += rh;
        }
        root.present().map_err(|e| plot_err(sheet, e))?;
    }
    RgbImage::from_raw(w, h, buf).ok_or_else(|| plot_err(sheet, "buffer size"))
}

fn size(plot: &Plot) -> (u32, u32) {
    match plot {
        Plot::Quiver { fields, .. } => (40 + 520 * fields.len().max(1) as u32, 40 + 700),
        Plot::Panels { columns, panels, .. } => {
            let c = (*columns).max(1) as u32;
            let r = (panels.len() as u32).div_ceil(c).max(1);
            (560 * c, 40 + 420 * r)
        }
        Plot::Images { images, .. } => {
            let w: u32 = images.iter().map(|(_, i)| i.width() + 20).sum::<u32>() + 20;
            let h = images.iter().map(|(_, i)| i.height()).max().unwrap_or(100) + 90;
            (w.max(300), h)
        }
        Plot::Table { header, rows, .. } => {
            (FIRST_COL + COL * header.len().saturating_sub(1) as u32 + 40, 90 + 32 * (rows.len() as u32 + 1))
        }
    }
}

fn draw_quiver(
    root: &DrawingArea<BitMapBackend<'_>, Shift>,
    title: &str,
    fields: &[VectorField],
    figure: &str,
) -> Result<()> {
    let area = title_area(root, title, figure)?;
    let cells = area.split_evenly((1, fields.len().max(1)));
    for (field, cell) in fields.iter().zip(cells.iter()) {
        let n = field.x.len();
        if field.u.len() != n * field.y.len() || field.v.len() != field.u.len() {
            return Err(plot_err(figure, format!("{}: components do not match the grid", field.title)));
        }
        let step = |c: &[f64]| if c.len() > 1 { (c[1] - c[0]).abs() } else { 1.0 };
        let (dx, dy) = (step(&field.x), step(&field.y));
        let range = |c: &[f64], d: f64| {
            let lo = c.iter().copied().fold(f64::INFINITY, f64::min) - 0.5 * d;
            let hi = c.iter().copied().fold(f64::NEG_INFINITY, f64::max) + 0.5 * d;
            if lo.is_finite() && hi > lo { (lo, hi) } else { (0.0, 1.0) }
        };
        let (x0, x1) = range(&field.x, dx);
        let (y0, y1) = range(&field.y, dy);
        let mut speeds: Vec<f64> =
            field.u.iter().zip(&field.v).map(|(a, b)| a.hypot(*b)).filter(|s| s.is_finite()).collect();
        speeds.sort_by(f64::total_cmp);
        // an arrow of the 90th percentile's speed spans 0.9 of a cell (blue); faster ones (a few
        // sparse cells) are drawn at 1.5 cells, in red
        let reference = speeds.get(speeds.len() * 9 / 10).copied().unwrap_or(0.0);
        let cell_len = dx.min(dy);
        let scale = if reference > 0.0 { 0.9 * cell_len / reference } else { 0.0 };
        let caption = format!("{} (one cell = {:.3} {})", field.title, reference / 0.9, field.units);
        let cell = titled_fit(cell, &caption, 16, &BLACK, figure)?;
        let mut chart = ChartBuilder::on(&cell)
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(48)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| plot_err(figure, e))?;
        chart
            .configure_mesh()
            .disable_mesh()
            .x_desc(field.x_label.as_str())
            .y_desc(field.y_label.as_str())
            .draw()
            .map_err(|e| plot_err(figure, e))?;
        for (row, &yc) in field.y.iter().enumerate() {
            for (col, &xc) in field.x.iter().enumerate() {
                let (a, b) = (field.u[row * n + col], field.v[row * n + col]);
                if !(a.is_finite() && b.is_finite()) {
                    continue;
                }
                let (mut ex, mut ey) = (scale * a, scale * b);
                let mut colour = PALETTE[2];
                let long = ex.hypot(ey);
                if long > 1.5 * cell_len {
                    (ex, ey) = (ex * 1.5 * cell_len / long, ey * 1.5 * cell_len / long);
                    colour = PALETTE[1];
                }
                let (sx, sy) = (xc - 0.5 * ex, yc - 0.5 * ey);
                let (tx, ty) = (xc + 0.5 * ex, yc + 0.5 * ey);
                chart.draw_series(LineSeries::new([(sx, sy), (tx, ty)], colour)).map_err(|e| plot_err(figure, e))?;
                // the head: two strokes at ±25° back from the tip, a quarter of the arrow long
                let len = ex.hypot(ey);
                if len > 0.0 {
                    let (cx, cy) = (-ex / len, -ey / len);
                    for angle in [0.44f64, -0.44] {
                        let (sn, cs) = angle.sin_cos();
                        let (hx, hy) = (cx * cs - cy * sn, cx * sn + cy * cs);
                        let h = 0.3 * len;
                        chart
                            .draw_series(LineSeries::new([(tx, ty), (tx + h * hx, ty + h * hy)], colour))
                            .map_err(|e| plot_err(figure, e))?;
                    }
                }
            }
        }
    }
    Ok(())
}

fn title_area<'a>(
    root: &DrawingArea<BitMapBackend<'a>, Shift>,
    title: &str,
    figure: &str,
) -> Result<DrawingArea<BitMapBackend<'a>, Shift>> {
    titled_fit(root, title, 22, &BLACK, figure)
}

/// Smallest font size a title is shrunk to before it is wrapped onto more lines.
const MIN_TITLE_SIZE: u32 = 12;

/// `area` below `text`, drawn centred at `size` points or smaller, down to [`MIN_TITLE_SIZE`],
/// so that it fits inside the width of `area`, and wrapped at spaces where it does not fit even
/// then. Empty text takes no room.
fn titled_fit<'a>(
    area: &DrawingArea<BitMapBackend<'a>, Shift>,
    text: &str,
    size: u32,
    colour: &RGBColor,
    figure: &str,
) -> Result<DrawingArea<BitMapBackend<'a>, Shift>> {
    if text.is_empty() {
        return Ok(area.clone());
    }
    let room = area.dim_in_pixel().0.saturating_sub(16);
    let width = |t: &str, s: u32| -> Result<u32> {
        Ok(area
            .estimate_text_size(t, &TextStyle::from(("sans-serif", s).into_font()))
            .map_err(|e| plot_err(figure, e))?
            .0)
    };
    let mut s = size;
    while s > MIN_TITLE_SIZE && width(text, s)? > room {
        s -= 1;
    }
    let mut lines = Vec::new();
    let mut line = String::new();
    for word in text.split(' ') {
        let longer = if line.is_empty() { word.to_owned() } else { format!("{line} {word}") };
        if !line.is_empty() && width(&longer, s)? > room {
            lines.push(std::mem::replace(&mut line, word.to_owned()));
        } else {
            line = longer;
        }
    }
    lines.push(line);
    let mut below = area.clone();
    for l in &lines {
        below = below.titled(l, ("sans-serif", s).into_font().color(colour)).map_err(|e| plot_err(figure, e))?;
    }
    Ok(below)
}

/// Where a panel's legend goes: the corner of the plotting area that covers the fewest drawn
/// points, or, when every corner covers some, the upper right with the y range raised so that
/// the data stay below the legend. Returns the position and the upper end of the y range.
fn legend_place(p: &Panel, range: [f64; 4], plot_px: (u32, u32), legend_px: (i32, i32)) -> (SeriesLabelPosition, f64) {
    let [x0, x1, y0, y1] = range;
    let (pw, ph) = (f64::from(plot_px.0.max(1)), f64::from(plot_px.1.max(1)));
    // What the legend must not cover, in plot coordinates (after the log transforms): markers,
    // error-bar ends, and points along the joining lines.
    let mut drawn = Vec::new();
    for s in &p.series {
        let ok = |x: f64, y: f64| x.is_finite() && y.is_finite() && (!p.x_log || x > 0.0) && (!p.y_log || y > 0.0);
        let pts: Vec<(f64, f64)> =
            s.x.iter()
                .zip(&s.y)
                .filter(|(x, y)| ok(**x, **y))
                .map(|(x, y)| (tx(*x, p.x_log), tx(*y, p.y_log)))
                .collect();
        drawn.extend(&pts);
        for (i, (x, y)) in s.x.iter().zip(&s.y).enumerate() {
            let e = s.y_err.get(i).copied().unwrap_or(f64::NAN);
            if ok(*x, *y) && e.is_finite() && e > 0.0 {
                drawn.push((tx(*x, p.x_log), tx(y + e, p.y_log)));
                if !p.y_log || y - e > 0.0 {
                    drawn.push((tx(*x, p.x_log), tx(y - e, p.y_log)));
                }
            }
        }
        if s.line {
            for w in pts.windows(2) {
                drawn.extend((1..8).map(|k| {
                    let t = f64::from(k) / 8.0;
                    (w[0].0 + t * (w[1].0 - w[0].0), w[0].1 + t * (w[1].1 - w[0].1))
                }));
            }
        }
    }
    // The legend's box in fractions of the plotting area (plotters keeps it 5 px from the
    // edges), widened by a marker's radius.
    let pad = 7.0;
    let (fw, fh) = ((f64::from(legend_px.0) + 5.0 + pad) / pw, (f64::from(legend_px.1) + 5.0 + pad) / ph);
    let covered = |right: bool, upper: bool, top: f64| {
        drawn
            .iter()
            .filter(|(x, y)| {
                let u = (x - x0) / (x1 - x0);
                let v = (y - y0) / (top - y0);
                let in_u = if right { u >= 1.0 - fw } else { u <= fw };
                let in_v = if upper { v >= 1.0 - fh } else { v <= fh };
                in_u && in_v && (0.0..=1.0).contains(&u) && (0.0..=1.0).contains(&v)
            })
            .count()
    };
    // (right, upper), in order of preference.
    let corners = [(true, true), (false, true), (true, false), (false, false)];
    let (n, right, upper) =
        corners.iter().map(|&(r, u)| (covered(r, u, y1), r, u)).min_by_key(|c| c.0).expect("four corners");
    if n == 0 || fh >= 0.6 {
        let pos = match (right, upper) {
            (true, true) => SeriesLabelPosition::UpperRight,
            (false, true) => SeriesLabelPosition::UpperLeft,
            (true, false) => SeriesLabelPosition::LowerRight,
            (false, false) => SeriesLabelPosition::LowerLeft,
        };
        return (pos, y1);
    }
    // Raise the top until the highest drawn point is below the legend's box.
    let highest = drawn.iter().map(|d| d.1).filter(|y| *y <= y1).fold(y0, f64::max);
    (SeriesLabelPosition::UpperRight, (y0 + (highest - y0) / (1.0 - fh)).max(y1))
}

fn finite_range(values: impl Iterator<Item = f64>, log: bool) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && (!log || *v > 0.0)) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return if log { (1.0, 10.0) } else { (0.0, 1.0) };
    }
    if log {
        let (a, b) = (lo.log10(), hi.log10());
        let pad = ((b - a) * 0.05).max(0.1);
        (10f64.powf(a - pad), 10f64.powf(b + pad))
    } else {
        let pad = if hi > lo { (hi - lo) * 0.08 } else { lo.abs().max(1.0) * 0.1 };
        (lo - pad, hi + pad)
    }
}

fn tx(v: f64, log: bool) -> f64 {
    if log { v.log10() } else { v }
}

fn draw_panels(
    root: &DrawingArea<BitMapBackend<'_>, Shift>,
    title: &str,
    columns: usize,
    panels: &[Panel],
    figure: &str,
) -> Result<()> {
    let area = title_area(root, title, figure)?;
    let c = columns.max(1);
    let r = panels.len().div_ceil(c).max(1);
    let cells = area.split_evenly((r, c));
    for (panel, cell) in panels.iter().zip(cells.iter()) {
        draw_panel(cell, panel, figure)?;
    }
    Ok(())
}

fn draw_panel(area: &DrawingArea<BitMapBackend<'_>, Shift>, p: &Panel, figure: &str) -> Result<()> {
    let xs = p.series.iter().flat_map(|s| s.x.iter().copied()).chain(p.v_lines.iter().copied());
    let (x0, x1) = finite_range(xs, p.x_log);
    let ys = p.series.iter().flat_map(|s| {
        s.y.iter().enumerate().flat_map(move |(i, y)| {
            let e = s.y_err.get(i).copied().filter(|e| e.is_finite()).unwrap_or(0.0);
            [y - e, y + e]
        })
    });
    let (y0, y1) = p.y_range.unwrap_or_else(|| finite_range(ys.chain(p.h_lines.iter().copied()), p.y_log));
    let (x0, x1, y0, y1) = (tx(x0, p.x_log), tx(x1, p.x_log), tx(y0, p.y_log), tx(y1, p.y_log));
    let area = titled_fit(area, &p.title, 16, &BLACK, figure)?;
    let area = titled_fit(&area, &p.note, 13, &RGBColor(90, 90, 90), figure)?;
    let builder = |area| {
        let mut b = ChartBuilder::on(area);
        b.margin(12).x_label_area_size(44).y_label_area_size(62);
        b
    };
    // The plotting area's size (building draws nothing) and the legend's, to place the legend.
    let plot_px = builder(&area)
        .build_cartesian_2d(x0..x1, y0..y1)
        .map_err(|e| plot_err(figure, e))?
        .plotting_area()
        .dim_in_pixel();
    let legend_font = TextStyle::from(("sans-serif", 13).into_font());
    let mut legend = MultiLineText::<_, &str>::new((0, 0), &legend_font);
    let labels: Vec<&str> = p.series.iter().map(|s| s.label.as_str()).filter(|l| !l.is_empty()).collect();
    for l in &labels {
        legend.push_line(*l);
    }
    let (lw, lh) = legend.estimate_dimension().map_err(|e| plot_err(figure, e))?;
    // plotters adds the symbol column (30 px) and a margin of 10 px on every side.
    let (position, y1) = if labels.is_empty() {
        (SeriesLabelPosition::UpperRight, y1)
    } else {
        legend_place(p, [x0, x1, y0, y1], plot_px, (lw + 50, lh + 20))
    };
    let mut chart = builder(&area).build_cartesian_2d(x0..x1, y0..y1).map_err(|e| plot_err(figure, e))?;
    let fmt = |log: bool| move |v: &f64| tick_label(*v, log);
    chart
        .configure_mesh()
        .disable_mesh()
        .x_desc(&p.x_label)
        .y_desc(&p.y_label)
        .x_labels(6)
        .y_labels(6)
        .x_label_formatter(&fmt(p.x_log))
        .y_label_formatter(&fmt(p.y_log))
        .label_style(("sans-serif", 13))
        .axis_desc_style(("sans-serif", 15))
        .draw()
        .map_err(|e| plot_err(figure, e))?;
    let dotted = ShapeStyle { color: RGBColor(120, 120, 120).to_rgba(), filled: false, stroke_width: 1 };
    for &v in &p.v_lines {
        let v = tx(v, p.x_log);
        chart.draw_series(DashedLineSeries::new([(v, y0), (v, y1)], 2, 4, dotted)).map_err(|e| plot_err(figure, e))?;
    }
    for &h in &p.h_lines {
        let h = tx(h, p.y_log);
        chart.draw_series(DashedLineSeries::new([(x0, h), (x1, h)], 2, 4, dotted)).map_err(|e| plot_err(figure, e))?;
    }
    let mut any_label = false;
    for s in &p.series {
        let col = color(s.color);
        let pts: Vec<(f64, f64)> =
            s.x.iter()
                .zip(&s.y)
                .filter(|(x, y)| x.is_finite() && y.is_finite() && (!p.x_log || **x > 0.0) && (!p.y_log || **y > 0.0))
                .map(|(x, y)| (tx(*x, p.x_log), tx(*y, p.y_log)))
                .collect();
        if s.line && pts.len() > 1 {
            chart.draw_series(LineSeries::new(pts.clone(), col.stroke_width(1))).map_err(|e| plot_err(figure, e))?;
        }
        for (i, (x, y)) in s.x.iter().zip(&s.y).enumerate() {
            let e = s.y_err.get(i).copied().unwrap_or(f64::NAN);
            if !(x.is_finite() && y.is_finite() && e.is_finite() && e > 0.0) {
                continue;
            }
            let (lo, hi) =
                (tx((y - e).max(if p.y_log { y * 1e-3 } else { f64::NEG_INFINITY }), p.y_log), tx(y + e, p.y_log));
            let xv = tx(*x, p.x_log);
            chart
                .draw_series(LineSeries::new([(xv, lo), (xv, hi)], col.stroke_width(1)))
                .map_err(|e| plot_err(figure, e))?;
        }
        let style = ShapeStyle { color: col.to_rgba(), filled: s.filled, stroke_width: 2 };
        let marker = s.marker;
        let drawn = match marker {
            Marker::Circle => chart.draw_series(pts.iter().map(|&p| Circle::new(p, 5, style))),
            Marker::Square => {
                chart.draw_series(pts.iter().map(|&p| EmptyElement::at(p) + Rectangle::new([(-5, -5), (5, 5)], style)))
            }
            Marker::Triangle if s.filled => chart.draw_series(
                pts.iter().map(|&p| EmptyElement::at(p) + Polygon::new(vec![(0, -6), (6, 5), (-6, 5)], style)),
            ),
            // plotters fills every polygon: an open triangle is its outline.
            Marker::Triangle => chart.draw_series(
                pts.iter()
                    .map(|&p| EmptyElement::at(p) + PathElement::new(vec![(0, -6), (6, 5), (-6, 5), (0, -6)], style)),
            ),
        }
        .map_err(|e| plot_err(figure, e))?;
        if !s.label.is_empty() {
            any_label = true;
            let anno = drawn.label(&s.label);
            match marker {
                Marker::Circle => {
                    anno.legend(move |(x, y)| Circle::new((x + 8, y), 5, style));
                }
                Marker::Square => {
                    anno.legend(move |(x, y)| Rectangle::new([(x + 3, y - 5), (x + 13, y + 5)], style));
                }
                Marker::Triangle if style.filled => {
                    anno.legend(move |(x, y)| {
                        Polygon::new(vec![(x + 8, y - 6), (x + 14, y + 5), (x + 2, y + 5)], style)
                    });
                }
                Marker::Triangle => {
                    anno.legend(move |(x, y)| {
                        PathElement::new(vec![(x + 8, y - 6), (x + 14, y + 5), (x + 2, y + 5), (x + 8, y - 6)], style)
                    });
                }
            }
        }
    }
    if any_label {
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 13))
            .position(position)
            .draw()
            .map_err(|e| plot_err(figure, e))?;
    }
    Ok(())
}

fn draw_images(
    root: &DrawingArea<BitMapBackend<'_>, Shift>,
    title: &str,
    images: &[(String, RgbImage)],
    figure: &str,
) -> Result<()> {
    let area = title_area(root, title, figure)?;
    let mut x = 20i32;
    for (caption, img) in images {
        for (px, py, pixel) in img.enumerate_pixels() {
            let [r, g, b] = pixel.0;
            area.draw_pixel((x + px as i32, 40 + py as i32), &RGBColor(r, g, b)).map_err(|e| plot_err(figure, e))?;
        }
        area.draw_text(caption, &("sans-serif", 16).into_font().color(&BLACK), (x, 12))
            .map_err(|e| plot_err(figure, e))?;
        x += img.width() as i32 + 20;
    }
    Ok(())
}

/// Width of a table's first column and of the others, pixels.
const FIRST_COL: u32 = 300;
const COL: u32 = 170;

fn col_x(j: usize) -> i32 {
    if j == 0 { 20 } else { 20 + FIRST_COL as i32 + COL as i32 * (j as i32 - 1) }
}

fn draw_table(
    root: &DrawingArea<BitMapBackend<'_>, Shift>,
    title: &str,
    header: &[String],
    rows: &[Vec<String>],
    figure: &str,
) -> Result<()> {
    let area = title_area(root, title, figure)?;
    let font = ("sans-serif", 15).into_font().color(&BLACK);
    for (j, h) in header.iter().enumerate() {
        area.draw_text(h, &font, (col_x(j), 20)).map_err(|e| plot_err(figure, e))?;
    }
    let width = col_x(header.len());
    area.draw(&PathElement::new(vec![(15, 44), (width, 44)], BLACK.stroke_width(2)))
        .map_err(|e| plot_err(figure, e))?;
    for (i, row) in rows.iter().enumerate() {
        for (j, cell) in row.iter().enumerate() {
            area.draw_text(cell, &font, (col_x(j), 54 + 32 * i as i32)).map_err(|e| plot_err(figure, e))?;
        }
    }
    Ok(())
}

/// The label of an axis tick at `v` (its log₁₀ on a log axis): three decimals at most, trailing
/// zeros dropped, and no "-0" where a tick near zero rounds to it.
fn tick_label(v: f64, log: bool) -> String {
    if log {
        return format!("{:.2e}", 10f64.powf(v));
    }
    let text = format!("{v:.3}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text == "-0" { "0".to_owned() } else { text.to_owned() }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tick_labels_are_short_and_never_negative_zero() {
        assert_eq!(tick_label(0.25, false), "0.25");
        assert_eq!(tick_label(2.0, false), "2");
        assert_eq!(tick_label(-1.5, false), "-1.5");
        assert_eq!(tick_label(-0.0, false), "0");
        assert_eq!(tick_label(-1e-17, false), "0");
        assert_eq!(tick_label(-0.0004, false), "0");
        assert_eq!(tick_label(2.0, true), "1.00e2");
    }

    #[test]
    fn a_panel_renders_with_text_and_is_not_blank() {
        let panel = Panel {
            title: "test".into(),
            x_label: "A / d_L".into(),
            y_label: "p".into(),
            series: vec![
                Series::new("p", vec![1.0, 2.0], vec![0.2, 0.8], 1, Marker::Circle, true).with_err(vec![0.1, f64::NAN]),
            ],
            ..Panel::default()
        };
        let img = render(&Plot::Panels { title: "t".into(), columns: 1, panels: vec![panel] }, "test").unwrap();
        assert_eq!(img.dimensions(), (560, 460));
        // the series in its palette colour, and text (dark pixels) in the title band
        let colour = PALETTE[1];
        assert!(img.pixels().any(|p| p.0 == [colour.0, colour.1, colour.2]), "no pixel of the series' colour");
        let dark_in_title = (0..img.width()).any(|x| (0..40).any(|y| img.get_pixel(x, y).0.iter().all(|&c| c < 100)));
        assert!(dark_in_title, "no title text in the top band");
    }

    #[test]
    fn a_contact_sheet_lays_out_thumbnails_in_rows_with_their_captions() {
        // Five images of two aspects, three to a row: two rows; every thumbnail THUMB_WIDTH wide.
        let wide = RgbImage::from_pixel(640, 320, image::Rgb([200, 30, 30]));
        let tall = RgbImage::from_pixel(400, 800, image::Rgb([30, 80, 200]));
        let items: Vec<(String, RgbImage)> =
            (0..5).map(|k| (format!("item{k}"), if k == 1 { tall.clone() } else { wide.clone() })).collect();
        let sheet = contact_sheet("sheet", &items, 3).unwrap();
        assert_eq!(sheet.width(), 16 + 3 * (THUMB_WIDTH + 16));
        // rows: max(160, 640) + caption + gap, then 160 + caption + gap, under a 40 px title band
        assert_eq!(sheet.height(), 40 + (640 + 22 + 16) + (160 + 22 + 16));
        // the middle of the first thumbnail is the first image's colour, of the second the tall one's
        let at = |x: u32, y: u32| sheet.get_pixel(x, y).0;
        assert_eq!(at(16 + THUMB_WIDTH / 2, 40 + 22 + 80), [200, 30, 30]);
        assert_eq!(at(16 + THUMB_WIDTH + 16 + THUMB_WIDTH / 2, 40 + 22 + 320), [30, 80, 200]);
        // a caption (dark text) above the first thumbnail
        let dark = (16..16 + THUMB_WIDTH).any(|x| (40..40 + 22).any(|y| at(x, y).iter().all(|&c| c < 100)));
        assert!(dark, "no caption text");
    }

    #[test]
    fn a_long_title_shrinks_or_wraps_to_stay_inside_the_image() {
        // Without fitting, this title at 22 pt is wider than the 560 px panel and would be cut
        // at both edges: the outermost columns must stay blank.
        let long = "Fig. 3: images (experiment's method) vs height rule (simulation's), and more words here";
        let panel = Panel {
            series: vec![Series::new("", vec![0.0, 1.0], vec![0.0, 1.0], 0, Marker::Circle, true)],
            ..Panel::default()
        };
        let img = render(&Plot::Panels { title: long.into(), columns: 1, panels: vec![panel] }, "test").unwrap();
        let blank_column = |x: u32| (0..40).all(|y| img.get_pixel(x, y).0 == [255, 255, 255]);
        assert!(blank_column(0) && blank_column(1) && blank_column(img.width() - 1) && blank_column(img.width() - 2));
        let dark_rows = (0..80).filter(|&y| (0..img.width()).any(|x| img.get_pixel(x, y).0.iter().all(|&c| c < 100)));
        assert!(dark_rows.count() > 0);
    }

    #[test]
    fn the_legend_goes_to_a_free_corner_or_above_the_data() {
        let points = |x: Vec<f64>, y: Vec<f64>| Series::new("a label of some length", x, y, 1, Marker::Circle, true);
        let panel = |s: Series| Panel { series: vec![s], ..Panel::default() };
        let range = [0.0, 1.0, 0.0, 1.0];
        let legend = (200, 40);
        // Points in the upper right only: the legend goes to the upper left.
        let p = panel(points(vec![0.9, 0.95], vec![0.9, 0.95]).points_only());
        let (pos, top) = legend_place(&p, range, (480, 360), legend);
        assert!(matches!(pos, SeriesLabelPosition::UpperLeft) && top == 1.0);
        // Points in all four corners: the range is raised until the highest one is below the box.
        let p = panel(points(vec![0.02, 0.98, 0.02, 0.98], vec![0.02, 0.02, 0.98, 0.98]).points_only());
        let (pos, top) = legend_place(&p, range, (480, 360), legend);
        assert!(matches!(pos, SeriesLabelPosition::UpperRight));
        let box_bottom = 1.0 - (40.0 + 5.0 + 7.0) / 360.0;
        assert!((0.98 / top - box_bottom).abs() < 1e-12, "{top}");
    }

    fn field(u: Vec<f64>, v: Vec<f64>) -> VectorField {
        VectorField {
            title: "f".into(),
            x_label: "x".into(),
            y_label: "z".into(),
            x: vec![0.5, 1.5],
            y: vec![0.5],
            u,
            v,
            units: "mm/s".into(),
        }
    }

    #[test]
    fn a_quiver_draws_one_arrow_per_cell_and_clips_the_outliers() {
        let plot = |f: VectorField| render(&Plot::Quiver { title: "q".into(), fields: vec![f] }, "test");
        let has = |img: &RgbImage, c: RGBColor| img.pixels().any(|p| p.0 == [c.0, c.1, c.2]);
        // two equal arrows: both of the reference length, none clipped
        let img = plot(field(vec![1.0, 1.0], vec![0.0, 0.0])).unwrap();
        assert!(has(&img, PALETTE[2]) && !has(&img, PALETTE[1]));
        // among twenty, one arrow 100 times the others (the 90th percentile): above 1.5 cells,
        // drawn clipped in red
        let mut many = field(vec![0.01; 20], vec![0.0; 20]);
        many.x = (0..20).map(|k| k as f64 + 0.5).collect();
        many.u[7] = 1.0;
        let img = plot(many).unwrap();
        assert!(has(&img, PALETTE[1]), "the outlier is not marked");
        // missing cells draw nothing; a grid that does not match its components is an error
        let img = plot(field(vec![f64::NAN, f64::NAN], vec![0.0, 0.0])).unwrap();
        assert!(!has(&img, PALETTE[2]) && !has(&img, PALETTE[1]));
        assert!(plot(field(vec![1.0], vec![1.0])).is_err());
    }
}
