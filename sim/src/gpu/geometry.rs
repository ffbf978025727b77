//! Scene geometry on the device: every item's mesh in its own frame, uploaded once and reused while the
//! scene holds the same meshes (poses change per frame and go in a separate transform buffer).

use std::collections::HashMap;
use std::sync::Arc;

use scenes::TriMesh;
use wgpu::util::DeviceExt;

use crate::render::RenderScene;

/// Identity of one item's mesh: the shared allocation and its size (a scene rebuilt from the same
/// instance shares the same `Arc`s, so this stays equal across frames and robot moves).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
struct MeshKey {
    ptr: usize,
    vertices: usize,
    triangles: usize,
}

fn key_of(mesh: &Arc<TriMesh>) -> MeshKey {
    MeshKey {
        ptr: Arc::as_ptr(mesh) as usize,
        vertices: mesh.vertices.len(),
        triangles: mesh.triangles.len(),
    }
}

/// Uploaded meshes of a list of items.
pub(crate) struct Geometry {
    keys: Vec<MeshKey>,
    /// Item-frame vertex positions (xyz, w unused), metres, all items concatenated.
    pub positions: wgpu::Buffer,
    /// Three global vertex indices per triangle.
    pub indices: wgpu::Buffer,
    /// Per triangle: item index, then the triangles across its edges (v0v1, v1v2, v2v0) in the same item,
    /// `u32::MAX` where there is none. The resolve pass walks these when a pixel's ray misses the triangle
    /// rasterised at the pixel (a sliver thinner than a texel between it and the hit).
    pub tri_item: wgpu::Buffer,
    /// Item index of each triangle, on the host (for labels after readback).
    pub tri_item_host: Vec<u32>,
    /// Number of triangles.
    pub num_triangles: u32,
}

/// Storage buffers may not be empty; pad to one element.
fn storage(device: &wgpu::Device, label: &str, bytes: &[u8]) -> wgpu::Buffer {
    let pad = [0u8; 16];
    let contents = if bytes.is_empty() { &pad[..] } else { bytes };
    device.create_buffer_init(&wgpu::util::BufferInitDescriptor {
        label: Some(label),
        contents,
        usage: wgpu::BufferUsages::STORAGE,
    })
}

impl Geometry {
    /// True when `scene`'s items have the meshes this geometry was built from, in the same order.
    pub fn matches(&self, scene: &RenderScene) -> bool {
        self.keys.len() == scene.items.len()
            && scene.items.iter().zip(&self.keys).all(|(it, k)| key_of(&it.mesh) == *k)
    }

    /// Uploads the meshes of `scene`'s items.
    pub fn upload(device: &wgpu::Device, scene: &RenderScene) -> Geometry {
        let nv: usize = scene.items.iter().map(|it| it.mesh.vertices.len()).sum();
        let nt: usize = scene.items.iter().map(|it| it.mesh.triangles.len()).sum();
        let mut positions: Vec<[f32; 4]> = Vec::with_capacity(nv);
        let mut indices: Vec<u32> = Vec::with_capacity(3 * nt);
        let mut tri_item: Vec<u32> = Vec::with_capacity(nt);
        for (i, it) in scene.items.iter().enumerate() {
            let base = positions.len() as u32;
            positions.extend(it.mesh.vertices.iter().map(|p| [p.x as f32, p.y as f32, p.z as f32, 1.0]));
            for t in &it.mesh.triangles {
                indices.extend([base + t[0], base + t[1], base + t[2]]);
            }
            tri_item.extend(std::iter::repeat_n(i as u32, it.mesh.triangles.len()));
        }
        let adjacency = adjacency(&positions, &indices, &tri_item);
        let tri_info: Vec<[u32; 4]> =
            tri_item.iter().zip(&adjacency).map(|(&item, n)| [item, n[0], n[1], n[2]]).collect();
        Geometry {
            keys: scene.items.iter().map(|it| key_of(&it.mesh)).collect(),
            positions: storage(device, "positions", bytemuck::cast_slice(&positions)),
            indices: storage(device, "indices", bytemuck::cast_slice(&indices)),
            tri_item: storage(device, "tri_info", bytemuck::cast_slice(&tri_info)),
            num_triangles: tri_item.len() as u32,
            tri_item_host: tri_item,
        }
    }
}

/// Edge neighbours of every triangle: for edge k (vertices k, k + 1 mod 3) another triangle of the same item
/// with an edge between the same two positions (compared as f32 bit patterns, so split vertices still join),
/// or `u32::MAX`. On non-manifold edges one of the others is taken.
fn adjacency(positions: &[[f32; 4]], indices: &[u32], tri_item: &[u32]) -> Vec<[u32; 3]> {
    type Key = (u32, [u32; 3], [u32; 3]);
    let bits = |v: u32| {
        let p = positions[v as usize];
        [p[0].to_bits(), p[1].to_bits(), p[2].to_bits()]
    };
    let key = |t: usize, k: usize| -> Key {
        let (a, b) = (bits(indices[3 * t + k]), bits(indices[3 * t + (k + 1) % 3]));
        (tri_item[t], a.min(b), a.max(b))
    };
    let mut edges: HashMap<Key, [u32; 2]> = HashMap::with_capacity(indices.len());
    for t in 0..tri_item.len() {
        for k in 0..3 {
            let e = edges.entry(key(t, k)).or_insert([u32::MAX; 2]);
            if e[0] == u32::MAX {
                e[0] = t as u32;
            } else if e[1] == u32::MAX {
                e[1] = t as u32;
            }
        }
    }
    (0..tri_item.len())
        .map(|t| {
            std::array::from_fn(|k| {
                let e = edges[&key(t, k)];
                if e[0] == t as u32 {
                    e[1]
                } else {
                    e[0]
                }
            })
        })
        .collect()
}
