//! A reader of PLY triangle meshes (ASCII and binary, either endianness).

use std::path::Path;

use crate::error::Error;

/// A triangle mesh read from a PLY file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlyMesh {
    /// Vertex positions (`x y z`).
    pub positions: Vec<[f32; 3]>,
    /// Per-vertex normals (`nx ny nz`), if the file has them.
    pub normals: Option<Vec<[f32; 3]>>,
    /// Per-vertex texture coordinates (`u v`, `s t`, `texture_u texture_v` or
    /// `texture_s texture_t`), if the file has them.
    pub uvs: Option<Vec<[f32; 2]>>,
    /// Triangle vertex indices, three per triangle (polygons are fan-triangulated).
    pub indices: Vec<u32>,
}

/// Reads the PLY file at `path`.
pub fn read_ply(path: &Path) -> Result<PlyMesh, Error> {
    let _bytes = std::fs::read(path).map_err(|e| Error::io(path, &e))?;
    Err(Error::msg(format!(
        "{}: PLY reader not implemented yet",
        path.display()
    )))
}
