//! Output that appears complete or not at all.
//!
//! Every file goes through the one atomic writer,
//! [`railwear_paper::atomic`] (temporary name, fsync, rename); this module
//! adds the directories: those the command had to create are removed again
//! if it fails.

use std::fs;
use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
pub use railwear_paper::AtomicFile;

/// The directories created for an output, removed again on drop unless
/// [`keep`](Self::keep) is called.
#[derive(Debug)]
pub struct CreatedDirs {
    /// Created directories, outermost first.
    created: Vec<PathBuf>,
    kept: bool,
}

impl CreatedDirs {
    /// Creates `dir` and any missing parents, remembering which ones did
    /// not exist before.
    ///
    /// # Errors
    /// When a directory cannot be created (or `dir` is a file); then
    /// whatever was created is removed again.
    pub fn create(dir: &Path) -> Result<Self> {
        let mut missing = Vec::new();
        let mut p = Some(dir);
        while let Some(d) = p {
            if d.as_os_str().is_empty() || d.exists() {
                break;
            }
            missing.push(d.to_path_buf());
            p = d.parent();
        }
        missing.reverse();
        let mut guard = Self {
            created: Vec::new(),
            kept: false,
        };
        for d in missing {
            fs::create_dir(&d)
                .with_context(|| format!("cannot create output directory {}", d.display()))?;
            guard.created.push(d);
        }
        if !dir.as_os_str().is_empty() && !dir.is_dir() {
            anyhow::bail!(
                "output directory {} exists and is not a directory",
                dir.display()
            );
        }
        Ok(guard)
    }

    /// Keeps the directories: the output is complete.
    pub fn keep(mut self) {
        self.kept = true;
    }
}

impl Drop for CreatedDirs {
    fn drop(&mut self) {
        if !self.kept {
            // Innermost first; `remove_dir` only removes empty directories,
            // so nothing that was already there is ever lost.
            for d in self.created.iter().rev() {
                let _ = fs::remove_dir(d);
            }
        }
    }
}

/// Writes `contents` to `path` atomically, creating missing parent directories.
///
/// # Errors
/// When the file cannot be written (nothing is left behind).
pub fn write_file(path: &Path, contents: &[u8]) -> Result<()> {
    let parent = path.parent().unwrap_or_else(|| Path::new(""));
    let dirs = CreatedDirs::create(parent)?;
    railwear_paper::write_atomic(path, contents)?;
    dirs.keep();
    Ok(())
}
