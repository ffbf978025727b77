//! Adapter and device selection, with the capability checks the renderer relies on.

use super::GpuError;

/// An open device and what it is.
pub(crate) struct Device {
    pub device: wgpu::Device,
    pub queue: wgpu::Queue,
    pub info: wgpu::AdapterInfo,
    pub limits: wgpu::Limits,
}

/// Opens the default adapter (backends from `WGPU_BACKEND`, else all compiled in; high performance
/// preferred) and checks it can run the renderer: compute shaders and storage buffers in the vertex stage.
pub(crate) fn open() -> Result<Device, GpuError> {
    let desc = wgpu::InstanceDescriptor::new_without_display_handle_from_env();
    let backends = desc.backends;
    let instance = wgpu::Instance::new(desc);
    let adapter = pollster::block_on(instance.request_adapter(&wgpu::RequestAdapterOptions {
        power_preference: wgpu::PowerPreference::HighPerformance,
        force_fallback_adapter: false,
        compatible_surface: None,
        apply_limit_buckets: false,
    }))
    .map_err(|_| GpuError::NoAdapter { backends: format!("{backends:?}") })?;
    let info = adapter.get_info();
    let down = adapter.get_downlevel_capabilities();
    let adapter_limits = adapter.limits();
    let mut missing = Vec::new();
    if !down.flags.contains(wgpu::DownlevelFlags::COMPUTE_SHADERS) {
        missing.push("compute shaders".to_string());
    }
    if !down.flags.contains(wgpu::DownlevelFlags::VERTEX_STORAGE) {
        missing.push("storage buffers in vertex shaders".to_string());
    }
    if adapter_limits.max_storage_buffers_per_shader_stage < 6 {
        missing.push(format!(
            "6 storage buffers per shader stage (has {})",
            adapter_limits.max_storage_buffers_per_shader_stage
        ));
    }
    if !missing.is_empty() {
        return Err(GpuError::MissingCapabilities {
            adapter: info.name.clone(),
            backend: format!("{:?}", info.backend),
            missing: missing.join(", "),
        });
    }
    // Ask for the adapter's own limits: large buffers let big candidate batches go in one submission.
    let (device, queue) = pollster::block_on(adapter.request_device(&wgpu::DeviceDescriptor {
        label: Some("sim::gpu"),
        required_features: wgpu::Features::empty(),
        required_limits: adapter_limits.clone(),
        experimental_features: wgpu::ExperimentalFeatures::disabled(),
        memory_hints: wgpu::MemoryHints::Performance,
        trace: wgpu::Trace::Off,
    }))
    .map_err(|e| GpuError::Device { adapter: info.name.clone(), reason: e.to_string() })?;
    Ok(Device { device, queue, info, limits: adapter_limits })
}
