//! Output files that are never destroyed or half-written.
//!
//! A command declares its outputs before it starts working ([`Outputs::declare`] checks the directory, that the
//! path is not a directory and the extension), writes each one into a temporary file beside its final place
//! ([`Outputs::stage`] or [`Outputs::stage_with`]), and only when everything has succeeded renames them all into
//! place ([`Outputs::commit`]). On any error before that, the temporary files are removed and every existing file
//! keeps its old contents: a failing plot does not leave a new JSON behind, and a full disk does not truncate
//! the old one. A report's directory ([`Outputs::declare_directory`]) is created only when its first file is
//! written, and removed again if the command then fails.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// One declared output and, once written, its temporary file.
#[derive(Debug)]
struct Output {
    target: PathBuf,
    staged: Option<PathBuf>,
}

/// The output files of one command. Dropping it without [`Outputs::commit`] removes the temporary files (and the
/// directories it created).
#[derive(Debug, Default)]
pub struct Outputs {
    outputs: Vec<Output>,
    /// Declared directories that do not exist yet: made when the first file is staged.
    pending_directories: Vec<PathBuf>,
    /// Directories made by [`Outputs::stage_with`], outermost first: removed again unless committed.
    created_directories: Vec<PathBuf>,
}

/// What a path names, whatever its spelling: `d/../d/p.json`, `./d/p.json` and a symbolic link to `d` are one
/// file. The longest existing ancestor is resolved by the file system, the rest (which cannot hold links) by
/// its components.
pub fn file_identity(path: &Path) -> PathBuf {
    let absolute =
        if path.is_absolute() { path.to_path_buf() } else { std::env::current_dir().unwrap_or_default().join(path) };
    let components: Vec<_> = absolute.components().collect();
    let mut identity = PathBuf::from("/");
    let mut resolved_up_to = 0;
    for end in (1..=components.len()).rev() {
        let prefix: PathBuf = components[..end].iter().collect();
        if let Ok(real) = std::fs::canonicalize(&prefix) {
            identity = real;
            resolved_up_to = end;
            break;
        }
    }
    // What does not exist yet cannot hold links: `..` and `.` there are resolved by their names.
    identity.extend(&components[resolved_up_to..]);
    let mut clean = PathBuf::new();
    for component in identity.components() {
        match component {
            std::path::Component::ParentDir => {
                clean.pop();
            }
            std::path::Component::CurDir => {}
            other => clean.push(other),
        }
    }
    clean
}

/// Whether two paths are one file: the same identity, or (hard links) the same device and inode.
pub fn same_file(a: &Path, b: &Path) -> bool {
    if file_identity(a) == file_identity(b) {
        return true;
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(ma), Ok(mb)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return ma.dev() == mb.dev() && ma.ino() == mb.ino();
        }
    }
    false
}

fn io_error(path: &Path, reason: impl std::fmt::Display) -> Error {
    Error::Io { path: path.to_path_buf(), reason: reason.to_string() }
}

/// `NAME<suffix>` beside `NAME.ext` (e.g. `ur5.urdf` → `ur5_diffusion.dm`); `path` itself when it has no stem.
pub fn sibling(path: &Path, suffix: &str) -> PathBuf {
    match path.file_stem().and_then(|s| s.to_str()) {
        Some(stem) => path.with_file_name(format!("{stem}{suffix}")),
        None => path.to_path_buf(),
    }
}

/// Check that `path` can be written as an output with extension `extension` (without the dot,
/// case-insensitive): the extension matches, its directory exists, and it is not itself a directory.
pub fn check_output_path(path: &Path, extension: &str) -> Result<()> {
    check_output_name(path, extension)?;
    let dir = directory_of(path);
    match std::fs::metadata(&dir) {
        Ok(m) if m.is_dir() => {}
        Ok(_) => return Err(io_error(path, format!("{} is not a directory", dir.display()))),
        Err(_) => return Err(io_error(path, format!("directory {} does not exist", dir.display()))),
    }
    Ok(())
}

/// The checks of [`check_output_path`] that do not need the directory to exist.
fn check_output_name(path: &Path, extension: &str) -> Result<()> {
    let ext_ok = path.extension().and_then(|e| e.to_str()).is_some_and(|e| e.eq_ignore_ascii_case(extension));
    if !ext_ok {
        return Err(io_error(path, format!("the output file name must end in .{extension}")));
    }
    if path.file_name().is_none() {
        return Err(io_error(path, "not a file name"));
    }
    if path.is_dir() {
        return Err(io_error(path, "is a directory"));
    }
    Ok(())
}

