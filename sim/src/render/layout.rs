//! Where each output pixel samples the scene, in ideal (undistorted) pinhole pixel space.
//!
//! Lens distortion bends straight lines, so a distorted image cannot be rasterised directly. Straight 3-D
//! edges stay straight in *undistorted* normalised coordinates, so triangles are rasterised there, and each
//! output pixel is one sample at the exact undistorted position of its pixel centre
//! (`CameraModel::pixel_to_normalized`). Labels, depth and colour of a pixel therefore all come from the one
//! ray through that pixel centre: no resampling, no mixed labels, exact silhouettes.
//!
//! Samples are bucketed into unit cells of the ideal pinhole pixel grid `u' = fx·xn + cx`, `v' = fy·yn + cy`
//! (for a camera without distortion every cell holds exactly its own pixel), and cells into square tiles that
//! are rasterised in parallel. Samples are stored tile by tile, so each tile owns one contiguous range.

use rayon::prelude::*;
use robots::CameraModel;

/// Side of a raster tile, in cells (ideal pixels).
pub const TILE: usize = 32;

/// The sample layout of one camera model. Building it costs one undistortion per pixel, so it is cached
/// (see [`LayoutCache`](super::LayoutCache)).
#[derive(Clone, Debug)]
pub struct SampleLayout {
    /// The camera this layout was built for.
    pub camera: CameraModel,
    /// First cell index (ideal pixel column, row) of the grid.
    pub(crate) cell_x0: i64,
    pub(crate) cell_y0: i64,
    /// Grid size in cells.
    pub(crate) cells_w: usize,
    pub(crate) cells_h: usize,
    /// Grid size in tiles.
    pub(crate) tiles_x: usize,
    pub(crate) tiles_y: usize,
    /// Sample range of each cell, indexed by [`SampleLayout::cell_slot`]; `cells + 1` entries.
    pub(crate) cell_start: Vec<u32>,
    /// Ideal pinhole pixel coordinates of each sample, in sample order.
    pub(crate) sample_uv: Vec<[f64; 2]>,
    /// Sample index of each output pixel (the inverse permutation).
    pub(crate) pixel_sample: Vec<u32>,
    /// Undistorted normalised coordinates (x/z, y/z) of each output pixel centre, in pixel order.
    pub(crate) pixel_xn: Vec<[f64; 2]>,
    /// Bounding box `[u_min, v_min, u_max, v_max]` of the samples of each tile row (`tile * TILE + row`),
    /// used to accept or reject whole rows of a large triangle with a few edge evaluations.
    pub(crate) row_bounds: Vec<[f64; 4]>,
}

impl SampleLayout {
    /// Builds the layout of `camera`: undistorts every pixel centre and buckets the samples.
    pub fn new(camera: &CameraModel) -> Self {
        let k = camera.intrinsics;
        let (w, h) = (k.width as usize, k.height as usize);
        let pixel_xn: Vec<[f64; 2]> = if camera.distortion.is_zero() {
            (0..w * h).map(|i| [((i % w) as f64 - k.cx) / k.fx, ((i / w) as f64 - k.cy) / k.fy]).collect()
        } else {
            (0..h)
                .into_par_iter()
                .flat_map_iter(|v| {
                    (0..w).map(move |u| {
                        let xn = camera.pixel_to_normalized(nalgebra::Point2::new(u as f64, v as f64));
                        [xn.x, xn.y]
                    })
                })
                .collect()
        };
        // Ideal pinhole pixel position of each pixel's sample; exact integers without distortion.
        let uv: Vec<[f64; 2]> = if camera.distortion.is_zero() {
            (0..w * h).map(|i| [(i % w) as f64, (i / w) as f64]).collect()
        } else {
            pixel_xn.iter().map(|x| [k.fx * x[0] + k.cx, k.fy * x[1] + k.cy]).collect()
        };
        let cell_of = |p: &[f64; 2]| ((p[0] + 0.5).floor() as i64, (p[1] + 0.5).floor() as i64);
        let (mut x0, mut y0, mut x1, mut y1) = (i64::MAX, i64::MAX, i64::MIN, i64::MIN);
        for p in &uv {
            let (cx, cy) = cell_of(p);
            x0 = x0.min(cx);
            y0 = y0.min(cy);
            x1 = x1.max(cx);
            y1 = y1.max(cy);
        }
        if uv.is_empty() {
            (x0, y0, x1, y1) = (0, 0, -1, -1);
        }
        let cells_w = (x1 - x0 + 1).max(0) as usize;
        let cells_h = (y1 - y0 + 1).max(0) as usize;
        let tiles_x = cells_w.div_ceil(TILE);
        let tiles_y = cells_h.div_ceil(TILE);
        let n_slots = tiles_x * tiles_y * TILE * TILE;
        let slot_of = |cx: i64, cy: i64| {
            let (lx, ly) = ((cx - x0) as usize, (cy - y0) as usize);
            Self::slot(tiles_x, lx, ly)
        };
        // Counting sort of the samples by cell slot (tile-major, then row-major inside the tile).
        let mut count = vec![0u32; n_slots + 1];
        let slots: Vec<usize> = uv
            .iter()
            .map(|p| {
                let (cx, cy) = cell_of(p);
                slot_of(cx, cy)
            })
            .collect();
        for &s in &slots {
            count[s + 1] += 1;
        }
        for i in 0..n_slots {
            count[i + 1] += count[i];
        }
        let cell_start = count.clone();
        let mut next = count;
        let mut sample_uv = vec![[0.0; 2]; uv.len()];
        let mut pixel_sample = vec![0u32; uv.len()];
        for (pix, &s) in slots.iter().enumerate() {
            let at = next[s] as usize;
            next[s] += 1;
            sample_uv[at] = uv[pix];
            pixel_sample[pix] = at as u32;
        }
        let n_rows = tiles_x * tiles_y * TILE;
        let mut row_bounds = vec![[f64::MAX, f64::MAX, f64::MIN, f64::MIN]; n_rows];
        for (r, b) in row_bounds.iter_mut().enumerate() {
            for &[u, v] in &sample_uv[cell_start[r * TILE] as usize..cell_start[(r + 1) * TILE] as usize] {
                *b = [b[0].min(u), b[1].min(v), b[2].max(u), b[3].max(v)];
            }
        }
        Self {
            camera: *camera,
            cell_x0: x0,
            cell_y0: y0,
            cells_w,
            cells_h,
            tiles_x,
            tiles_y,
            cell_start,
            sample_uv,
            pixel_sample,
            pixel_xn,
            row_bounds,
        }
    }

