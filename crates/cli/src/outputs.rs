//! Output files: every one is checked before the work starts, and one whose write fails at the
//! end is saved to a fallback file instead of being lost.
//!
//! [`check`] refuses, before a render, an output whose extension is not known for its kind,
//! whose folder is missing, not a folder or not writable (a file is created in it and removed
//! again), that is a directory or a block device, or that two flags share.
//! [`write_or_rescue`] writes atomically (into it, for a named pipe or a character device); if
//! that fails (the disk filled, the folder was removed during the render), the bytes go to
//! `mlt-rescued-NAME` in the working directory or, failing that, in the temporary folder, and
//! the error names that file.

use anyhow::{bail, Result};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// What an output holds, which decides the extensions it may have.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Kind {
    /// An image: `.exr`, `.pfm` or `.png`.
    Image,
    /// A partial film (a shard's output, a checkpoint): `.exr`.
    Partial,
    /// Statistics: `.json`.
    Json,
}

/// One output to check: the flag that names it (for the messages), its path and kind.
pub struct Target<'a> {
    /// The flag, e.g. `-o`.
    pub flag: &'a str,
    /// The file.
    pub path: &'a Path,
    /// Its kind.
    pub kind: Kind,
}

impl<'a> Target<'a> {
    /// A target.
    pub fn new(flag: &'a str, path: &'a Path, kind: Kind) -> Target<'a> {
        Target { flag, path, kind }
    }
}

/// The folder a file is written into (`.` for a bare file name).
pub fn folder_of(path: &Path) -> &Path {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    }
}

/// Checks that each target can be written: a known extension, an existing writable folder (or
/// an existing pipe or character device), not a directory or block device, and no two targets
/// the same file.
pub fn check(targets: &[Target]) -> Result<()> {
    for t in targets {
        check_one(t)?;
    }
    for (i, a) in targets.iter().enumerate() {
        for b in &targets[i + 1..] {
            if same_file(a.path, b.path) {
                bail!(
                    "{} and {} name the same file {}: one would overwrite the other",
                    a.flag,
                    b.flag,
                    a.path.display()
                );
            }
        }
    }
    Ok(())
}

fn same_file(a: &Path, b: &Path) -> bool {
    match (std::path::absolute(a), std::path::absolute(b)) {
        (Ok(a), Ok(b)) => a == b,
        _ => a == b,
    }
}

fn check_one(t: &Target) -> Result<()> {
    let shown = t.path.display();
    if t.path.file_name().is_none() || t.path.as_os_str().to_string_lossy().ends_with('/') {
        bail!("{} {shown}: not a file name", t.flag);
    }
    let ext = t
        .path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase())
        .unwrap_or_default();
    let (known, expected): (&[&str], &str) = match t.kind {
        Kind::Image => (&["exr", "pfm", "png"], ".exr, .pfm or .png"),
        Kind::Partial => (&["exr"], ".exr (a partial film)"),
        Kind::Json => (&["json"], ".json"),
    };
    if !known.contains(&ext.as_str()) {
        let got = if ext.is_empty() {
            "no extension".to_string()
        } else {
            format!("the extension \".{ext}\"")
        };
        bail!("{} {shown}: {got}, expected {expected}", t.flag);
    }
    if let Ok(meta) = std::fs::metadata(t.path) {
        if meta.is_dir() {
            bail!("{} {shown}: is a directory, not a file", t.flag);
        }
        if is_stream(&meta) {
            // Written into, not replaced: nothing is created in its folder.
            return Ok(());
        }
        if !meta.is_file() {
            bail!(
                "{} {shown}: exists and is neither a regular file nor a pipe or character device; \
                 it is not overwritten",
                t.flag
            );
        }
    }
    check_folder(t.flag, t.path, folder_of(t.path))
}

/// A named pipe or a character device (`/dev/null`, a terminal): an output that is written
/// into as it is, rather than replaced by a new file.
fn is_stream(meta: &std::fs::Metadata) -> bool {
    #[cfg(unix)]
    {
        use std::os::unix::fs::FileTypeExt;
        let t = meta.file_type();
        t.is_fifo() || t.is_char_device()
    }
    #[cfg(not(unix))]
    {
        let _ = meta;
        false
    }
}

