//! Writing result files so that a failure never destroys good output.
//!
//! Every output of dasfa goes through here: [`write_atomic`] for one file,
//! [`OutputSet`] for the several files of one command (`dasfa linearize`:
//! linear.json, linear.mat, bode.csv), which are all written to temporary
//! files first and renamed into place only when every one of them is
//! complete. A result file gets the mode the user's umask gives a new file
//! (0644 under umask 022), not the 0600 of a temporary file. Error messages
//! name the user's path, never the temporary one.
//!
//! [`check_output_file`] and [`check_output_dir`] validate an output path
//! before any computation, so a run that cannot write its result fails at
//! once rather than after the work.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// The directory a file `path` is written into (`.` for a bare file name).
fn parent_dir(path: &Path) -> PathBuf {
    match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// The operating-system error inside `e`, without the temporary file's path
/// that `tempfile` appends (`... at path "/out/.tmpAbC"`): the message then
/// names only the user's path.
pub(crate) fn os_error(e: std::io::Error) -> std::io::Error {
    if e.raw_os_error().is_some() || e.get_ref().is_none() {
        return e;
    }
    // tempfile's wrapper keeps the OS error only as text: `{err} at path {path:?}`
    let text = e.to_string();
    match text.rfind(" at path \"") {
        Some(k) => std::io::Error::new(e.kind(), text[..k].to_string()),
        None => e,
    }
}

/// A temporary file in `dir` created with mode 0666 before the umask (so the
/// renamed result has the mode of any new file of the user).
pub(crate) fn temp_in(dir: &Path, for_path: &Path) -> Result<tempfile::NamedTempFile> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let mut b = tempfile::Builder::new();
    b.prefix(".dasfa-tmp");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        b.permissions(std::fs::Permissions::from_mode(0o666));
    }
    b.tempfile_in(dir)
        .map_err(|e| Error::io(for_path, os_error(e)))
}

/// Move a complete temporary file onto `path`.
fn persist(tmp: tempfile::NamedTempFile, path: &Path) -> Result<()> {
    tmp.persist(path)
        .map(|_| ())
        .map_err(|e| Error::io(path, os_error(e.error)))
}

/// Write a file atomically: into a temporary file in the same directory,
/// then renamed into place, so a failure never leaves half a file (and an
/// existing file at `path` stays as it was).
pub fn write_atomic(
    path: &Path,
    f: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let mut tmp = temp_in(&parent_dir(path), path)?;
    write_into(&mut tmp, path, f)?;
    persist(tmp, path)
}

