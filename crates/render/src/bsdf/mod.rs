//! BSDFs (placeholder).
