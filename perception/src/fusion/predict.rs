//! The map's predicted view: surfels splatted into the depth camera at a pose with a z-buffer, giving the
//! vertex, normal and intensity maps tracking aligns to, and the surfel index map fusion associates with.

use nalgebra::Isometry3;
use rayon::prelude::*;

use super::camera::{FusionCamera, LANES};
use super::math::{dot, to_lanes, Rigid32};
use super::pyramid::MapPyramid;
use super::simd::avx2_multiversion;
use super::surfel::{Surfel, MAX_LABELS};

/// Index-map entry of a pixel no surfel covers.
pub const NO_SURFEL: u32 = u32::MAX;

/// What the predicted view's intensity map holds.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PredictedIntensity {
    /// Nothing (ICP only).
    None,
    /// Label id x scale.
    Label(f32),
    /// Grey level of the surfel colour, 0..1.
    Grey,
}

/// Grey level (0..1) of an 8-bit RGB colour (ITU-R BT.601 weights).
#[inline]
pub fn grey(c: [u8; 3]) -> f32 {
    (0.299 * c[0] as f32 + 0.587 * c[1] as f32 + 0.114 * c[2] as f32) * (1.0 / 255.0)
}

/// The label "intensity" of label id `label`: `label · scale`, NaN for ids outside the histogram (unknown).
#[inline]
pub fn label_intensity(label: u8, scale: f32) -> f32 {
    if (label as usize) < MAX_LABELS {
        label as f32 * scale
    } else {
        f32::NAN
    }
}

/// Calls `f(index in the band, squared distance to the pixel centre)` for the 2x2 pixels around `px` that
/// lie in image rows `r0..r1` and columns `0..w` (`px` > -1 in both coordinates); the band's buffers start
/// at row `r0`.
#[inline(always)]
fn for_footprint_in_rows(px: [f32; 2], w: usize, r0: usize, r1: usize, mut f: impl FnMut(usize, f32)) {
    // floor(x) = trunc(x + 1) - 1 for x > -1, without a libm call.
    let (u0, v0) = ((px[0] + 1.0) as i64 - 1, (px[1] + 1.0) as i64 - 1);
    for v in v0..v0 + 2 {
        if v < r0 as i64 || v >= r1 as i64 {
            continue;
        }
        for u in u0..u0 + 2 {
            if u < 0 || u >= w as i64 {
                continue;
            }
            let (du, dv) = (px[0] - u as f32, px[1] - v as f32);
            f((v as usize - r0) * w + u as usize, du * du + dv * dv);
        }
    }
}

/// Image rows per splatting band: the bands are splatted in parallel, each into its own rows of the
/// z-buffers (a band's buffers, ~250 KB, stay in the core's cache; no per-thread full-frame buffers to clear
/// and merge).
const BAND_ROWS: usize = 32;
/// Most surfels one projection chunk holds (a splat's rank in its band keeps the chunk in bits 24..32 and
/// the position in the chunk's band list in bits 0..24).
const MAX_CHUNK_SURFELS: usize = 1 << 24;

/// What the z-passes read of a splatted surfel: level-0 pixel coordinates and depth (camera frame, metres).
#[derive(Clone, Copy, Debug)]
struct Splat {
    px: [f32; 2],
    z: f32,
}

/// What the maps take from the surfel that wins a pixel (camera frame of the prediction).
#[derive(Clone, Copy, Debug)]
struct SplatAttr {
    vertex: [f32; 3],
    normal: [f32; 3],
    radius: f32,
    intensity: f32,
    index: u32,
}

/// One projection chunk's visible surfels, listed per band their footprint touches, in surfel order.
#[derive(Debug, Default)]
struct ChunkSplats {
    splats: Vec<Vec<Splat>>,
    attrs: Vec<Vec<SplatAttr>>,
}

/// Buffers of the predicted view, reused every frame.
#[derive(Debug)]
pub struct Prediction {
    chunks: Vec<ChunkSplats>,
    zmin: Vec<u32>,
    key: Vec<u64>,
    /// Surfel index per level-0 pixel ([`NO_SURFEL`] for none).
    pub index: Vec<u32>,
    /// Radius of the surfel of each level-0 pixel, metres (0 for none).
    pub radius: Vec<f32>,
    /// Vertex/normal/intensity pyramid of the prediction, in the camera frame of `t_world_camera`.
    pub maps: MapPyramid,
    /// Pose the prediction was made at (`T_world_ir`).
    pub t_world_camera: Isometry3<f64>,
    /// False until the first prediction.
    pub valid: bool,
    /// Time the last [`Prediction::render`] spent on the pyramid of the view, milliseconds.
    pub pyramid_ms: f64,
}

