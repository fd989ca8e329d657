//! A long track read through a read-only memory map instead of `read(2)`
//! (issue 15): the parser works on the page cache's own pages, so the
//! kernel no longer copies every byte of the file into a buffer first.
//!
//! On the 2 GB benchmark track the copy was 14 % of the run's CPU
//! (`_copy_to_iter`, 1.1-1.2 s of system time for 2 GB at about
//! 1.8 GB/s); mapped, the same bytes cost 0.02-0.06 s of page faults
//! (BENCHMARKS.md, "Ninth round").
//!
//! Memory stays bounded by what is being parsed, not by the file: the
//! reader hands back each block's pages ([`Mapped::release_to`],
//! `madvise(MADV_DONTNEED)`) once its lines are parsed, so the file's pages
//! leave the resident set as they were read (they stay in the page cache).
//!
//! Only regular, non-empty files are mapped, on Linux; anything else (a
//! pipe, a device, a platform without `mmap`, a map that fails) is read as
//! before. The length is the file's at opening: lines appended while it is
//! read are not seen.
//!
//! One cost of a map: if another program truncates the file while it is
//! being read, touching the pages past the new end raises `SIGBUS`, which
//! would kill the process with no word of why. So the first map installs a
//! `SIGBUS` handler that writes one line naming the mapped file to stderr
//! and ends the process with [`crate::error::EXIT_IO_INTERNAL`], as any
//! other failed read does (the handler may only do async-signal-safe work:
//! `write(2)` of a message prepared when the file was mapped, then
//! `_exit(2)`). A program using rangefit as a library gets the same
//! handler once it reads a long track.

use std::fs::File;
use std::path::Path;

/// A whole file mapped read-only; see the module's text.
pub(crate) struct Mapped {
    ptr: *mut libc::c_void,
    len: usize,
    /// Bytes from the start already handed back to the kernel.
    released: usize,
}

impl Mapped {
    /// Maps `file` (opened from `path`, which the `SIGBUS` message names)
    /// when it is a regular, non-empty file on Linux; `None` otherwise, or
    /// when the map fails (the caller then reads it).
    pub(crate) fn new(file: &File, path: &Path) -> Option<Mapped> {
        let meta = file.metadata().ok()?;
        let len = usize::try_from(meta.len()).ok()?;
        if !meta.is_file() || len == 0 {
            return None;
        }
        map(file, len, path)
    }

    /// The file's bytes, as they were at opening.
    pub(crate) fn bytes(&self) -> &[u8] {
        // SAFETY: `ptr` maps `len` readable bytes for as long as `self`
        // lives; released pages read back from the page cache when touched.
        unsafe { std::slice::from_raw_parts(self.ptr.cast::<u8>(), self.len) }
    }

    /// Hands the whole pages below byte `end` back to the kernel: they are
    /// parsed and will not be read again (if they are, they fault back in).
    pub(crate) fn release_to(&mut self, end: usize) {
        let end = (end.min(self.len) / PAGE) * PAGE;
        if end <= self.released {
            return;
        }
        // SAFETY: the range lies inside the mapping and starts on a page
        // boundary (`released` is a multiple of PAGE, as the mapping's start
        // is); MADV_DONTNEED on a private read-only file map only drops the
        // process's page-table entries.
        #[cfg(target_os = "linux")]
        unsafe {
            let start = self.ptr.cast::<u8>().add(self.released);
            libc::madvise(start.cast(), end - self.released, libc::MADV_DONTNEED);
        }
        self.released = end;
    }
}

/// The page size `release_to` rounds to: 4 KiB, the smallest Linux uses
/// on the platforms it maps for (a larger real page only makes the advice
/// round to it).
const PAGE: usize = 4096;

#[cfg(target_os = "linux")]
fn map(file: &File, len: usize, path: &Path) -> Option<Mapped> {
    use std::os::unix::io::AsRawFd;
    // SAFETY: a fresh private read-only mapping of `len` bytes of an open
    // file; the result is checked before use.
    let ptr = unsafe {
        libc::mmap(
            std::ptr::null_mut(),
            len,
            libc::PROT_READ,
            libc::MAP_PRIVATE,
            file.as_raw_fd(),
            0,
        )
    };
    if ptr == libc::MAP_FAILED {
        return None;
    }
    bus::arm(path.display().to_string());
    // SAFETY: advice on the mapping just made; a failure changes nothing.
    unsafe { libc::madvise(ptr, len, libc::MADV_SEQUENTIAL) };
    Some(Mapped {
        ptr,
        len,
        released: 0,
    })
}

/// The `SIGBUS` handler of a mapped file that shrank; see the module's text.
#[cfg(target_os = "linux")]
mod bus {
    use std::sync::atomic::{AtomicPtr, AtomicUsize, Ordering};
    use std::sync::Once;

    /// The message the handler writes: set before the handler can run for
    /// the map it names, never freed (one short string per map made).
    static MESSAGE: AtomicPtr<u8> = AtomicPtr::new(std::ptr::null_mut());
    static MESSAGE_LEN: AtomicUsize = AtomicUsize::new(0);
    static INSTALL: Once = Once::new();

