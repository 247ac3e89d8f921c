//! Atomic file replacement: write to a temporary file beside the target, then rename.

use super::IoError;
use std::fs::{self, File, OpenOptions};
use std::io::{self, BufWriter, Write};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

/// Writes a file atomically: `write` gets a buffered writer on a new temporary file in the same
/// directory as `path` (named `.NAME.tmp-PID-N`), which is flushed, synced to disk and renamed
/// over `path` only if `write` returns `Ok`.
///
/// If `write` fails, the process is interrupted, or `write` panics, `path` keeps its old
/// contents (or stays absent) and the temporary file is removed (after a panic too; only a
/// killed process can leave a `.NAME.tmp-*` file, never a half-written `path`).
///
/// The directory must exist: it is not created. Any error comes back as
/// [`IoError::Write`] naming `path`.
///
/// ```no_run
/// use std::io::Write;
/// sleepy_sph::io::write_atomic("out/notes.txt", |w| writeln!(w, "hello"))?;
/// # Ok::<(), sleepy_sph::io::IoError>(())
/// ```
pub fn write_atomic<P, F>(path: P, write: F) -> Result<(), IoError>
where
    P: AsRef<Path>,
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    let path = path.as_ref();
    write_atomic_impl(path, write).map_err(|source| IoError::Write {
        path: path.to_path_buf(),
        source,
    })
}

/// Removes the temporary file on drop unless the rename went through.
struct TempGuard {
    path: PathBuf,
    armed: bool,
}

impl Drop for TempGuard {
    fn drop(&mut self) {
        if self.armed {
            let _ = fs::remove_file(&self.path);
        }
    }
}

fn write_atomic_impl<F>(path: &Path, write: F) -> io::Result<()>
where
    F: FnOnce(&mut dyn Write) -> io::Result<()>,
{
    let name = path.file_name().ok_or_else(|| {
        io::Error::new(
            io::ErrorKind::InvalidInput,
            "the path does not end in a file name",
        )
    })?;
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    if path.is_dir() {
        return Err(io::Error::new(
            io::ErrorKind::InvalidInput,
            "the path is a directory",
        ));
    }

    let (file, temp) = create_temp(dir, name)?;
    let mut guard = TempGuard {
        path: temp,
        armed: true,
    };

    let mut w = BufWriter::with_capacity(1 << 16, file);
    write(&mut w)?;
    let file = w.into_inner().map_err(io::IntoInnerError::into_error)?;
    file.sync_all()?;
    drop(file);

    fs::rename(&guard.path, path)?;
    guard.armed = false;
    sync_dir(dir);
    Ok(())
}

/// Creates a fresh temporary file in `dir`; never reuses an existing name.
fn create_temp(dir: &Path, name: &std::ffi::OsStr) -> io::Result<(File, PathBuf)> {
    static COUNTER: AtomicU64 = AtomicU64::new(0);
    let pid = std::process::id();
    let mut last_err = None;
    for _ in 0..16 {
        let n = COUNTER.fetch_add(1, Ordering::Relaxed);
        let mut temp_name = std::ffi::OsString::from(".");
        temp_name.push(name);
        temp_name.push(format!(".tmp-{pid}-{n}"));
        let temp = dir.join(temp_name);
        match OpenOptions::new().write(true).create_new(true).open(&temp) {
            Ok(f) => return Ok((f, temp)),
            Err(e) if e.kind() == io::ErrorKind::AlreadyExists => last_err = Some(e),
            Err(e) => return Err(e),
        }
    }
    Err(last_err.unwrap_or_else(|| io::Error::other("no free temporary file name")))
}

/// Makes the rename durable where the platform allows syncing a directory; best effort.
fn sync_dir(dir: &Path) {
    #[cfg(unix)]
    if let Ok(d) = File::open(dir) {
        let _ = d.sync_all();
    }
    #[cfg(not(unix))]
    let _ = dir;
}
