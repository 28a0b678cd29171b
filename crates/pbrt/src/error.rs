//! Source locations, errors and warnings.

use std::fmt;
use std::path::{Path, PathBuf};
use std::sync::Arc;

/// A position in a scene file: the file, a 1-based line and a 1-based column (in characters).
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Loc {
    /// The file the position is in (as opened, i.e. joined to the including directory).
    pub file: Arc<PathBuf>,
    /// 1-based line number.
    pub line: u32,
    /// 1-based column, counted in characters (not bytes) from the start of the line.
    pub col: u32,
}

impl Loc {
    /// A location in `file` at `line:col`.
    pub fn new(file: Arc<PathBuf>, line: u32, col: u32) -> Loc {
        Loc { file, line, col }
    }

    /// The directory containing this location's file (`.` if it has none).
    pub fn dir(&self) -> &Path {
        match self.file.parent() {
            Some(p) if !p.as_os_str().is_empty() => p,
            _ => Path::new("."),
        }
    }
}

impl fmt::Display for Loc {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.file.display(), self.line, self.col)
    }
}

/// A fatal problem with a scene or mesh file.
///
/// Displayed as `file:line:col: message` when the location is known, else as `message` (I/O and
/// PLY errors name the path in the message).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{}{}", loc_prefix(.loc), .message)]
pub struct Error {
    /// Where the problem is, if it is in a scene file.
    pub loc: Option<Loc>,
    /// What is wrong (and, for syntax errors, what was expected).
    pub message: String,
}

fn loc_prefix(loc: &Option<Loc>) -> String {
    match loc {
        Some(l) => format!("{l}: "),
        None => String::new(),
    }
}

impl Error {
    /// An error at a location.
    pub fn at(loc: &Loc, message: impl Into<String>) -> Error {
        Error {
            loc: Some(loc.clone()),
            message: message.into(),
        }
    }

    /// An error without a scene-file location (the message should name the path involved).
    pub fn msg(message: impl Into<String>) -> Error {
        Error {
            loc: None,
            message: message.into(),
        }
    }

    /// An I/O error while reading `path`.
    pub fn io(path: &Path, err: &std::io::Error) -> Error {
        Error::msg(format!("cannot read '{}': {err}", path.display()))
    }
}

/// A non-fatal remark about the scene (something ignored or approximated).
///
/// Displayed as `file:line:col: message`; a program printing it says that it is a warning
/// (`warning: file:line:col: message`).
#[derive(Debug, Clone, PartialEq)]
pub struct Warning {
    /// Where the remark applies.
    pub loc: Loc,
    /// The remark.
    pub message: String,
}

impl fmt::Display for Warning {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.loc, self.message)
    }
}

/// The largest scene, include or mesh file read (a bigger one is surely not a scene, and
/// reading it would exhaust memory).
pub const MAX_FILE_BYTES: u64 = 16 << 30;

/// Reads a whole file, refusing anything but a regular file (a directory, a device such as
/// `/dev/zero`, a FIFO) and files larger than [`MAX_FILE_BYTES`], which would otherwise block
/// or read forever.
pub fn read_regular_file(path: &Path) -> std::io::Result<Vec<u8>> {
    let meta = std::fs::metadata(path)?;
    if !meta.is_file() {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "not a regular file (a directory, device or pipe)",
        ));
    }
    if meta.len() > MAX_FILE_BYTES {
        return Err(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            format!(
                "{} bytes is larger than the limit of {MAX_FILE_BYTES} bytes",
                meta.len()
            ),
        ));
    }
    std::fs::read(path)
}
