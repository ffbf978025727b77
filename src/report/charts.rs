//! SVG charts for reports (plotters' SVG backend).

use plotters::prelude::*;

/// A histogram of `values` (e.g. translation errors in mm) with `bins` bins, as an SVG document.
/// Several named series are drawn side by side in different colours (e.g. SegICP vs SegICP-DSR).
pub fn histogram_svg(
    title: &str,
    x_label: &str,
    series: &[(&str, &[f64])],
    bins: usize,
) -> anyhow::Result<String> {
    let bins = bins.max(1);
    let all = series.iter().flat_map(|(_, v)| v.iter().copied()).filter(|v| v.is_finite());
    let max = all.fold(0.0f64, f64::max).max(1e-9);
    let width = max / bins as f64;
    let counts: Vec<Vec<usize>> = series
        .iter()
        .map(|(_, values)| {
            let mut c = vec![0usize; bins];
            for v in values.iter().filter(|v| v.is_finite()) {
                c[((v / width) as usize).min(bins - 1)] += 1;
            }
            c
        })
        .collect();
    let y_max = counts.iter().flatten().copied().max().unwrap_or(1).max(1);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (640, 360)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(45)
            .build_cartesian_2d(0.0..max, 0usize..(y_max + y_max / 10 + 1))?;
        chart.configure_mesh().x_desc(x_label).y_desc("count").draw()?;
        let n = series.len().max(1) as f64;
        for (s, ((name, _), c)) in series.iter().zip(&counts).enumerate() {
            let color = Palette99::pick(s).to_rgba();
            let bars = c.iter().enumerate().map(|(i, &count)| {
                let x0 = i as f64 * width + s as f64 * width / n;
                Rectangle::new([(x0, 0), (x0 + width / n, count)], color.filled())
            });
            chart
                .draw_series(bars)?
                .label(*name)
                .legend(move |(x, y)| Rectangle::new([(x, y - 5), (x + 10, y + 5)], color.filled()));
        }
        chart.configure_series_labels().border_style(BLACK).background_style(WHITE.mix(0.8)).draw()?;
        root.present()?;
    }
    Ok(svg)
}

/// Colour of series `k` (SegICP, SegICP-DSR, oracle, ...), the same in every chart.
pub fn series_colour(k: usize) -> RGBAColor {
    const C: [(u8, u8, u8); 4] = [(214, 69, 50), (40, 100, 200), (60, 160, 60), (140, 80, 170)];
    let (r, g, b) = C[k % C.len()];
    RGBColor(r, g, b).to_rgba()
}

/// Upper end of an axis from `0`: the largest finite value (or 1), padded by 5 %.
fn axis_max(values: impl Iterator<Item = f64>) -> f64 {
    let m = values.filter(|v| v.is_finite()).fold(0.0f64, f64::max);
    if m > 0.0 {
        m * 1.05
    } else {
        1.0
    }
}

/// A scatter of (x, y) points per named series on axes from 0 (e.g. per-frame error against the frame number,
/// or translation against rotation error). `y_max` clips the y axis (points above are drawn on the top edge,
/// so outliers stay visible); `None` fits the data.
pub fn scatter_svg(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(&str, &[(f64, f64)])],
    y_max: Option<f64>,
) -> anyhow::Result<String> {
    let all = || series.iter().flat_map(|(_, v)| v.iter().copied());
    let x_max = axis_max(all().map(|p| p.0));
    let y_max = y_max.unwrap_or_else(|| axis_max(all().map(|p| p.1)));
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (720, 380)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 17))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..x_max, 0.0..y_max)?;
        chart.configure_mesh().x_desc(x_label).y_desc(y_label).draw()?;
        for (s, (name, pts)) in series.iter().enumerate() {
            let c = series_colour(s).mix(0.6);
            let dots = pts
                .iter()
                .filter(|p| p.0.is_finite() && p.1.is_finite())
                .map(move |&(x, y)| Circle::new((x, y.min(y_max)), 2, c.filled()));
            chart
                .draw_series(dots)?
                .label(*name)
                .legend(move |(x, y)| Circle::new((x + 5, y), 4, series_colour(s).filled()));
        }
        chart.configure_series_labels().border_style(BLACK).background_style(WHITE.mix(0.85)).draw()?;
        root.present()?;
    }
    Ok(svg)
}

/// Polylines per named series on axes from 0 (e.g. mean error against the frame number in the sequence).
pub fn lines_svg(
    title: &str,
    x_label: &str,
    y_label: &str,
    series: &[(&str, &[(f64, f64)])],
) -> anyhow::Result<String> {
    let all = || series.iter().flat_map(|(_, v)| v.iter().copied());
    let x_max = axis_max(all().map(|p| p.0));
    let y_max = axis_max(all().map(|p| p.1));
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (720, 380)).into_drawing_area();
        root.fill(&WHITE)?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 17))
            .margin(10)
            .x_label_area_size(35)
            .y_label_area_size(50)
            .build_cartesian_2d(0.0..x_max, 0.0..y_max)?;
        chart.configure_mesh().x_desc(x_label).y_desc(y_label).draw()?;
        for (s, (name, pts)) in series.iter().enumerate() {
            let c = series_colour(s);
            let line: Vec<(f64, f64)> =
                pts.iter().copied().filter(|p| p.0.is_finite() && p.1.is_finite()).collect();
            chart
                .draw_series(LineSeries::new(line, c.stroke_width(2)))?
                .label(*name)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 12, y)], c.stroke_width(2)));
        }
        chart.configure_series_labels().border_style(BLACK).background_style(WHITE.mix(0.85)).draw()?;
        root.present()?;
    }
    Ok(svg)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn histogram_is_an_svg_with_both_series() {
        let a = [1.0, 2.0, 2.5, 9.0];
        let b = [0.5, 0.7];
        let svg = histogram_svg("errors", "mm", &[("SegICP", &a), ("SegICP-DSR", &b)], 10).unwrap();
        assert!(svg.contains("<svg"));
        assert!(svg.contains("SegICP-DSR"));
    }

    #[test]
    fn scatter_and_lines_are_svg_with_every_series() {
        let a = [(0.0, 1.0), (1.0, 80.0), (2.0, f64::NAN)];
        let b = [(0.0, 0.5), (2.0, 0.7)];
        let svg = scatter_svg("e", "frame", "mm", &[("SegICP", &a), ("SegICP-DSR", &b)], Some(50.0)).unwrap();
        assert!(svg.contains("<svg") && svg.contains("SegICP-DSR"));
        assert!(svg.matches("<circle").count() >= 4, "one dot per finite point");
        let svg = lines_svg("e", "frame", "mm", &[("SegICP", &a), ("SegICP-DSR", &b)]).unwrap();
        assert!(svg.contains("<polyline") && svg.contains("SegICP"));
    }
}
