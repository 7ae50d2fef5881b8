//! Figures rendered to SVG strings with plotters (SVG backend only: no fonts needed, text is
//! left to the browser).

use crate::{Error, Result};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

fn err(e: impl std::fmt::Display) -> Error {
    Error::format("figure", e)
}

/// Colours for successive series, chosen to stay distinguishable in print.
pub const PALETTE: [RGBColor; 9] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    // Appended (not inserted) so that charts with up to six series keep their colours and
    // bytes; 13.6.2's seven-line charts no longer repeat the first colour.
    RGBColor(140, 86, 75),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
];

/// What to draw in one cell of a grid figure.
#[derive(Debug, Clone, PartialEq)]
pub struct GridCell {
    /// Background colour.
    pub fill: RGBColor,
    /// Arrow direction as (dx, dy) in cell units, y pointing up; `None` for no arrow.
    pub arrow: Option<(f64, f64)>,
    /// Text under the arrow (e.g. `V=0.70`).
    pub label: String,
}

/// A rows × cols grid of cells (row 0 at the top) with arrows and labels, under `title`.
pub fn grid(rows: usize, cols: usize, title: &str, cells: &[GridCell]) -> Result<String> {
    // 90 px cells keep CliffWalking's 12 columns (1100 px) inside the book's column, so the
    // labels are shown at their size.
    const CELL: i32 = 90;
    const TOP: i32 = 40;
    const MARGIN: i32 = 10;
    let (w, h) = (
        cols as i32 * CELL + 2 * MARGIN,
        rows as i32 * CELL + TOP + MARGIN,
    );
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w as u32, h as u32)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let centre = Pos::new(HPos::Center, VPos::Center);
        let title_style = TextStyle::from(("sans-serif", 18).into_font())
            .color(&BLACK)
            .pos(centre);
        root.draw(&Text::new(title.to_string(), (w / 2, TOP / 2), title_style))
            .map_err(err)?;
        // A step above the axes' type: the values are what a grid figure is read for.
        let label_style = TextStyle::from(("sans-serif", AXIS_FONT + 1).into_font())
            .color(&BLACK)
            .pos(centre);
        for (i, cell) in cells.iter().enumerate().take(rows * cols) {
            let (r, c) = ((i / cols) as i32, (i % cols) as i32);
            let (x0, y0) = (MARGIN + c * CELL, TOP + r * CELL);
            root.draw(&Rectangle::new(
                [(x0, y0), (x0 + CELL, y0 + CELL)],
                cell.fill.filled(),
            ))
            .map_err(err)?;
            root.draw(&Rectangle::new(
                [(x0, y0), (x0 + CELL, y0 + CELL)],
                BLACK.stroke_width(1),
            ))
            .map_err(err)?;
            let (cx, cy) = (x0 + CELL / 2, y0 + CELL / 2);
            // On dark cells (the low end of the heat colours) black text and blue arrows
            // vanish: draw them white there. Light cells keep their colours.
            let dark = is_dark(cell.fill);
            let ink = if dark { WHITE } else { BLACK };
            if let Some((dx, dy)) = cell.arrow {
                // The arrow sits in the upper part of the cell, clear of the label under it.
                let len = f64::from(CELL) * 0.26;
                let (ex, ey) = ((dx * len) as i32, (-dy * len) as i32);
                let (from, to) = ((cx - ex, cy - 14 - ey), (cx + ex, cy - 14 + ey));
                // Blue arrows on white and pastel cells; on the saturated heat colours (teal,
                // green, yellow) blue has too little contrast, so black there.
                let ink = if dark {
                    WHITE
                } else if is_pastel(cell.fill) {
                    PALETTE[0]
                } else {
                    BLACK
                };
                let style = ink.stroke_width(3);
                root.draw(&PathElement::new(vec![from, to], style))
                    .map_err(err)?;
                // Arrow head: two short strokes back from the tip, at ±30°.
                let (ux, uy) = (f64::from(to.0 - from.0), f64::from(to.1 - from.1));
                let norm = (ux * ux + uy * uy).sqrt().max(1.0);
                let (ux, uy) = (ux / norm, uy / norm);
                for (s, c) in [(0.5f64, 0.866f64), (-0.5, 0.866)] {
                    let hx = -(ux * c - uy * s) * 12.0;
                    let hy = -(uy * c + ux * s) * 12.0;
                    let tip = (to.0 + hx as i32, to.1 + hy as i32);
                    root.draw(&PathElement::new(vec![to, tip], style))
                        .map_err(err)?;
                }
            }
            let ly = if cell.arrow.is_some() { cy + 26 } else { cy };
            root.draw(&Text::new(
                cell.label.clone(),
                (cx, ly),
                label_style.clone().color(&ink),
            ))
            .map_err(err)?;
        }
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// One line of a [`line_chart`], optionally with a shaded band (e.g. a 95% interval).
#[derive(Debug, Clone, PartialEq)]
pub struct Series {
    /// Legend entry.
    pub name: String,
    /// (x, y) points, in x order.
    pub points: Vec<(f64, f64)>,
    /// (x, low, high) band, drawn under the line.
    pub band: Option<Vec<(f64, f64, f64)>>,
}

