//! The Kinect1 depth noise model: structured-light triangulation with a quantised disparity.
//!
//! Per IR pixel, starting from the ideal rendered depth z (m) and the incidence angle θ between the surface
//! normal and the viewing ray:
//! 1. **Pixel shift** (Handa et al. 2014, ICL-NUIM): the depth is read at the pixel position shifted by
//!    N(0, σ_p²) in u and v (σ_p = 0.5 px), bilinearly where the four neighbours lie on one surface.
//! 2. **Disparity**: d = f·b / z (px), f the IR focal length, b the IR-camera–projector baseline (0.075 m).
//! 3. **Axial noise** on the disparity, so that depth noise grows the physical way (∝ z²): the depth σ of
//!    Nguyen, Izadi & Lovell 2012, σ_N(z, θ) = 0.0012 + 0.0019 (z − 0.4)² + 0.0001/√z · θ²/(π/2 − θ)² (m),
//!    is mapped to disparity, σ_d = σ_N · f·b / z², and d += N(0, σ_d²).
//! 4. **Quantisation** of d to 1/8 px (the Kinect1's sub-pixel disparity step), then z' = f·b / d_q.
//! 5. Output in whole millimetres (u16, 0 = invalid).
//!
//! Pixels are invalid (0) where nothing is seen, outside the range limits (0.5–4 m), at surfaces seen at
//! more than ~80° incidence, where the projector cannot see the point (projector shadows, tested against a
//! depth map rendered from the projector), and along depth discontinuities (both sides of a jump, plus a
//! seeded ragged fringe one pixel further).
//!
//! **Expected σ_z** ([`expected_sigma_z`]) adds the independent variances of the terms above:
//! σ_z² = σ_N(z, θ)² + σ_q² + σ_shift² + σ_mm², with
//! σ_q = z²/(f·b) · q/√12 (disparity step q = 1/8 px acting as uniform noise once σ_d is a sizeable fraction
//! of q, which holds over the whole range), σ_shift = σ_p · z·tan θ / f (the depth slope of a tilted
//! plane under the pixel shift) and σ_mm = 1 mm/√12 (millimetre rounding).

use std::f64::consts::FRAC_PI_2;

use serde::{Deserialize, Serialize};

/// Parameters of the Kinect1 depth and colour noise. [`NoiseParams::default`] is the model described in the
/// module docs; [`NoiseParams::ideal`] turns every random effect and every hole except the range limits off.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct NoiseParams {
    /// Ideal mode: depth is the rendered depth rounded to mm, invalid only outside the range limits; colour
    /// is noise-free with unit exposure.
    pub no_noise: bool,
    /// σ of the random pixel shift, pixels (ICL-NUIM: 0.5).
    pub pixel_shift_sigma_px: f64,
    /// Disparity quantisation step, pixels (Kinect1: 1/8).
    pub disparity_step_px: f64,
    /// Nguyen constant term, metres (0.0012).
    pub axial_c0_m: f64,
    /// Nguyen quadratic coefficient, 1/m (0.0019).
    pub axial_c2_per_m: f64,
    /// Nguyen reference depth, metres (0.4).
    pub axial_z0_m: f64,
    /// Nguyen grazing-angle coefficient, m^1.5 (0.0001): adds c/√z · θ²/(π/2 − θ)².
    pub axial_grazing_m: f64,
    /// Pixels whose incidence angle exceeds this are invalid, radians (80°).
    pub max_incidence_rad: f64,
    /// A depth step larger than `edge_jump_frac · z` (and at least `edge_jump_min_m`) between 4-neighbours
    /// is a depth edge: both sides become invalid.
    pub edge_jump_frac: f64,
    /// Smallest depth step treated as an edge, metres.
    pub edge_jump_min_m: f64,
    /// Probability that a pixel next to an edge pixel is invalid too (ragged edges).
    pub edge_fringe_prob: f64,
    /// A point is lit by the projector when its depth along the projector axis is within
    /// `shadow_tol_m + shadow_tol_frac · z` of the projector's depth map.
    pub shadow_tol_m: f64,
    /// Depth-proportional part of the shadow test tolerance.
    pub shadow_tol_frac: f64,
    /// σ of the per-frame exposure gain (multiplies linear colour), e.g. 0.03.
    pub exposure_sigma: f64,
    /// σ of per-pixel, per-channel colour noise, in 8-bit levels.
    pub rgb_sigma_levels: f64,
}

impl Default for NoiseParams {
    fn default() -> Self {
        Self {
            no_noise: false,
            pixel_shift_sigma_px: 0.5,
            disparity_step_px: 0.125,
            axial_c0_m: 0.0012,
            axial_c2_per_m: 0.0019,
            axial_z0_m: 0.4,
            axial_grazing_m: 0.0001,
            max_incidence_rad: 80f64.to_radians(),
            edge_jump_frac: 0.04,
            edge_jump_min_m: 0.02,
            edge_fringe_prob: 0.5,
            shadow_tol_m: 0.004,
            shadow_tol_frac: 0.01,
            exposure_sigma: 0.03,
            rgb_sigma_levels: 2.0,
        }
    }
}

