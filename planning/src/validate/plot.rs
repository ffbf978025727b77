//! SVG plot of a trajectory: per joint, position (left) and velocity (right) over time with the limits drawn
//! as red lines, violation times marked.

use std::path::Path;

use plotters::prelude::*;

use super::violation::ValidationReport;
use crate::error::PlanningError;
use crate::trajectory::JointTrajectory;

/// Per-joint limits drawn on the plot: position range (rad) and velocity limit (rad/s).
#[derive(Clone, Debug, PartialEq)]
pub struct PlotLimits {
    /// Lower position limits, trajectory column order.
    pub lower: Vec<f64>,
    /// Upper position limits.
    pub upper: Vec<f64>,
    /// Velocity limits (symmetric).
    pub velocity: Vec<f64>,
}

/// Writes the SVG plot to `path`. Velocities are the given ones, or finite differences when absent.
///
/// # Errors
/// [`PlanningError::Plot`] if the file cannot be written or the backend fails.
pub fn write_svg(
    path: &Path,
    traj: &JointTrajectory,
    limits: &PlotLimits,
    report: Option<&ValidationReport>,
) -> Result<(), PlanningError> {
    let err = |e: &dyn std::fmt::Display| PlanningError::Plot {
        path: path.display().to_string(),
        message: e.to_string(),
    };
    let n = traj.dof();
    let times: Vec<f64> = traj.points.iter().map(|p| p.time_s).collect();
    let t_max = times.iter().cloned().fold(0.0f64, f64::max).max(1e-3);
    let t_min = times.iter().cloned().fold(0.0f64, f64::min);
    let vel: Vec<Vec<f64>> = (0..traj.points.len())
        .map(|i| match &traj.points[i].velocities {
            Some(v) => v.clone(),
            None => {
                let (a, b) = (i.saturating_sub(1), (i + 1).min(traj.points.len() - 1));
                let dt = times[b] - times[a];
                (0..n)
                    .map(|k| {
                        if dt > 0.0 {
                            (traj.points[b].positions[k] - traj.points[a].positions[k]) / dt
                        } else {
                            0.0
                        }
                    })
                    .collect()
            }
        })
        .collect();
    let marks: Vec<f64> = report.map(|r| r.violations.iter().map(|v| v.time_s).collect()).unwrap_or_default();
    let root = SVGBackend::new(path, (1400, 180 * n as u32 + 40)).into_drawing_area();
    root.fill(&WHITE).map_err(|e| err(&e))?;
    let (title, body) = root.split_vertically(40);
    title
        .draw(&Text::new(
            format!(
                "joint positions (rad) and velocities (rad/s); red: limits; orange: violations ({})",
                marks.len()
            ),
            (10, 12),
            ("sans-serif", 16).into_font(),
        ))
        .map_err(|e| err(&e))?;
    let cells = body.split_evenly((n, 2));
    for k in 0..n {
        for (col, area) in [(0, &cells[2 * k]), (1, &cells[2 * k + 1])] {
            let series: Vec<(f64, f64)> = if col == 0 {
                traj.points.iter().map(|p| (p.time_s, p.positions[k])).collect()
            } else {
                times.iter().zip(&vel).map(|(&t, v)| (t, v[k])).collect()
            };
            let (lo, hi) = if col == 0 {
                (limits.lower.get(k).copied().unwrap_or(-1.0), limits.upper.get(k).copied().unwrap_or(1.0))
            } else {
                let v = limits.velocity.get(k).copied().unwrap_or(1.0);
                (-v, v)
            };
            let (dmin, dmax) = series.iter().fold((lo, hi), |(a, b), &(_, y)| (a.min(y), b.max(y)));
            let pad = 0.05 * (dmax - dmin).max(1e-6);
            let name = traj.joint_names.get(k).cloned().unwrap_or_default();
            let caption = format!("{name} {}", if col == 0 { "position" } else { "velocity" });
            let mut chart = ChartBuilder::on(area)
                .caption(caption, ("sans-serif", 13))
                .margin(6)
                .x_label_area_size(18)
                .y_label_area_size(48)
                .build_cartesian_2d(t_min..t_max, (dmin - pad)..(dmax + pad))
                .map_err(|e| err(&e))?;
            chart
                .configure_mesh()
                .x_labels(6)
                .y_labels(4)
                .label_style(("sans-serif", 10))
                .draw()
                .map_err(|e| err(&e))?;
            chart.draw_series(LineSeries::new(series, &BLUE)).map_err(|e| err(&e))?;
            for y in [lo, hi] {
                chart
                    .draw_series(LineSeries::new(vec![(t_min, y), (t_max, y)], &RED))
                    .map_err(|e| err(&e))?;
            }
            for &t in &marks {
                chart
                    .draw_series(LineSeries::new(
                        vec![(t, dmin - pad), (t, dmax + pad)],
                        &RGBColor(255, 140, 0),
                    ))
                    .map_err(|e| err(&e))?;
            }
        }
    }
    root.present().map_err(|e| err(&e))?;
    Ok(())
}
