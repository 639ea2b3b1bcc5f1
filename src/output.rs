//! Output files that are never destroyed or half-written.
//!
//! A command declares its outputs before it starts working ([`Outputs::declare`] checks the directory, that the
//! path is not a directory and the extension), writes each one into a temporary file beside its final place
//! ([`Outputs::stage`] or [`Outputs::stage_with`]), and only when everything has succeeded renames them all into
//! place ([`Outputs::commit`]). On any error before that, the temporary files are removed and every existing file
//! keeps its old contents: a failing plot does not leave a new JSON behind, and a full disk does not truncate
//! the old one.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::{Error, Result};

/// One declared output and, once written, its temporary file.
#[derive(Debug)]
struct Output {
    target: PathBuf,
    staged: Option<PathBuf>,
}

/// The output files of one command. Dropping it without [`Outputs::commit`] removes the temporary files.
#[derive(Debug, Default)]
pub struct Outputs {
    outputs: Vec<Output>,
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
    let dir = directory_of(path);
    match std::fs::metadata(&dir) {
        Ok(m) if m.is_dir() => {}
        Ok(_) => return Err(io_error(path, format!("{} is not a directory", dir.display()))),
        Err(_) => return Err(io_error(path, format!("directory {} does not exist", dir.display()))),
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

    /// Declare an output file; see [`check_output_path`]. Two outputs may not share a path.
    pub fn declare(&mut self, path: &Path, extension: &str) -> Result<()> {
        check_output_path(path, extension)?;
        if self.outputs.iter().any(|o| o.target == path) {
            return Err(io_error(path, "given for two outputs"));
        }
        self.outputs.push(Output { target: path.to_path_buf(), staged: None });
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
}
