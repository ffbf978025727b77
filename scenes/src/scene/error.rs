//! Scene errors: each names the file, the line and the field at fault.

/// A scene could not be loaded or instantiated. `file` is the path (or `builtin:<name>`), `line` is 1-based,
/// `field` a dotted path such as `objects[3].mass` (objects and lights counted from 0).
#[derive(Debug, thiserror::Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("{file}: {source}")]
    Io {
        /// The file.
        file: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The TOML is malformed, a field is missing or has the wrong type, or a key is unknown (the message,
    /// from the TOML parser, names the field; `snippet` is the offending line).
    #[error("{file}:{line}:{column}: {message} (in `{snippet}`)")]
    Syntax {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column (bytes).
        column: usize,
        /// The parser's message.
        message: String,
        /// The source line, trimmed.
        snippet: String,
    },
    /// `kind` names no known object kind (or texture, light or trajectory kind).
    #[error("{file}:{line}: field `{field}`: unknown kind `{kind}` (known: {known})")]
    UnknownKind {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// Field path.
        field: String,
        /// The unknown name.
        kind: String,
        /// The accepted names, comma separated.
        known: String,
    },
    /// `on` or `seated_in` names no object of the scene, or one that cannot hold this object.
    #[error("{file}:{line}: field `{field}`: {message}")]
    BadTarget {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// Field path.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// A number is outside its allowed range.
    #[error("{file}:{line}: field `{field}`: {value} is out of range ({range})")]
    OutOfRange {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// Field path.
        field: String,
        /// The value given.
        value: String,
        /// The allowed range.
        range: String,
    },
    /// Fields that cannot go together, or a missing choice (e.g. neither `pose`, `on` nor `seated_in`).
    #[error("{file}:{line}: field `{field}`: {message}")]
    Invalid {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// Field path.
        field: String,
        /// What is wrong.
        message: String,
    },
    /// No collision-free random placement was found.
    #[error("{file}:{line}: field `{field}`: no collision-free place for `{object}` found in {tries} tries")]
    Placement {
        /// The file.
        file: String,
        /// 1-based line.
        line: usize,
        /// Field path.
        field: String,
        /// The object that could not be placed.
        object: String,
        /// Attempts made.
        tries: usize,
    },
    /// `scenes::builtin` was asked for a name it does not have.
    #[error("no builtin scene `{name}` (builtins: {known}); to load a file, give a path ending in .toml")]
    UnknownBuiltin {
        /// The name asked for.
        name: String,
        /// The builtin names, comma separated.
        known: String,
    },
}

/// Maps byte offsets of one source text to 1-based lines and columns.
#[derive(Clone, Debug)]
pub(crate) struct SourceMap {
    /// The file name used in errors.
    pub file: String,
    line_starts: Vec<usize>,
    text: String,
}

impl SourceMap {
    pub fn new(text: &str, file: &str) -> SourceMap {
        let mut line_starts = vec![0];
        line_starts.extend(text.match_indices('\n').map(|(i, _)| i + 1));
        SourceMap { file: file.to_string(), line_starts, text: text.to_string() }
    }

    /// 1-based (line, column) of a byte offset (clamped into the text).
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        let offset = offset.min(self.text.len());
        let line = self.line_starts.partition_point(|&s| s <= offset).max(1);
        (line, offset - self.line_starts[line - 1] + 1)
    }

    /// Byte offset where a 1-based line starts.
    pub fn offset_of_line(&self, line: usize) -> usize {
        self.line_starts.get(line.saturating_sub(1)).copied().unwrap_or(self.text.len())
    }

    /// 1-based line of a byte offset.
    pub fn line(&self, offset: usize) -> usize {
        self.line_col(offset).0
    }

    /// The text of a 1-based line, trimmed.
    pub fn snippet(&self, line: usize) -> String {
        self.text.lines().nth(line.saturating_sub(1)).unwrap_or("").trim().to_string()
    }

    /// Wraps a TOML deserialisation error.
    pub fn syntax(&self, err: &toml::de::Error) -> SceneError {
        let (line, column) = err.span().map_or((1, 1), |s| self.line_col(s.start));
        SceneError::Syntax {
            file: self.file.clone(),
            line,
            column,
            message: err.message().trim().to_string(),
            snippet: self.snippet(line),
        }
    }

    pub fn out_of_range(
        &self,
        at: usize,
        field: &str,
        value: impl std::fmt::Display,
        range: &str,
    ) -> SceneError {
        SceneError::OutOfRange {
            file: self.file.clone(),
            line: self.line(at),
            field: field.to_string(),
            value: value.to_string(),
            range: range.to_string(),
        }
    }

    pub fn invalid(&self, at: usize, field: &str, message: impl Into<String>) -> SceneError {
        SceneError::Invalid {
            file: self.file.clone(),
            line: self.line(at),
            field: field.to_string(),
            message: message.into(),
        }
    }

    pub fn bad_target(&self, at: usize, field: &str, message: impl Into<String>) -> SceneError {
        SceneError::BadTarget {
            file: self.file.clone(),
            line: self.line(at),
            field: field.to_string(),
            message: message.into(),
        }
    }

    pub fn unknown_kind(&self, at: usize, field: &str, kind: &str, known: &[&str]) -> SceneError {
        SceneError::UnknownKind {
            file: self.file.clone(),
            line: self.line(at),
            field: field.to_string(),
            kind: kind.to_string(),
            known: known.join(", "),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_map_to_lines_and_columns() {
        let map = SourceMap::new("a = 1\nbb = 2\n\nc = 3", "f.toml");
        assert_eq!(map.line_col(0), (1, 1));
        assert_eq!(map.line_col(6), (2, 1));
        assert_eq!(map.line_col(9), (2, 4));
        assert_eq!(map.line_col(13), (3, 1));
        assert_eq!(map.line_col(14), (4, 1));
        assert_eq!(map.line_col(999), (4, 6));
        assert_eq!(map.snippet(2), "bb = 2");
    }
}
