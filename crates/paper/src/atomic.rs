//! Output that appears complete or not at all: the one atomic writer every
//! output of railwear (the reproduction's files, the command line's) goes
//! through.
//!
//! A file is written to a temporary name in its final directory
//! (`.NAME.tmp-PID`), flushed and synced to disk (`fsync`), and renamed over
//! the final name only once it is complete, so a reader never sees a
//! half-written file and a failed write leaves the previous file (if any)
//! untouched. A temporary that is not committed is removed.

use std::fs::{self, File};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};

/// An I/O error with the file it concerns in its message.
fn naming(path: &Path, what: &str, e: io::Error) -> io::Error {
    io::Error::new(e.kind(), format!("{what} {}: {e}", path.display()))
}

/// A file written under a temporary name and renamed into place by
/// [`commit`](Self::commit); dropped without commit, the temporary is removed.
#[derive(Debug)]
pub struct AtomicFile {
    path: PathBuf,
    temporary: PathBuf,
    writer: Option<BufWriter<File>>,
}

impl AtomicFile {
    /// Opens the temporary for `path` (`.NAME.tmp-PID` next to it).
    ///
    /// # Errors
    /// When `path` has no file name or the temporary cannot be created (the
    /// message names the file).
    pub fn create(path: &Path) -> io::Result<Self> {
        let name = path.file_name().ok_or_else(|| {
            io::Error::new(
                io::ErrorKind::InvalidInput,
                format!("output path {} has no file name", path.display()),
            )
        })?;
        let mut tmp_name = std::ffi::OsString::from(".");
        tmp_name.push(name);
        tmp_name.push(format!(".tmp-{}", std::process::id()));
        let temporary = path.with_file_name(tmp_name);
        let file = File::create(&temporary).map_err(|e| naming(&temporary, "cannot create", e))?;
        Ok(Self {
            path: path.to_path_buf(),
            temporary,
            writer: Some(BufWriter::with_capacity(1 << 16, file)),
        })
    }

    /// The final path.
    #[must_use]
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The buffered writer to the temporary.
    ///
    /// # Errors
    /// After [`finish`](Self::finish).
    pub fn writer(&mut self) -> io::Result<&mut BufWriter<File>> {
        self.writer
            .as_mut()
            .ok_or_else(|| io::Error::other("file already finished"))
    }

    /// Flushes the temporary and syncs it to disk, ready for
    /// [`commit`](Self::commit).
    ///
    /// # Errors
    /// When the data cannot be written (the message names the temporary).
    pub fn finish(&mut self) -> io::Result<()> {
        if let Some(writer) = self.writer.take() {
            let file = writer
                .into_inner()
                .map_err(|e| naming(&self.temporary, "cannot write", e.into_error()))?;
            file.sync_all()
                .map_err(|e| naming(&self.temporary, "cannot write", e))?;
        }
        Ok(())
    }

    /// Finishes the temporary and renames it over the final path.
    ///
    /// # Errors
    /// When it cannot be finished or renamed; the temporary is removed.
    pub fn commit(mut self) -> io::Result<()> {
        self.finish()?;
        fs::rename(&self.temporary, &self.path)
            .map_err(|e| naming(&self.temporary, "cannot rename into place", e))?;
        // Renamed: nothing left to remove.
        self.temporary = PathBuf::new();
        Ok(())
    }
}

impl Drop for AtomicFile {
    fn drop(&mut self) {
        self.writer = None;
        if !self.temporary.as_os_str().is_empty() {
            let _ = fs::remove_file(&self.temporary);
        }
    }
}

