//! What can go wrong on the GPU path.

/// Errors of the GPU renderer. Each message is one line and says how to fall back to the CPU renderer.
#[derive(Debug, thiserror::Error)]
pub enum GpuError {
    /// No wgpu adapter (Vulkan, Metal, DX12 or GL) was found.
    #[error(
        "no GPU adapter found (backends tried: {backends}; set WGPU_BACKEND=vulkan|gl to force one, or install a \
         Vulkan driver such as Debian's mesa-vulkan-drivers); use --backend cpu"
    )]
    NoAdapter {
        /// The backends that were searched.
        backends: String,
    },
    /// The adapter lacks a capability the renderer needs.
    #[error("GPU adapter \"{adapter}\" ({backend}) lacks {missing}; use --backend cpu")]
    MissingCapabilities {
        /// Adapter name.
        adapter: String,
        /// Backend of the adapter.
        backend: String,
        /// What is missing.
        missing: String,
    },
    /// The device could not be created.
    #[error("GPU adapter \"{adapter}\" refused a device: {reason}; use --backend cpu")]
    Device {
        /// Adapter name.
        adapter: String,
        /// The driver's reason.
        reason: String,
    },
    /// A render needs more memory per buffer than the device allows.
    #[error("a GPU buffer of {needed} bytes exceeds the device limit of {limit} bytes; use --backend cpu")]
    TooLarge {
        /// Bytes needed.
        needed: u64,
        /// Largest storage buffer binding, bytes.
        limit: u64,
    },
    /// Reading results back failed (device lost, out of memory).
    #[error("GPU readback failed: {0}; use --backend cpu")]
    Readback(String),
}
