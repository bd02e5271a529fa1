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

/// The file a railwear command leaves in every output directory it
/// commits: the directory is then known to be railwear's own, and a later
/// run may replace it as a whole.
pub const MARKER: &str = ".railwear-output";

/// Prefix of the sibling directories a command works in, after the
/// output directory's own name: `.DIR.railwear-new-PID` (the output being
/// written) and `.DIR.railwear-old-PID` (the previous output, between the
/// two renames where the file system cannot exchange directories).
const SIBLING: &str = ".railwear-";

/// An output directory written as a whole: every file of a command goes
/// into a staging directory beside `--out` (`.DIR.railwear-new-PID`), and
/// [`commit`](Self::commit) puts it in place of `--out` with one rename
/// (an atomic exchange where `--out` already exists, on Linux). A reader
/// sees the previous output or the new one, never a mixture.
///
/// Dropped without commit (an error), the staging directory is removed.
/// A run that was killed leaves its staging directory behind; the next
/// [`begin`](Self::begin) beside the same `--out` removes it (its process
/// is gone), and restores a previous output left aside.
#[derive(Debug)]
pub struct StagedDir {
    target: PathBuf,
    staging: PathBuf,
    command: &'static str,
    parents: Option<CreatedDirs>,
}

/// The name of `dir` and its parent, resolved so that `.` or a trailing
/// `..` name a real directory.
fn name_and_parent(dir: &Path) -> Result<(PathBuf, std::ffi::OsString)> {
    let absolute = if dir.exists() {
        fs::canonicalize(dir)
            .with_context(|| format!("cannot resolve output directory {}", dir.display()))?
    } else {
        std::path::absolute(dir)
            .with_context(|| format!("cannot resolve output directory {}", dir.display()))?
    };
    match (absolute.parent(), absolute.file_name()) {
        (Some(parent), Some(name)) if !matches!(name.to_str(), Some("." | "..")) => {
            Ok((parent.to_path_buf(), name.to_os_string()))
        }
        _ => anyhow::bail!(
            "--out {} does not name a directory that can be replaced",
            dir.display()
        ),
    }
}

/// Whether process `pid` is alive (a signal could be sent to it).
fn alive(pid: u32) -> bool {
    #[cfg(unix)]
    {
        let Some(pid) = i32::try_from(pid)
            .ok()
            .and_then(rustix::process::Pid::from_raw)
        else {
            return false;
        };
        // EPERM: it exists, owned by someone else.
        !matches!(
            rustix::process::test_kill_process(pid),
            Err(rustix::io::Errno::SRCH)
        )
    }
    #[cfg(not(unix))]
    {
        let _ = pid;
        true
    }
}

/// Bytes free for an unprivileged user on the file system holding `dir`,
/// if the platform says.
fn free_bytes(dir: &Path) -> Option<u64> {
    #[cfg(unix)]
    {
        rustix::fs::statvfs(dir)
            .ok()
            .map(|s| s.f_bavail.saturating_mul(s.f_frsize))
    }
    #[cfg(not(unix))]
    {
        let _ = dir;
        None
    }
}

/// Exchanges two directories atomically; `Ok(false)` where the platform or
/// file system cannot.
fn exchange(a: &Path, b: &Path) -> std::io::Result<bool> {
    #[cfg(target_os = "linux")]
    {
        use rustix::fs::{CWD, RenameFlags, renameat_with};
        match renameat_with(CWD, a, CWD, b, RenameFlags::EXCHANGE) {
            Ok(()) => Ok(true),
            Err(rustix::io::Errno::INVAL | rustix::io::Errno::NOSYS) => Ok(false),
            Err(e) => Err(e.into()),
        }
    }
    #[cfg(not(target_os = "linux"))]
    {
        let _ = (a, b);
        Ok(false)
    }
}

/// Flushes a directory's entries to disk (best effort: not every platform
/// can open a directory).
fn sync_dir(dir: &Path) {
    if let Ok(f) = fs::File::open(dir) {
        let _ = f.sync_all();
    }
}

impl StagedDir {
    /// Checks `target` and prepares its staging directory, before any
    /// work is done, so that a run of minutes does not fail at its end:
    ///
    /// - leftovers of killed runs beside `target` are cleaned first;
    /// - `target`, if it exists, must be a writable directory that is empty,
    ///   carries the [`MARKER`] of an earlier railwear output, or holds only
    ///   the names in `owned` (what this command writes) and hidden
    ///   temporaries: the commit replaces the directory as a whole, and
    ///   nothing else may be lost with it;
    /// - the staging directory is created beside `target` (the parent must
    ///   be writable; missing parents are created, and removed on failure);
    /// - the file system must have `need_bytes` free (an estimate of the
    ///   output's size).
    ///
    /// `command` is written into the marker.
    ///
    /// # Errors
    /// Any of the checks, as bad input (nothing is left behind).
    pub fn begin(
        target: &Path,
        command: &'static str,
        owned: &[&str],
        need_bytes: u64,
    ) -> Result<Self, crate::failure::Failure> {
        use crate::failure::Failure;
        if target.exists() && !target.is_dir() {
            return Err(Failure::input(anyhow::anyhow!(
                "--out {} exists and is not a directory",
                target.display()
            )));
        }
        let (parent, name) = name_and_parent(target).map_err(Failure::input)?;
        let mut prefix = std::ffi::OsString::from(".");
        prefix.push(&name);
        prefix.push(SIBLING);
        let prefix = prefix.to_string_lossy().into_owned();
        let final_path = parent.join(&name);
        if parent.is_dir() {
            clean_leftovers(&parent, &prefix, &final_path);
        }
        if final_path.is_dir() {
            check_replaceable(&final_path, target, owned).map_err(Failure::input)?;
        }
        let parents = CreatedDirs::create(&parent).map_err(Failure::input)?;
        let staging = parent.join(format!("{prefix}new-{}", std::process::id()));
        if staging.exists() {
            let _ = fs::remove_dir_all(&staging);
        }
        fs::create_dir(&staging).map_err(|e| {
            Failure::input(anyhow::anyhow!(
                "cannot write the output beside --out {}: cannot create {}: {e}",
                target.display(),
                staging.display()
            ))
        })?;
        let staged = Self {
            target: final_path,
            staging,
            command,
            parents: Some(parents),
        };
        if let Some(free) = free_bytes(&parent)
            && free < need_bytes
        {
            return Err(Failure::input(anyhow::anyhow!(
                "not enough free space for --out {}: the output needs about {:.1} MB, \
                 {:.1} MB are free on its file system",
                target.display(),
                need_bytes as f64 / 1e6,
                free as f64 / 1e6
            )));
        }
        Ok(staged)
    }

