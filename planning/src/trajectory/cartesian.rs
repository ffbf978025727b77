//! Straight-line tool motions: IK at closely spaced poses along the line (each seeded from the previous
//! answer, so the arm stays on one solution branch), then a spline through the joint waypoints.

use nalgebra::Isometry3;

use crate::error::PlanningError;
use crate::ik::IkSolver;

/// Spacing of the straight-line waypoints.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LineSpacing {
    /// Largest translation between waypoints (m). Default 2 mm.
    pub max_step_m: f64,
    /// Largest rotation between waypoints (rad). Default 0.02 rad.
    pub max_step_rad: f64,
    /// Largest joint change between consecutive waypoints (rad) before the line counts as broken (a branch
    /// flip or a singularity). Default 0.15 rad.
    pub max_joint_jump: f64,
}

impl Default for LineSpacing {
    fn default() -> Self {
        LineSpacing { max_step_m: 0.002, max_step_rad: 0.02, max_joint_jump: 0.15 }
    }
}

/// Joint waypoints (starting with `q_start`) that move the IK chain's tip along the straight line from its
/// pose at `q_start` to `goal` (`T_base_tip`), orientation slerped.
///
/// # Errors
/// [`PlanningError::IkFailed`] if a waypoint has no IK solution near the previous one,
/// [`PlanningError::PlanFailed`] on a joint jump larger than `spacing.max_joint_jump`.
pub fn straight_line(
    ik: &mut IkSolver,
    q_start: &[f64],
    goal: &Isometry3<f64>,
    spacing: LineSpacing,
    name: &str,
) -> Result<Vec<Vec<f64>>, PlanningError> {
    let start = ik.chain().fk(q_start);
    let dist = (goal.translation.vector - start.translation.vector).norm();
    let angle = start.rotation.angle_to(&goal.rotation);
    let k = ((dist / spacing.max_step_m).max(angle / spacing.max_step_rad).ceil() as usize).max(1);
    let restarts = ik.params().max_restarts;
    // No random restarts along a line: a far-away solution would be a branch flip.
    ik.params_mut().max_restarts = 0;
    let mut waypoints = vec![q_start.to_vec()];
    let mut result = Ok(());
    for i in 1..=k {
        let s = i as f64 / k as f64;
        let pose = Isometry3::from_parts(
            (start.translation.vector + s * (goal.translation.vector - start.translation.vector)).into(),
            start.rotation.slerp(&goal.rotation, s),
        );
        let prev = waypoints.last().cloned().unwrap_or_default();
        match ik.solve(&pose, &prev) {
            Ok(sol) => {
                let jump = sol.q.iter().zip(&prev).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
                if jump > spacing.max_joint_jump {
                    result = Err(PlanningError::PlanFailed {
                        plan: name.into(),
                        reason: format!(
                            "joint jump of {jump:.3} rad at waypoint {i}/{k} (branch flip or singularity)"
                        ),
                    });
                    break;
                }
                waypoints.push(sol.q);
            }
            Err(PlanningError::IkFailed { pos_err_m, angle_err_rad, .. }) => {
                result = Err(PlanningError::IkFailed {
                    what: format!("{name}: waypoint {i}/{k}"),
                    pos_err_m,
                    angle_err_rad,
                });
                break;
            }
            Err(e) => {
                result = Err(e);
                break;
            }
        }
    }
    ik.params_mut().max_restarts = restarts;
    result.map(|_| waypoints)
}