/// The intensity a surfel shows in the predicted view.
#[inline(always)]
fn surfel_intensity(s: &Surfel, intensity: PredictedIntensity) -> f32 {
    match intensity {
        PredictedIntensity::None => f32::NAN,
        PredictedIntensity::Label(scale) => label_intensity(s.label, scale),
        PredictedIntensity::Grey => grey(s.color),
    }
}

avx2_multiversion! {
    /// Projects the chunk of `chunk_len` surfels from `start` into `buf`'s band lists (see
    /// [`Prediction::render`]).
    fn project_chunk(
        camera: &FusionCamera,
        surfels: &[Surfel],
        start: usize,
        chunk_len: usize,
        t_cw: &Rigid32,
        min_depth_m: f32,
        intensity: PredictedIntensity,
        buf: &mut ChunkSplats,
    ) {
        let (w, h) = (camera.width(), camera.height());
        let lo = start.min(surfels.len());
        let hi = (lo + chunk_len).min(surfels.len());
        for (g, group) in surfels[lo..hi].chunks(LANES).enumerate() {
            // The group's transform and projection lane by lane (vector code), the rest per surfel.
            let pw = to_lanes(group.iter().map(|s| s.position));
            let (pl, pu, pv, projected) = camera.move_and_project_lanes(t_cw, &pw);
            for (l, s) in group.iter().enumerate() {
                let k = g * LANES + l;
                let p = [pl[0][l], pl[1][l], pl[2][l]];
                if p[2] < min_depth_m {
                    continue;
                }
                let nc = t_cw.rotate(s.normal);
                if dot(nc, p) > 0.0 {
                    continue; // seen from behind
                }
                if !projected[l] {
                    continue;
                }
                let px = [pu[l], pv[l]];
                if !(px[0] > -1.0 && px[1] > -1.0 && px[0] < w as f32 && px[1] < h as f32) {
                    continue;
                }
                let splat = Splat { px, z: p[2] };
                let attr = SplatAttr {
                    vertex: p,
                    normal: nc,
                    radius: s.radius,
                    intensity: surfel_intensity(s, intensity),
                    index: (lo + k) as u32,
                };
                // The footprint's rows are floor(py) and the one below (floor as in the footprint).
                let v0 = (px[1] + 1.0) as i64 - 1;
                let first = v0.max(0) as usize / BAND_ROWS;
                let last = (v0 + 1).min(h as i64 - 1) as usize / BAND_ROWS;
                for b in first..=last {
                    buf.splats[b].push(splat);
                    buf.attrs[b].push(attr);
                }
            }
        }
    }
}

avx2_multiversion! {
    /// Both z-passes of band `b` over the chunks' lists, and the band's rows of the maps (see
    /// [`Prediction::render`]).
    fn splat_band(
        chunks: &[ChunkSplats],
        b: usize,
        w: usize,
        h: usize,
        zmin: &mut [u32],
        key: &mut [u64],
        vertex: &mut [[f32; 3]],
        normal: &mut [[f32; 3]],
        inten: &mut [f32],
        index: &mut [u32],
        radius: &mut [f32],
    ) {
        let (r0, r1) = (b * BAND_ROWS, (b * BAND_ROWS + BAND_ROWS).min(h));
        zmin.fill(u32::MAX);
        for c in chunks {
            for s in &c.splats[b] {
                let zb = s.z.to_bits();
                for_footprint_in_rows(s.px, w, r0, r1, |j, _| zmin[j] = zmin[j].min(zb));
            }
        }
        // Each pixel's depth limit of pass 2: within 1 cm or 2 % of the nearest depth (NaN, so no
        // surfel passes, where nothing landed).
        for z in zmin.iter_mut() {
            let near = f32::from_bits(*z);
            *z = (near + (0.01f32).max(0.02 * near)).to_bits();
        }
        // Pass 2 writes a pixel's maps whenever its key improves, so they end up holding the minimum
        // key's surfel without a gather over the surfels afterwards.
        key.fill(u64::MAX);
        vertex.fill([0.0; 3]);
        normal.fill([0.0; 3]);
        inten.fill(f32::NAN);
        index.fill(NO_SURFEL);
        radius.fill(0.0);
        for (ci, c) in chunks.iter().enumerate() {
            for (k, (s, a)) in c.splats[b].iter().zip(&c.attrs[b]).enumerate() {
                // Rank in the band: chunk, then position in the chunk's list, i.e. surfel order.
                let rank = ((ci as u64) << 24) | k as u64;
                let z = s.z;
                for_footprint_in_rows(s.px, w, r0, r1, |j, d2| {
                    if z <= f32::from_bits(zmin[j]) {
                        // d2 < 2 (pixel units), so d2·1e6 fits a u32 (a cheaper conversion than u64).
                        let kj = (((d2 * 1e6) as u32 as u64) << 32) | rank;
                        if kj < key[j] {
                            key[j] = kj;
                            vertex[j] = a.vertex;
                            normal[j] = a.normal;
                            inten[j] = a.intensity;
                            index[j] = a.index;
                            radius[j] = a.radius;
                        }
                    }
                });
            }
        }
    }
}

