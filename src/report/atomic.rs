//! Writing a report folder so that a crash never leaves half of one, an
//! existing report is replaced only on request, and nothing rangefit did not
//! write is ever deleted.
//!
//! - Files are written into a hidden sibling folder `.NAME.tmp-PID` that
//!   holds the marker file [`MARKER`] from its first moment.
//! - `--force` replaces only a folder rangefit wrote (it holds [`MARKER`], or
//!   a `result.json` whose `tool.name` is `rangefit`) or an empty one;
//!   anything else is refused, naming what is there.
//! - Even then, it replaces the folder only while it holds nothing but what
//!   rangefit wrote: the marker lists every file and folder of the report
//!   (written when the report is committed), and a folder holding anything
//!   else (notes added to a report, another tool's output) is refused,
//!   naming what would have been lost. A report written before the list
//!   existed may hold only the names rangefit's reports have
//!   ([`LEGACY_NAMES`]) and report folders of its own.
//! - The finished folder is swapped onto `NAME` in one step with Linux
//!   `renameat2(RENAME_EXCHANGE)`, so there is no moment when `NAME` holds no
//!   report; the old report, now at the temporary name, is removed after.
//!   Where the exchange is not available (another OS, or a file system that
//!   refuses it: `EINVAL`/`ENOSYS`), the fallback renames the old folder to
//!   `.NAME.old-PID` and the new one onto `NAME`: between the two renames
//!   `NAME` is briefly absent, and the old report is still complete at the
//!   `.old` name, where the next run removes it.
//! - Runs on one destination serialise on an `flock` of `.NAME.lock` beside
//!   it (kept, empty: removing a lock file races with its waiters); a run
//!   that waits longer than [`LOCK_WAIT`] fails saying the folder is in use.
//! - SIGINT, SIGTERM and SIGHUP remove the temporary folders of this
//!   process (see [`signals`]); leftovers of a killed run (`.NAME.tmp-PID`
//!   or `.NAME.old-PID` whose PID no longer runs, holding the marker) are
//!   removed by the next run on the same destination.

use crate::error::{Error, Result};
use std::fs::File;
use std::path::{Path, PathBuf};
use std::time::Duration;

/// The marker file in every folder rangefit writes: `--force` replaces only
/// folders that hold it (or an old report's `result.json`).
pub const MARKER: &str = ".rangefit-report";

/// The marker's first line; the paths rangefit wrote follow it, one a line,
/// folders ending in `/`.
const MARKER_NOTE: &str = "This folder was written by rangefit; `--force` may replace it.";

/// The files of a report, a comparison and a multi-target index: what a
/// report folder whose marker lists nothing (written before the list
/// existed, or a run killed before its commit) may hold for `--force` to
/// replace it.
pub const LEGACY_NAMES: &[&str] = &[
    MARKER,
    "result.json",
    "residuals.csv",
    "skipped.csv",
    "track.geojson",
    "report.md",
    "report.html",
    "config.toml",
    "compare.md",
    "compare.json",
    "index.json",
    "index.md",
    "index.html",
    "residual_histogram.png",
    "residual_histogram.svg",
    "qq.png",
    "qq.svg",
    "residual_series.png",
    "residual_series.svg",
    "track.png",
    "track.svg",
    "error_budget.png",
    "error_budget.svg",
    "compare_residuals.png",
    "compare_residuals.svg",
    "compare_standardised.png",
    "compare_standardised.svg",
];

/// How long a run waits for another run on the same destination to finish.
pub const LOCK_WAIT: Duration = Duration::from_secs(120);

/// A report folder being written.
#[derive(Debug)]
pub struct ReportDir {
    final_dir: PathBuf,
    tmp_dir: PathBuf,
    force: bool,
    committed: bool,
    /// Held from creation to commit: the `flock` on `.NAME.lock`.
    _lock: DestinationLock,
}

/// Refuses an output folder that is, or holds, one of the inputs: writing
/// the report must never touch an input file. Symbolic links are resolved
/// on both sides, so a link to an input, or into the output, is caught.
pub fn check_not_input(out: &Path, inputs: &[&Path]) -> Result<()> {
    let out_abs = absolute(out);
    for input in inputs {
        let i = absolute(input);
        if i == out_abs || i.starts_with(&out_abs) {
            return Err(Error::Usage(format!(
                "the output folder {} is or contains the input {}: choose another --out",
                crate::report::escape::terminal(&out.display().to_string()),
                crate::report::escape::terminal(&input.display().to_string())
            )));
        }
    }
    Ok(())
}

/// `p` made absolute, links resolved as far as the path exists (a folder
/// not made yet is its resolved parent joined with its name).
fn absolute(p: &Path) -> PathBuf {
    if let Ok(c) = std::fs::canonicalize(p) {
        return c;
    }
    let parent = p.parent().filter(|q| !q.as_os_str().is_empty());
    let base = parent
        .map(absolute)
        .unwrap_or_else(|| std::fs::canonicalize(".").unwrap_or_else(|_| PathBuf::from(".")));
    match p.file_name() {
        Some(n) => base.join(n),
        None => base,
    }
}

