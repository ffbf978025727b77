//! Planning: differential IK as a QP, trajectories, grasp and insertion planners, trajectory validation.
