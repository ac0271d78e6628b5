//! The SVG of one plot: plotters' SVG backend drawing a figure's lines, limit lines, marks and
//! legend, with the axes padded so that a flat line or a lone point still has a range.

use crate::html::{Decor, Line};
use plotters::prelude::*;
use plotters::prelude::{DashedLineSeries, Text};
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::IntoFont;

/// A range around `lo..hi` with a margin, never empty or non-finite.
fn padded(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) || lo > hi {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    if span < 1e-9 * lo.abs().max(1.0) {
        return (lo - 1.0, hi + 1.0);
    }
    (lo - 0.05 * span, hi + 0.05 * span)
}

/// An axis label: [`short`].
fn tick(v: &f64) -> String {
    short(*v)
}

/// A number for an axis label or a sentence: at most three decimals, no trailing zeros, no
/// `-0`, a true minus sign.
pub(crate) fn short(v: f64) -> String {
    let s = format!("{v:.3}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.replace('-', "−")
    }
}

/// The plot as SVG, drawn with plotters' SVG backend (it escapes the text it writes).
pub(crate) fn svg(
    y_desc: &str,
    (w, h): (u32, u32),
    lines: &[Line],
    decor: &Decor,
) -> Result<String, String> {
    let pts = || lines.iter().flat_map(|l| l.points.iter());
    let (x0, x1) = match decor.x_range {
        Some(r) => r,
        None => pts().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| {
            (a.min(p.0), b.max(p.0))
        }),
    };
    let (y0, y1) = match decor.y_range {
        Some(r) => r,
        None => pts()
            .map(|p| p.1)
            .chain(decor.levels.iter().map(|l| l.at))
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| {
                (a.min(y), b.max(y))
            }),
    };
    let (x0, x1) = if x0.is_finite() && x1 > x0 {
        (x0, x1)
    } else {
        padded(x0, x1)
    };
    let (y0, y1) = match decor.y_range {
        Some((a, b)) if a.is_finite() && b > a => (a, b),
        _ => padded(y0, y1),
    };
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let mut chart = ChartBuilder::on(&root)
            .margin_top(12)
            .margin_right(24)
            .margin_left(8)
            .margin_bottom(6)
            .x_label_area_size(52)
            .y_label_area_size(86)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| e.to_string())?;
        let grid = RGBColor(0xDD, 0xDD, 0xDD);
        let fine = RGBColor(0xF2, 0xF2, 0xF2);
        let axis = RGBColor(0x44, 0x44, 0x44);
        chart
            .configure_mesh()
            .x_desc("Time (s)")
            .y_desc(y_desc)
            .x_labels(if w > 800 { 14 } else { 7 })
            .y_labels(if h > 360 { 10 } else { 6 })
            .label_style(("sans-serif", 17, &axis))
            .axis_desc_style(("sans-serif", 19, &axis))
            .axis_style(axis)
            .x_label_formatter(&tick)
            .y_label_formatter(&tick)
            .bold_line_style(grid)
            .light_line_style(fine)
            .draw()
            .map_err(|e| e.to_string())?;
        if y0 < 0.0 && y1 > 0.0 {
            chart
                .draw_series(LineSeries::new([(x0, 0.0), (x1, 0.0)], axis.mix(0.6)))
                .map_err(|e| e.to_string())?;
        }
        for l in lines {
            let style = l.colour.stroke_width(l.width);
            chart
                .draw_series(LineSeries::new(
                    l.points
                        .iter()
                        .filter(|p| (x0..=x1).contains(&p.0))
                        .map(|p| (p.0, p.1.clamp(y0, y1))),
                    style,
                ))
                .map_err(|e| e.to_string())?;
        }
        let label_font = |c: RGBColor, pos: Pos| ("sans-serif", 15).into_font().color(&c).pos(pos);
        let mut placed: Vec<(f64, bool)> = Vec::new();
        for lv in decor.levels.iter().filter(|l| (y0..=y1).contains(&l.at)) {
            chart
                .draw_series(DashedLineSeries::new(
                    [(x0, lv.at), (x1, lv.at)],
                    8,
                    5,
                    lv.colour.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?;
            // A label close to one already written goes to the other end of its line.
            let close = placed
                .iter()
                .filter(|(at, _)| (lv.at - at).abs() < 0.06 * (y1 - y0))
                .count();
            let left = close % 2 == 1;
            placed.push((lv.at, left));
            let (x, h) = if left {
                (x0, HPos::Left)
            } else {
                (x1, HPos::Right)
            };
            chart
                .draw_series(std::iter::once(Text::new(
                    format!(" {} ", lv.label),
                    (x, lv.at),
                    label_font(lv.colour, Pos::new(h, VPos::Bottom)),
                )))
                .map_err(|e| e.to_string())?;
        }
        // Labels of marks close together are staggered down so they do not overwrite each
        // other.
        let mut last_label: Option<f64> = None;
        let mut row = 0u32;
        for m in decor.marks.iter().filter(|m| (x0..=x1).contains(&m.at)) {
            chart
                .draw_series(DashedLineSeries::new(
                    [(m.at, y0), (m.at, y1)],
                    6,
                    4,
                    m.colour.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?;
            if m.label.is_empty() {
                continue;
            }
            let near = last_label.is_some_and(|t| (m.at - t).abs() < 0.12 * (x1 - x0));
            row = if near { (row + 1) % 4 } else { 0 };
            last_label = Some(m.at);
            let y = y1 - (y1 - y0) * (0.01 + 0.07 * f64::from(row));
            chart
                .draw_series(std::iter::once(Text::new(
                    format!(" {}", m.label),
                    (m.at, y),
                    label_font(m.colour, Pos::new(HPos::Left, VPos::Top)),
                )))
                .map_err(|e| e.to_string())?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(buf)
}
