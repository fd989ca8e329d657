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
    use super::*;
    use std::sync::atomic::{AtomicU64, AtomicUsize, Ordering};
    use std::sync::Mutex;

    /// Counts bytes and remembers the files begun.
    #[derive(Default)]
    struct Count {
        total: AtomicU64,
        read: AtomicU64,
        calls: AtomicUsize,
        files: Mutex<Vec<std::path::PathBuf>>,
    }

    impl Progress for Count {
        fn begin(&self, path: &Path, total_bytes: u64) {
            self.total.fetch_add(total_bytes, Ordering::Relaxed);
            self.files.lock().unwrap().push(path.to_path_buf());
        }
        fn advance(&self, bytes: u64) {
            self.read.fetch_add(bytes, Ordering::Relaxed);
            self.calls.fetch_add(1, Ordering::Relaxed);
        }
    }

    fn sample(name: &str) -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("data")
            .join(name)
    }

    fn size(p: &Path) -> u64 {
        std::fs::metadata(p).unwrap().len()
    }

    #[test]
    fn a_whole_analysis_reports_every_byte_of_log_and_track() {
        let (log, track) = (sample("deep/mission.log"), sample("deep/track.csv"));
        let cfg = crate::analysis::Config {
            log: log.clone(),
            track: Some(track.clone()),
            lever_arm_m: [0.0, 0.0, 7.0],
            sound_speed_mps: Some(1490.0),
            ..Default::default()
        };
        let c = Count::default();
        let mut warnings = Vec::new();
        crate::analysis::read_and_align_with(&cfg, &mut warnings, &c).unwrap();
        let want = size(&log) + size(&track);
        assert!(want > 1_000_000, "the sample is {want} bytes");
        assert_eq!(c.total.load(Ordering::Relaxed), want);
        assert_eq!(c.read.load(Ordering::Relaxed), want);
        let mut files = c.files.lock().unwrap().clone();
        files.sort();
        assert_eq!(files, [log, track]);
    }

    #[test]
    fn a_track_streamed_in_blocks_counts_to_its_size() {
        // A generic CSV past the first 16 MiB block: the streamed path
        // reports several times, and the sum is the file's size.
        let dir = std::env::temp_dir().join(format!("rangefit-progress-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("track.csv");
        let mut text = String::from("time,lat,lon\n");
        let mut i = 0u64;
        while text.len() < 17 << 20 {
            text.push_str(&format!(
                "2024-05-{:02}T{:02}:{:02}:{:02}Z,36.{:07},-122.{:07}\n",
                1 + i / 86_400,
                (i / 3600) % 24,
                (i / 60) % 60,
                i % 60,
                i % 10_000_000,
                (i * 7) % 10_000_000
            ));
            i += 1;
        }
        std::fs::write(&path, &text).unwrap();
        let c = Count::default();
        let opts = crate::ingest::track::TrackOptions::default();
        let track = crate::ingest::track::read_track_with(&path, &opts, &c);
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(track.unwrap().fixes.len() as u64, i);
        assert_eq!(c.total.load(Ordering::Relaxed), text.len() as u64);
        assert_eq!(c.read.load(Ordering::Relaxed), text.len() as u64);
        assert!(c.calls.load(Ordering::Relaxed) >= 3, "{:?}", c.calls);
    }

    #[test]
    fn a_device_has_no_length() {
        let f = std::fs::File::open("/dev/null").unwrap();
        assert_eq!(file_len(&f), 0);
        let f = std::fs::File::open(sample("deep/mission.log")).unwrap();
        assert_eq!(file_len(&f), size(&sample("deep/mission.log")));
    }
}
