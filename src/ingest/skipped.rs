//! The list of skipped lines, bounded in memory whatever the input.
//!
//! A log of ten million garbage lines must not become ten million strings in
//! memory and in `result.json`. [`SkippedList`] keeps the first
//! [`KEEP_PER_REASON`] lines of each reason (at most [`KEEP_TOTAL`] in all)
//! for the report, an exact count per reason for all of them, and every line
//! in a spill: in memory up to [`SPILL_AT`] lines, then in an unnamed
//! temporary file (removed from its folder as soon as it is made, so no
//! leftover survives a crash), from which the report writes `skipped.csv`.

use super::Skipped;
use serde::Serialize;
use std::collections::BTreeMap;
use std::fs::File;
use std::io::{BufWriter, Seek, Write};
use std::sync::{Arc, Mutex};

/// Lines of one reason kept in memory and in `result.json`.
pub const KEEP_PER_REASON: usize = 20;
/// Lines kept in memory and in `result.json` in all.
pub const KEEP_TOTAL: usize = 500;
/// Lines held in memory for `skipped.csv` before they go to a temporary file.
pub const SPILL_AT: usize = 10_000;

/// Skipped lines: the first of each reason, exact counts, and all of them
/// on the side for `skipped.csv`. Iterating yields the kept lines, in the
/// order they were pushed; [`len`](Self::len) counts all.
#[derive(Debug, Clone, Default)]
pub struct SkippedList {
    kept: Vec<Skipped>,
    counts: BTreeMap<String, usize>,
    total: usize,
    /// Every line while there are few (the file is `None` then).
    mem: Vec<Skipped>,
    /// Every line as CSV rows once there were more than [`SPILL_AT`].
    file: Option<Arc<Mutex<BufWriter<File>>>>,
}

impl PartialEq for SkippedList {
    fn eq(&self, other: &Self) -> bool {
        self.kept == other.kept && self.counts == other.counts && self.total == other.total
    }
}

impl Serialize for SkippedList {
    /// As the list of kept lines (FORMATS.md §4 `ledger.skipped`).
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        self.kept.serialize(s)
    }
}

impl<'a> IntoIterator for &'a SkippedList {
    type Item = &'a Skipped;
    type IntoIter = std::slice::Iter<'a, Skipped>;
    fn into_iter(self) -> Self::IntoIter {
        self.kept.iter()
    }
}

impl std::ops::Index<usize> for SkippedList {
    type Output = Skipped;
    fn index(&self, i: usize) -> &Skipped {
        &self.kept[i]
    }
}

impl From<Vec<Skipped>> for SkippedList {
    fn from(v: Vec<Skipped>) -> Self {
        let mut l = SkippedList::default();
        for s in v {
            l.push(s);
        }
        l
    }
}

/// The reason's kind, for counting: the text before its details (a colon,
/// a parenthesis or a quote), with numbers as `N`.
///
/// ```
/// use rangefit::ingest::skipped::reason_class;
/// assert_eq!(reason_class("malformed range reply (x): 'abc'"), "malformed range reply");
/// assert_eq!(reason_class("duplicate time of line 37 (first kept)"), "duplicate time of line N");
/// ```
pub fn reason_class(reason: &str) -> String {
    let head = reason
        .split(|c| matches!(c, ':' | '(' | '\'' | '"'))
        .next()
        .unwrap_or("")
        .trim();
    let mut out = String::with_capacity(head.len());
    let mut in_digits = false;
    for c in head.chars() {
        if c.is_ascii_digit() {
            if !in_digits {
                out.push('N');
            }
            in_digits = true;
        } else {
            in_digits = false;
            out.push(c);
        }
    }
    if out.is_empty() {
        "other".into()
    } else {
        out
    }
}

/// One CSV row `file,line,reason` (RFC 4180 quoting).
fn csv_row(out: &mut impl Write, s: &Skipped) -> std::io::Result<()> {
    let q = |t: &str| format!("\"{}\"", t.replace('"', "\"\""));
    writeln!(out, "{},{},{}", q(&s.file), s.line, q(&s.reason))
}

