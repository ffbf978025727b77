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
}
