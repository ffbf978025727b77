//! Camera (head) trajectories: the pan/tilt of the pan-tilt head per frame.

use serde::{Deserialize, Serialize};

/// How the head moves over a recording.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum CameraTrajectory {
    /// Pan sweeps from `pan[0]` to `pan[1]` and back, `passes` one-way sweeps in all, while tilt moves
    /// linearly from `tilt[0]` to `tilt[1]`; `frames` poses. Radians.
    HeadSweep {
        /// Pan at the start and end of the first sweep, radians.
        pan: [f64; 2],
        /// Tilt at the first and last frame, radians.
        tilt: [f64; 2],
        /// Number of poses.
        frames: usize,
        /// One-way pan sweeps.
        passes: usize,
    },
    /// Piecewise-linear through `(pan, tilt)` keyframes (radians), resampled to `frames` poses evenly spaced
    /// in keyframe index; `frames = None` gives one pose per keyframe.
    Keyframes {
        /// `(pan, tilt)` keyframes, radians.
        keyframes: Vec<(f64, f64)>,
        /// Resample to this many poses.
        frames: Option<usize>,
    },
}

impl CameraTrajectory {
    /// `(pan, tilt)` per frame, radians.
    pub fn head_poses(&self) -> Vec<(f64, f64)> {
        match self {
            CameraTrajectory::HeadSweep { pan, tilt, frames, passes } => {
                let n = (*frames).max(1);
                (0..n)
                    .map(|i| {
                        let s = if n == 1 { 0.0 } else { i as f64 / (n - 1) as f64 };
                        let u = s * (*passes).max(1) as f64;
                        let k = u.floor();
                        // Triangle wave: even sweeps go pan[0] → pan[1], odd ones come back.
                        let f = if (k as i64) % 2 == 0 { u - k } else { 1.0 - (u - k) };
                        (pan[0] + (pan[1] - pan[0]) * f, tilt[0] + (tilt[1] - tilt[0]) * s)
                    })
                    .collect()
            }
            CameraTrajectory::Keyframes { keyframes, frames } => {
                let Some(n) = *frames else { return keyframes.clone() };
                if keyframes.len() < 2 || n < 2 {
                    // Nothing to interpolate: hold the first keyframe.
                    return keyframes.first().map_or_else(Vec::new, |&k| vec![k; n]);
                }
                (0..n)
                    .map(|i| {
                        let u = i as f64 / (n - 1) as f64 * (keyframes.len() - 1) as f64;
                        let k = (u.floor() as usize).min(keyframes.len() - 2);
                        let f = u - k as f64;
                        let (a, b) = (keyframes[k], keyframes[k + 1]);
                        (a.0 + (b.0 - a.0) * f, a.1 + (b.1 - a.1) * f)
                    })
                    .collect()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sweep_goes_there_and_back() {
        let t = CameraTrajectory::HeadSweep { pan: [-0.5, 0.5], tilt: [-0.7, -0.5], frames: 5, passes: 2 };
        let p = t.head_poses();
        assert_eq!(p.len(), 5);
        let pans: Vec<f64> = p.iter().map(|q| q.0).collect();
        let expect = [-0.5, 0.0, 0.5, 0.0, -0.5];
        for (a, b) in pans.iter().zip(expect) {
            assert!((a - b).abs() < 1e-12, "{pans:?}");
        }
        assert!((p[4].1 + 0.5).abs() < 1e-12 && (p[0].1 + 0.7).abs() < 1e-12);
        let one = CameraTrajectory::HeadSweep { pan: [-0.5, 0.5], tilt: [-0.6, -0.6], frames: 3, passes: 1 };
        assert_eq!(one.head_poses().last().unwrap().0, 0.5);
    }

    #[test]
    fn keyframes_interpolate() {
        let t = CameraTrajectory::Keyframes { keyframes: vec![(0.0, -0.6), (1.0, -0.4)], frames: Some(3) };
        assert_eq!(t.head_poses(), vec![(0.0, -0.6), (0.5, -0.5), (1.0, -0.4)]);
        let raw = CameraTrajectory::Keyframes { keyframes: vec![(0.1, -0.6)], frames: None };
        assert_eq!(raw.head_poses(), vec![(0.1, -0.6)]);
        let held = CameraTrajectory::Keyframes { keyframes: vec![(0.1, -0.6)], frames: Some(3) };
        assert_eq!(held.head_poses().len(), 3);
    }
}
