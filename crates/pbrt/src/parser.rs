//! The directive parser and graphics-state machine.

use std::path::Path;

use crate::error::Error;
use crate::scene::SceneDesc;

pub(crate) fn parse_file(path: &Path) -> Result<SceneDesc, Error> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, &e))?;
    parse_bytes(&bytes, path)
}

pub(crate) fn parse_bytes(_bytes: &[u8], _path: &Path) -> Result<SceneDesc, Error> {
    Err(Error::msg("pbrt parser: not implemented yet"))
}
