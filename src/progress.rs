//! Progress of long reads, reported to whoever drives the library.
//!
//! A month of 1 Hz track is 250 MB and takes seconds to read; a caller with
//! a terminal wants to show how far it got, a library caller or a test
//! wants nothing. So the readers of [`crate::ingest`] announce each file and
//! count the bytes they take from it through a [`Progress`], and the caller
//! decides what, if anything, to draw: the binary's byte bar
//! (`src/cmd/progress.rs`, indicatif) when stderr is a terminal, [`Silent`]
//! otherwise. No terminal code lives in the library.
//!
//! The trait is `Sync` because the track is read on its own thread while
//! the log is parsed (`analysis::read_and_align_with`).
//!
//! ```
//! use rangefit::progress::Progress;
//! use std::sync::atomic::{AtomicU64, Ordering};
//!
//! /// Counts what the readers report.
//! #[derive(Default)]
//! struct Count { total: AtomicU64, read: AtomicU64 }
//! impl Progress for Count {
//!     fn begin(&self, _path: &std::path::Path, total_bytes: u64) {
//!         self.total.fetch_add(total_bytes, Ordering::Relaxed);
//!     }
//!     fn advance(&self, bytes: u64) {
//!         self.read.fetch_add(bytes, Ordering::Relaxed);
//!     }
//! }
//!
//! let c = Count::default();
//! let path = std::path::Path::new("data/deep/mission.log");
//! let bytes = rangefit::ingest::read_bounded_with(path, &c).unwrap();
//! assert_eq!(c.read.load(Ordering::Relaxed), bytes.len() as u64);
//! assert_eq!(c.total.load(Ordering::Relaxed), bytes.len() as u64);
//! ```

use std::path::Path;

/// Receives the progress of the readers. Both methods are called often (per
/// block of a streamed file, 1 MiB to 16 MiB): keep them cheap.
pub trait Progress: Sync {
    /// Reading `path` starts; `total_bytes` is its size, 0 when unknown
    /// (a pipe or a device, which has no length).
    fn begin(&self, path: &Path, total_bytes: u64);
    /// `bytes` more bytes were read from the file begun last (or from the
    /// one read beside it on another thread).
    fn advance(&self, bytes: u64);
}

/// Reports nowhere: for library callers, tests and piped output.
#[derive(Debug, Clone, Copy, Default)]
pub struct Silent;

impl Progress for Silent {
    fn begin(&self, _path: &Path, _total_bytes: u64) {}
    fn advance(&self, _bytes: u64) {}
}

/// The size of an open file for [`Progress::begin`]: its length when it is
/// a regular file, 0 otherwise (a FIFO or `/dev/zero` reports no length
/// worth showing).
pub fn file_len(file: &std::fs::File) -> u64 {
    file.metadata()
        .ok()
        .filter(|m| m.is_file())
        .map_or(0, |m| m.len())
}

#[cfg(test)]
mod tests {
    // The readers' reports (a whole analysis, a streamed track) are
    // checked in tests/it/cmd_progress.rs: this module sits below ingest
    // and analysis in the module graph, so its own tests use neither.
    use super::*;

    #[test]
    fn a_device_has_no_length() {
        let f = std::fs::File::open("/dev/null").unwrap();
        assert_eq!(file_len(&f), 0);
        let log = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/deep/mission.log");
        let f = std::fs::File::open(&log).unwrap();
        assert_eq!(file_len(&f), std::fs::metadata(&log).unwrap().len());
    }
}
