//! Small f32 vector helpers and pose conversions for the hot loops.

use nalgebra::Isometry3;

/// A rigid transform in f32: `p' = r * p + t` (row-major rotation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rigid32 {
    /// Rotation, row-major.
    pub r: [[f32; 3]; 3],
    /// Translation, metres.
    pub t: [f32; 3],
}

impl Rigid32 {
    /// From an f64 isometry.
    pub fn from_isometry(iso: &Isometry3<f64>) -> Self {
        let m = iso.rotation.to_rotation_matrix();
        let m = m.matrix();
        let mut r = [[0.0f32; 3]; 3];
        for (i, row) in r.iter_mut().enumerate() {
            for (j, x) in row.iter_mut().enumerate() {
                *x = m[(i, j)] as f32;
            }
        }
        let t = iso.translation.vector;
        Self { r, t: [t.x as f32, t.y as f32, t.z as f32] }
    }

    /// `r * p + t`.
    #[inline]
    pub fn apply(&self, p: [f32; 3]) -> [f32; 3] {
        let r = &self.r;
        [
            r[0][0] * p[0] + r[0][1] * p[1] + r[0][2] * p[2] + self.t[0],
            r[1][0] * p[0] + r[1][1] * p[1] + r[1][2] * p[2] + self.t[1],
            r[2][0] * p[0] + r[2][1] * p[1] + r[2][2] * p[2] + self.t[2],
        ]
    }

    /// [`Rigid32::apply`] of `N` points given as coordinate arrays, lane by lane (the same bits; vector
    /// code).
    #[inline(always)]
    pub fn apply_lanes<const N: usize>(&self, p: &[[f32; N]; 3]) -> [[f32; N]; 3] {
        let (r, t) = (&self.r, &self.t);
        let mut o = [[0.0f32; N]; 3];
        for (k, ok) in o.iter_mut().enumerate() {
            for l in 0..N {
                ok[l] = r[k][0] * p[0][l] + r[k][1] * p[1][l] + r[k][2] * p[2][l] + t[k];
            }
        }
        o
    }

    /// `r * v` (directions).
    #[inline]
    pub fn rotate(&self, v: [f32; 3]) -> [f32; 3] {
        let r = &self.r;
        [
            r[0][0] * v[0] + r[0][1] * v[1] + r[0][2] * v[2],
            r[1][0] * v[0] + r[1][1] * v[1] + r[1][2] * v[2],
            r[2][0] * v[0] + r[2][1] * v[1] + r[2][2] * v[2],
        ]
    }
}

/// Up to `N` points as coordinate arrays (`[xs, ys, zs]`), the lanes past the last point zero.
#[inline(always)]
pub fn to_lanes<const N: usize>(points: impl Iterator<Item = [f32; 3]>) -> [[f32; N]; 3] {
    let mut o = [[0.0f32; N]; 3];
    for (l, q) in points.take(N).enumerate() {
        (o[0][l], o[1][l], o[2][l]) = (q[0], q[1], q[2]);
    }
    o
}

/// Dot product.
#[inline]
pub fn dot(a: [f32; 3], b: [f32; 3]) -> f32 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Cross product.
#[inline]
pub fn cross(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

/// `a - b`.
#[inline]
pub fn sub(a: [f32; 3], b: [f32; 3]) -> [f32; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// True for a non-zero (valid) normal.
#[inline]
pub fn is_valid_normal(n: [f32; 3]) -> bool {
    n[0] != 0.0 || n[1] != 0.0 || n[2] != 0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Isometry3, Translation3, UnitQuaternion};

    #[test]
    fn lane_transform_gives_the_bits_of_the_scalar_one() {
        let t = Rigid32::from_isometry(&Isometry3::from_parts(
            Translation3::new(0.3, -1.2, 2.5),
            UnitQuaternion::from_euler_angles(0.4, -1.1, 2.9),
        ));
        let pts: Vec<[f32; 3]> = (0..8)
            .map(|k| [k as f32 * 0.37 - 1.0, 1.5 - k as f32 * 0.11, 0.01 + k as f32 * k as f32])
            .collect();
        let o = t.apply_lanes(&to_lanes::<8>(pts.iter().copied()));
        for (l, q) in pts.iter().enumerate() {
            let s = t.apply(*q);
            assert_eq!(
                [s[0].to_bits(), s[1].to_bits(), s[2].to_bits()],
                [o[0][l].to_bits(), o[1][l].to_bits(), o[2][l].to_bits()]
            );
        }
    }
}
