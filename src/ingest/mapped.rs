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
//! before. One cost of a map: if another program truncates the file while
//! it is being read, touching the pages past the new end raises `SIGBUS`,
//! as in every mapping reader (ripgrep documents the same). The length is
//! the file's at opening: lines appended while it is read are not seen.

use std::fs::File;

/// A whole file mapped read-only; see the module's text.
pub(crate) struct Mapped {
    ptr: *mut libc::c_void,
    len: usize,
    /// Bytes from the start already handed back to the kernel.
    released: usize,
}

// SAFETY: the mapping is read-only and owned by this value alone; its bytes
// are only ever read, from any thread, through `bytes`.
unsafe impl Send for Mapped {}
unsafe impl Sync for Mapped {}

impl Mapped {
    /// Maps `file` when it is a regular, non-empty file on Linux; `None`
    /// otherwise, or when the map fails (the caller then reads it).
    pub(crate) fn new(file: &File) -> Option<Mapped> {
        let meta = file.metadata().ok()?;
        let len = usize::try_from(meta.len()).ok()?;
        if !meta.is_file() || len == 0 {
            return None;
        }
        map(file, len)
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
fn map(file: &File, len: usize) -> Option<Mapped> {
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
    // SAFETY: advice on the mapping just made; a failure changes nothing.
    unsafe { libc::madvise(ptr, len, libc::MADV_SEQUENTIAL) };
    Some(Mapped {
        ptr,
        len,
        released: 0,
    })
}

#[cfg(not(target_os = "linux"))]
fn map(_file: &File, _len: usize) -> Option<Mapped> {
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
    use std::io::Write;

    #[test]
    fn maps_a_file_and_reads_it_after_release() {
        let dir = std::env::temp_dir().join(format!("rangefit-mapped-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.csv");
        let body: Vec<u8> = (0..3 * PAGE + 17).map(|i| (i % 251) as u8).collect();
        std::fs::File::create(&path)
            .unwrap()
            .write_all(&body)
            .unwrap();
        let f = File::open(&path).unwrap();
        let mut m = Mapped::new(&f).expect("a regular file maps on Linux");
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

    #[test]
    fn an_empty_file_or_a_pipe_is_not_mapped() {
        let dir = std::env::temp_dir().join(format!("rangefit-mapped-e-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("empty.csv");
        std::fs::File::create(&path).unwrap();
        assert!(Mapped::new(&File::open(&path).unwrap()).is_none());
        std::fs::remove_dir_all(&dir).unwrap();
        if let Ok(null) = File::open("/dev/null") {
            assert!(Mapped::new(&null).is_none());
        }
    }
}