/// The error for an output folder that exists when `--force` is off.
pub fn exists_error(dir: &Path) -> Error {
    Error::Usage(format!(
        "{} already exists: pass --force to replace it, or choose another --out",
        crate::report::escape::terminal(&dir.display().to_string())
    ))
}

/// Whether `dir` is a folder rangefit wrote: it holds [`MARKER`], or a
/// `result.json` that starts with rangefit's `tool` key (reports written
/// before the marker existed).
pub fn is_rangefit_folder(dir: &Path) -> bool {
    if dir.join(MARKER).is_file() {
        return true;
    }
    let Ok(f) = File::open(dir.join("result.json")) else {
        return false;
    };
    use std::io::Read;
    let mut head = Vec::with_capacity(512);
    if f.take(512).read_to_end(&mut head).is_err() {
        return false;
    }
    let text = String::from_utf8_lossy(&head);
    let compact: String = text.chars().filter(|c| !c.is_whitespace()).collect();
    compact.starts_with("{\"tool\":{\"name\":\"rangefit\"")
}

/// Refuses to replace `dir` unless it is absent, empty, or rangefit's and
/// holding nothing rangefit did not write (see the module notes). The
/// refusal names what is there, so the user sees what was protected.
pub fn check_replaceable(dir: &Path) -> Result<()> {
    let shown = || crate::report::escape::terminal(&dir.display().to_string());
    let meta = match std::fs::symlink_metadata(dir) {
        Ok(m) => m,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(()),
        Err(e) => return Err(Error::io(dir, e)),
    };
    if meta.file_type().is_symlink() {
        return Err(Error::Usage(format!(
            "{} is a symbolic link: rangefit replaces only a report folder it wrote; choose another --out",
            shown()
        )));
    }
    if !meta.is_dir() {
        return Err(Error::Usage(format!(
            "{} exists and is not a folder: rangefit will not replace it; choose another --out",
            shown()
        )));
    }
    if is_rangefit_folder(dir) {
        let mut foreign = Vec::new();
        not_written(dir, "", &mut foreign)?;
        if foreign.is_empty() {
            return Ok(());
        }
        return Err(Error::Usage(format!(
            "{} is a rangefit report but holds {}: --force would delete {}; move {} out of \
             the folder, or choose another --out",
            shown(),
            listing(foreign.clone()),
            if foreign.len() == 1 { "it" } else { "them" },
            if foreign.len() == 1 { "it" } else { "them" }
        )));
    }
    let names: Vec<String> = std::fs::read_dir(dir)
        .map_err(|e| Error::io(dir, e))?
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().to_string())
        .collect();
    if names.is_empty() {
        return Ok(());
    }
    Err(Error::Usage(format!(
        "{} holds {}: --force replaces only a report folder rangefit wrote or an empty folder; \
         choose another --out",
        shown(),
        listing(names)
    )))
}

/// "3 entries rangefit did not write (a, b, c)": the count, and the first
/// five names sorted, escaped for the terminal.
fn listing(mut names: Vec<String>) -> String {
    names.sort();
    let n = names.len();
    let shown: Vec<String> = names
        .iter()
        .take(5)
        .map(|s| crate::report::escape::terminal(s))
        .collect();
    format!(
        "{n} entr{} rangefit did not write ({}{})",
        if n == 1 { "y" } else { "ies" },
        shown.join(", "),
        if n > 5 { ", …" } else { "" }
    )
}

/// What rangefit wrote into a report folder, from its marker: the paths
/// after [`MARKER_NOTE`]. `None` for a marker that lists nothing (a report
/// written before the list existed, or a run killed before its commit), or
/// no marker at all.
fn written_list(dir: &Path) -> Option<std::collections::HashSet<String>> {
    listed_after(&dir.join(MARKER), MARKER_NOTE)
}

/// The non-empty lines of the file `path` after its first line, when that
/// line is `note` (a list rangefit wrote); `None` when the file is missing,
/// not rangefit's, over [`MAX_MARKER_BYTES`] or lists nothing.
fn listed_after(path: &Path, note: &str) -> Option<std::collections::HashSet<String>> {
    use std::io::Read;
    let f = File::open(path).ok()?;
    // A marker is a line a file; a report of a hundred targets lists a few
    // thousand. Anything past this is not one rangefit wrote.
    let mut text = String::new();
    f.take(MAX_MARKER_BYTES).read_to_string(&mut text).ok()?;
    let mut lines = text.lines();
    if lines.next() != Some(note) {
        return None;
    }
    let listed: std::collections::HashSet<String> = lines
        .filter(|l| !l.is_empty())
        .map(str::to_string)
        .collect();
    (!listed.is_empty()).then_some(listed)
}

