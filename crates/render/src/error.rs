//! The renderer's error type: scene errors carry the file, line and column.

/// An error loading or rendering a scene.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A syntax or parameter error in a scene file (file:line:col in its message).
    #[error("{0}")]
    Scene(#[from] pbrt::Error),
    /// Anything else, with a message that names what failed.
    #[error("{0}")]
    Msg(String),
}

impl Error {
    /// An error with a message.
    pub fn msg(m: impl Into<String>) -> Error {
        Error::Msg(m.into())
    }
    /// An error at a scene location.
    pub fn at(loc: &pbrt::Loc, m: impl Into<String>) -> Error {
        Error::Scene(pbrt::Error::at(loc, m))
    }
}

/// Result with [`Error`].
pub type Result<T> = std::result::Result<T, Error>;
