//! Parameters of the fusion pipeline; the defaults are ElasticFusion's (Whelan et al. 2015/2016) where it has
//! one.

use serde::{Deserialize, Serialize};

use super::error::FusionError;

/// Number of pyramid levels used by tracking (level 0 = full resolution).
pub const PYRAMID_LEVELS: usize = 3;

/// Which terms the tracker minimises besides point-to-plane ICP.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum TrackingMode {
    /// Point-to-plane ICP only.
    Icp,
    /// ICP plus ElasticFusion's photometric term on grey intensity (`A = A_rgb + w²·A_icp`).
    IcpRgb,
    /// ICP plus the SegICP-DSR label term `E_label` (`A = A_label + w²·A_icp`).
    IcpLabel,
    /// No tracking: the pose is taken as given (the kinematic or true prior); fusion only.
    None,
}

impl TrackingMode {
    /// Short name for tables.
    pub fn name(&self) -> &'static str {
        match self {
            TrackingMode::Icp => "icp",
            TrackingMode::IcpRgb => "icp+rgb",
            TrackingMode::IcpLabel => "icp+label",
            TrackingMode::None => "none",
        }
    }
}

/// How the tracker's initial guess of each frame's pose is formed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum InitMode {
    /// The previous frame's pose (constant position, as ElasticFusion).
    Previous,
    /// The previous pose moved by the prior's relative motion between the two frames
    /// (`T_prev * T_prior_prev⁻¹ * T_prior_now`): robot head kinematics as an odometry guess. A constant bias
    /// of the prior (a hand-eye error) cancels. Falls back to `Previous` on frames without a prior.
    PriorMotion,
    /// The prior pose itself (absolute kinematics). Falls back to `Previous` on frames without a prior.
    PriorAbsolute,
}

/// Everything the pipeline can be tuned with.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FusionParams {
    /// Tracking terms.
    pub mode: TrackingMode,
    /// Initial-guess policy.
    pub init: InitMode,
    /// Closest depth used, metres (ElasticFusion 0.3).
    pub min_depth_m: f32,
    /// Farthest depth used, metres (ElasticFusion 3.0).
    pub max_depth_m: f32,
    /// Bilateral filter half window, pixels (6 gives ElasticFusion's 13x13).
    pub bilateral_radius: usize,
    /// Bilateral spatial sigma, pixels (4.5).
    pub bilateral_sigma_px: f32,
    /// Bilateral range sigma, metres (0.03).
    pub bilateral_sigma_m: f32,
    /// Exact 2-D bilateral filter (169 taps per pixel) instead of the separable approximation over the same
    /// 13x13 window (rows then columns, 26 taps). The separable filter is the default because the exact one
    /// alone costs more than a 30 Hz frame budget on two cores.
    pub bilateral_exact: bool,
    /// Track with raw-depth vertices (normals still from the filtered depth) instead of ElasticFusion's
    /// filtered vertices: the map holds raw positions, and the filter's blending across depth steps of a
    /// few centimetres otherwise biases the alignment.
    pub track_raw_vertices: bool,
    /// Gauss-Newton iterations per pyramid level, fine to coarse (ElasticFusion 4, 5, 10).
    pub iterations: [usize; PYRAMID_LEVELS],
    /// Pixel stride of the finest tracking level, in rows and columns (1: every pixel, as ElasticFusion on a
    /// GPU; 2: a quarter of the pixels, staggered, against the full-resolution model).
    pub level0_stride: usize,
    /// ICP association distance, metres (0.10).
    pub icp_max_distance_m: f32,
    /// ICP normal angle limit, radians (20 degrees).
    pub icp_max_angle_rad: f32,
    /// Huber threshold of the point-to-plane residual, metres (ElasticFusion has none; points on both sides
    /// of an occluding edge that pass the 0.10 m gate otherwise pull with their full offset).
    pub icp_huber_m: f32,
    /// Weight of ICP against the image term: `A = A_image + w²·A_icp` (10).
    pub icp_weight: f32,
    /// Scale of label ids when used as the label "intensity" S (ids are multiplied by this): it sets the
    /// label term's weight against ICP (`A_label` grows with its square). 0.1: with `w` = 10, a label step
    /// of one id then weighs as ElasticFusion's grey step of 0.1; at 1.0 the label term outweighed ICP and
    /// the label tracker drifted (`dsr bench fusion --modes label`, oracle labels, 60 frames: ATE 1.33 mm
    /// and 9.8 Gauss-Newton iterations per frame at 1.0, 0.34 mm and 6.9 at 0.1; ICP alone 0.39 mm).
    pub label_intensity_scale: f32,
    /// Huber threshold of the image residual: label ids for the label term (applied as ids x
    /// `label_intensity_scale`), grey levels 0..1 for the photometric term.
    pub image_huber: f32,
    /// Stop the finest level's iterations when the update is below this (norm of the 6-vector of radians and
    /// metres).
    pub convergence_eps: f64,
    /// The same for the two coarse levels, whose result the finer levels refine (3e-4: 0.3 mm or 0.02°, a
    /// tenth of a level-1 pixel at 1 m; stops ~30% of the iterations early with no loss of ATE, surface or
    /// label accuracy in the fusion tests).
    #[serde(default = "default_coarse_convergence_eps")]
    pub coarse_convergence_eps: f64,
    /// Fewest ICP correspondences for a level to be trusted.
    pub min_correspondences: usize,
    /// Confidence above which a surfel is stable (10).
    pub confidence_threshold: f32,
    /// Frames after which a still unstable surfel is removed (20).
    pub unstable_window_frames: u64,
    /// Sigma of ElasticFusion's radial measurement weight exp(-γ²/2σ²), γ the normalised distance from the
    /// image centre (0.6).
    pub weight_sigma: f32,
    /// Largest angle between a measurement's and a surfel's normals for them to fuse, radians.
    pub fuse_max_angle_rad: f32,
    /// Fusion distance along the surfel normal: max(this, 3 σ_z(z)), metres.
    pub fuse_min_distance_m: f32,
    /// Kinect depth noise coefficient: σ_z = k·z² (Khoshelham & Elberink 2012: 1.42e-3 /m).
    pub depth_noise_k: f32,
    /// Label histogram total above which all bins are halved, so a surfel whose object really changed can
    /// relabel, while one bad frame cannot flip it.
    pub label_histogram_cap: f32,
}

