//! Writing a report folder so that a crash never leaves half of one and an
//! existing report is replaced only on request.
//!
//! Files are written into a hidden sibling folder `.NAME.tmp-PID`, which is
//! renamed onto `NAME` at the end. With `force`, an existing `NAME` is first
//! moved aside and removed only after the new folder is in place.

use crate::error::{Error, Result};
use std::path::{Path, PathBuf};

/// A report folder being written.
#[derive(Debug)]
pub struct ReportDir {
    final_dir: PathBuf,
    tmp_dir: PathBuf,
    force: bool,
    committed: bool,
}

/// Refuses an output folder that is, or holds, one of the inputs: writing
/// the report must never touch an input file.
pub fn check_not_input(out: &Path, inputs: &[&Path]) -> Result<()> {
    let norm = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let out_abs = match std::fs::canonicalize(out) {
        Ok(p) => p,
        Err(_) => {
            // Not there yet: compare against its parent made absolute.
            let parent = out.parent().filter(|p| !p.as_os_str().is_empty());
            let base = parent.map(norm).unwrap_or_else(|| norm(Path::new(".")));
            base.join(out.file_name().unwrap_or_default())
        }
    };
    for input in inputs {
        let i = norm(input);
        if i == out_abs || i.starts_with(&out_abs) {
            return Err(Error::Usage(format!(
                "the output folder {} is or contains the input {}: choose another --out",
                out.display(),
                input.display()
            )));
        }
    }
    Ok(())
}

/// The error for an output folder that exists when `--force` is off.
pub fn exists_error(dir: &Path) -> Error {
    Error::Usage(format!(
        "{} already exists: pass --force to replace it, or choose another --out",
        dir.display()
    ))
}

impl ReportDir {
    /// Starts a report at `dir`. Fails when `dir` exists and `force` is off.
    pub fn create(dir: &Path, force: bool) -> Result<ReportDir> {
        if dir.exists() && !force {
            return Err(exists_error(dir));
        }
        if dir.exists() && !dir.is_dir() {
            return Err(Error::Usage(format!(
                "{} exists and is not a folder",
                dir.display()
            )));
        }
        let parent = dir
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        std::fs::create_dir_all(parent).map_err(|e| Error::io(parent, e))?;
        let name = dir
            .file_name()
            .ok_or_else(|| Error::Usage(format!("{}: not a folder name", dir.display())))?
            .to_string_lossy()
            .to_string();
        let tmp_dir = parent.join(format!(".{name}.tmp-{}", std::process::id()));
        if tmp_dir.exists() {
            std::fs::remove_dir_all(&tmp_dir).map_err(|e| Error::io(&tmp_dir, e))?;
        }
        std::fs::create_dir(&tmp_dir).map_err(|e| Error::io(&tmp_dir, e))?;
        Ok(ReportDir {
            final_dir: dir.to_path_buf(),
            tmp_dir,
            force,
            committed: false,
        })
    }

    /// The folder files are written into now.
    pub fn path(&self) -> &Path {
        &self.tmp_dir
    }

    /// Path of a file inside the report being written.
    pub fn file(&self, name: &str) -> PathBuf {
        self.tmp_dir.join(name)
    }

    /// Writes a whole file into the report.
    pub fn write(&self, name: &str, bytes: &[u8]) -> Result<()> {
        let p = self.file(name);
        std::fs::write(&p, bytes).map_err(|e| Error::io(&p, e))
    }

    /// Moves the finished report into place.
    pub fn commit(mut self) -> Result<PathBuf> {
        let old = if self.final_dir.exists() && self.force {
            let parent = self.tmp_dir.parent().unwrap_or(Path::new("."));
            let name = self
                .final_dir
                .file_name()
                .unwrap_or_default()
                .to_string_lossy()
                .to_string();
            let old = parent.join(format!(".{name}.old-{}", std::process::id()));
            std::fs::rename(&self.final_dir, &old).map_err(|e| Error::io(&self.final_dir, e))?;
            Some(old)
        } else {
            None
        };
        std::fs::rename(&self.tmp_dir, &self.final_dir)
            .map_err(|e| Error::io(&self.final_dir, e))?;
        self.committed = true;
        if let Some(old) = old {
            std::fs::remove_dir_all(&old).map_err(|e| Error::io(&old, e))?;
        }
        Ok(self.final_dir.clone())
    }
}

impl Drop for ReportDir {
    fn drop(&mut self) {
        if !self.committed {
            let _ = std::fs::remove_dir_all(&self.tmp_dir);
        }
    }
}

/// Refuses to overwrite the file `path` unless `force` (simulate's outputs).
pub fn check_free(path: &Path, force: bool) -> Result<()> {
    if !force && path.exists() {
        return Err(Error::Usage(format!(
            "{} exists; pass --force to overwrite it",
            path.display()
        )));
    }
    Ok(())
}

/// Writes one file outside a report folder (simulate's mission files) through
/// a temporary file in the same folder and a rename, so a reader never sees
/// half a file; refuses an existing `path` unless `force`.
pub fn write_file(path: &Path, bytes: &[u8], force: bool) -> Result<()> {
    use std::io::Write as _;
    check_free(path, force)?;
    let dir = path.parent().unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let result = (|| {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
        std::fs::rename(&tmp, path)
    })();
    result.map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        Error::io(path, e)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn existing_folder_needs_force_and_failed_report_leaves_nothing() {
        let base = std::env::temp_dir().join(format!("rangefit-atomic-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&base);
        let dir = base.join("r");
        let r = ReportDir::create(&dir, false).unwrap();
        r.write("a.txt", b"1").unwrap();
        let tmp = r.path().to_path_buf();
        drop(r); // a crash before commit
        assert!(!dir.exists() && !tmp.exists());
        let r = ReportDir::create(&dir, false).unwrap();
        r.write("a.txt", b"1").unwrap();
        r.commit().unwrap();
        assert!(ReportDir::create(&dir, false).is_err());
        let r = ReportDir::create(&dir, true).unwrap();
        r.write("b.txt", b"2").unwrap();
        r.commit().unwrap();
        assert!(dir.join("b.txt").exists() && !dir.join("a.txt").exists());
        std::fs::remove_dir_all(&base).unwrap();
    }

    #[test]
    fn output_over_an_input_is_refused() {
        let base = std::env::temp_dir().join(format!("rangefit-in-{}", std::process::id()));
        std::fs::create_dir_all(&base).unwrap();
        let input = base.join("mission.log");
        std::fs::write(&input, b"x").unwrap();
        assert!(check_not_input(&base, &[input.as_path()]).is_err());
        assert!(check_not_input(&input, &[input.as_path()]).is_err());
        assert!(check_not_input(&base.join("out"), &[input.as_path()]).is_ok());
        std::fs::remove_dir_all(&base).unwrap();
    }
}
