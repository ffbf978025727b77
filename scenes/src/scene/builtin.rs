//! The scenes shipped in `scenes/data/`, embedded in the binary.

use super::{Scene, SceneError};

/// (name, file path shown in errors, TOML text).
const BUILTINS: [(&str, &str, &str); 4] = [
    ("oil_change", "scenes/data/oil_change.toml", include_str!("../../data/oil_change.toml")),
    ("cluttered_1", "scenes/data/cluttered_1.toml", include_str!("../../data/cluttered_1.toml")),
    ("cluttered_2", "scenes/data/cluttered_2.toml", include_str!("../../data/cluttered_2.toml")),
    ("cluttered_3", "scenes/data/cluttered_3.toml", include_str!("../../data/cluttered_3.toml")),
];

const NAMES: [&str; 4] = [BUILTINS[0].0, BUILTINS[1].0, BUILTINS[2].0, BUILTINS[3].0];

/// Names of the builtin scenes; `oil_change` is the default.
pub fn builtin_names() -> &'static [&'static str] {
    &NAMES
}

/// A builtin scene by name.
pub fn builtin(name: &str) -> Result<Scene, SceneError> {
    let (_, file, text) = BUILTINS
        .iter()
        .find(|b| b.0 == name)
        .ok_or_else(|| SceneError::UnknownBuiltin { name: name.to_string(), known: NAMES.join(", ") })?;
    Scene::from_toml_str(text, file)
}