/// A tick label with no trailing zeros ("1000", "0.5", "-0.15"), so that axes do not read
/// "1000.0": six significant digits below a million, whole numbers from a million to 9,999,999
/// (an axis of environment steps that ends at a million reads "1000000" like its other ticks,
/// not "1e6"), and scientific notation outside 1e-4 to 1e7.
pub fn tick_label(v: f64) -> String {
    if v == 0.0 {
        return "0".into();
    }
    let mag = v.abs().log10().floor() as i32;
    if !(-4..7).contains(&mag) {
        return format!("{v:e}");
    }
    let decimals = (5 - mag).max(0) as usize;
    let s = format!("{v:.decimals$}");
    let s = if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    };
    if s == "-0" { "0".into() } else { s }
}

/// A tick label on an axis spanning `span`: a tick within a billionth of the span of zero is
/// zero (the tick generator's float arithmetic leaves values such as -1.1e-16 there).
pub fn axis_tick_label(v: f64, span: f64) -> String {
    if v.abs() <= span.abs() * 1e-9 {
        return "0".into();
    }
    tick_label(v)
}

/// Tick positions for a logarithmic axis over [lo, hi] (both > 0): 1, 2 and 5 times each power
/// of ten inside the range, or only the powers of ten when that would give more than 12 ticks,
/// or 1 to 9 times them when it would give fewer than 4. (Plotters' own log axis labels only
/// the powers of ten and, over less than a decade or two, leaves the lower part unlabelled.)
pub fn log_ticks(lo: f64, hi: f64) -> Vec<f64> {
    if !(lo > 0.0 && hi >= lo && hi.is_finite()) {
        return Vec::new();
    }
    let in_range = |v: f64| v >= lo * (1.0 - 1e-9) && v <= hi * (1.0 + 1e-9);
    let ticks = |mantissas: &[f64]| -> Vec<f64> {
        let (e0, e1) = (lo.log10().floor() as i32, hi.log10().ceil() as i32);
        (e0..=e1)
            .flat_map(|e| mantissas.iter().map(move |m| m * 10f64.powi(e)))
            .filter(|&v| in_range(v))
            .collect()
    };
    let sparse = ticks(&[1.0, 2.0, 5.0]);
    if sparse.len() > 12 {
        ticks(&[1.0])
    } else if sparse.len() < 4 {
        ticks(&[1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0])
    } else {
        sparse
    }
}

/// Font size (plotters' units; the SVG gets 1/1.24 of it in px) of tick labels and legends:
/// 14 gives 11.3 px, readable at the chart's natural width, which fits the book's column.
const AXIS_FONT: u32 = 14;
/// Height of one row of the legend strip under a [`line_chart`] (px).
const LEGEND_ROW: u32 = 24;
/// Width of the book's text column (px), `--content-max-width` in book/theme/rlbook.css: a
/// wider figure is shown scaled down to it.
pub const COLUMN_PX: u32 = 1150;
/// Width of the chart (px); the legend wraps at it.
const CHART_W: u32 = 720;
/// Height of the plotting part of a [`line_chart`] (px).
const CHART_H: u32 = 420;

/// Legend entries laid out left to right in rows under the chart: (row, x offset) per entry.
/// Widths are estimated from the name (about 7 px per character at the legend's font).
fn legend_layout(names: &[&str]) -> Vec<(u32, u32)> {
    let (mut row, mut x) = (0u32, 70u32);
    names
        .iter()
        .map(|n| {
            let w = 34 + 8 * n.chars().count() as u32 + 18;
            if x + w > CHART_W - 10 && x > 70 {
                row += 1;
                x = 70;
            }
            let at = (row, x);
            x += w;
            at
        })
        .collect()
}