fn default_coarse_convergence_eps() -> f64 {
    FusionParams::default().coarse_convergence_eps
}

impl Default for FusionParams {
    fn default() -> Self {
        Self {
            mode: TrackingMode::IcpLabel,
            init: InitMode::Previous,
            min_depth_m: 0.3,
            max_depth_m: 3.0,
            bilateral_radius: 6,
            bilateral_sigma_px: 4.5,
            bilateral_sigma_m: 0.03,
            bilateral_exact: false,
            track_raw_vertices: true,
            iterations: [4, 5, 10],
            level0_stride: 2,
            icp_max_distance_m: 0.10,
            icp_max_angle_rad: 20f32.to_radians(),
            icp_huber_m: 0.003,
            icp_weight: 10.0,
            label_intensity_scale: 0.1,
            image_huber: 0.5,
            convergence_eps: 1e-5,
            coarse_convergence_eps: 3e-4,
            min_correspondences: 200,
            confidence_threshold: 10.0,
            unstable_window_frames: 20,
            weight_sigma: 0.6,
            fuse_max_angle_rad: 30f32.to_radians(),
            fuse_min_distance_m: 0.005,
            depth_noise_k: 1.42e-3,
            label_histogram_cap: 200.0,
        }
    }
}

impl FusionParams {
    /// `self` with the overrides of a TOML file, when one is given: any subset of the fields by name (e.g.
    /// `iterations = [4, 5, 10]`, `mode = "IcpLabel"`), the rest taken from `self`; the result is validated.
    /// `None`: `self` as it is.
    ///
    /// # Errors
    /// [`FusionError::Io`] when the file cannot be read; [`FusionError::Parse`] with the line for bad TOML, an
    /// unknown field or a value of the wrong type; [`FusionError::BadParameter`] for a value out of range.
    pub fn with_overrides(&self, file: Option<&std::path::Path>) -> Result<Self, FusionError> {
        let Some(path) = file else { return Ok(self.clone()) };
        let text =
            std::fs::read_to_string(path).map_err(|error| FusionError::Io { path: path.into(), error })?;
        self.with_overrides_toml(&text, path)
    }

    /// [`FusionParams::with_overrides`] on the text of `path` (named in the errors; line 0 when unknown).
    fn with_overrides_toml(&self, text: &str, path: &std::path::Path) -> Result<Self, FusionError> {
        let parse = |line: usize, message: String| FusionError::Parse { path: path.into(), line, message };
        let line_of = |span: Option<std::ops::Range<usize>>| {
            span.map_or(0, |r| text[..r.start.min(text.len())].matches('\n').count() + 1)
        };
        let overrides: toml::Table =
            toml::from_str(text).map_err(|e| parse(line_of(e.span()), e.message().to_string()))?;
        let toml::Value::Table(mut merged) = toml::Value::try_from(self)
            .map_err(|e| parse(0, format!("cannot serialise the base parameters: {e}")))?
        else {
            return Err(parse(0, "the base parameters are not a table".into()));
        };
        for (key, value) in overrides {
            if !merged.contains_key(&key) {
                let line =
                    text.lines().position(|l| l.trim_start().starts_with(key.as_str())).map_or(0, |i| i + 1);
                return Err(parse(line, format!("unknown fusion parameter '{key}'")));
            }
            merged.insert(key, value);
        }
        let params: Self = toml::Value::Table(merged)
            .try_into()
            .map_err(|e: toml::de::Error| parse(0, e.message().to_string()))?;
        params.validate()?;
        Ok(params)
    }

