use crate::IoError;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The temporary files of every [`AtomicFile`] not yet committed or dropped, for
/// [`remove_pending`].
static PENDING: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn pending() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    PENDING.lock().unwrap_or_else(|e| e.into_inner())
}

/// Removes the temporary file of every [`AtomicFile`] still being written: for a program
/// about to end on a signal (SIGINT, SIGTERM), which runs no destructors. The targets are
/// left as they were.
pub fn remove_pending() {
    for p in pending().drain(..) {
        let _ = std::fs::remove_file(p);
    }
}

/// An output file that appears whole or not at all: data goes to a temporary file in the same
/// folder, which [`AtomicFile::commit`] renames over the target. Dropped without a commit (an
/// error, a panic, Ctrl-C unwinding), the temporary file is removed and the target untouched.
pub struct AtomicFile {
    path: PathBuf,
    /// The temporary file's path, registered in [`PENDING`] while it is being written.
    tmp_path: PathBuf,
    /// None once committed.
    writer: Option<BufWriter<tempfile::NamedTempFile>>,
}

impl AtomicFile {
    /// Starts writing `path`.
    pub fn create(path: impl AsRef<Path>) -> Result<Self, IoError> {
        let path = path.as_ref().to_path_buf();
        let dir = match path.parent() {
            Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
            _ => PathBuf::from("."),
        };
        let tmp = tempfile::Builder::new()
            .prefix(".gyroarray-")
            .suffix(".tmp")
            .tempfile_in(&dir)
            // tempfile's error names the temporary file; the user asked for `path`, and the
            // folder it would be written in is what is wrong.
            .map_err(|e| {
                let why = match e.kind() {
                    std::io::ErrorKind::NotFound => "no such folder".to_string(),
                    std::io::ErrorKind::PermissionDenied => "permission denied".to_string(),
                    k => k.to_string(),
                };
                IoError::io(&path, std::io::Error::new(e.kind(), format!("cannot write in {}: {why}", dir.display())))
            })?;
        let tmp_path = tmp.path().to_path_buf();
        pending().push(tmp_path.clone());
        Ok(Self { path, tmp_path, writer: Some(BufWriter::with_capacity(1 << 20, tmp)) })
    }

    /// The target path.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// Flushes, syncs and renames the temporary file over the target.
    pub fn commit(mut self) -> Result<(), IoError> {
        let path = self.path.clone();
        let Some(writer) = self.writer.take() else { return Ok(()) };
        let tmp = writer.into_inner().map_err(|e| IoError::io(&path, e.into_error()))?;
        tmp.as_file().sync_all().map_err(|e| IoError::io(&path, e))?;
        // Temporary files are created private (0600); an output file gets the usual 0644, or
        // the permissions of the file it replaces.
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let perms = std::fs::metadata(&path)
                .map(|m| m.permissions())
                .unwrap_or_else(|_| std::fs::Permissions::from_mode(0o644));
            tmp.as_file().set_permissions(perms).map_err(|e| IoError::io(&path, e))?;
        }
        tmp.persist(&path).map_err(|e| IoError::io(&path, e.error))?;
        Ok(())
    }
}

impl AtomicFile {
    fn writer(&mut self) -> std::io::Result<&mut BufWriter<tempfile::NamedTempFile>> {
        self.writer.as_mut().ok_or_else(|| std::io::Error::other("the file is committed"))
    }
}

impl Drop for AtomicFile {
    /// The temporary file goes with its writer (removed unless committed); it is no longer
    /// pending either way.
    fn drop(&mut self) {
        drop(self.writer.take());
        pending().retain(|p| p != &self.tmp_path);
    }
}

impl Write for AtomicFile {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        self.writer()?.write(buf)
    }

    fn write_all(&mut self, buf: &[u8]) -> std::io::Result<()> {
        self.writer()?.write_all(buf)
    }

    fn flush(&mut self) -> std::io::Result<()> {
        self.writer()?.flush()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn commit_or_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("out.csv");
        {
            let mut f = AtomicFile::create(&target).unwrap();
            f.write_all(b"half").unwrap();
            // dropped: no commit
        }
        assert!(!target.exists());
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0, "temporary file left behind");
        let mut f = AtomicFile::create(&target).unwrap();
        f.write_all(b"whole").unwrap();
        f.commit().unwrap();
        assert_eq!(std::fs::read(&target).unwrap(), b"whole");
    }
}
