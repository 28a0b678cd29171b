//! Warnings on stderr, which `--no-warnings` silences.

/// Prints warnings to stderr (whatever `--quiet` says) unless `--no-warnings`.
#[derive(Clone, Copy)]
pub(crate) struct Warnings {
    pub(crate) enabled: bool,
}

impl Warnings {
    /// Prints `message` as a warning (if enabled).
    pub(crate) fn warn(&self, message: impl std::fmt::Display) {
        if self.enabled {
            eprintln!("warning: {message}");
        }
    }
}