    /// Slot of the cell at grid position (lx, ly): tiles in row-major order, cells row-major inside a tile.
    #[inline]
    pub(crate) fn slot(tiles_x: usize, lx: usize, ly: usize) -> usize {
        let (tx, ty) = (lx / TILE, ly / TILE);
        (ty * tiles_x + tx) * TILE * TILE + (ly % TILE) * TILE + (lx % TILE)
    }

    /// Number of output pixels.
    pub fn num_pixels(&self) -> usize {
        self.pixel_xn.len()
    }

    /// Number of raster tiles.
    pub(crate) fn num_tiles(&self) -> usize {
        self.tiles_x * self.tiles_y
    }

    /// Sample index range of tile `t`.
    pub(crate) fn tile_samples(&self, t: usize) -> std::ops::Range<usize> {
        let s0 = self.cell_start[t * TILE * TILE] as usize;
        let s1 = self.cell_start[(t + 1) * TILE * TILE] as usize;
        s0..s1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use robots::{Distortion, Intrinsics};

    fn cam(distortion: Distortion) -> CameraModel {
        CameraModel {
            intrinsics: Intrinsics { width: 64, height: 48, fx: 60.0, fy: 58.0, cx: 31.2, cy: 23.7 },
            distortion,
        }
    }

    #[test]
    fn every_pixel_is_sampled_once_in_its_cell() {
        for d in [Distortion::NONE, Distortion { k1: -0.2, k2: 0.1, p1: 0.002, p2: -0.001, k3: 0.0 }] {
            let l = SampleLayout::new(&cam(d));
            assert_eq!(l.num_pixels(), 64 * 48);
            let mut seen = vec![false; l.num_pixels()];
            for (p, &s) in l.pixel_sample.iter().enumerate() {
                assert!(!seen[s as usize], "sample {s} used twice");
                seen[s as usize] = true;
                // The sample holds this pixel's ideal position.
                let xn = l.pixel_xn[p];
                let k = l.camera.intrinsics;
                let [u, v] = l.sample_uv[s as usize];
                assert!((u - (k.fx * xn[0] + k.cx)).abs() < 1e-9 && (v - (k.fy * xn[1] + k.cy)).abs() < 1e-9);
            }
            // Each sample sits inside the cell whose range holds it.
            for ly in 0..l.cells_h {
                for lx in 0..l.cells_w {
                    let slot = SampleLayout::slot(l.tiles_x, lx, ly);
                    for s in l.cell_start[slot] as usize..l.cell_start[slot + 1] as usize {
                        let [u, v] = l.sample_uv[s];
                        assert_eq!((u + 0.5).floor() as i64, l.cell_x0 + lx as i64);
                        assert_eq!((v + 0.5).floor() as i64, l.cell_y0 + ly as i64);
                    }
                }
            }
            // The tiles partition the samples.
            let total: usize = (0..l.num_tiles()).map(|t| l.tile_samples(t).len()).sum();
            assert_eq!(total, l.num_pixels());
        }
    }

    #[test]
    fn samples_reproject_to_their_pixel_centres() {
        let c = cam(Distortion { k1: -0.2, k2: 0.1, p1: 0.002, p2: -0.001, k3: 0.0 });
        let l = SampleLayout::new(&c);
        for (pix, xn) in l.pixel_xn.iter().enumerate() {
            let px = c.normalized_to_pixel(nalgebra::Vector2::new(xn[0], xn[1]));
            assert!((px.x - (pix % 64) as f64).abs() < 1e-6 && (px.y - (pix / 64) as f64).abs() < 1e-6);
        }
    }
}