/// Runs `body` with a `nudge` that asks a thread of its own to flush
/// `file`'s data written so far to disk (`fdatasync`; a nudge while one is
/// under way is merged into the next), so that a long file is mostly on
/// disk when its [`AtomicFile::finish`] syncs it: the wait for the disk
/// overlaps the work that writes the file instead of following it. The
/// commit's own sync is still what makes the file durable.
///
/// `file` is a second handle of the file being written
/// (`File::try_clone`). Returns what `body` returned and the first error
/// of the flushes (an error a flush reports may not be reported again by
/// the final sync, so it must not be dropped).
pub fn sync_behind<R>(
    file: File,
    body: impl FnOnce(&(dyn Fn() + Sync)) -> R,
) -> (R, io::Result<()>) {
    std::thread::scope(|scope| {
        let (nudge, nudges) = std::sync::mpsc::sync_channel::<()>(1);
        let syncer = scope.spawn(move || -> io::Result<()> {
            for () in nudges {
                file.sync_data()?;
            }
            Ok(())
        });
        let result = body(&|| {
            // Full: a flush is already asked for; it will take these bytes too.
            let _ = nudge.try_send(());
        });
        drop(nudge);
        let synced = syncer
            .join()
            .unwrap_or_else(|_| Err(io::Error::other("the flushing thread panicked")));
        (result, synced)
    })
}

/// Writes `bytes` to `path` atomically (through an [`AtomicFile`]); the
/// parent directory must exist.
///
/// # Errors
/// When the file cannot be written; nothing is left behind.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> io::Result<()> {
    let mut file = AtomicFile::create(path)?;
    file.writer()?
        .write_all(bytes)
        .map_err(|e| naming(path, "cannot write", e))?;
    file.commit()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir =
            std::env::temp_dir().join(format!("railwear-atomic-{name}-{}", std::process::id()));
        let _ = fs::remove_dir_all(&dir);
        fs::create_dir_all(&dir).unwrap();
        dir
    }

    fn entries(dir: &Path) -> Vec<String> {
        let mut v: Vec<_> = fs::read_dir(dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        v.sort();
        v
    }

    #[test]
    fn a_committed_file_replaces_the_old_one_and_leaves_no_temporary() {
        let dir = scratch("commit");
        let path = dir.join("claims.json");
        fs::write(&path, b"old").unwrap();
        write_atomic(&path, b"new").unwrap();
        assert_eq!(fs::read(&path).unwrap(), b"new");
        assert_eq!(entries(&dir), ["claims.json"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn an_uncommitted_file_keeps_the_old_one_and_removes_its_temporary() {
        let dir = scratch("drop");
        let path = dir.join("claims.json");
        fs::write(&path, b"old").unwrap();
        {
            let mut f = AtomicFile::create(&path).unwrap();
            f.writer().unwrap().write_all(b"half").unwrap();
        }
        assert_eq!(fs::read(&path).unwrap(), b"old");
        assert_eq!(entries(&dir), ["claims.json"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn a_failed_rename_removes_the_temporary() {
        let dir = scratch("rename");
        // A directory in the way of the final name: rename fails.
        let path = dir.join("figure.png");
        fs::create_dir(&path).unwrap();
        fs::write(path.join("inside"), b"x").unwrap();
        let err = write_atomic(&path, b"png").unwrap_err();
        assert!(err.to_string().contains("figure.png"), "{err}");
        assert_eq!(entries(&dir), ["figure.png"]);
        fs::remove_dir_all(&dir).unwrap();
    }

    /// A file flushed while it is written (nudged after every block) and
    /// committed is whole, and the body's result comes back; nudges after
    /// the flushing thread is busy are merged, not queued without bound.
    #[test]
    fn a_file_flushed_while_written_commits_whole() {
        let dir = scratch("sync-behind");
        let path = dir.join("series.csv");
        let mut file = AtomicFile::create(&path).unwrap();
        let second = file.writer().unwrap().get_ref().try_clone().unwrap();
        let block = vec![b'x'; 1 << 16];
        let writer = file.writer().unwrap();
        let (blocks, flushed) = sync_behind(second, |nudge| {
            for _ in 0..64 {
                writer.write_all(&block).unwrap();
                writer.flush().unwrap();
                nudge();
            }
            64usize
        });
        flushed.unwrap();
        assert_eq!(blocks, 64);
        file.commit().unwrap();
        assert_eq!(fs::metadata(&path).unwrap().len(), 64 << 16);
        assert_eq!(entries(&dir), ["series.csv"]);
    }
}
