//! Errors from loading and validating scene files.

use thiserror::Error;

/// What is wrong with a scene, and where: every message is one line naming the
/// file, the field path (e.g. `lots[2].house.wall_height_m`) and the value.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SceneError {
    /// The file could not be read.
    #[error("{file}: cannot read the scene file: {message}")]
    Io {
        /// The file.
        file: String,
        /// The operating system's reason.
        message: String,
    },
    /// The text is not a scene (bad JSON, wrong type, missing or unknown field).
    #[error("{file}: at `{path}` (line {line}, column {column}): {message}")]
    Parse {
        /// The file.
        file: String,
        /// Field path where parsing failed (`.` for the top level).
        path: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// serde's reason.
        message: String,
    },
    /// The scene parsed but describes something impossible.
    #[error("{file}: `{path}` = {value}: {problem}")]
    Invalid {
        /// The file (or `<scene>` for a scene built in memory).
        file: String,
        /// Field path.
        path: String,
        /// The offending value, as text.
        value: String,
        /// What is wrong and what to do.
        problem: String,
    },
}

impl SceneError {
    /// The same error, attributed to `file`.
    pub fn in_file(self, file: &str) -> Self {
        match self {
            SceneError::Invalid {
                path,
                value,
                problem,
                ..
            } => SceneError::Invalid {
                file: file.to_string(),
                path,
                value,
                problem,
            },
            other => other,
        }
    }
}