/// Largest marker read: 4 MB.
const MAX_MARKER_BYTES: u64 = 4 << 20;

/// The record, in a folder that is not a report, of the loose files rangefit
/// wrote into it (`rangefit model --out DIR`'s figures): `--force`
/// overwrites only files this record, or a report folder's marker, lists,
/// so a user's own `error_budget.png` is never lost to a flag.
pub const FILES_RECORD: &str = ".rangefit-files";

/// The record's first line; the file names follow it, one a line.
const FILES_NOTE: &str =
    "rangefit wrote the files listed below into this folder; `--force` may overwrite them.";

/// Whether rangefit wrote the file `name` in `dir`, as far as rangefit can
/// know: [`FILES_RECORD`] lists it, or `dir` is a report folder whose marker
/// lists it (or, for a marker that lists nothing, a report's own name from
/// [`LEGACY_NAMES`]). What `--force` may overwrite outside a report folder.
pub fn wrote_file(dir: &Path, name: &str) -> bool {
    if listed_after(&dir.join(FILES_RECORD), FILES_NOTE).is_some_and(|l| l.contains(name)) {
        return true;
    }
    match written_list(dir) {
        Some(l) => l.contains(name),
        None => is_rangefit_folder(dir) && LEGACY_NAMES.contains(&name),
    }
}

/// Adds `names` to `dir`'s [`FILES_RECORD`] (written atomically, the names
/// sorted), after rangefit has written those files there.
pub fn record_files(dir: &Path, names: &[&str]) -> Result<()> {
    let mut listed = listed_after(&dir.join(FILES_RECORD), FILES_NOTE).unwrap_or_default();
    listed.extend(names.iter().map(|n| n.to_string()));
    let mut sorted: Vec<String> = listed.into_iter().collect();
    sorted.sort();
    let mut text = format!("{FILES_NOTE}\n");
    for n in sorted {
        text.push_str(&n);
        text.push('\n');
    }
    write_file(&dir.join(FILES_RECORD), text.as_bytes(), true)
}

/// Collects into `out` (shown under `prefix`) what the rangefit folder
/// `dir` holds that rangefit did not write: anything its marker does not
/// list, or, for a marker that lists nothing, any file not among
/// [`LEGACY_NAMES`] and any folder that is not a rangefit folder holding
/// only its own. A folder not listed is named, not walked.
fn not_written(dir: &Path, prefix: &str, out: &mut Vec<String>) -> Result<()> {
    let listed = written_list(dir);
    let mut stack = vec![(dir.to_path_buf(), String::new())];
    while let Some((d, rel)) = stack.pop() {
        for e in std::fs::read_dir(&d).map_err(|e| Error::io(&d, e))? {
            let e = e.map_err(|e| Error::io(&d, e))?;
            let is_dir = e.file_type().map_err(|x| Error::io(e.path(), x))?.is_dir();
            let name = format!(
                "{rel}{}{}",
                e.file_name().to_string_lossy(),
                if is_dir { "/" } else { "" }
            );
            if rel.is_empty() && name == MARKER {
                continue;
            }
            match &listed {
                Some(l) if l.contains(&name) => {
                    if is_dir {
                        stack.push((e.path(), name));
                    }
                }
                Some(_) => out.push(format!("{prefix}{name}")),
                None if !is_dir && LEGACY_NAMES.contains(&name.as_str()) => {}
                None if is_dir && is_rangefit_folder(&e.path()) => {
                    not_written(&e.path(), &format!("{prefix}{name}"), out)?;
                }
                None => out.push(format!("{prefix}{name}")),
            }
        }
    }
    Ok(())
}

/// Every path under `dir`, relative, folders ending in `/` (not following
/// symbolic links), sorted: what the marker lists.
fn written_under(dir: &Path) -> Result<Vec<String>> {
    let mut all = Vec::new();
    let mut stack = vec![(dir.to_path_buf(), String::new())];
    while let Some((d, rel)) = stack.pop() {
        for e in std::fs::read_dir(&d).map_err(|e| Error::io(&d, e))? {
            let e = e.map_err(|e| Error::io(&d, e))?;
            let is_dir = e.file_type().map_err(|x| Error::io(e.path(), x))?.is_dir();
            let name = format!("{rel}{}", e.file_name().to_string_lossy());
            if rel.is_empty() && name == MARKER {
                continue;
            }
            if is_dir {
                let name = format!("{name}/");
                stack.push((e.path(), name.clone()));
                all.push(name);
            } else {
                all.push(name);
            }
        }
    }
    all.sort();
    Ok(all)
}

/// Writes the marker of the folder `dir` (being written, not yet in
/// place): the note, then every path in it.
fn write_marker(dir: &Path) -> Result<()> {
    let mut text = format!("{MARKER_NOTE}\n");
    for p in written_under(dir)? {
        text.push_str(&p);
        text.push('\n');
    }
    let marker = dir.join(MARKER);
    std::fs::write(&marker, text).map_err(|e| Error::io(&marker, e))
}