fn write_into(
    tmp: &mut tempfile::NamedTempFile,
    path: &Path,
    f: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<()> {
    let mut w = std::io::BufWriter::new(tmp.as_file_mut());
    f(&mut w).map_err(|e| Error::io(path, os_error(e)))?;
    w.flush().map_err(|e| Error::io(path, os_error(e)))?;
    Ok(())
}

/// The files of one command, written as one step: each [`OutputSet::write`]
/// goes to a temporary file beside its destination; [`OutputSet::commit`]
/// renames them all into place once every file is complete. Dropped without
/// a commit (an error on the way), it removes its temporary files and leaves
/// the destinations as they were.
#[derive(Default)]
pub struct OutputSet {
    staged: Vec<(PathBuf, tempfile::NamedTempFile)>,
}

impl OutputSet {
    /// An empty set.
    pub fn new() -> OutputSet {
        OutputSet::default()
    }

    /// Stage `path` with the bytes `f` writes.
    pub fn write(
        &mut self,
        path: &Path,
        f: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
    ) -> Result<()> {
        if self.staged.iter().any(|(p, _)| p == path) {
            return Err(Error::invalid(
                path.display().to_string(),
                "written twice by one command",
            ));
        }
        let mut tmp = temp_in(&parent_dir(path), path)?;
        write_into(&mut tmp, path, f)?;
        self.staged.push((path.to_path_buf(), tmp));
        Ok(())
    }

    /// Stage `path` with `bytes`.
    pub fn write_bytes(&mut self, path: &Path, bytes: &[u8]) -> Result<()> {
        self.write(path, |w| w.write_all(bytes))
    }

    /// The destinations staged so far, in order.
    pub fn paths(&self) -> Vec<&Path> {
        self.staged.iter().map(|(p, _)| p.as_path()).collect()
    }

    /// Rename every staged file into place. Renames within a directory are
    /// atomic one by one; all content is complete before the first rename,
    /// so only an OS failure between two renames (a full disk cannot cause
    /// one) could leave a mixed set.
    pub fn commit(self) -> Result<()> {
        for (path, tmp) in self.staged {
            persist(tmp, &path)?;
        }
        Ok(())
    }
}

/// Check, before any work, that `path` can be an output file: not an
/// existing directory, and its directory either exists as a directory or
/// can be created (no existing file in the way).
pub fn check_output_file(path: &Path) -> Result<()> {
    if path.as_os_str().is_empty() {
        return Err(Error::invalid("output path", "empty; expected a file name"));
    }
    if path.is_dir() {
        return Err(Error::io(
            path,
            std::io::Error::other("is a directory; expected the name of the file to write"),
        ));
    }
    check_dir_creatable(&parent_dir(path))
}

/// Check, before any work, that `dir` can be an output directory: an
/// existing directory, or a path that can be created (no file in the way).
pub fn check_output_dir(dir: &Path) -> Result<()> {
    check_dir_creatable(dir)
}

fn check_dir_creatable(dir: &Path) -> Result<()> {
    let mut p = Some(dir);
    while let Some(d) = p {
        if d.as_os_str().is_empty() {
            return Ok(());
        }
        if d.exists() {
            if d.is_dir() {
                return Ok(());
            }
            return Err(Error::io(
                d,
                std::io::Error::other("is a file; expected a directory for the output"),
            ));
        }
        p = d.parent();
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_failed_write_keeps_the_old_file_and_leaves_no_temporary() {
        let dir = tempfile::tempdir().unwrap();
        let p = dir.path().join("a.json");
        write_atomic(&p, |w| w.write_all(b"good")).unwrap();
        let e = write_atomic(&p, |w| {
            w.write_all(b"half")?;
            Err(std::io::Error::other("disk on fire"))
        })
        .unwrap_err();
        assert!(e.to_string().contains("a.json"), "{e}");
        assert_eq!(std::fs::read(&p).unwrap(), b"good");
        let n = std::fs::read_dir(dir.path()).unwrap().count();
        assert_eq!(n, 1, "only a.json remains");
    }

    #[test]
    fn an_output_set_renames_nothing_until_commit_and_nothing_on_drop() {
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("a"), dir.path().join("sub/b"));
        std::fs::write(&a, b"old").unwrap();
        let mut set = OutputSet::new();
        set.write_bytes(&a, b"new").unwrap();
        set.write_bytes(&b, b"new").unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"old");
        assert!(!b.exists());
        drop(set);
        assert_eq!(std::fs::read(&a).unwrap(), b"old");
        assert_eq!(
            std::fs::read_dir(dir.path().join("sub")).unwrap().count(),
            0
        );
        let mut set = OutputSet::new();
        set.write_bytes(&a, b"new").unwrap();
        set.write_bytes(&b, b"new").unwrap();
        assert!(set.write_bytes(&a, b"again").is_err());
        set.commit().unwrap();
        assert_eq!(std::fs::read(&a).unwrap(), b"new");
        assert_eq!(std::fs::read(&b).unwrap(), b"new");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 2);
    }

    #[test]
    fn output_paths_are_checked_before_the_work() {
        let dir = tempfile::tempdir().unwrap();
        let e = check_output_file(dir.path()).unwrap_err().to_string();
        assert!(e.contains("is a directory"), "{e}");
        let file = dir.path().join("f");
        std::fs::write(&file, b"").unwrap();
        let e = check_output_dir(&file.join("out")).unwrap_err().to_string();
        assert!(e.contains("is a file"), "{e}");
        check_output_dir(&dir.path().join("new/deeper")).unwrap();
        check_output_file(&dir.path().join("new/run.mcap")).unwrap();
        check_output_file(Path::new("run.mcap")).unwrap();
    }

    /// Outputs get the mode of any new file under the user's umask (the
    /// test binary's umask is read back from a plain `File::create`).
    #[cfg(unix)]
    #[test]
    fn outputs_get_the_umask_mode_not_0600() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let plain = dir.path().join("plain");
        std::fs::File::create(&plain).unwrap();
        let want = std::fs::metadata(&plain).unwrap().permissions().mode() & 0o777;
        let p = dir.path().join("atomic");
        write_atomic(&p, |w| w.write_all(b"x")).unwrap();
        let got = std::fs::metadata(&p).unwrap().permissions().mode() & 0o777;
        assert_eq!(got, want, "{got:o} vs {want:o}");
        assert_ne!(got, 0o600, "the temporary file's mode leaked");
    }

    /// A directory that cannot be written: the error names the user's
    /// path, once, and no `.tmp` path.
    #[cfg(unix)]
    #[test]
    fn a_read_only_directory_error_names_the_users_path() {
        use std::os::unix::fs::PermissionsExt;
        let dir = tempfile::tempdir().unwrap();
        let ro = dir.path().join("ro");
        std::fs::create_dir(&ro).unwrap();
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o555)).unwrap();
        let p = ro.join("model.json");
        let r = write_atomic(&p, |w| w.write_all(b"x"));
        let root = std::fs::File::create(ro.join("probe")).is_ok();
        std::fs::set_permissions(&ro, std::fs::Permissions::from_mode(0o755)).unwrap();
        if root {
            return; // running as root: permissions do not bind
        }
        let e = r.unwrap_err().to_string();
        assert!(e.starts_with(&p.display().to_string()), "{e}");
        assert!(!e.contains(".tmp") && !e.contains("dasfa-tmp"), "{e}");
        assert_eq!(e.matches("os error").count(), 1, "{e}");
    }
}
