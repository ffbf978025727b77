//! Natural cubic splines through joint waypoints at uniform parameter knots u = 0, 1/(m−1), ..., 1.

/// A per-joint natural cubic spline `q(u)`, `u ∈ [0, 1]`, through `m ≥ 2` waypoints (C² continuous, so its
/// time-parametrised jerk is bounded).
#[derive(Clone, Debug)]
pub struct JointSpline {
    waypoints: Vec<Vec<f64>>,
    /// Second derivatives w.r.t. the segment-local parameter at the knots, per waypoint, per joint.
    m2: Vec<Vec<f64>>,
}

impl JointSpline {
    /// Fits the spline. Waypoints must all have the same length and there must be at least two.
    ///
    /// # Panics
    /// With fewer than two waypoints.
    pub fn new(waypoints: Vec<Vec<f64>>) -> JointSpline {
        assert!(waypoints.len() >= 2, "a spline needs two waypoints");
        let m = waypoints.len();
        let n = waypoints[0].len();
        let mut m2 = vec![vec![0.0; n]; m];
        if m > 2 {
            // Natural spline with unit knot spacing (in segment units): M[i-1] + 4 M[i] + M[i+1] = 6 (y[i-1] − 2y[i] + y[i+1]).
            for j in 0..n {
                let k = m - 2;
                let mut c = vec![0.0; k];
                let mut d = vec![0.0; k];
                for i in 0..k {
                    let rhs = 6.0 * (waypoints[i][j] - 2.0 * waypoints[i + 1][j] + waypoints[i + 2][j]);
                    if i == 0 {
                        c[i] = 1.0 / 4.0;
                        d[i] = rhs / 4.0;
                    } else {
                        let den = 4.0 - c[i - 1];
                        c[i] = 1.0 / den;
                        d[i] = (rhs - d[i - 1]) / den;
                    }
                }
                let mut x = vec![0.0; k];
                for i in (0..k).rev() {
                    x[i] = d[i] - if i + 1 < k { c[i] * x[i + 1] } else { 0.0 };
                }
                for i in 0..k {
                    m2[i + 1][j] = x[i];
                }
            }
        }
        JointSpline { waypoints, m2 }
    }

    /// Number of joints.
    pub fn dof(&self) -> usize {
        self.waypoints[0].len()
    }

    /// Position and its first three derivatives w.r.t. `u` at `u ∈ [0, 1]`, written into the four buffers.
    pub fn eval(&self, u: f64, q: &mut [f64], d1: &mut [f64], d2: &mut [f64], d3: &mut [f64]) {
        let segs = (self.waypoints.len() - 1) as f64;
        let x = (u.clamp(0.0, 1.0) * segs).min(segs);
        let i = (x.floor() as usize).min(self.waypoints.len() - 2);
        let t = x - i as f64;
        let (y0, y1) = (&self.waypoints[i], &self.waypoints[i + 1]);
        let (m0, m1) = (&self.m2[i], &self.m2[i + 1]);
        for j in 0..self.dof() {
            let a = y0[j];
            let b = y1[j] - y0[j] - (2.0 * m0[j] + m1[j]) / 6.0;
            let c = m0[j] / 2.0;
            let d = (m1[j] - m0[j]) / 6.0;
            q[j] = a + t * (b + t * (c + t * d));
            // Chain rule: dx/du = segs.
            d1[j] = (b + t * (2.0 * c + 3.0 * t * d)) * segs;
            d2[j] = (2.0 * c + 6.0 * t * d) * segs * segs;
            d3[j] = 6.0 * d * segs * segs * segs;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn passes_through_waypoints_and_is_c2() {
        let wp = vec![vec![0.0, 1.0], vec![0.5, 0.0], vec![0.2, -1.0], vec![1.0, 0.5]];
        let s = JointSpline::new(wp.clone());
        let (mut q, mut a, mut b, mut c) = (vec![0.0; 2], vec![0.0; 2], vec![0.0; 2], vec![0.0; 2]);
        for (i, w) in wp.iter().enumerate() {
            s.eval(i as f64 / 3.0, &mut q, &mut a, &mut b, &mut c);
            assert!((q[0] - w[0]).abs() < 1e-12 && (q[1] - w[1]).abs() < 1e-12);
        }
        // Second derivative continuous across the knot at u = 1/3.
        let (mut b2, mut a2) = (vec![0.0; 2], vec![0.0; 2]);
        s.eval(1.0 / 3.0 - 1e-9, &mut q, &mut a, &mut b, &mut c);
        s.eval(1.0 / 3.0 + 1e-9, &mut q, &mut a2, &mut b2, &mut c);
        assert!((b[0] - b2[0]).abs() < 1e-5 && (a[0] - a2[0]).abs() < 1e-6);
    }
}