/// A line chart of `series` with axis labels (units belong in the labels). With more than one
/// series, the legend is a strip under the chart, so it never covers the data.
pub fn line_chart(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    log_y: bool,
) -> Result<String> {
    chart(
        title,
        x_label,
        y_label,
        series,
        log_y,
        false,
        &Look::default(),
    )
}

/// How a [`line_chart_with`] draws its series beyond the defaults.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Look {
    /// A marker at every point, for charts where a series can hold a single point (a line
    /// through one point draws nothing).
    pub markers: bool,
    /// The family (0, 1, 2, …) of each series, where series come in families (TD(0) at several
    /// step sizes against MC at several): each family keeps one hue, its members going from
    /// dark to light, and one dash pattern (solid, dashed, dotted, then again). Empty: every
    /// series its own colour of [`PALETTE`], all solid.
    pub families: Vec<usize>,
    /// The series drawn as a faint trace (thin, 35% opaque) under the others: a single seed's
    /// noisy curve beside means over seeds, which at full strength would hide them.
    pub faint: Vec<usize>,
    /// Values the vertical axis reaches whether or not a series does: a limit or threshold
    /// the caption names (a clip above which points are left out), so the reader sees where it
    /// lies against the curves.
    pub reach: Vec<f64>,
}

/// The line style of series `i` under `look`: `width` px wide (at least 2), a faint series 1 px
/// thinner.
fn series_style(i: usize, look: &Look, width: u32) -> ShapeStyle {
    let color = series_color(i, look);
    if look.faint.contains(&i) {
        color.mix(0.35).stroke_width(width - 1)
    } else {
        color.stroke_width(width)
    }
}

/// A [`line_chart`] drawn with `look`.
pub fn line_chart_with(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    log_y: bool,
    look: &Look,
) -> Result<String> {
    if !look.families.is_empty() && look.families.len() != series.len() {
        return Err(err(format!(
            "{title}: {} families for {} series",
            look.families.len(),
            series.len()
        )));
    }
    chart(title, x_label, y_label, series, log_y, false, look)
}

/// The colour of series `i` under `look`: its place in [`PALETTE`], or its family's hue
/// lightened by its rank within the family.
fn series_color(i: usize, look: &Look) -> RGBColor {
    let Some(&family) = look.families.get(i) else {
        return PALETTE[i % PALETTE.len()];
    };
    let rank = look.families[..i].iter().filter(|&&f| f == family).count();
    let size = look.families.iter().filter(|&&f| f == family).count();
    let RGBColor(r, g, b) = PALETTE[family % PALETTE.len()];
    // The lightest member is 55% of the way to white: still visible on the white ground.
    let t = if size > 1 {
        0.55 * rank as f64 / (size - 1) as f64
    } else {
        0.0
    };
    let lighten = |c: u8| (f64::from(c) + (255.0 - f64::from(c)) * t).round() as u8;
    RGBColor(lighten(r), lighten(g), lighten(b))
}

/// The dash pattern of series `i` under `look` (dash and gap in px), `None` for solid.
fn series_dash(i: usize, look: &Look) -> Option<(u32, u32)> {
    match look.families.get(i).map(|f| f % 3) {
        Some(1) => Some((9, 5)),
        Some(2) => Some((2, 4)),
        _ => None,
    }
}

/// A [`line_chart`] over a count (record 1, 2, 3, ...): x ticks at whole numbers only, and a
/// marker at every point, since such charts often have only a few.
pub fn line_chart_counted(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
) -> Result<String> {
    chart(
        title,
        x_label,
        y_label,
        series,
        false,
        true,
        &Look::default(),
    )
}