/// An unnamed temporary file: made in the temporary folder and unlinked at
/// once on Unix, so it disappears with the process however it ends.
fn anonymous_file() -> std::io::Result<File> {
    use std::sync::atomic::{AtomicU64, Ordering};
    static N: AtomicU64 = AtomicU64::new(0);
    let p = std::env::temp_dir().join(format!(
        ".rangefit-skipped-{}-{}",
        std::process::id(),
        N.fetch_add(1, Ordering::Relaxed)
    ));
    let f = std::fs::OpenOptions::new()
        .create_new(true)
        .read(true)
        .write(true)
        .open(&p)?;
    #[cfg(unix)]
    std::fs::remove_file(&p)?;
    Ok(f)
}

impl SkippedList {
    /// An empty list.
    pub fn new() -> Self {
        Self::default()
    }

    /// Number of skipped lines, all of them (not only the kept ones).
    pub fn len(&self) -> usize {
        self.total
    }

    /// Whether no line was skipped.
    pub fn is_empty(&self) -> bool {
        self.total == 0
    }

    /// The first kept line.
    pub fn first(&self) -> Option<&Skipped> {
        self.kept.first()
    }

    /// The kept lines (the first of each reason), in push order.
    pub fn iter(&self) -> std::slice::Iter<'_, Skipped> {
        self.kept.iter()
    }

    /// Exact number of lines per reason kind ([`reason_class`]).
    pub fn counts(&self) -> &BTreeMap<String, usize> {
        &self.counts
    }

    /// Whether lines were left out of the kept list.
    pub fn truncated(&self) -> bool {
        self.kept.len() < self.total
    }

    fn keep(&self, class: &str) -> bool {
        self.kept.len() < KEEP_TOTAL
            && self.counts.get(class).copied().unwrap_or(0) <= KEEP_PER_REASON
    }

    /// Records a skipped line.
    pub fn push(&mut self, s: Skipped) {
        let class = reason_class(&s.reason);
        *self.counts.entry(class.clone()).or_insert(0) += 1;
        self.total += 1;
        if self.keep(&class) {
            self.kept.push(s.clone());
        }
        self.spill_one(s);
    }

    fn spill_one(&mut self, s: Skipped) {
        if self.file.is_none() && self.mem.len() < SPILL_AT {
            self.mem.push(s);
            return;
        }
        if let Some(f) = self.spill_file() {
            if let Ok(mut w) = f.lock() {
                let _ = csv_row(&mut *w, &s);
            }
        }
    }

    /// The spill file, made (and the lines in memory moved to it) on first use.
    fn spill_file(&mut self) -> Option<Arc<Mutex<BufWriter<File>>>> {
        if self.file.is_none() {
            let mut w = BufWriter::new(anonymous_file().ok()?);
            for s in self.mem.drain(..) {
                let _ = csv_row(&mut w, &s);
            }
            self.mem.shrink_to_fit();
            self.file = Some(Arc::new(Mutex::new(w)));
        }
        self.file.clone()
    }

    /// Appends another list (a block of a file parsed on its own thread).
    pub fn extend(&mut self, other: impl Into<SkippedList>) {
        let other: SkippedList = other.into();
        for (class, n) in &other.counts {
            let before = self.counts.get(class).copied().unwrap_or(0);
            self.counts.insert(class.clone(), before + n);
        }
        self.total += other.total;
        let mut seen: BTreeMap<String, usize> = BTreeMap::new();
        for s in &other.kept {
            let class = reason_class(&s.reason);
            let k = seen.entry(class.clone()).or_insert(0);
            *k += 1;
            let had = self
                .kept
                .iter()
                .filter(|x| reason_class(&x.reason) == class)
                .count();
            if self.kept.len() < KEEP_TOTAL && had < KEEP_PER_REASON {
                self.kept.push(s.clone());
            }
        }
        if other.file.is_none()
            && self.file.is_none()
            && self.mem.len() + other.mem.len() <= SPILL_AT
        {
            self.mem.extend(other.mem);
            return;
        }
        let Some(mine) = self.spill_file() else {
            return;
        };
        let Ok(mut w) = mine.lock() else { return };
        if let Some(theirs) = &other.file {
            if let Ok(mut t) = theirs.lock() {
                let _ = t.flush();
                let f = t.get_mut();
                if f.rewind().is_ok() {
                    let _ = std::io::copy(f, &mut *w);
                }
                let _ = f.seek(std::io::SeekFrom::End(0));
            }
        }
        for s in &other.mem {
            let _ = csv_row(&mut *w, s);
        }
    }

    /// Writes every skipped line as CSV rows `file,line,reason`, without a
    /// header (the report writes one header for all lists).
    pub fn write_csv_rows(&self, out: &mut impl Write) -> std::io::Result<()> {
        match &self.file {
            None => {
                for s in &self.mem {
                    csv_row(out, s)?;
                }
                Ok(())
            }
            Some(f) => {
                let mut w = f.lock().map_err(|_| std::io::Error::other("spill lock"))?;
                w.flush()?;
                let file = w.get_mut();
                file.rewind()?;
                std::io::copy(file, out)?;
                file.seek(std::io::SeekFrom::End(0))?;
                Ok(())
            }
        }
    }
}

