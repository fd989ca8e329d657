//! What a long run shows on the terminal: a byte bar while the inputs are
//! read (a month of track is 250 MB), then one line per stage (solving,
//! writing), all on stderr and cleared before the summary is printed.
//!
//! Drawn with indicatif, and only when stderr is a terminal and the user
//! did not ask for silence (`-q`, `--json`): piped or redirected output gets
//! no bar, no carriage returns and no escape sequences. The library never
//! draws; it reports to this bar through [`rangefit::progress::Progress`].
//! No colour is used, so NO_COLOR holds trivially.

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use rangefit::progress::Progress;
use std::path::Path;

/// The terminal's progress line, or nothing.
pub struct Bar {
    bar: Option<ProgressBar>,
}

/// The read phase: file name, bar, bytes of the total, rate, time left.
/// The bar takes the width the text leaves, so the line never wraps.
const READ_TEMPLATE: &str =
    "{msg} [{wide_bar}] {binary_bytes}/{binary_total_bytes} {binary_bytes_per_sec} {eta}";

fn style(template: &str) -> ProgressStyle {
    ProgressStyle::with_template(template)
        .map(|s| s.progress_chars("=> "))
        .unwrap_or_else(|_| ProgressStyle::default_bar())
}

impl Bar {
    /// A bar on stderr when `wanted` and stderr is a terminal; else one
    /// that draws nothing and costs nothing.
    pub fn new(wanted: bool) -> Bar {
        Bar::on(wanted && std::io::IsTerminal::is_terminal(&std::io::stderr()))
    }

    /// A bar drawn when `draw` (the caller decided about the terminal).
    fn on(draw: bool) -> Bar {
        let bar = draw.then(|| {
            let b = ProgressBar::with_draw_target(Some(0), ProgressDrawTarget::stderr());
            b.set_style(style(READ_TEMPLATE));
            b
        });
        Bar { bar }
    }

    /// Replaces the bar by a stage message ("solving 126 pings ...").
    pub fn stage(&self, msg: &str) {
        if let Some(b) = &self.bar {
            b.set_style(style("{msg}"));
            b.set_message(msg.to_string());
        }
    }

    /// Clears the line, so that the summary or an error starts clean.
    pub fn clear(&self) {
        if let Some(b) = &self.bar {
            b.finish_and_clear();
        }
    }
}

impl Drop for Bar {
    /// An error returned through `?` clears the line too before `main`
    /// prints it.
    fn drop(&mut self) {
        self.clear();
    }
}

impl Progress for Bar {
    fn begin(&self, path: &Path, total_bytes: u64) {
        if let Some(b) = &self.bar {
            let name = path.file_name().unwrap_or(path.as_os_str());
            // Length first: a message drawn over a 0-byte total shows a full bar.
            b.inc_length(total_bytes);
            b.set_message(format!("reading {}", name.to_string_lossy()));
        }
    }

    fn advance(&self, bytes: u64) {
        if let Some(b) = &self.bar {
            b.inc(bytes);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_bar_sums_the_files_and_the_bytes_the_library_reports() {
        let bar = Bar {
            bar: Some(ProgressBar::with_draw_target(
                Some(0),
                ProgressDrawTarget::hidden(),
            )),
        };
        let log = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/deep/mission.log");
        let bytes = rangefit::ingest::read_bounded_with(&log, &bar).unwrap();
        let b = bar.bar.as_ref().unwrap();
        assert_eq!(b.length(), Some(bytes.len() as u64));
        assert_eq!(b.position(), bytes.len() as u64);
        assert_eq!(b.message(), "reading mission.log");
    }

    #[test]
    fn no_bar_when_not_drawn() {
        let bar = Bar::on(false);
        assert!(bar.bar.is_none());
        bar.begin(Path::new("x"), 10);
        bar.advance(10);
        bar.stage("solving");
        bar.clear();
    }
}
