//! Textures (placeholder).
