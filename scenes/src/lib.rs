//! Objects (procedural CAD meshes), scene files (TOML) and their loading.