impl NoiseParams {
    /// The ideal sensor: no random effects, holes only outside the range limits.
    pub fn ideal() -> Self {
        Self { no_noise: true, ..Self::default() }
    }

    /// Nguyen et al.'s axial σ at depth `z_m` (m) and incidence `theta_rad` (rad), metres.
    pub fn nguyen_sigma_z(&self, z_m: f64, theta_rad: f64) -> f64 {
        let th = theta_rad.clamp(0.0, FRAC_PI_2 - 1e-3);
        let dz = z_m - self.axial_z0_m;
        self.axial_c0_m
            + self.axial_c2_per_m * dz * dz
            + self.axial_grazing_m / z_m.sqrt() * th * th / ((FRAC_PI_2 - th) * (FRAC_PI_2 - th))
    }

    /// The σ of the disparity noise (px) that produces [`NoiseParams::nguyen_sigma_z`] at this depth, for a
    /// sensor with focal length `focal_px` and baseline `baseline_m`.
    pub fn disparity_sigma_px(&self, z_m: f64, theta_rad: f64, focal_px: f64, baseline_m: f64) -> f64 {
        self.nguyen_sigma_z(z_m, theta_rad) * focal_px * baseline_m / (z_m * z_m)
    }
}

/// The expected standard deviation (m) of a valid depth measurement at depth `z_m` and incidence angle
/// `theta_rad`, for focal length `focal_px` and baseline `baseline_m`:
/// √(σ_N² + σ_q² + σ_shift² + σ_mm²) (see the module docs). Zero in ideal mode except the mm rounding.
pub fn expected_sigma_z(
    params: &NoiseParams,
    z_m: f64,
    theta_rad: f64,
    focal_px: f64,
    baseline_m: f64,
) -> f64 {
    let mm = 0.001 / 12f64.sqrt();
    if params.no_noise {
        return mm;
    }
    let sn = params.nguyen_sigma_z(z_m, theta_rad);
    let sq = z_m * z_m / (focal_px * baseline_m) * params.disparity_step_px / 12f64.sqrt();
    let ss = params.pixel_shift_sigma_px * z_m * theta_rad.tan() / focal_px;
    (sn * sn + sq * sq + ss * ss + mm * mm).sqrt()
}

/// Applies the disparity model to one ideal depth: noise `gauss` (a standard normal draw) on the disparity,
/// quantisation, back to depth (m). Returns `None` if the disparity falls to zero or below.
pub fn noisy_depth(
    params: &NoiseParams,
    z_m: f64,
    theta_rad: f64,
    focal_px: f64,
    baseline_m: f64,
    gauss: f64,
) -> Option<f64> {
    let fb = focal_px * baseline_m;
    let d = fb / z_m + gauss * params.disparity_sigma_px(z_m, theta_rad, focal_px, baseline_m);
    let q = params.disparity_step_px;
    let dq = crate::render::fastmath::round_i64(d / q) as f64 * q;
    (dq > 0.0).then(|| fb / dq)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nguyen_values_at_normal_incidence() {
        let p = NoiseParams::default();
        assert!((p.nguyen_sigma_z(0.4, 0.0) - 0.0012).abs() < 1e-12);
        assert!((p.nguyen_sigma_z(2.4, 0.0) - (0.0012 + 0.0019 * 4.0)).abs() < 1e-12);
        // The grazing term is small below 60° and dominates near 90°.
        assert!(p.nguyen_sigma_z(1.0, 0.5) - p.nguyen_sigma_z(1.0, 0.0) < 1e-4);
        assert!(p.nguyen_sigma_z(1.0, 1.45) > 3.0 * p.nguyen_sigma_z(1.0, 0.0));
    }

    #[test]
    fn quantisation_alone_snaps_to_disparity_steps() {
        let p = NoiseParams::default();
        let (f, b) = (580.0, 0.075);
        let z = noisy_depth(&p, 2.0, 0.0, f, b, 0.0).unwrap();
        let d = f * b / z;
        assert!((d * 8.0 - (d * 8.0).round()).abs() < 1e-9);
        // Relative depth steps grow linearly with depth: step ≈ z²·q/(f·b).
        assert!((z - 2.0).abs() <= 2.0 * 2.0 * 0.125 / (f * b));
    }

    #[test]
    fn expected_sigma_grows_with_depth() {
        let p = NoiseParams::default();
        let s: Vec<f64> =
            [0.8, 1.5, 3.0].iter().map(|&z| expected_sigma_z(&p, z, 0.0, 582.93, 0.075)).collect();
        assert!(s[0] < s[1] && s[1] < s[2]);
        assert!(s[2] > 0.014 && s[2] < 0.02, "{}", s[2]);
        assert!(expected_sigma_z(&NoiseParams::ideal(), 3.0, 0.0, 582.93, 0.075) < 0.0003);
    }
}