    /// Prepares the message naming `path` and installs the handler once.
    pub(super) fn arm(path: String) {
        let msg = format!(
            "rangefit: {path}: the file shrank while it was being read (another program truncated or rewrote it); run again on the complete file\n"
        )
        .into_bytes()
        .into_boxed_slice();
        let len = msg.len();
        let ptr = Box::leak(msg).as_mut_ptr();
        // The length first, then the pointer: the handler reads the pointer
        // and then the length, so it never reads past a message.
        MESSAGE_LEN.store(0, Ordering::SeqCst);
        MESSAGE.store(ptr, Ordering::SeqCst);
        MESSAGE_LEN.store(len, Ordering::SeqCst);
        INSTALL.call_once(|| {
            // SAFETY: a zeroed sigaction with a plain handler and an empty
            // mask is a valid argument; the handler only calls write(2) and
            // _exit(2), both async-signal-safe.
            unsafe {
                let mut sa: libc::sigaction = std::mem::zeroed();
                sa.sa_sigaction = on_bus as extern "C" fn(libc::c_int) as usize;
                libc::sigemptyset(&mut sa.sa_mask);
                libc::sigaction(libc::SIGBUS, &sa, std::ptr::null_mut());
            }
        });
    }

    extern "C" fn on_bus(_sig: libc::c_int) {
        let ptr = MESSAGE.load(Ordering::SeqCst);
        let len = MESSAGE_LEN.load(Ordering::SeqCst);
        // SAFETY: `ptr` is null or a leaked message of at least `len` bytes;
        // write(2) and _exit(2) are async-signal-safe.
        unsafe {
            if !ptr.is_null() {
                libc::write(2, ptr.cast(), len);
            }
            libc::_exit(crate::error::EXIT_IO_INTERNAL);
        }
    }
}

#[cfg(not(target_os = "linux"))]
fn map(_file: &File, _len: usize, _path: &Path) -> Option<Mapped> {
    None
}

impl Drop for Mapped {
    fn drop(&mut self) {
        // SAFETY: unmaps exactly the mapping `map` made; no slice of it
        // outlives `self` (`bytes` borrows it).
        #[cfg(target_os = "linux")]
        unsafe {
            libc::munmap(self.ptr, self.len);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    /// A file of `body` named `name` in a fresh scratch folder of this
    /// process: (folder, file).
    fn scratch(tag: &str, name: &str, body: &[u8]) -> (PathBuf, PathBuf) {
        let dir =
            std::env::temp_dir().join(format!("rangefit-mapped-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(name);
        std::fs::write(&path, body).unwrap();
        (dir, path)
    }

    #[cfg(target_os = "linux")]
    #[test]
    fn maps_a_file_and_reads_it_after_release() {
        let body: Vec<u8> = (0..3 * PAGE + 17).map(|i| (i % 251) as u8).collect();
        let (dir, path) = scratch("read", "t.csv", &body);
        let f = File::open(&path).unwrap();
        let mut m = Mapped::new(&f, &path).expect("a regular file maps on Linux");
        assert_eq!(m.bytes(), &body[..]);
        m.release_to(2 * PAGE + 5);
        assert_eq!(m.released, 2 * PAGE);
        m.release_to(PAGE);
        assert_eq!(m.released, 2 * PAGE);
        // Released pages read back the file's bytes.
        assert_eq!(m.bytes(), &body[..]);
        m.release_to(usize::MAX);
        assert_eq!(m.released, 3 * PAGE);
        assert_eq!(m.bytes(), &body[..]);
        drop(m);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// A mapped file truncated under the reader: the child process (this
    /// test binary again, running only the ignored test below) ends with
    /// the I/O exit code and a message naming the file, not with a bare
    /// SIGBUS.
    #[cfg(target_os = "linux")]
    #[test]
    fn a_file_truncated_while_mapped_is_a_clean_error() {
        let exe = std::env::current_exe().unwrap();
        let out = std::process::Command::new(exe)
            .args([
                "--ignored",
                "--exact",
                "ingest::mapped::tests::truncate_under_the_map",
            ])
            .args(["--nocapture", "--test-threads", "1"])
            .env("RANGEFIT_MAPPED_CHILD", "1")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(
            out.status.code(),
            Some(crate::error::EXIT_IO_INTERNAL),
            "{err}"
        );
        assert!(
            err.contains("shrunk.csv: the file shrank while it was being read"),
            "{err}"
        );
    }

    /// The child of the test above (ignored, so that a plain run does not
    /// count it as a pass): maps, truncates, touches the lost page.
    #[cfg(target_os = "linux")]
    #[test]
    #[ignore = "run as a child by a_file_truncated_while_mapped_is_a_clean_error"]
    fn truncate_under_the_map() {
        if std::env::var_os("RANGEFIT_MAPPED_CHILD").is_none() {
            return;
        }
        let (dir, path) = scratch("cut", "shrunk.csv", &vec![b'x'; 4 * PAGE]);
        let m = Mapped::new(&File::open(&path).unwrap(), &path).unwrap();
        std::fs::OpenOptions::new()
            .write(true)
            .open(&path)
            .unwrap()
            .set_len(0)
            .unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        let b = std::hint::black_box(m.bytes()[3 * PAGE]);
        panic!("read {b} past the end without SIGBUS");
    }

    #[test]
    fn an_empty_file_or_a_pipe_is_not_mapped() {
        let (dir, path) = scratch("empty", "empty.csv", b"");
        assert!(Mapped::new(&File::open(&path).unwrap(), &path).is_none());
        std::fs::remove_dir_all(&dir).unwrap();
        let null = Path::new("/dev/null");
        if let Ok(f) = File::open(null) {
            assert!(Mapped::new(&f, null).is_none());
        }
    }
}