    /// Checks every field's range.
    ///
    /// # Errors
    /// [`FusionError::BadParameter`] naming the first bad field.
    pub fn validate(&self) -> Result<(), FusionError> {
        let bad = |name: &'static str, value: String, why: &'static str| {
            Err(FusionError::BadParameter { name, value, why })
        };
        if !(self.min_depth_m > 0.0 && self.max_depth_m > self.min_depth_m) {
            return bad(
                "min_depth_m/max_depth_m",
                format!("{}..{}", self.min_depth_m, self.max_depth_m),
                "0 < min < max",
            );
        }
        if self.bilateral_radius > 15 {
            return bad("bilateral_radius", self.bilateral_radius.to_string(), "at most 15 pixels");
        }
        if !(self.bilateral_sigma_px > 0.0 && self.bilateral_sigma_m > 0.0) {
            return bad(
                "bilateral_sigma",
                format!("{} px, {} m", self.bilateral_sigma_px, self.bilateral_sigma_m),
                "> 0",
            );
        }
        if !(1..=8).contains(&self.level0_stride) {
            return bad("level0_stride", self.level0_stride.to_string(), "1..=8 pixels");
        }
        if self.icp_max_distance_m.is_nan() || self.icp_max_distance_m <= 0.0 {
            return bad("icp_max_distance_m", self.icp_max_distance_m.to_string(), "> 0");
        }
        if !(self.icp_max_angle_rad > 0.0 && self.icp_max_angle_rad < std::f32::consts::FRAC_PI_2) {
            return bad("icp_max_angle_rad", self.icp_max_angle_rad.to_string(), "in (0, pi/2)");
        }
        if !(self.icp_weight > 0.0 && self.icp_weight.is_finite()) {
            return bad("icp_weight", self.icp_weight.to_string(), "finite and > 0");
        }
        if !(self.label_intensity_scale > 0.0 && self.label_intensity_scale.is_finite()) {
            return bad("label_intensity_scale", self.label_intensity_scale.to_string(), "finite and > 0");
        }
        if self.image_huber.is_nan() || self.image_huber <= 0.0 {
            return bad("image_huber", self.image_huber.to_string(), "> 0");
        }
        if self.confidence_threshold.is_nan() || self.confidence_threshold < 0.0 {
            return bad("confidence_threshold", self.confidence_threshold.to_string(), ">= 0");
        }
        if self.weight_sigma.is_nan() || self.weight_sigma <= 0.0 {
            return bad("weight_sigma", self.weight_sigma.to_string(), "> 0");
        }
        if self.label_histogram_cap.is_nan() || self.label_histogram_cap < 2.0 {
            return bad("label_histogram_cap", self.label_histogram_cap.to_string(), ">= 2");
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn overrides_replace_only_the_named_fields_and_errors_name_the_line() {
        let base = FusionParams::default();
        let file = std::path::Path::new("tuning.toml");
        let parse_error = |text: &str| match base.with_overrides_toml(text, file) {
            Err(FusionError::Parse { line, message, .. }) => (line, message),
            other => panic!("not a parse error: {other:?}"),
        };
        let p =
            base.with_overrides_toml("# tuning\niterations = [2, 5, 10]\nmode = \"Icp\"\n", file).unwrap();
        assert_eq!(p.iterations, [2, 5, 10]);
        assert_eq!(p.mode, TrackingMode::Icp);
        assert_eq!(FusionParams { iterations: base.iterations, mode: base.mode, ..p }, base);
        let (line, message) = parse_error("icp_weight = 3.0\nicp_wieght = 2.0\n");
        assert_eq!(line, 2);
        assert!(message.contains("icp_wieght"), "{message}");
        let (line, _) = parse_error("icp_weight = 1.0\niterations = [1, 2\n");
        assert_eq!(line, 2);
        assert!(matches!(
            base.with_overrides_toml("level0_stride = 0\n", file),
            Err(FusionError::BadParameter { .. })
        ));
        parse_error("mode = 3\n");
        assert_eq!(base.with_overrides(None).unwrap(), base);
    }
}