fn chart(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    log_y: bool,
    counted: bool,
    look: &Look,
) -> Result<String> {
    let xs = series.iter().flat_map(|s| s.points.iter().map(|p| p.0));
    let (x0, x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
        (a.min(x), b.max(x))
    });
    let ys = series.iter().flat_map(|s| {
        s.points
            .iter()
            .map(|p| p.1)
            .chain(s.band.iter().flatten().flat_map(|b| [b.1, b.2]))
    });
    let (mut y0, mut y1) = ys
        .filter(|y| y.is_finite() && (!log_y || *y > 0.0))
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
            (a.min(y), b.max(y))
        });
    if !(x0.is_finite() && y0.is_finite()) {
        return Err(err(format!("{title}: nothing to plot")));
    }
    for &v in &look.reach {
        if v.is_finite() && (!log_y || v > 0.0) {
            (y0, y1) = (y0.min(v), y1.max(v));
        }
    }
    if y0 == y1 {
        y0 -= 1.0;
        y1 += 1.0;
    }
    let pad = if log_y { 0.0 } else { (y1 - y0) * 0.05 };
    let names: Vec<&str> = series.iter().map(|s| s.name.as_str()).collect();
    let layout = if series.len() > 1 {
        legend_layout(&names)
    } else {
        Vec::new()
    };
    let legend_h = layout
        .last()
        .map_or(0, |&(row, _)| (row + 1) * LEGEND_ROW + 8);
    let mut svg = String::new();
    {
        let root =
            SVGBackend::with_string(&mut svg, (CHART_W, CHART_H + legend_h)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let (plot_area, legend_area) = root.split_vertically(CHART_H);
        let mut builder = ChartBuilder::on(&plot_area);
        builder
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .margin_right(24)
            .x_label_area_size(40)
            .y_label_area_size(70);
        let x_tick = |x: &f64| axis_tick_label(*x, x1 - x0);
        let y_tick = |y: &f64| axis_tick_label(*y, y1 - y0);
        // Over a count, only whole numbers get a label.
        let x_count_tick = |x: &f64| {
            if x.fract() == 0.0 {
                axis_tick_label(*x, x1 - x0)
            } else {
                String::new()
            }
        };
        macro_rules! draw {
            ($chart:expr) => {{
                let mut chart = $chart;
                let mut mesh = chart.configure_mesh();
                mesh.x_desc(x_label)
                    .y_desc(y_label)
                    .x_label_style(("sans-serif", AXIS_FONT))
                    .y_label_style(("sans-serif", AXIS_FONT))
                    .axis_desc_style(("sans-serif", AXIS_FONT + 1))
                    .x_label_formatter(&x_tick)
                    .y_label_formatter(&y_tick);
                if counted {
                    // One label per whole number (plotters would otherwise put ten between two
                    // records), no fine grid between them.
                    mesh.x_labels((x1 - x0).round() as usize + 1)
                        .x_max_light_lines(0)
                        .x_label_formatter(&x_count_tick);
                }
                mesh.draw().map_err(err)?;
                // Every band first, then every line, so that no band hides a line; lines go
                // from the longest series to the shortest, so that a variant that ran fewer
                // steps is drawn over the ones it overlaps.
                for (i, s) in series.iter().enumerate() {
                    let color = series_color(i, look);
                    if let Some(band) = &s.band {
                        // On a log axis, an end at or below zero has no place: it is drawn on
                        // the axis floor (the smallest positive value plotted).
                        let end = |y: f64| if log_y { y.max(y0) } else { y };
                        let mut poly: Vec<(f64, f64)> =
                            band.iter().map(|b| (b.0, end(b.2))).collect();
                        poly.extend(band.iter().rev().map(|b| (b.0, end(b.1))));
                        chart
                            .draw_series(std::iter::once(Polygon::new(
                                poly,
                                color.mix(0.2).filled(),
                            )))
                            .map_err(err)?;
                    }
                }
                let mut by_length: Vec<usize> = (0..series.len()).collect();
                by_length.sort_by_key(|&i| {
                    (
                        !look.faint.contains(&i),
                        std::cmp::Reverse(series[i].points.len()),
                    )
                });
                for i in by_length {
                    let s = &series[i];
                    let color = series_color(i, look);
                    let pts = s.points.iter().copied().filter(|p| !log_y || p.1 > 0.0);
                    let style = series_style(i, look, 2);
                    match series_dash(i, look) {
                        None => chart
                            .draw_series(LineSeries::new(pts.clone(), style))
                            .map_err(err)?,
                        Some((dash, gap)) => chart
                            .draw_series(DashedLineSeries::new(pts.clone(), dash, gap, style))
                            .map_err(err)?,
                    };
                    if counted || look.markers {
                        chart
                            .draw_series(pts.map(|p| Circle::new(p, 3, color.filled())))
                            .map_err(err)?;
                    }
                }
            }};
        }
        if log_y {
            draw!(
                builder
                    .build_cartesian_2d(
                        x0..x1,
                        (y0..y1).log_scale().with_key_points(log_ticks(y0, y1)),
                    )
                    .map_err(err)?
            );
        } else {
            draw!(
                builder
                    .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
                    .map_err(err)?
            );
        }
        let text = TextStyle::from(("sans-serif", AXIS_FONT).into_font())
            .color(&BLACK)
            .pos(Pos::new(HPos::Left, VPos::Center));
        for (i, &(row, x)) in layout.iter().enumerate() {
            let color = series_color(i, look);
            let (x, y) = (x as i32, (row * LEGEND_ROW + LEGEND_ROW / 2 + 4) as i32);
            // The legend's sample shows the series' dash pattern too.
            let (dash, gap) = series_dash(i, look).map_or((26, 0), |(d, g)| (d as i32, g as i32));
            let mut x0 = x;
            while x0 < x + 26 {
                let x1 = (x0 + dash).min(x + 26);
                legend_area
                    .draw(&PathElement::new(
                        vec![(x0, y), (x1, y)],
                        series_style(i, look, 3),
                    ))
                    .map_err(err)?;
                x0 = x1 + gap.max(1);
            }
            if look.markers {
                legend_area
                    .draw(&Circle::new((x + 13, y), 3, color.filled()))
                    .map_err(err)?;
            }
            legend_area
                .draw(&Text::new(names[i].to_string(), (x + 32, y), text.clone()))
                .map_err(err)?;
        }
        root.present().map_err(err)?;
    }
    Ok(svg)
}

