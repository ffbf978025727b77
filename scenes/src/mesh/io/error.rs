//! Errors from reading and writing mesh files.

/// A mesh file could not be read or written. Every variant names the file; parse errors also say where
/// (`line 12`, `face 7`, `header`).
#[derive(Debug, thiserror::Error)]
pub enum MeshError {
    /// The file could not be opened, read or written.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The extension is neither `.ply` nor `.obj`.
    #[error("{file}: unknown mesh format (expected a .ply or .obj extension)")]
    UnknownFormat {
        /// The file.
        file: String,
    },
    /// The content is malformed.
    #[error("{file}: {location}: {message}")]
    Parse {
        /// The file.
        file: String,
        /// Where: `line 12`, `face 7 (byte 300)`, `header`.
        location: String,
        /// What is wrong.
        message: String,
    },
}

impl MeshError {
    /// A parse error at `location` (e.g. `"line 4"`, `"vertex 12"`).
    pub(crate) fn parse(file: &str, location: impl Into<String>, message: impl Into<String>) -> MeshError {
        MeshError::Parse { file: file.to_string(), location: location.into(), message: message.into() }
    }
}
