//! Materials (work in progress: a stub so that dependent modules compile).

/// A surface material (stub; the full set follows).
#[derive(Clone, Debug)]
pub enum Material {
    /// No surface.
    None,
}

impl Material {
    /// pbrt-v3's default material (stub).
    pub fn default_matte() -> Material {
        Material::None
    }
}
