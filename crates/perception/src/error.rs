//! The perception crate's error type.

use std::path::PathBuf;

/// Everything that can go wrong while loading, running, training or evaluating a
/// segmenter. Messages say what was wrong and what to do about it.
#[derive(Debug, thiserror::Error)]
pub enum PerceptionError {
    /// A file could not be read or written.
    // The OS's reason is in the message and deliberately not a `source`:
    // anyhow's `{:#}` prints the message and then every source, so a source
    // field said "No such file or directory (os error 2)" twice.
    #[error("cannot access {path}: {error}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The underlying error.
        error: std::io::Error,
    },
    /// An image could not be decoded or encoded.
    #[error("image {path}: {message}")]
    Image {
        /// The file (or a description of the in-memory image).
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// A JSON file (model sidecar, dataset manifest, config) is malformed.
    #[error("{path} is not valid: {message}")]
    BadJson {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// The model sidecar describes a network this build cannot run.
    #[error("model description {source_name} is unusable: {message}")]
    BadModelSpec {
        /// Where the sidecar came from.
        source_name: String,
        /// What is wrong with it.
        message: String,
    },
    /// The weights do not fit the network their sidecar describes.
    #[error(
        "weights {source_name} do not fit the network in their sidecar: {message}; \
         the .safetensors file and the .json sidecar must come from the same training run \
         (retrain with `doorstep train segmenter` or restore both files together)"
    )]
    WeightsMismatch {
        /// Where the weights came from.
        source_name: String,
        /// The mismatching tensors.
        message: String,
    },
    /// This build carries no trained weights.
    #[error(
        "this build has no trained segmenter weights (models/segmenter/ was empty when it was \
         compiled); train them with `doorstep train segmenter` and rebuild, load a model \
         directory explicitly, or use `--segmenter oracle`"
    )]
    NoShippedModel,
    /// Saving the weights failed.
    #[error("cannot save weights to {path}: {message}")]
    SaveWeights {
        /// Destination.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
    /// An input frame is unusable (empty image, ...).
    #[error("bad input frame: {0}")]
    BadFrame(String),
    /// The dataset is unusable.
    #[error("dataset {path}: {message}")]
    Dataset {
        /// The dataset directory or file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A training or evaluation setting is out of range.
    #[error("bad configuration: {0}")]
    BadConfig(String),
    /// The network produced something unusable (NaN loss, wrong output shape).
    #[error("network failure: {0}")]
    Network(String),
    /// A plot could not be drawn.
    #[error("cannot draw {path}: {message}")]
    Plot {
        /// The output file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

impl PerceptionError {
    /// An [`PerceptionError::Io`] for `path`.
    pub fn io(path: impl Into<PathBuf>, error: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            error,
        }
    }
}