    /// The directory to write the output into (the staging directory).
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// Puts the complete output in place of `--out` as a whole: writes the
    /// [`MARKER`], syncs, and renames (or exchanges) the staging directory
    /// onto `--out`; the previous output is removed.
    ///
    /// # Errors
    /// When the marker cannot be written or the rename fails; the previous
    /// output is then still in place, and the staging directory is removed.
    pub fn commit(mut self) -> Result<()> {
        let marker = format!("railwear {} {}\n", env!("CARGO_PKG_VERSION"), self.command);
        railwear_paper::write_atomic(&self.staging.join(MARKER), marker.as_bytes())?;
        sync_dir(&self.staging);
        let old = if !self.target.exists() {
            fs::rename(&self.staging, &self.target).with_context(|| {
                format!("cannot rename the output into {}", self.target.display())
            })?;
            None
        } else if exchange(&self.staging, &self.target)
            .with_context(|| format!("cannot exchange the output with {}", self.target.display()))?
        {
            // The previous output now sits at the staging name.
            Some(self.staging.clone())
        } else {
            let aside = self.staging.with_file_name(
                self.staging
                    .file_name()
                    .map(|n| {
                        n.to_string_lossy()
                            .replacen("railwear-new-", "railwear-old-", 1)
                    })
                    .unwrap_or_default(),
            );
            fs::rename(&self.target, &aside).with_context(|| {
                format!("cannot move the previous {} aside", self.target.display())
            })?;
            if let Err(e) = fs::rename(&self.staging, &self.target) {
                let _ = fs::rename(&aside, &self.target);
                return Err(anyhow::Error::new(e).context(format!(
                    "cannot rename the output into {}",
                    self.target.display()
                )));
            }
            Some(aside)
        };
        if let Some(parent) = self.target.parent() {
            sync_dir(parent);
        }
        // In place: nothing of ours to remove on drop but the old output.
        self.staging = PathBuf::new();
        if let Some(old) = old {
            let _ = fs::remove_dir_all(old);
        }
        if let Some(p) = self.parents.take() {
            p.keep();
        }
        Ok(())
    }
}

impl Drop for StagedDir {
    fn drop(&mut self) {
        if !self.staging.as_os_str().is_empty() {
            let _ = fs::remove_dir_all(&self.staging);
        }
    }
}

/// Removes what killed runs left beside `target` (names starting with
/// `prefix`, ending in the id of a process that is gone): a staging
/// directory is removed; a previous output left aside is put back if
/// `target` is missing (the run died between its two renames), else removed.
fn clean_leftovers(parent: &Path, prefix: &str, target: &Path) {
    let Ok(entries) = fs::read_dir(parent) else {
        return;
    };
    for entry in entries.flatten() {
        let name = entry.file_name().to_string_lossy().into_owned();
        let Some(rest) = name.strip_prefix(prefix) else {
            continue;
        };
        let Some((kind, pid)) = rest.split_once('-') else {
            continue;
        };
        let Ok(pid) = pid.parse::<u32>() else {
            continue;
        };
        if pid == std::process::id() || alive(pid) {
            continue;
        }
        let path = entry.path();
        match kind {
            "old" if !target.exists() => {
                let _ = fs::rename(&path, target);
            }
            "new" | "old" => {
                let _ = fs::remove_dir_all(&path);
            }
            _ => {}
        }
    }
}

/// Whether `dir` may be replaced by a new output: writable, and empty,
/// marked as railwear's, or holding only `owned` names and hidden
/// temporaries (`.NAME.tmp-PID`).
fn check_replaceable(dir: &Path, shown: &Path, owned: &[&str]) -> Result<()> {
    let meta = fs::metadata(dir)
        .with_context(|| format!("cannot read output directory {}", shown.display()))?;
    if meta.permissions().readonly() {
        anyhow::bail!(
            "--out {} is read-only: make it writable or give another directory",
            shown.display()
        );
    }
    let mut foreign = None;
    for entry in fs::read_dir(dir)
        .with_context(|| format!("cannot read output directory {}", shown.display()))?
    {
        let entry =
            entry.with_context(|| format!("cannot read output directory {}", shown.display()))?;
        let name = entry.file_name().to_string_lossy().into_owned();
        if name == MARKER {
            return Ok(());
        }
        let temporary = name.starts_with('.') && name.contains(".tmp-");
        if !temporary && !owned.contains(&name.as_str()) && foreign.is_none() {
            foreign = Some(name);
        }
    }
    match foreign {
        None => Ok(()),
        Some(name) => anyhow::bail!(
            "--out {} holds `{name}`, which railwear did not write: the output replaces \
             the directory as a whole, so give a new or empty directory (or one a railwear \
             command wrote)",
            shown.display()
        ),
    }
}
