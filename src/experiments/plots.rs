//! SVG charts of the grasp and insertion experiments (plotters' SVG backend): grouped bars per engine pose,
//! signed scatter of estimate deviations on equal axes, and time histories of estimates per axis in panels
//! (the charts in `report::charts` start their axes at 0).

use plotters::prelude::*;

use crate::report::charts::series_colour as colour;

/// The (lo, hi) of finite values, padded by 8 % (and at least `min_span`), for an axis range.
fn span(values: impl Iterator<Item = f64>, include_zero: bool, min_span: f64) -> (f64, f64) {
    let (mut lo, mut hi) = values
        .filter(|v| v.is_finite())
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), v| (l.min(v), h.max(v)));
    if !lo.is_finite() {
        (lo, hi) = (0.0, 1.0);
    }
    if include_zero {
        lo = lo.min(0.0);
        hi = hi.max(0.0);
    }
    if hi - lo < min_span {
        let c = (hi + lo) / 2.0;
        (lo, hi) = (c - min_span / 2.0, c + min_span / 2.0);
    }
    let pad = (hi - lo) * 0.08;
    (if include_zero && lo >= 0.0 { 0.0 } else { lo - pad }, hi + pad)
}

/// Grouped bars: one group per category (e.g. engine pose), one bar per series. Non-finite values are drawn
/// as missing.
pub fn grouped_bars_svg(
    title: &str,
    y_label: &str,
    categories: &[String],
    series: &[(&str, Vec<f64>)],
) -> anyhow::Result<String> {
    let n = categories.len().max(1);
    let (_, y_max) = span(series.iter().flat_map(|(_, v)| v.iter().copied()), true, 1e-6);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (760, 340)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 17))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(55)
            .build_cartesian_2d(-0.5f64..(n as f64 - 0.5), 0.0..y_max)?;
        let cats = categories.to_vec();
        chart
            .configure_mesh()
            .disable_x_mesh()
            .x_labels(n.min(25))
            .x_label_formatter(&|x| {
                let i = x.round();
                if (x - i).abs() < 1e-6 && i >= 0.0 {
                    cats.get(i as usize).cloned().unwrap_or_default()
                } else {
                    String::new()
                }
            })
            .y_desc(y_label)
            .draw()?;
        let m = series.len().max(1) as f64;
        let w = 0.8 / m;
        for (s, (name, values)) in series.iter().enumerate() {
            let c = colour(s);
            let bars = values.iter().enumerate().filter(|(_, v)| v.is_finite()).map(move |(i, &v)| {
                let x0 = i as f64 - 0.4 + s as f64 * w;
                Rectangle::new([(x0, 0.0), (x0 + w * 0.9, v)], c.filled())
            });
            chart
                .draw_series(bars)?
                .label(*name)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], c.filled()));
        }
        chart.configure_series_labels().border_style(BLACK).background_style(WHITE.mix(0.85)).draw()?;
        root.present()?;
    }
    Ok(svg)
}

/// A scatter of points per series (e.g. estimate − truth in x-y, mm), equal axis scales, the origin marked.
pub fn scatter_svg(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(&str, Vec<(f64, f64)>)],
) -> anyhow::Result<String> {
    let all = || series.iter().flat_map(|(_, v)| v.iter().copied());
    let (x0, x1) = span(all().map(|p| p.0).chain([0.0]), false, 1.0);
    let (y0, y1) = span(all().map(|p| p.1).chain([0.0]), false, 1.0);
    // Equal scales: both axes get the larger span, centred on their own data.
    let half = ((x1 - x0).max(y1 - y0)) / 2.0;
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (480, 460)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 17))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d((cx - half)..(cx + half), (cy - half)..(cy + half))?;
        chart.configure_mesh().x_desc(x_label).y_desc(y_label).draw()?;
        chart.draw_series([Cross::new((0.0, 0.0), 7, BLACK.stroke_width(2))])?;
        for (s, (name, pts)) in series.iter().enumerate() {
            let c = colour(s);
            chart
                .draw_series(pts.iter().map(move |&(x, y)| Circle::new((x, y), 3, c.filled())))?
                .label(*name)
                .legend(move |(x, y)| Circle::new((x + 5, y), 4, c.filled()));
        }
        chart.configure_series_labels().border_style(BLACK).background_style(WHITE.mix(0.85)).draw()?;
        root.present()?;
    }
    Ok(svg)
}