/// The parent folder and the file name of a destination.
fn split(dir: &Path) -> Result<(PathBuf, String)> {
    let parent = dir
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."))
        .to_path_buf();
    let name = dir
        .file_name()
        .ok_or_else(|| {
            Error::Usage(format!(
                "{}: not a folder name",
                crate::report::escape::terminal(&dir.display().to_string())
            ))
        })?
        .to_string_lossy()
        .to_string();
    Ok((parent, name))
}

impl ReportDir {
    /// Starts a report at `dir`, refusing it when it is or holds one of
    /// `inputs`, when it exists and `force` is off, or when it exists and is
    /// not a folder rangefit wrote. Takes the destination's lock (waiting
    /// for another run), then removes leftovers of killed runs.
    pub fn create(dir: &Path, force: bool, inputs: &[&Path]) -> Result<ReportDir> {
        check_not_input(dir, inputs)?;
        let exists = std::fs::symlink_metadata(dir).is_ok();
        if exists && !force {
            return Err(exists_error(dir));
        }
        check_replaceable(dir)?;
        let (parent, name) = split(dir)?;
        std::fs::create_dir_all(&parent).map_err(|e| Error::io(&parent, e))?;
        let lock = DestinationLock::acquire(&parent.join(format!(".{name}.lock")), dir)?;
        remove_leftovers(&parent, &name);
        let tmp_dir = parent.join(format!(".{name}.tmp-{}", std::process::id()));
        if tmp_dir.exists() {
            std::fs::remove_dir_all(&tmp_dir).map_err(|e| Error::io(&tmp_dir, e))?;
        }
        signals::install();
        signals::register(&tmp_dir);
        std::fs::create_dir(&tmp_dir).map_err(|e| Error::io(&tmp_dir, e))?;
        let marker = tmp_dir.join(MARKER);
        std::fs::write(&marker, format!("{MARKER_NOTE}\n")).map_err(|e| Error::io(&marker, e))?;
        Ok(ReportDir {
            final_dir: dir.to_path_buf(),
            tmp_dir,
            force,
            committed: false,
            _lock: lock,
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

    /// Moves the finished report into place (see the module notes).
    pub fn commit(mut self) -> Result<PathBuf> {
        write_marker(&self.tmp_dir)?;
        let exists = std::fs::symlink_metadata(&self.final_dir).is_ok();
        if exists {
            // Checked again under the lock: the folder may have changed
            // since `create`.
            if !self.force {
                return Err(exists_error(&self.final_dir));
            }
            check_replaceable(&self.final_dir)?;
            if exchange(&self.tmp_dir, &self.final_dir)? {
                // The old report is now at the temporary name.
                self.committed = true;
                signals::unregister(&self.tmp_dir);
                remove_quietly(&self.tmp_dir);
                return Ok(self.final_dir.clone());
            }
            let (parent, name) = split(&self.final_dir)?;
            let old = parent.join(format!(".{name}.old-{}", std::process::id()));
            std::fs::rename(&self.final_dir, &old).map_err(|e| Error::io(&self.final_dir, e))?;
            std::fs::rename(&self.tmp_dir, &self.final_dir)
                .map_err(|e| Error::io(&self.final_dir, e))?;
            self.committed = true;
            signals::unregister(&self.tmp_dir);
            remove_quietly(&old);
            return Ok(self.final_dir.clone());
        }
        std::fs::rename(&self.tmp_dir, &self.final_dir)
            .map_err(|e| Error::io(&self.final_dir, e))?;
        self.committed = true;
        signals::unregister(&self.tmp_dir);
        Ok(self.final_dir.clone())
    }
}

/// Best-effort removal of a folder rangefit made (a failure leaves a
/// leftover that the next run removes; it is never an error of the run).
fn remove_quietly(dir: &Path) {
    let _ = std::fs::remove_dir_all(dir);
}

/// Swaps `a` and `b` in one step. `Ok(false)` when the system cannot (the
/// caller falls back to two renames).
#[cfg(target_os = "linux")]
fn exchange(a: &Path, b: &Path) -> Result<bool> {
    use std::os::unix::ffi::OsStrExt;
    let ca = std::ffi::CString::new(a.as_os_str().as_bytes())
        .map_err(|_| Error::Usage(format!("{}: NUL in path", a.display())))?;
    let cb = std::ffi::CString::new(b.as_os_str().as_bytes())
        .map_err(|_| Error::Usage(format!("{}: NUL in path", b.display())))?;
    // SAFETY: both are valid NUL-terminated paths, relative to the current
    // folder (AT_FDCWD); renameat2 reads them and touches no memory of ours.
    let r = unsafe {
        libc::renameat2(
            libc::AT_FDCWD,
            ca.as_ptr(),
            libc::AT_FDCWD,
            cb.as_ptr(),
            libc::RENAME_EXCHANGE,
        )
    };
    if r == 0 {
        return Ok(true);
    }
    let err = std::io::Error::last_os_error();
    match err.raw_os_error() {
        Some(libc::EINVAL) | Some(libc::ENOSYS) | Some(libc::EOPNOTSUPP) => Ok(false),
        _ => Err(Error::io(b, err)),
    }
}

/// No atomic exchange off Linux: the documented two-rename fallback.
#[cfg(not(target_os = "linux"))]
fn exchange(_a: &Path, _b: &Path) -> Result<bool> {
    Ok(false)
}

/// Whether process `pid` still runs (a PID reused by another process
/// counts as running: its leftover then waits for a later run).
fn pid_alive(pid: u32) -> bool {
    #[cfg(unix)]
    {
        let Ok(p) = libc::pid_t::try_from(pid) else {
            return false;
        };
        // SAFETY: signal 0 only checks that the process exists.
        let r = unsafe { libc::kill(p, 0) };
        r == 0 || std::io::Error::last_os_error().raw_os_error() == Some(libc::EPERM)
    }
    #[cfg(not(unix))]
    {
        let _ = pid;
        true
    }
}

/// Removes `.NAME.tmp-PID` and `.NAME.old-PID` beside the destination whose
/// PID is dead (or is this process: a PID reused after a kill) and that
/// hold rangefit's marker or report, or nothing. Called under the lock.
fn remove_leftovers(parent: &Path, name: &str) {
    let Ok(entries) = std::fs::read_dir(parent) else {
        return;
    };
    let own = std::process::id();
    for e in entries.filter_map(|e| e.ok()) {
        let file = e.file_name().to_string_lossy().to_string();
        let Some(pid) = leftover_pid(&file, name) else {
            continue;
        };
        if pid != own && pid_alive(pid) {
            continue;
        }
        let p = e.path();
        let is_dir = std::fs::symlink_metadata(&p).is_ok_and(|m| m.is_dir());
        if is_dir && check_replaceable(&p).is_ok() {
            remove_quietly(&p);
        }
    }
}

/// The PID of a leftover name `.NAME.tmp-PID`, `.NAME.old-PID` or
/// `.NAME.dead-PID` (an interrupted run's folder being removed).
fn leftover_pid(file: &str, name: &str) -> Option<u32> {
    let rest = file.strip_prefix('.')?.strip_prefix(name)?;
    let digits = rest
        .strip_prefix(".tmp-")
        .or_else(|| rest.strip_prefix(".old-"))
        .or_else(|| rest.strip_prefix(".dead-"))?;
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    digits.parse().ok()
}

/// An exclusive `flock` on a destination's lock file, released when the
/// file is closed (also when the process dies).
#[derive(Debug)]
struct DestinationLock {
    _file: File,
}

impl DestinationLock {
    fn acquire(lock_path: &Path, dir: &Path) -> Result<DestinationLock> {
        let file = std::fs::OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(lock_path)
            .map_err(|e| Error::io(lock_path, e))?;
        #[cfg(unix)]
        {
            use std::os::unix::io::AsRawFd;
            let start = std::time::Instant::now();
            loop {
                // SAFETY: a valid open descriptor; flock touches no memory.
                let r = unsafe { libc::flock(file.as_raw_fd(), libc::LOCK_EX | libc::LOCK_NB) };
                if r == 0 {
                    break;
                }
                let err = std::io::Error::last_os_error();
                if err.raw_os_error() != Some(libc::EWOULDBLOCK) {
                    return Err(Error::io(lock_path, err));
                }
                if start.elapsed() > LOCK_WAIT {
                    return Err(Error::Usage(format!(
                        "{} is in use by another rangefit run (lock {} held for over {} s): wait for it, or choose another --out",
                        crate::report::escape::terminal(&dir.display().to_string()),
                        crate::report::escape::terminal(&lock_path.display().to_string()),
                        LOCK_WAIT.as_secs()
                    )));
                }
                std::thread::sleep(Duration::from_millis(50));
            }
        }
        #[cfg(not(unix))]
        let _ = dir;
        Ok(DestinationLock { _file: file })
    }
}

impl Drop for ReportDir {
    fn drop(&mut self) {
        if !self.committed {
            remove_quietly(&self.tmp_dir);
            signals::unregister(&self.tmp_dir);
        }
    }
}

/// Removing the temporary folders when the run is interrupted.
///
/// A signal handler may only do async-signal-safe work, so the handler
/// (installed with `sigaction` for SIGINT, SIGTERM and SIGHUP) writes the
/// signal number to a pipe, which is all it does. A watcher thread reads the
/// pipe, removes the registered temporary folders with ordinary code, puts
/// the signal's default action back and raises it again, so the process ends
/// as the signal asked (the shell sees 130 for Ctrl-C).
pub mod signals {
    use std::path::{Path, PathBuf};
    use std::sync::{Mutex, Once};

    static TEMPS: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());
    static INSTALL: Once = Once::new();
    #[cfg(unix)]
    static PIPE_WRITE: std::sync::atomic::AtomicI32 = std::sync::atomic::AtomicI32::new(-1);

    static TERMINATING: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

    /// Whether a signal is being handled: the report's folders are being
    /// removed under the writers' feet, so their errors are the signal's
    /// doing, and the process is about to end by the signal itself. The
    /// CLI then waits for it rather than exiting with an I/O error's code.
    pub fn terminating() -> bool {
        TERMINATING.load(std::sync::atomic::Ordering::SeqCst)
    }

    /// Adds a folder to remove on SIGINT, SIGTERM or SIGHUP.
    pub fn register(dir: &Path) {
        if let Ok(mut t) = TEMPS.lock() {
            t.push(dir.to_path_buf());
        }
    }

    /// Forgets a folder (committed or removed).
    pub fn unregister(dir: &Path) {
        if let Ok(mut t) = TEMPS.lock() {
            t.retain(|p| p != dir);
        }
    }

    #[cfg(unix)]
    extern "C" fn on_signal(sig: libc::c_int) {
        let fd = PIPE_WRITE.load(std::sync::atomic::Ordering::Relaxed);
        if fd >= 0 {
            let b = sig as u8;
            // SAFETY: write(2) is async-signal-safe; one byte from the stack.
            unsafe {
                libc::write(fd, (&b as *const u8).cast(), 1);
            }
        }
    }

    /// Installs the handlers and the watcher thread, once per process.
    pub fn install() {
        INSTALL.call_once(|| {
            #[cfg(unix)]
            install_unix();
        });
    }

    #[cfg(unix)]
    fn install_unix() {
        let mut fds = [0 as libc::c_int; 2];
        // SAFETY: fds has room for the two descriptors pipe(2) writes.
        if unsafe { libc::pipe(fds.as_mut_ptr()) } != 0 {
            return;
        }
        let (read_fd, write_fd) = (fds[0], fds[1]);
        PIPE_WRITE.store(write_fd, std::sync::atomic::Ordering::Relaxed);
        let spawned = std::thread::Builder::new()
            .name("rangefit-signals".into())
            .spawn(move || watch(read_fd));
        if spawned.is_err() {
            return;
        }
        for sig in [libc::SIGINT, libc::SIGTERM, libc::SIGHUP] {
            // SAFETY: a zeroed sigaction with a plain handler and an empty
            // mask is a valid argument; the handler only calls write(2).
            unsafe {
                let mut sa: libc::sigaction = std::mem::zeroed();
                sa.sa_sigaction = on_signal as extern "C" fn(libc::c_int) as usize;
                libc::sigemptyset(&mut sa.sa_mask);
                sa.sa_flags = libc::SA_RESTART;
                libc::sigaction(sig, &sa, std::ptr::null_mut());
            }
        }
    }

    #[cfg(unix)]
    fn watch(read_fd: libc::c_int) {
        let mut b = 0u8;
        loop {
            // SAFETY: reads one byte into `b`.
            let n = unsafe { libc::read(read_fd, (&mut b as *mut u8).cast(), 1) };
            if n == 1 {
                break;
            }
            if n == 0 {
                return;
            }
        }
        TERMINATING.store(true, std::sync::atomic::Ordering::SeqCst);
        let dirs: Vec<PathBuf> = TEMPS.lock().map(|t| t.clone()).unwrap_or_default();
        for d in &dirs {
            // The report's threads are still writing into it: first move it
            // out of their way (new files by its old path now fail), then
            // remove it there, then whatever a thread re-made at the old path.
            let dead = d.with_extension(format!("dead-{}", std::process::id()));
            let target = if std::fs::rename(d, &dead).is_ok() {
                dead
            } else {
                d.clone()
            };
            for _ in 0..100 {
                if std::fs::remove_dir_all(&target).is_ok() || !target.exists() {
                    break;
                }
                std::thread::sleep(std::time::Duration::from_millis(1));
            }
            // A figure thread may re-make the folder (create_dir_all) until
            // the process ends: keep removing it for a moment.
            for _ in 0..50 {
                let _ = std::fs::remove_dir_all(d);
            }
            let _ = std::fs::remove_dir_all(d);
        }
        let sig = libc::c_int::from(b);
        // SAFETY: restoring the default action and raising the signal again
        // ends the process as the signal asked.
        unsafe {
            libc::signal(sig, libc::SIG_DFL);
            libc::raise(sig);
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

    fn base(tag: &str) -> PathBuf {
        let b = std::env::temp_dir().join(format!("rangefit-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&b);
        std::fs::create_dir_all(&b).unwrap();
        b
    }

    #[test]
    fn existing_folder_needs_force_and_failed_report_leaves_nothing() {
        let base = base("atomic");
        let dir = base.join("r");
        let r = ReportDir::create(&dir, false, &[]).unwrap();
        r.write("a.txt", b"1").unwrap();
        let tmp = r.path().to_path_buf();
        drop(r); // a crash before commit
        assert!(!dir.exists() && !tmp.exists());
        let r = ReportDir::create(&dir, false, &[]).unwrap();
        r.write("a.txt", b"1").unwrap();
        r.commit().unwrap();
        assert!(ReportDir::create(&dir, false, &[]).is_err());
        let r = ReportDir::create(&dir, true, &[]).unwrap();
        r.write("b.txt", b"2").unwrap();
        r.commit().unwrap();
        assert!(dir.join("b.txt").exists() && !dir.join("a.txt").exists());
        assert!(dir.join(MARKER).exists());
        std::fs::remove_dir_all(&base).unwrap();
    }

    #[test]
    fn a_loose_file_counts_as_rangefit_s_only_where_a_record_lists_it() {
        let base = base("wrote");
        let plain = base.join("figs");
        std::fs::create_dir_all(&plain).unwrap();
        std::fs::write(plain.join("error_budget.png"), b"mine").unwrap();
        assert!(!wrote_file(&plain, "error_budget.png"));
        // A record written by someone else (another first line) counts for nothing.
        std::fs::write(plain.join(FILES_RECORD), "note\nerror_budget.png\n").unwrap();
        assert!(!wrote_file(&plain, "error_budget.png"));
        std::fs::remove_file(plain.join(FILES_RECORD)).unwrap();
        record_files(&plain, &["error_budget.svg"]).unwrap();
        record_files(&plain, &["error_budget.png", "error_budget.svg"]).unwrap();
        assert!(wrote_file(&plain, "error_budget.png"));
        assert!(!wrote_file(&plain, "notes.txt"));
        let record = std::fs::read_to_string(plain.join(FILES_RECORD)).unwrap();
        assert_eq!(record.lines().count(), 3, "{record}");
        // A report folder: what its marker lists; a legacy marker, a report's names.
        let r = ReportDir::create(&base.join("r"), false, &[]).unwrap();
        r.write("error_budget.png", b"1").unwrap();
        let dir = r.commit().unwrap();
        assert!(wrote_file(&dir, "error_budget.png"));
        assert!(!wrote_file(&dir, "error_budget.svg"));
        std::fs::write(dir.join(MARKER), format!("{MARKER_NOTE}\n")).unwrap();
        assert!(wrote_file(&dir, "error_budget.svg"));
        assert!(!wrote_file(&dir, "notes.txt"));
    }

    #[test]
    fn output_over_an_input_is_refused() {
        let base = base("in");
        let input = base.join("mission.log");
        std::fs::write(&input, b"x").unwrap();
        assert!(check_not_input(&base, &[input.as_path()]).is_err());
        assert!(check_not_input(&input, &[input.as_path()]).is_err());
        assert!(check_not_input(&base.join("out"), &[input.as_path()]).is_ok());
        std::fs::remove_dir_all(&base).unwrap();
    }

    #[test]
    fn force_refuses_a_folder_rangefit_did_not_write() {
        let base = base("foreign");
        let dir = base.join("thesis");
        std::fs::create_dir_all(dir.join(".ssh")).unwrap();
        std::fs::write(dir.join("thesis.tex"), b"years of work").unwrap();
        let e = ReportDir::create(&dir, true, &[]).unwrap_err().to_string();
        assert!(e.contains("thesis.tex") && e.contains(".ssh"), "{e}");
        assert!(dir.join("thesis.tex").exists());
        // An empty folder and an old report (result.json only) are replaceable.
        let empty = base.join("empty");
        std::fs::create_dir_all(&empty).unwrap();
        assert!(check_replaceable(&empty).is_ok());
        let old = base.join("old");
        std::fs::create_dir_all(&old).unwrap();
        std::fs::write(
            old.join("result.json"),
            "{\n  \"tool\": {\n    \"name\": \"rangefit\",\n    \"version\": \"0.0.1\"\n  }\n}",
        )
        .unwrap();
        assert!(check_replaceable(&old).is_ok());
        std::fs::write(old.join("result.json"), "{\"tool\": {\"name\": \"other\"}}").unwrap();
        assert!(check_replaceable(&old).is_err());
        std::fs::remove_dir_all(&base).unwrap();
    }

    #[test]
    fn force_keeps_what_a_user_added_to_a_report() {
        let base = base("added");
        let dir = base.join("r");
        let r = ReportDir::create(&dir, false, &[]).unwrap();
        r.write("result.json", b"{}").unwrap();
        let nested = ReportDir::create(&r.file("t2"), false, &[]).unwrap();
        nested.write("report.md", b"#").unwrap();
        nested.commit().unwrap();
        r.commit().unwrap();
        let marker = std::fs::read_to_string(dir.join(MARKER)).unwrap();
        assert!(marker.starts_with(MARKER_NOTE), "{marker}");
        for listed in ["result.json", "t2/", "t2/report.md", "t2/.rangefit-report"] {
            assert!(marker.lines().any(|l| l == listed), "{listed} in {marker}");
        }
        assert!(check_replaceable(&dir).is_ok());
        // Notes and photos added to the report, and a file in the nested one.
        std::fs::write(dir.join("notes.txt"), b"mine").unwrap();
        std::fs::create_dir(dir.join("photos")).unwrap();
        std::fs::write(dir.join("photos").join("rov.jpg"), b"jpg").unwrap();
        std::fs::write(dir.join("t2").join("thesis.tex"), b"mine").unwrap();
        let e = ReportDir::create(&dir, true, &[]).unwrap_err().to_string();
        assert!(
            e.contains("3 entries") && e.contains("notes.txt") && e.contains("photos/"),
            "{e}"
        );
        assert!(e.contains("t2/thesis.tex") && !e.contains("rov.jpg"), "{e}");
        std::fs::remove_dir_all(dir.join("photos")).unwrap();
        std::fs::remove_file(dir.join("notes.txt")).unwrap();
        assert!(
            check_replaceable(&dir).is_err(),
            "the nested file is still there"
        );
        std::fs::remove_file(dir.join("t2").join("thesis.tex")).unwrap();
        // A file rangefit wrote, replaced by a folder, is not rangefit's.
        std::fs::remove_file(dir.join("result.json")).unwrap();
        std::fs::create_dir(dir.join("result.json")).unwrap();
        assert!(check_replaceable(&dir).is_err());
        std::fs::remove_dir(dir.join("result.json")).unwrap();
        let r = ReportDir::create(&dir, true, &[]).unwrap();
        r.write("b.txt", b"2").unwrap();
        r.commit().unwrap();
        assert!(dir.join("b.txt").exists() && !dir.join("t2").exists());
        std::fs::remove_dir_all(&base).unwrap();
    }

    #[test]
    fn a_report_whose_marker_lists_nothing_may_hold_only_report_files() {
        let base = base("legacy");
        let dir = base.join("r");
        std::fs::create_dir_all(dir.join("compare")).unwrap();
        std::fs::write(dir.join(MARKER), format!("{MARKER_NOTE}\n")).unwrap();
        for f in ["result.json", "qq.png", "report.md", "index.json"] {
            std::fs::write(dir.join(f), b"x").unwrap();
        }
        std::fs::write(dir.join("compare").join(MARKER), b"").unwrap();
        std::fs::write(dir.join("compare").join("compare.json"), b"{}").unwrap();
        assert!(check_replaceable(&dir).is_ok());
        std::fs::write(dir.join("compare").join("notes.txt"), b"mine").unwrap();
        std::fs::write(dir.join("thesis.tex"), b"mine").unwrap();
        std::fs::create_dir(dir.join("data")).unwrap();
        let e = check_replaceable(&dir).unwrap_err().to_string();
        assert!(
            e.contains("compare/notes.txt") && e.contains("thesis.tex") && e.contains("data/"),
            "{e}"
        );
        std::fs::remove_dir_all(&base).unwrap();
    }

    #[test]
    fn leftovers_of_dead_runs_are_removed_and_live_ones_kept() {
        let base = base("leftover");
        let dir = base.join("r");
        // PID 0x7fff_fff0 does not run; PID 1 (init) always does.
        let dead = base.join(".r.tmp-2147483632");
        let dead_old = base.join(".r.old-2147483632");
        let live = base.join(".r.tmp-1");
        let foreign = base.join(".r.old-2147483633");
        for d in [&dead, &dead_old, &live, &foreign] {
            std::fs::create_dir_all(d).unwrap();
        }
        for d in [&dead, &dead_old, &live] {
            std::fs::write(d.join(MARKER), b"").unwrap();
        }
        std::fs::write(foreign.join("notes.txt"), b"mine").unwrap();
        ReportDir::create(&dir, false, &[])
            .unwrap()
            .commit()
            .unwrap();
        assert!(!dead.exists() && !dead_old.exists());
        assert!(live.exists(), "a running PID's folder is kept");
        assert!(
            foreign.join("notes.txt").exists(),
            "a folder without the marker is kept"
        );
        assert_eq!(leftover_pid(".r.tmp-12", "r"), Some(12));
        assert_eq!(leftover_pid(".r.tmp-", "r"), None);
        assert_eq!(leftover_pid(".r.dead-7", "r"), Some(7));
        assert_eq!(leftover_pid(".rr.tmp-12", "r"), None);
        std::fs::remove_dir_all(&base).unwrap();
    }
}