/// The warning for lists that were cut short in `result.json`: how many
/// lines were skipped, by reason, and where all of them are.
pub fn warning(lists: &[&SkippedList]) -> Option<String> {
    if !lists.iter().any(|l| l.truncated()) {
        return None;
    }
    let mut by: BTreeMap<&str, usize> = BTreeMap::new();
    for l in lists {
        for (k, n) in l.counts() {
            *by.entry(k).or_insert(0) += n;
        }
    }
    let mut top: Vec<(&str, usize)> = by.into_iter().collect();
    top.sort_by(|a, b| b.1.cmp(&a.1));
    let listed: Vec<String> = top
        .iter()
        .take(5)
        .map(|(k, n)| format!("{n} {k}"))
        .collect();
    let total: usize = lists.iter().map(|l| l.len()).sum();
    Some(format!(
        "{total} lines were skipped ({}{}): result.json lists the first {KEEP_PER_REASON} of each reason, the report's skipped.csv all of them; so much noise may mean a wrong --log-format or a damaged file",
        listed.join(", "),
        if top.len() > 5 { ", …" } else { "" }
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sk(line: usize, reason: &str) -> Skipped {
        Skipped {
            file: "a.log".into(),
            line,
            reason: reason.into(),
        }
    }

    #[test]
    fn counts_are_exact_and_memory_is_capped() {
        let mut l = SkippedList::new();
        let n = SPILL_AT * 3 + 7;
        for i in 0..n {
            l.push(sk(
                i + 1,
                &format!("malformed range reply (bad {i}): 'x{i}'"),
            ));
        }
        l.push(sk(n + 1, "unreadable turn-around time: 'q'"));
        assert_eq!(l.len(), n + 1);
        assert_eq!(l.counts()["malformed range reply"], n);
        assert_eq!(l.counts()["unreadable turn-around time"], 1);
        assert_eq!(l.iter().count(), KEEP_PER_REASON + 1);
        assert_eq!(l[0].line, 1);
        assert!(l.mem.is_empty() && l.file.is_some());
        let mut csv = Vec::new();
        l.write_csv_rows(&mut csv).unwrap();
        let text = String::from_utf8(csv).unwrap();
        assert_eq!(text.lines().count(), n + 1);
        assert!(text.starts_with("\"a.log\",1,\"malformed range reply (bad 0): 'x0'\"\n"));
        // Writing twice gives the same rows (the file is rewound each time).
        let mut again = Vec::new();
        l.write_csv_rows(&mut again).unwrap();
        assert_eq!(again, text.as_bytes());
    }

    #[test]
    fn extend_merges_counts_kept_lines_and_rows() {
        let mut a = SkippedList::new();
        let mut b = SkippedList::new();
        for i in 0..(SPILL_AT + 5) {
            b.push(sk(i, "bad \"quoted\""));
        }
        a.push(sk(1, "first"));
        a.extend(b);
        a.extend(vec![sk(99, "last")]);
        assert_eq!(a.len(), SPILL_AT + 7);
        let mut csv = Vec::new();
        a.write_csv_rows(&mut csv).unwrap();
        let text = String::from_utf8(csv).unwrap();
        assert_eq!(text.lines().count(), SPILL_AT + 7);
        assert!(text.contains("\"bad \"\"quoted\"\"\""));
        assert!(text.ends_with("\"a.log\",99,\"last\"\n"));
        assert_eq!(
            a.iter().filter(|s| s.reason.starts_with("bad")).count(),
            KEEP_PER_REASON
        );
    }
}