/// One panel of a time history: its title and unit, and per series a set of polylines (x = frame number).
pub struct HistoryPanel {
    /// Panel title (e.g. `x`).
    pub title: String,
    /// Unit of the values (e.g. `mm`).
    pub unit: String,
    /// Per series (same order as the series names): polylines of (frame, value).
    pub lines: Vec<Vec<Vec<(f64, f64)>>>,
}

/// Time histories in a grid of panels (`cols` wide), one colour per series.
pub fn history_svg(
    title: &str,
    series_names: &[&str],
    panels: &[HistoryPanel],
    cols: usize,
) -> anyhow::Result<String> {
    let cols = cols.max(1);
    let rows = panels.len().div_ceil(cols).max(1);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (320 * cols as u32, 40 + 240 * rows as u32))
            .into_drawing_area();
        root.fill(&WHITE)?;
        let root = root.titled(title, ("sans-serif", 18))?;
        let areas = root.split_evenly((rows, cols));
        for (panel, area) in panels.iter().zip(areas.iter()) {
            let pts = || panel.lines.iter().flatten().flatten().copied();
            let (x0, x1) = span(pts().map(|p| p.0), false, 1.0);
            let (y0, y1) = span(pts().map(|p| p.1), false, 1e-3);
            let mut chart = ChartBuilder::on(area)
                .caption(format!("{} ({})", panel.title, panel.unit), ("sans-serif", 14))
                .margin(6)
                .x_label_area_size(25)
                .y_label_area_size(45)
                .build_cartesian_2d(x0..x1, y0..y1)?;
            chart.configure_mesh().x_labels(6).y_labels(6).x_desc("frame").draw()?;
            for (s, lines) in panel.lines.iter().enumerate() {
                let c = colour(s);
                for (k, line) in lines.iter().enumerate() {
                    let drawn =
                        chart.draw_series(LineSeries::new(line.iter().copied(), c.stroke_width(1)))?;
                    if k == 0 {
                        if let Some(name) = series_names.get(s) {
                            drawn.label(*name).legend(move |(x, y)| {
                                PathElement::new([(x, y), (x + 12, y)], c.stroke_width(2))
                            });
                        }
                    }
                }
            }
            if panel.lines.iter().any(|l| !l.is_empty()) {
                chart
                    .configure_series_labels()
                    .border_style(BLACK)
                    .background_style(WHITE.mix(0.85))
                    .draw()?;
            }
        }
        root.present()?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn charts_are_svg_documents_with_their_series() {
        let cats: Vec<String> = (0..3).map(|i| i.to_string()).collect();
        let bars = grouped_bars_svg(
            "σ",
            "mm",
            &cats,
            &[("SegICP", vec![1.0, f64::NAN, 3.0]), ("DSR", vec![0.1; 3])],
        )
        .unwrap();
        assert!(bars.contains("<svg") && bars.contains("SegICP"));
        let sc = scatter_svg("xy", "x mm", "y mm", &[("SegICP-DSR", vec![(0.1, -0.2), (0.3, 0.0)])]).unwrap();
        assert!(sc.contains("<svg") && sc.contains("SegICP-DSR"));
        let panel = HistoryPanel {
            title: "x".into(),
            unit: "mm".into(),
            lines: vec![vec![vec![(0.0, 1.0), (1.0, 2.0)]], vec![]],
        };
        let h = history_svg("history", &["SegICP", "SegICP-DSR"], &[panel], 3).unwrap();
        assert!(h.contains("<svg") && h.contains("history"));
    }
}
