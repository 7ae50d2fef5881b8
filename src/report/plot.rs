//! Figures rendered to SVG strings with plotters (SVG backend only: no fonts needed, text is
//! left to the browser).

use crate::{Error, Result};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

fn err(e: impl std::fmt::Display) -> Error {
    Error::format("figure", e)
}

/// Colours for successive series, chosen to stay distinguishable in print.
pub const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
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
    const CELL: i32 = 110;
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
        let title_style = TextStyle::from(("sans-serif", 16).into_font())
            .color(&BLACK)
            .pos(centre);
        root.draw(&Text::new(title.to_string(), (w / 2, TOP / 2), title_style))
            .map_err(err)?;
        let label_style = TextStyle::from(("sans-serif", 14).into_font())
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
            if let Some((dx, dy)) = cell.arrow {
                let len = f64::from(CELL) * 0.3;
                let (ex, ey) = ((dx * len) as i32, (-dy * len) as i32);
                let (from, to) = ((cx - ex, cy - 12 - ey), (cx + ex, cy - 12 + ey));
                let style = PALETTE[0].stroke_width(3);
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
            let ly = if cell.arrow.is_some() { cy + 28 } else { cy };
            root.draw(&Text::new(
                cell.label.clone(),
                (cx, ly),
                label_style.clone(),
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

/// A line chart of `series` with axis labels (units belong in the labels).
pub fn line_chart(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[Series],
    log_y: bool,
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
    if y0 == y1 {
        y0 -= 1.0;
        y1 += 1.0;
    }
    let pad = if log_y { 0.0 } else { (y1 - y0) * 0.05 };
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (720, 420)).into_drawing_area();
        root.fill(&WHITE).map_err(err)?;
        let mut builder = ChartBuilder::on(&root);
        builder
            .caption(title, ("sans-serif", 18))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70);
        macro_rules! draw {
            ($chart:expr) => {{
                let mut chart = $chart;
                chart
                    .configure_mesh()
                    .x_desc(x_label)
                    .y_desc(y_label)
                    .draw()
                    .map_err(err)?;
                for (i, s) in series.iter().enumerate() {
                    let color = PALETTE[i % PALETTE.len()];
                    if let Some(band) = &s.band {
                        let mut poly: Vec<(f64, f64)> = band.iter().map(|b| (b.0, b.2)).collect();
                        poly.extend(band.iter().rev().map(|b| (b.0, b.1)));
                        chart
                            .draw_series(std::iter::once(Polygon::new(
                                poly,
                                color.mix(0.2).filled(),
                            )))
                            .map_err(err)?;
                    }
                    let pts = s.points.iter().copied().filter(|p| !log_y || p.1 > 0.0);
                    chart
                        .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                        .map_err(err)?
                        .label(s.name.clone())
                        .legend(move |(x, y)| {
                            PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                        });
                }
                if series.len() > 1 {
                    chart
                        .configure_series_labels()
                        .background_style(WHITE.mix(0.8))
                        .border_style(BLACK)
                        .draw()
                        .map_err(err)?;
                }
            }};
        }
        if log_y {
            draw!(
                builder
                    .build_cartesian_2d(x0..x1, (y0..y1).log_scale())
                    .map_err(err)?
            );
        } else {
            draw!(
                builder
                    .build_cartesian_2d(x0..x1, (y0 - pad)..(y1 + pad))
                    .map_err(err)?
            );
        }
        root.present().map_err(err)?;
    }
    Ok(svg)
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
