//! A long track, and the modem log of an analysis, read through a
//! read-only memory map instead of `read(2)` (issue 15): the parser works
//! on the page cache's own pages, so the kernel no longer copies every
//! byte of the file into a buffer first (the log: `ingest::read_mapped_with`).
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
//! handler once it analyses a log from a file or reads a long track.

use std::fs::File;
use std::path::Path;

/// A whole file mapped read-only; see the module's text.
pub(crate) struct Mapped {
    ptr: *mut libc::c_void,
    len: usize,
    /// Bytes from the start already handed back to the kernel.
    released: usize,
    /// The `SIGBUS` handler's slot naming this map's file.
    slot: Option<usize>,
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
    let slot = bus::arm(ptr as usize, len, path.display().to_string());
    // SAFETY: advice on the mapping just made; a failure changes nothing.
    unsafe { libc::madvise(ptr, len, libc::MADV_SEQUENTIAL) };
    Some(Mapped {
        ptr,
        len,
        released: 0,
        slot,
    })
}

/// The `SIGBUS` handler of a mapped file that shrank; see the module's text.
///
/// Several files can be mapped at once (the modem log while the track is
/// read), so each map has a slot with its address range and its message,
/// and the handler names the file whose page faulted (the signal's
/// address); past [`SLOTS`] maps at once, or for an address in none of
/// them, it names the file mapped last.
#[cfg(target_os = "linux")]
mod bus {
    use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicUsize, Ordering};
    use std::sync::Once;

    /// A message the handler writes: set before the handler can run for
    /// the map it names, never freed (one short string per map made).
    struct Message {
        ptr: AtomicPtr<u8>,
        len: AtomicUsize,
    }

    impl Message {
        const fn new() -> Self {
            Message {
                ptr: AtomicPtr::new(std::ptr::null_mut()),
                len: AtomicUsize::new(0),
            }
        }

        /// The length first, then the pointer: the handler reads the
        /// pointer and then the length, so it never reads past a message.
        fn set(&self, msg: &'static [u8]) {
            self.len.store(0, Ordering::SeqCst);
            self.ptr.store(msg.as_ptr().cast_mut(), Ordering::SeqCst);
            self.len.store(msg.len(), Ordering::SeqCst);
        }
    }

    /// One live map: its address range (`len` 0 when the slot is free for
    /// the handler) and message.
    struct Slot {
        taken: AtomicBool,
        start: AtomicUsize,
        len: AtomicUsize,
        message: Message,
    }

    /// Maps named by their own address range at once.
    const SLOTS: usize = 8;

    static MAPS: [Slot; SLOTS] = [const {
        Slot {
            taken: AtomicBool::new(false),
            start: AtomicUsize::new(0),
            len: AtomicUsize::new(0),
            message: Message::new(),
        }
    }; SLOTS];
    static LAST: Message = Message::new();
    static INSTALL: Once = Once::new();

    /// Prepares the message naming `path` for the map of `len` bytes at
    /// `start` and installs the handler once; the slot taken, if one was
    /// free, for [`disarm`].
    pub(super) fn arm(start: usize, len: usize, path: String) -> Option<usize> {
        let msg: &'static [u8] = Box::leak(
            format!(
                "rangefit: {path}: the file shrank while it was being read (another program truncated or rewrote it); run again on the complete file\n"
            )
            .into_bytes()
            .into_boxed_slice(),
        );
        LAST.set(msg);
        let slot = MAPS
            .iter()
            .position(|s| !s.taken.swap(true, Ordering::SeqCst));
        if let Some(k) = slot {
            let s = &MAPS[k];
            s.message.set(msg);
            s.start.store(start, Ordering::SeqCst);
            s.len.store(len, Ordering::SeqCst);
        }
        INSTALL.call_once(|| {
            // SAFETY: a zeroed sigaction with a three-argument handler
            // (SA_SIGINFO) and an empty mask is a valid argument; the
            // handler only reads atomics and calls write(2) and _exit(2),
            // all async-signal-safe.
            unsafe {
                let mut sa: libc::sigaction = std::mem::zeroed();
                sa.sa_sigaction = on_bus
                    as extern "C" fn(libc::c_int, *mut libc::siginfo_t, *mut libc::c_void)
                    as usize;
                sa.sa_flags = libc::SA_SIGINFO;
                libc::sigemptyset(&mut sa.sa_mask);
                libc::sigaction(libc::SIGBUS, &sa, std::ptr::null_mut());
            }
        });
        slot
    }

    /// Frees the slot of a map about to be unmapped.
    pub(super) fn disarm(slot: usize) {
        if let Some(s) = MAPS.get(slot) {
            s.len.store(0, Ordering::SeqCst);
            s.taken.store(false, Ordering::SeqCst);
        }
    }

    extern "C" fn on_bus(_sig: libc::c_int, info: *mut libc::siginfo_t, _ctx: *mut libc::c_void) {
        // SAFETY: the kernel passes a valid siginfo_t to an SA_SIGINFO
        // handler; for SIGBUS its address field is the faulting address.
        let addr = if info.is_null() {
            0
        } else {
            unsafe { (*info).si_addr() as usize }
        };
        let message = MAPS
            .iter()
            .find(|s| {
                let (start, len) = (s.start.load(Ordering::SeqCst), s.len.load(Ordering::SeqCst));
                len > 0 && addr >= start && addr - start < len
            })
            .map_or(&LAST, |s| &s.message);
        let ptr = message.ptr.load(Ordering::SeqCst);
        let len = message.len.load(Ordering::SeqCst);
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
        #[cfg(target_os = "linux")]
        {
            if let Some(slot) = self.slot {
                bus::disarm(slot);
            }
            // SAFETY: unmaps exactly the mapping `map` made; no slice of it
            // outlives `self` (`bytes` borrows it).
            unsafe {
                libc::munmap(self.ptr, self.len);
            }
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
        // The file mapped after it is not the one named.
        assert!(!err.contains("later.csv"), "{err}");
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
        // Another file mapped after it, as a track is after the log.
        let later = dir.join("later.csv");
        std::fs::write(&later, vec![b'y'; 2 * PAGE]).unwrap();
        let _later = Mapped::new(&File::open(&later).unwrap(), &later).unwrap();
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

    /// `read_mapped_with` (in `ingest`) gives the bytes `read_bounded`
    /// gives, mapped or not.
    #[cfg(target_os = "linux")]
    #[test]
    fn a_mapped_read_gives_the_bytes_read() {
        let body: Vec<u8> = (0..5 * PAGE + 3).map(|i| (i % 253) as u8).collect();
        let (dir, path) = scratch("same", "m.log", &body);
        let p = crate::progress::Silent;
        let mapped = super::super::read_mapped_with(&path, &p).unwrap();
        assert!(matches!(mapped.0, super::super::Held::Mapped(_)));
        assert_eq!(&*mapped, &body[..]);
        assert_eq!(&*mapped, &super::super::read_bounded(&path).unwrap()[..]);
        let (_, empty) = scratch("same", "empty.log", b"");
        let e = super::super::read_mapped_with(&empty, &p).unwrap();
        assert!(matches!(e.0, super::super::Held::Read(_)) && e.is_empty());
        let null = Path::new("/dev/null");
        if null.exists() {
            assert!(super::super::read_mapped_with(null, &p).unwrap().is_empty());
        }
        std::fs::remove_dir_all(&dir).unwrap();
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