fn directory_of(path: &Path) -> PathBuf {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

impl Outputs {
    pub fn new() -> Outputs {
        Outputs::default()
    }

    /// Declare an output file; see [`check_output_path`] (its directory may be a declared one that does not exist
    /// yet). Two outputs may not be one file, however they are spelt.
    pub fn declare(&mut self, path: &Path, extension: &str) -> Result<()> {
        let dir = file_identity(&directory_of(path));
        if self.pending_directories.iter().any(|d| dir.starts_with(file_identity(d))) {
            check_output_name(path, extension)?;
        } else {
            check_output_path(path, extension)?;
        }
        if let Some(other) = self.outputs.iter().find(|o| same_file(&o.target, path)) {
            let reason = if other.target == path {
                "given for two outputs".to_string()
            } else {
                format!("is the same file as {}, given for another output", other.target.display())
            };
            return Err(io_error(path, reason));
        }
        self.outputs.push(Output { target: path.to_path_buf(), staged: None });
        Ok(())
    }

    /// Declare a directory for a report's files. It is created (with any missing parents) when the first file is
    /// staged, i.e. after the work succeeded, and removed again if the command fails before [`Outputs::commit`].
    pub fn declare_directory(&mut self, dir: &Path) -> Result<()> {
        match std::fs::metadata(dir) {
            Ok(m) if m.is_dir() => return Ok(()),
            Ok(_) => return Err(io_error(dir, "is not a directory")),
            Err(_) => {}
        }
        // The nearest existing ancestor must be a directory, or creating it will fail later.
        let absolute = file_identity(dir);
        match absolute.ancestors().skip(1).find(|a| a.exists()) {
            Some(a) if a.is_dir() => {}
            Some(a) => {
                return Err(io_error(dir, format!("cannot create the directory: {} is not a directory", a.display())))
            }
            None => return Err(io_error(dir, "cannot create the directory")),
        }
        self.pending_directories.push(dir.to_path_buf());
        Ok(())
    }

    /// Make the pending directories, remembering which this command created.
    fn make_pending_directories(&mut self) -> Result<()> {
        for dir in std::mem::take(&mut self.pending_directories) {
            let absolute = file_identity(&dir);
            let missing: Vec<PathBuf> =
                absolute.ancestors().take_while(|a| !a.exists()).map(Path::to_path_buf).collect();
            std::fs::create_dir_all(&dir).map_err(|e| io_error(&dir, format!("cannot create the directory: {e}")))?;
            self.created_directories.extend(missing.into_iter().rev());
        }
        Ok(())
    }

    fn declared(&mut self, path: &Path) -> Result<&mut Output> {
        self.outputs
            .iter_mut()
            .find(|o| o.target == path)
            .ok_or_else(|| io_error(path, "internal error: output was not declared"))
    }

    /// A temporary path beside `target` that keeps its extension (plotters picks the format from it).
    fn temporary_path(target: &Path) -> PathBuf {
        let name = target.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        let ext = target.extension().map(|e| e.to_string_lossy().into_owned()).unwrap_or_default();
        directory_of(target).join(format!(".{name}.rmplan-{}.{ext}", std::process::id()))
    }

    /// Write `bytes` as the new contents of the declared output `path` (into its temporary file, synced to disk).
    pub fn stage(&mut self, path: &Path, bytes: &[u8]) -> Result<()> {
        self.stage_with(path, |tmp| {
            let mut file = std::fs::File::create(tmp).map_err(|e| io_error(path, e))?;
            file.write_all(bytes).and_then(|_| file.sync_all()).map_err(|e| io_error(path, e))
        })
    }

    /// Let `write` produce the declared output `path` at the temporary path it is given.
    pub fn stage_with(&mut self, path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
        self.make_pending_directories()?;
        let tmp = Self::temporary_path(path);
        let output = self.declared(path)?;
        output.staged = Some(tmp.clone());
        // Errors name the file the user asked for, not the temporary one.
        write(&tmp).map_err(|e| match e {
            Error::Io { path: p, reason } if p == tmp => Error::Io { path: path.to_path_buf(), reason },
            other => other,
        })
    }

    /// Rename every staged output into place. Outputs that were declared but not staged are left alone.
    pub fn commit(mut self) -> Result<()> {
        for output in &mut self.outputs {
            if let Some(tmp) = output.staged.take() {
                if let Err(e) = std::fs::rename(&tmp, &output.target) {
                    let _ = std::fs::remove_file(&tmp);
                    return Err(io_error(&output.target, e));
                }
            }
        }
        self.created_directories.clear();
        Ok(())
    }
}

impl Drop for Outputs {
    fn drop(&mut self) {
        for output in &self.outputs {
            if let Some(tmp) = &output.staged {
                let _ = std::fs::remove_file(tmp);
            }
        }
        // Innermost first; a directory that is not empty (someone else wrote there) stays.
        for dir in self.created_directories.iter().rev() {
            let _ = std::fs::remove_dir(dir);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scratch(name: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("rmplan-output-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        dir
    }

    #[test]
    fn nothing_changes_until_commit_and_failures_leave_old_files() {
        let dir = scratch("commit");
        let json = dir.join("a.json");
        std::fs::write(&json, "old").unwrap();
        let mut outputs = Outputs::new();
        outputs.declare(&json, "json").unwrap();
        outputs.stage(&json, b"new").unwrap();
        assert_eq!(std::fs::read_to_string(&json).unwrap(), "old");
        drop(outputs); // an error before commit
        assert_eq!(std::fs::read_to_string(&json).unwrap(), "old");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1, "temporary file removed");

        let mut outputs = Outputs::new();
        outputs.declare(&json, "json").unwrap();
        outputs.stage(&json, b"new").unwrap();
        outputs.commit().unwrap();
        assert_eq!(std::fs::read_to_string(&json).unwrap(), "new");
        assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
    }

    #[test]
    fn bad_paths_are_refused_up_front() {
        let dir = scratch("paths");
        let mut outputs = Outputs::new();
        assert!(outputs
            .declare(&dir.join("missing/a.json"), "json")
            .unwrap_err()
            .to_string()
            .contains("does not exist"));
        assert!(outputs.declare(&dir.join("a.txt"), "json").unwrap_err().to_string().contains(".json"));
        let sub = dir.join("d.png");
        std::fs::create_dir_all(&sub).unwrap();
        assert!(outputs.declare(&sub, "png").unwrap_err().to_string().contains("directory"));
        outputs.declare(&dir.join("b.PNG"), "png").unwrap();
        assert!(outputs.declare(&dir.join("b.PNG"), "png").is_err());
    }

    #[test]
    fn one_file_under_two_spellings_is_refused() {
        let dir = scratch("spellings");
        std::fs::create_dir_all(dir.join("d")).unwrap();
        let plain = dir.join("d/p.json");
        let mut outputs = Outputs::new();
        outputs.declare(&plain, "json").unwrap();
        for other in [
            dir.join("d/../d/p.json"),
            dir.join("d/./p.json"),
            dir.join("d/../../").join(dir.file_name().unwrap()).join("d/p.json"),
        ] {
            let error = outputs.declare(&other, "json").unwrap_err().to_string();
            assert!(error.contains("same file") || error.contains("two outputs"), "{error}");
        }
        // A symbolic link to the directory, and a hard link to an existing file.
        std::os::unix::fs::symlink(dir.join("d"), dir.join("link")).unwrap();
        assert!(outputs.declare(&dir.join("link/p.json"), "json").is_err());
        std::fs::write(dir.join("d/q.json"), "q").unwrap();
        std::fs::hard_link(dir.join("d/q.json"), dir.join("d/r.json")).unwrap();
        outputs.declare(&dir.join("d/q.json"), "json").unwrap();
        assert!(outputs.declare(&dir.join("d/r.json"), "json").is_err());
        outputs.declare(&dir.join("d/s.json"), "json").unwrap();
    }

    #[test]
    fn a_declared_directory_exists_only_once_something_is_written() {
        let dir = scratch("directory");
        let report = dir.join("new/report");
        let mut outputs = Outputs::new();
        outputs.declare_directory(&report).unwrap();
        outputs.declare(&report.join("a.md"), "md").unwrap();
        assert!(!dir.join("new").exists(), "nothing made at declaration");
        outputs.stage(&report.join("a.md"), b"a").unwrap();
        assert!(report.is_dir());
        drop(outputs); // a failure after the first file
        assert!(!dir.join("new").exists(), "the directories made are removed again");

        let mut outputs = Outputs::new();
        outputs.declare_directory(&report).unwrap();
        outputs.declare(&report.join("a.md"), "md").unwrap();
        outputs.stage(&report.join("a.md"), b"a").unwrap();
        outputs.commit().unwrap();
        assert_eq!(std::fs::read_to_string(report.join("a.md")).unwrap(), "a");
        // Under a file: refused up front.
        let file = dir.join("file");
        std::fs::write(&file, "x").unwrap();
        assert!(Outputs::new().declare_directory(&file.join("sub")).is_err());
        assert!(Outputs::new().declare_directory(&file).is_err());
    }
}
