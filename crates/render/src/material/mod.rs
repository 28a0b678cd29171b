//! Materials (placeholder).