impl Prediction {
    /// Buffers for `camera`.
    pub fn new(camera: &FusionCamera) -> Self {
        let n = camera.width() * camera.height();
        Self {
            chunks: Vec::new(),
            zmin: vec![u32::MAX; n],
            key: vec![u64::MAX; n],
            index: vec![NO_SURFEL; n],
            radius: vec![0.0; n],
            maps: MapPyramid::new(camera),
            t_world_camera: Isometry3::identity(),
            valid: false,
            pyramid_ms: 0.0,
        }
    }

    /// Renders `surfels` from `t_world_camera`: each surfel in front of the camera and facing it covers the
    /// 2x2 pixels around its projection (its radius is at least √2 pixels where it was made), nearest wins.
    ///
    /// Pass 1: nearest depth per pixel over each surfel's 2x2 footprint. Pass 2: among the surfels within a
    /// depth tolerance of that nearest one, the one projecting closest to the pixel centre wins, ties to the
    /// lower surfel index (a pure z-test would prefer whichever neighbour's quantised depth happens to be
    /// smaller: a bias towards the camera). The surfels are projected once, in parallel chunks, into lists
    /// per band of [`BAND_ROWS`] image rows; then each band runs both passes over its lists and fills its rows
    /// of the maps on its own. Both passes take minima of keys that keep the surfel order, so the view does
    /// not depend on the number of threads or on the split.
    pub fn render(
        &mut self,
        camera: &FusionCamera,
        surfels: &[Surfel],
        t_world_camera: &Isometry3<f64>,
        min_depth_m: f32,
        intensity: PredictedIntensity,
    ) {
        let (w, h) = (camera.width(), camera.height());
        let t_cw = Rigid32::from_isometry(&t_world_camera.inverse());
        let bands = h.div_ceil(BAND_ROWS);
        // Chunks only spread the projection over the threads (any split gives the same view).
        let n_chunks =
            (4 * rayon::current_num_threads()).max(surfels.len().div_ceil(MAX_CHUNK_SURFELS)).clamp(1, 255);
        let chunk_len = surfels.len().div_ceil(n_chunks).max(1);
        self.chunks.resize_with(n_chunks, ChunkSplats::default);
        self.chunks.par_iter_mut().enumerate().for_each(|(c, buf)| {
            buf.splats.resize_with(bands, Vec::new);
            buf.attrs.resize_with(bands, Vec::new);
            buf.splats.iter_mut().for_each(Vec::clear);
            buf.attrs.iter_mut().for_each(Vec::clear);
            project_chunk(camera, surfels, c * chunk_len, chunk_len, &t_cw, min_depth_m, intensity, buf);
        });
        let chunks = &self.chunks;
        let rows = BAND_ROWS * w;
        let l0 = &mut self.maps.levels[0];
        self.zmin
            .par_chunks_mut(rows)
            .zip(self.key.par_chunks_mut(rows))
            .zip(l0.vertex.par_chunks_mut(rows))
            .zip(l0.normal.par_chunks_mut(rows))
            .zip(l0.intensity.par_chunks_mut(rows))
            .zip(self.index.par_chunks_mut(rows))
            .zip(self.radius.par_chunks_mut(rows))
            .enumerate()
            .for_each(|(b, ((((((zmin, key), vertex), normal), inten), index), radius))| {
                splat_band(chunks, b, w, h, zmin, key, vertex, normal, inten, index, radius)
            });
        let t_pyr = std::time::Instant::now();
        self.maps.build_from_level0(intensity != PredictedIntensity::None, true);
        self.pyramid_ms = t_pyr.elapsed().as_secs_f64() * 1e3;
        self.t_world_camera = *t_world_camera;
        self.valid = true;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fusion::surfel::NO_LABEL;
    use nalgebra::{Translation3, UnitQuaternion};
    use rand::{Rng, SeedableRng};

    /// Surfels on a few overlapping planes in front of the camera, more than the pixels (several per pixel,
    /// as in a dense map), with noise so that near depths tie and compete.
    fn scene(n: usize) -> Vec<Surfel> {
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        (0..n)
            .map(|k| {
                let z = [0.8f32, 0.805, 1.2][k % 3] + rng.random_range(-0.002..0.002);
                let (x, y) = (rng.random_range(-0.6..0.6) * z, rng.random_range(-0.45..0.45) * z);
                Surfel {
                    position: [x, y, z],
                    radius: 0.002,
                    normal: [0.0, 0.0, -1.0],
                    confidence: 1.0,
                    color: [0; 3],
                    label: (k % 5) as u8,
                    init_frame: 0,
                    last_frame: 0,
                    label_weights: [0.0; MAX_LABELS],
                }
            })
            .chain(std::iter::once(Surfel {
                label: NO_LABEL,
                ..Surfel {
                    position: [0.0, 0.0, -1.0], // behind the camera
                    radius: 0.002,
                    normal: [0.0, 0.0, 1.0],
                    confidence: 1.0,
                    color: [0; 3],
                    label: 0,
                    init_frame: 0,
                    last_frame: 0,
                    label_weights: [0.0; MAX_LABELS],
                }
            }))
            .collect()
    }

    #[test]
    fn view_does_not_depend_on_the_thread_count_and_keeps_the_nearest_layer() {
        let cam = FusionCamera::new(&robots::Kinect1Rig::nominal().ir);
        let surfels = scene(400_000);
        let pose = Isometry3::from_parts(
            Translation3::new(0.01, -0.02, 0.0),
            UnitQuaternion::from_euler_angles(0.01, -0.02, 0.005),
        );
        let render = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let mut p = Prediction::new(&cam);
            pool.install(|| p.render(&cam, &surfels, &pose, 0.3, PredictedIntensity::Label(1.0)));
            p
        };
        let (a, b) = (render(1), render(3));
        assert!(a.valid && b.valid);
        assert_eq!(a.index, b.index);
        assert_eq!(a.radius, b.radius);
        let l = (&a.maps.levels[0], &b.maps.levels[0]);
        assert_eq!(l.0.vertex, l.1.vertex);
        assert_eq!(l.0.normal, l.1.normal);
        assert!(l.0.intensity.iter().zip(&l.1.intensity).all(|(x, y)| x.to_bits() == y.to_bits()));
        // Each pixel's maps are those of the surfel its index names, and a pixel that any near-layer surfel
        // covers never shows the far layer at 1.2 m.
        let t_cw = Rigid32::from_isometry(&pose.inverse());
        let (w, h) = (cam.width(), cam.height());
        let mut near_cover = vec![false; w * h];
        for s in surfels.iter().filter(|s| s.position[2] < 1.0 && s.position[2] > 0.0) {
            if let Some(px) = cam.project(t_cw.apply(s.position)) {
                if px[0] > -1.0 && px[1] > -1.0 {
                    for_footprint_in_rows(px, w, 0, h, |j, _| near_cover[j] = true);
                }
            }
        }
        let covered = a.index.iter().filter(|&&i| i != NO_SURFEL).count();
        assert!(covered > 280_000, "{covered}");
        for (j, &i) in a.index.iter().enumerate().filter(|(_, &i)| i != NO_SURFEL) {
            let s = &surfels[i as usize];
            assert!(!near_cover[j] || s.position[2] < 1.0, "pixel {j} shows the hidden layer");
            assert_eq!(l.0.vertex[j], t_cw.apply(s.position));
            assert_eq!(a.radius[j], s.radius);
        }
    }
}