/// Writes `bytes` to `path`: into it if it is a pipe or character device, else atomically (a
/// temporary file renamed over it).
fn write(path: &Path, bytes: &[u8]) -> std::result::Result<(), String> {
    if std::fs::metadata(path).is_ok_and(|m| is_stream(&m)) {
        use std::io::Write;
        return std::fs::OpenOptions::new()
            .write(true)
            .open(path)
            .and_then(|mut f| f.write_all(bytes))
            .map_err(|e| e.to_string());
    }
    render::film::io::write_atomic(path, bytes).map_err(|e| e.message)
}

/// Checks that `folder` (the folder of `path`, named by `flag`) exists and that a file can be
/// created in it.
fn check_folder(flag: &str, path: &Path, folder: &Path) -> Result<()> {
    let (shown, dir) = (path.display(), folder.display());
    match std::fs::metadata(folder) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            bail!("{flag} {shown}: the folder {dir} does not exist")
        }
        Err(e) => bail!("{flag} {shown}: cannot use the folder {dir}: {e}"),
        Ok(m) if !m.is_dir() => bail!("{flag} {shown}: {dir} is not a folder"),
        Ok(_) => {}
    }
    static PROBES: AtomicU64 = AtomicU64::new(0);
    let probe = folder.join(format!(
        ".mlt-write-check-{}-{}",
        std::process::id(),
        PROBES.fetch_add(1, Ordering::Relaxed)
    ));
    match std::fs::OpenOptions::new().write(true).create_new(true).open(&probe) {
        Ok(f) => {
            drop(f);
            let _ = std::fs::remove_file(&probe);
            Ok(())
        }
        Err(e) => bail!("{flag} {shown}: cannot write into the folder {dir}: {e}"),
    }
}

/// Creates the output folder `dir` (named by `flag`) if needed and checks that it is writable.
pub fn check_output_folder(flag: &str, dir: &Path) -> Result<()> {
    if let Err(e) = std::fs::create_dir_all(dir) {
        bail!("{flag} {}: cannot create the folder: {e}", dir.display());
    }
    check_folder(flag, dir, dir)
}

/// A write that failed: why, and where the bytes went instead (if anywhere).
#[derive(Debug)]
pub struct WriteFailure {
    /// The error of the write to the requested path.
    pub error: String,
    /// The fallback file that holds the bytes.
    pub rescued: Option<PathBuf>,
    /// The errors of the fallback writes, when none succeeded.
    pub fallback_errors: Vec<String>,
}

impl WriteFailure {
    /// The message: `writing WHAT to PATH failed (WHY); it was saved to FALLBACK instead`.
    pub fn message(&self, what: &str, path: &Path) -> String {
        let head = format!("writing {what} to {} failed ({})", path.display(), self.error);
        match &self.rescued {
            Some(f) => format!("{head}; it was saved to {} instead", f.display()),
            None => format!(
                "{head}, and so did every fallback ({}): it is lost",
                self.fallback_errors.join("; ")
            ),
        }
    }
}

/// Writes `bytes` to `path` atomically; if that fails, to a fallback file (see the module
/// documentation). `Ok` is the requested path written.
pub fn write_or_rescue(path: &Path, bytes: &[u8]) -> std::result::Result<(), WriteFailure> {
    let error = match write(path, bytes) {
        Ok(()) => return Ok(()),
        Err(e) => e,
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "output".to_string());
    let mut folders = Vec::new();
    if let Ok(d) = std::env::current_dir() {
        folders.push(d);
    }
    folders.push(std::env::temp_dir());
    let mut fallback_errors = Vec::new();
    for dir in folders {
        let Some(file) = free_name(&dir, &name) else {
            fallback_errors.push(format!("{}: no free file name", dir.display()));
            continue;
        };
        match render::film::io::write_atomic(&file, bytes) {
            Ok(()) => {
                return Err(WriteFailure {
                    error,
                    rescued: Some(file),
                    fallback_errors,
                })
            }
            Err(e) => fallback_errors.push(e.to_string()),
        }
    }
    Err(WriteFailure {
        error,
        rescued: None,
        fallback_errors,
    })
}

/// `dir/mlt-rescued-NAME`, or `dir/mlt-rescued-K-NAME` for the first K from 2 that names no
/// existing file.
fn free_name(dir: &Path, name: &str) -> Option<PathBuf> {
    (1..1000)
        .map(|k| match k {
            1 => dir.join(format!("mlt-rescued-{name}")),
            k => dir.join(format!("mlt-rescued-{k}-{name}")),
        })
        .find(|p| std::fs::symlink_metadata(p).is_err())
}
