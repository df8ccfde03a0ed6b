//! The one error type of ld-core.

use std::path::PathBuf;

/// Everything that can go wrong in the image-space planner.
///
/// Scene errors name the archive key and the rule it breaks, so that a user who wrote a
/// `scene.npz` by hand can fix it from the message alone.
#[derive(Debug, thiserror::Error)]
pub enum CoreError {
    /// The scene file could not be opened or is not a zip/npz archive.
    #[error("cannot read scene {path}: {reason}")]
    SceneUnreadable { path: PathBuf, reason: String },

    /// A key of contract 1 is missing from the archive.
    #[error("scene.npz: missing key '{key}'")]
    SceneMissingKey { key: &'static str },

    /// A key breaks a rule of contract 1 (dtype, shape, value range, ...).
    #[error("scene.npz: key '{key}' {rule}")]
    SceneInvalid { key: &'static str, rule: String },

    /// A photo is not an image, is over the pixel budget or does not decode.
    #[error("photo {path} {reason}")]
    PhotoInvalid { path: PathBuf, reason: String },

    /// A planning parameter is out of its range.
    #[error("invalid parameter {name}: {reason}")]
    InvalidParameter { name: &'static str, reason: String },

    /// A plan file (MCAP or JSON) could not be read or breaks contract 2.
    #[error("plan {path}: {reason}")]
    PlanInvalid { path: PathBuf, reason: String },

    /// Writing an output failed.
    #[error("cannot write {path}: {reason}")]
    Write { path: PathBuf, reason: String },
}

impl CoreError {
    pub(crate) fn invalid(key: &'static str, rule: impl Into<String>) -> Self {
        Self::SceneInvalid {
            key,
            rule: rule.into(),
        }
    }

    pub(crate) fn param(name: &'static str, reason: impl Into<String>) -> Self {
        Self::InvalidParameter {
            name,
            reason: reason.into(),
        }
    }

    pub(crate) fn write(path: impl Into<PathBuf>, reason: impl std::fmt::Display) -> Self {
        Self::Write {
            path: path.into(),
            reason: reason.to_string(),
        }
    }
}

/// Result alias of ld-core.
pub type Result<T> = std::result::Result<T, CoreError>;
