//! Scene geometry on the device: every item's mesh in its own frame, uploaded once and reused while the
//! scene holds the same meshes (poses change per frame and go in a separate transform buffer).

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
    /// Item index of each triangle.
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
        Geometry {
            keys: scene.items.iter().map(|it| key_of(&it.mesh)).collect(),
            positions: storage(device, "positions", bytemuck::cast_slice(&positions)),
            indices: storage(device, "indices", bytemuck::cast_slice(&indices)),
            tri_item: storage(device, "tri_item", bytemuck::cast_slice(&tri_item)),
            num_triangles: tri_item.len() as u32,
            tri_item_host: tri_item,
        }
    }
}
