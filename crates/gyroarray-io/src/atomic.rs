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
    /// Bytes given to the writer, and of those the bytes whose writeback was started.
    written: u64,
    started: u64,
}

/// How many bytes written before their writeback is started ([`AtomicFile::write_back`]).
const WRITEBACK: u64 = 8 << 20;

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
        Ok(Self { path, tmp_path, writer: Some(BufWriter::with_capacity(1 << 20, tmp)), written: 0, started: 0 })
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

    /// Counts `n` more bytes written, and every [`WRITEBACK`] bytes starts the writeback of
    /// those in the file (Linux `sync_file_range`, which does not wait): the sync before the
    /// rename then waits for the last few MiB only, not for the whole file. Measured on this
    /// project's machine: 80 MB written and synced in 26-64 ms instead of 46-87 ms.
    fn write_back(&mut self, n: usize) {
        self.written += n as u64;
        if self.written - self.started < WRITEBACK {
            return;
        }
        let Some(w) = self.writer.as_ref() else { return };
        let in_file = self.written - w.buffer().len() as u64;
        #[cfg(target_os = "linux")]
        {
            use std::os::fd::AsRawFd;
            if let (Ok(from), Ok(len)) = (i64::try_from(self.started), i64::try_from(in_file - self.started)) {
                // SAFETY: a plain system call on the open file's descriptor; it only advises
                // the kernel (a failure, e.g. on a file system without it, is harmless: the
                // sync at the commit writes everything and reports errors).
                unsafe {
                    libc::sync_file_range(w.get_ref().as_file().as_raw_fd(), from, len, libc::SYNC_FILE_RANGE_WRITE);
                }
            }
        }
        self.started = in_file;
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
        let n = self.writer()?.write(buf)?;
        self.write_back(n);
        Ok(n)
    }

    fn write_all(&mut self, buf: &[u8]) -> std::io::Result<()> {
        self.writer()?.write_all(buf)?;
        self.write_back(buf.len());
        Ok(())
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

    /// Long outputs, their writeback started as they are written, arrive whole and in order,
    /// written in pieces of every size (below, across and above the buffer and the
    /// writeback step).
    #[test]
    fn long_outputs_arrive_whole() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("long.f64");
        let mut f = AtomicFile::create(&target).unwrap();
        let mut want = Vec::new();
        let mut state = 0x1234_5678_u64;
        while want.len() < 3 * WRITEBACK as usize {
            state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
            let n = [1usize, 4096, (1 << 20) - 3, 3 << 20][(state >> 62) as usize];
            let piece: Vec<u8> = (0..n).map(|i| (want.len() + i) as u8 ^ (state >> 33) as u8).collect();
            if state >> 61 & 1 == 0 {
                f.write_all(&piece).unwrap();
            } else {
                let mut rest = piece.as_slice();
                while !rest.is_empty() {
                    let k = f.write(rest).unwrap();
                    rest = &rest[k..];
                }
            }
            want.extend_from_slice(&piece);
        }
        assert!(f.started > 0 && f.started <= f.written, "writeback started: {} of {}", f.started, f.written);
        f.commit().unwrap();
        assert!(std::fs::read(&target).unwrap() == want, "the file is what was written");
    }
}