/// Clamps every point and band of `series` to at least `floor`, so that a chart's y-range
/// shows the region the text discusses (early episodes far below it sit on the lower edge).
pub fn clip_below(series: &mut [Series], floor: f64) {
    for s in series {
        for p in &mut s.points {
            p.1 = p.1.max(floor);
        }
        for b in s.band.iter_mut().flatten() {
            b.1 = b.1.max(floor);
            b.2 = b.2.max(floor);
        }
    }
}

/// Relative luminance of `c` (Rec. 709 weights), 0 to 255.
fn luminance(c: RGBColor) -> f64 {
    let RGBColor(r, g, b) = c;
    0.2126 * f64::from(r) + 0.7152 * f64::from(g) + 0.0722 * f64::from(b)
}

/// Whether `c` is white or a pale tint (every channel high), on which blue stands out.
fn is_pastel(c: RGBColor) -> bool {
    let RGBColor(r, g, b) = c;
    r.min(g).min(b) > 150
}

/// Whether text on `c` should be light: relative luminance below 0.4.
fn is_dark(c: RGBColor) -> bool {
    luminance(c) < 0.4 * 255.0
}

/// A perceptually ordered colour for `t` ∈ [0, 1] (dark purple → blue → green → yellow, by
/// linear interpolation between five anchor colours), for value heatmaps.
pub fn heat_color(t: f64) -> RGBColor {
    const ANCHORS: [(f64, f64, f64); 5] = [
        (68.0, 1.0, 84.0),
        (59.0, 82.0, 139.0),
        (33.0, 145.0, 140.0),
        (94.0, 201.0, 98.0),
        (253.0, 231.0, 37.0),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let pos = t * (ANCHORS.len() - 1) as f64;
    let i = (pos.floor() as usize).min(ANCHORS.len() - 2);
    let f = pos - i as f64;
    let (a, b) = (ANCHORS[i], ANCHORS[i + 1]);
    let mix = |x: f64, y: f64| (x + (y - x) * f).round() as u8;
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// One panel of a [`heatmaps`] figure: a grid of coloured cells with optional text.
#[derive(Debug, Clone, PartialEq)]
pub struct HeatPanel {
    /// Panel title.
    pub title: String,
    /// Labels of the columns, left to right.
    pub x_ticks: Vec<String>,
    /// Labels of the rows, top to bottom.
    pub y_ticks: Vec<String>,
    /// Cell values, `values[row][col]`, row 0 at the top; NaN draws a grey cell.
    pub values: Vec<Vec<f64>>,
    /// Text in each cell (same shape as `values`, or empty for none).
    pub labels: Vec<Vec<String>>,
    /// The value drawn in the first palette colour (blue).
    pub low: f64,
    /// The value drawn in the last palette colour (red); values in between blend through white.
    pub high: f64,
}

fn diverging(x: f64, low: f64, high: f64) -> RGBColor {
    if !x.is_finite() {
        return RGBColor(200, 200, 200);
    }
    let t = if high > low {
        ((x - low) / (high - low)).clamp(0.0, 1.0)
    } else {
        0.5
    };
    let mix = |a: u8, b: u8, u: f64| (f64::from(a) + (f64::from(b) - f64::from(a)) * u) as u8;
    let (blue, white, red) = (
        (59u8, 110u8, 180u8),
        (255u8, 255u8, 255u8),
        (200u8, 60u8, 50u8),
    );
    if t < 0.5 {
        let u = t * 2.0;
        RGBColor(
            mix(blue.0, white.0, u),
            mix(blue.1, white.1, u),
            mix(blue.2, white.2, u),
        )
    } else {
        let u = (t - 0.5) * 2.0;
        RGBColor(
            mix(white.0, red.0, u),
            mix(white.1, red.1, u),
            mix(white.2, red.2, u),
        )
    }
}

/// Panels of heatmaps side by side under one `title`, with axis labels `x_label` (under each
/// panel) and `y_label` (left of each panel).
pub fn heatmaps(title: &str, x_label: &str, y_label: &str, panels: &[HeatPanel]) -> Result<String> {
    const CELL: i32 = 34;
    const TOP: i32 = 60;
    const LEFT: i32 = 70;
    const GAP: i32 = 30;
    let cols = panels.iter().map(|p| p.x_ticks.len()).max().unwrap_or(0) as i32;
    let rows = panels.iter().map(|p| p.y_ticks.len()).max().unwrap_or(0) as i32;
    if panels.is_empty() || cols == 0 || rows == 0 {
        return Err(err(format!("{title}: nothing to plot")));
    }
    let panel_w = LEFT + cols * CELL + GAP;
    let (w, h) = (panel_w * panels.len() as i32 + 10, TOP + rows * CELL + 60);
    // A figure wider than the book's column is scaled down to it: size the type so that it is
    // still at least 11 px there.
    let shrink = (f64::from(w as u32) / f64::from(COLUMN_PX)).max(1.0);
    let size = |base: f64| (base * shrink).ceil();
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (w as u32, h as u32)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let centre = Pos::new(HPos::Center, VPos::Center);
        let big = TextStyle::from(("sans-serif", size(18.0)).into_font())
            .color(&BLACK)
            .pos(centre);
        let small = TextStyle::from(("sans-serif", size(14.0)).into_font())
            .color(&BLACK)
            .pos(centre);
        let mid = TextStyle::from(("sans-serif", size(15.0)).into_font())
            .color(&BLACK)
            .pos(centre);
        root.draw(&Text::new(title.to_string(), (w / 2, 16), big))
            .map_err(err)?;
        for (k, p) in panels.iter().enumerate() {
            let x0 = k as i32 * panel_w + LEFT;
            root.draw(&Text::new(
                p.title.clone(),
                (x0 + p.x_ticks.len() as i32 * CELL / 2, TOP - 22),
                mid.clone(),
            ))
            .map_err(err)?;
            for (r, row) in p.values.iter().enumerate() {
                for (c, &v) in row.iter().enumerate() {
                    let (cx, cy) = (x0 + c as i32 * CELL, TOP + r as i32 * CELL);
                    root.draw(&Rectangle::new(
                        [(cx, cy), (cx + CELL, cy + CELL)],
                        diverging(v, p.low, p.high).filled(),
                    ))
                    .map_err(err)?;
                    root.draw(&Rectangle::new(
                        [(cx, cy), (cx + CELL, cy + CELL)],
                        RGBColor(120, 120, 120).stroke_width(1),
                    ))
                    .map_err(err)?;
                    if let Some(l) = p.labels.get(r).and_then(|lr| lr.get(c)) {
                        root.draw(&Text::new(
                            l.clone(),
                            (cx + CELL / 2, cy + CELL / 2),
                            small.clone(),
                        ))
                        .map_err(err)?;
                    }
                }
            }
            for (c, t) in p.x_ticks.iter().enumerate() {
                root.draw(&Text::new(
                    t.clone(),
                    (
                        x0 + c as i32 * CELL + CELL / 2,
                        TOP + p.y_ticks.len() as i32 * CELL + 10,
                    ),
                    small.clone(),
                ))
                .map_err(err)?;
            }
            for (r, t) in p.y_ticks.iter().enumerate() {
                root.draw(&Text::new(
                    t.clone(),
                    (x0 - 12, TOP + r as i32 * CELL + CELL / 2),
                    small.clone(),
                ))
                .map_err(err)?;
            }
            root.draw(&Text::new(
                x_label.to_string(),
                (
                    x0 + p.x_ticks.len() as i32 * CELL / 2,
                    TOP + p.y_ticks.len() as i32 * CELL + 32,
                ),
                mid.clone(),
            ))
            .map_err(err)?;
            // Turned on its side left of the tick labels, so that it never runs into them.
            root.draw(&Text::new(
                y_label.to_string(),
                (x0 - 50, TOP + p.y_ticks.len() as i32 * CELL / 2),
                mid.clone()
                    .transform(plotters::style::FontTransform::Rotate270),
            ))
            .map_err(err)?;
        }
        root.present().map_err(err)?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn families_keep_one_hue_dark_to_light_and_one_dash_pattern() {
        let look = Look {
            markers: false,
            families: vec![0, 0, 0, 1, 1],
            ..Default::default()
        };
        assert_eq!(series_color(0, &look), PALETTE[0]);
        assert_eq!(series_color(3, &look), PALETTE[1]);
        let (RGBColor(r0, _, _), RGBColor(r2, _, _)) =
            (series_color(0, &look), series_color(2, &look));
        assert!(r2 > r0, "the last member of a family is the lightest");
        assert_eq!(series_dash(0, &look), None);
        assert_eq!(series_dash(4, &look), Some((9, 5)));
        // Without families every series keeps its own palette colour, solid.
        let plain = Look::default();
        assert_eq!(series_color(3, &plain), PALETTE[3]);
        assert_eq!(series_dash(3, &plain), None);
        let one = Series {
            name: "one point".into(),
            points: vec![(1.0, 2.0)],
            band: None,
        };
        let two = Series {
            name: "two".into(),
            points: vec![(0.0, 1.0), (2.0, 3.0)],
            band: None,
        };
        let marked = line_chart_with(
            "t",
            "x",
            "y",
            &[one.clone(), two.clone()],
            false,
            &Look {
                markers: true,
                families: Vec::new(),
                ..Default::default()
            },
        )
        .unwrap();
        let unmarked = line_chart("t", "x", "y", &[one, two], false).unwrap();
        assert!(
            marked.matches("<circle").count() >= 3,
            "a marker at each point"
        );
        assert_eq!(unmarked.matches("<circle").count(), 0);
        assert!(
            line_chart_with("t", "x", "y", &[], false, &look).is_err(),
            "a family per series"
        );
    }

    fn banded(name: &str, n: usize, level: f64, low: f64) -> Series {
        Series {
            name: name.to_string(),
            points: (0..n).map(|t| (t as f64, level)).collect(),
            band: Some((0..n).map(|t| (t as f64, low, 2.0 * level)).collect()),
        }
    }

    #[test]
    fn bands_never_cover_lines_and_short_series_are_drawn_last() {
        let series = [
            banded("long", 40, 100.0, 50.0),
            banded("short", 10, 80.0, 40.0),
        ];
        let svg = line_chart("t", "x", "y", &series, false).unwrap();
        // Series lines are the polylines of stroke width 2 (axes and ticks are thinner).
        let lines: Vec<(usize, usize)> = svg
            .match_indices("<polyline")
            .filter_map(|(i, _)| {
                let element = &svg[i..i + svg[i..].find("/>").unwrap()];
                element
                    .contains("stroke-width=\"2\"")
                    .then(|| (i, element.matches(',').count()))
            })
            .collect();
        let last_band = svg.rfind("<polygon").unwrap();
        assert!(last_band < lines[0].0, "a band is drawn over a line");
        // The short series' line (10 points) comes after the long one's (40 points).
        let lengths: Vec<usize> = lines.iter().map(|l| l.1).collect();
        assert_eq!(lengths, vec![40, 10]);
    }

    #[test]
    fn a_faint_series_is_thin_translucent_and_under_the_others() {
        let series = [
            banded("mean", 10, 80.0, 40.0),
            banded("seed 0", 40, 100.0, 50.0),
        ];
        let look = Look {
            faint: vec![1],
            ..Default::default()
        };
        let svg = line_chart_with("t", "x", "y", &series, false, &look).unwrap();
        let faint = svg.find("opacity=\"0.35\" stroke=\"#D62728\" stroke-width=\"1\"");
        let mean = svg.find("opacity=\"1\" stroke=\"#1F77B4\" stroke-width=\"2\"");
        // Longer, but faint: drawn before the mean, so the mean lies on top.
        assert!(faint.unwrap() < mean.unwrap(), "{svg}");
        let plain = line_chart("t", "x", "y", &series, false).unwrap();
        assert!(!plain.contains("opacity=\"0.35\" stroke=\"#D62728\""));
    }

    #[test]
    fn the_axis_reaches_a_declared_value_beyond_the_data() {
        let s = [banded("a", 10, 0.3, 0.2), banded("b", 10, 0.4, 0.25)];
        let reach = Look {
            reach: vec![1.5],
            ..Default::default()
        };
        let plain = line_chart("t", "x", "y", &s, false).unwrap();
        let reached = line_chart_with("t", "x", "y", &s, false, &reach).unwrap();
        // The data end at 0.8 (b's band); a tick at 1.4 exists only on the axis that reaches 1.5.
        assert!(
            !plain.contains("\n1.4\n") && reached.contains("\n1.4\n"),
            "{reached}"
        );
        assert_eq!(
            line_chart_with("t", "x", "y", &s, false, &Look::default()).unwrap(),
            plain,
            "no reach, no change"
        );
    }

    #[test]
    fn a_band_reaching_zero_on_a_log_axis_is_drawn_to_the_floor() {
        let series = [
            banded("loss", 20, 1000.0, -500.0),
            banded("other", 20, 300.0, 200.0),
        ];
        let svg = line_chart("t", "x", "y", &series, true).unwrap();
        let (bottom, _) = svg
            .match_indices("<polygon")
            .map(|(i, _)| &svg[i..i + svg[i..].find("/>").unwrap()])
            .flat_map(|p| {
                let pts = &p[p.find("points=\"").unwrap() + 8..];
                let pts = &pts[..pts.find('"').unwrap()];
                pts.split(' ')
                    .filter(|xy| !xy.is_empty())
                    .map(|xy| xy.split(',').nth(1).unwrap().parse::<f64>().unwrap())
                    .collect::<Vec<_>>()
            })
            .fold((f64::NEG_INFINITY, 0), |(m, k), y| (m.max(y), k + 1));
        // Every band vertex is a finite pixel row inside the chart (no stroke to -∞).
        assert!(
            bottom.is_finite() && bottom <= f64::from(CHART_H),
            "{bottom}"
        );
    }

    #[test]
    fn log_ticks_label_every_decade_in_range() {
        assert_eq!(
            log_ticks(8.0, 1100.0),
            vec![10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1000.0]
        );
        // Many decades: powers of ten only.
        assert_eq!(log_ticks(1e-3, 1e3).len(), 7);
        // Less than a decade: every integer multiple inside.
        assert_eq!(log_ticks(120.0, 480.0), vec![200.0, 300.0, 400.0]);
        assert!(log_ticks(0.0, 1.0).is_empty());
    }

    #[test]
    fn dark_cells_get_light_ink() {
        assert!(is_dark(heat_color(0.0)));
        assert!(!is_dark(heat_color(1.0)));
        assert!(!is_dark(WHITE));
    }

    #[test]
    fn tick_labels_are_plain_numbers() {
        assert_eq!(tick_label(1000.0), "1000");
        assert_eq!(tick_label(-0.15), "-0.15");
        assert_eq!(tick_label(0.30000000000000004), "0.3");
        assert_eq!(tick_label(2.5), "2.5");
        assert_eq!(tick_label(-0.0), "0");
        assert_eq!(tick_label(20000.0), "20000");
        assert_eq!(tick_label(500000.0), "500000");
        assert_eq!(tick_label(1e6), "1000000");
        assert_eq!(tick_label(1.5e7), "1.5e7");
        assert_eq!(tick_label(1e-7), "1e-7");
        // Float noise at zero on an axis from -1 to 1 is zero, a small tick on a tiny axis is not.
        assert_eq!(axis_tick_label(-1.1102230246251565e-16, 2.0), "0");
        assert_eq!(axis_tick_label(1e-7, 1e-6), "1e-7");
    }

    #[test]
    fn legends_wrap_inside_the_chart_and_sit_under_it() {
        let names = ["a fairly long series name"; 5];
        let layout = legend_layout(&names);
        assert!(layout.iter().all(|&(_, x)| x < CHART_W));
        assert!(
            layout.last().unwrap().0 >= 1,
            "five long names need two rows"
        );
        let s = Series {
            name: "x".into(),
            points: vec![(0.0, 0.0), (1.0, 1.0)],
            band: None,
        };
        let one = line_chart("t", "x", "y", std::slice::from_ref(&s), false).unwrap();
        let two = line_chart("t", "x", "y", &[s.clone(), s], false).unwrap();
        assert!(one.contains(&format!("height=\"{CHART_H}\"")));
        assert!(two.contains(&format!("height=\"{}\"", CHART_H + LEGEND_ROW + 8)));
    }
}
