//! Several targets in one input (issue 16 item 4, docs/FORMATS.md §7):
//! which targets a modem log holds, and the log of one of them alone.
//!
//! A log that interrogates several modems prints each reply's destination
//! (`Range 1 to 3 : …`, or an ATM-88x `Destination: 3` line). Solving them
//! together would mix ranges to different points, so rangefit either takes
//! one (`--target-address`) or solves each (`--all-targets`). For each
//! target, [`log_for_target`] keeps its replies and timeouts and moves the
//! other targets' into `other`, counted again under `other_targets`, so
//! that the ledger of each target's report still puts every line of the
//! file in exactly one bucket.

use super::{ModemLog, RangeRecord};
use std::collections::BTreeMap;

/// One target of a several-target run: a modem address of a log, or a
/// transponder name of a GARPOS shot table.
#[derive(Debug, Clone, PartialEq, Eq, PartialOrd, Ord)]
pub enum TargetId {
    /// A modem address (`Range 1 to ADDR`).
    Address(u32),
    /// A GARPOS transponder (`MT`).
    Transponder(String),
    /// The one target of an input that names none (an ATM-88x log without
    /// address lines, a GNSS-A ping table).
    Only,
}

impl TargetId {
    /// The name of the target's report folder: the address, the
    /// transponder name with anything but letters, digits, `-`, `_` and `.`
    /// replaced by `_` (a name cannot climb out of the folder), or `target`.
    pub fn folder(&self) -> String {
        match self {
            TargetId::Address(a) => a.to_string(),
            TargetId::Transponder(t) => {
                let s: String = t
                    .chars()
                    .map(|c| {
                        if c.is_ascii_alphanumeric() || matches!(c, '-' | '_' | '.') {
                            c
                        } else {
                            '_'
                        }
                    })
                    .collect();
                match s.trim_matches('.') {
                    "" => "_".to_string(),
                    x => x.to_string(),
                }
            }
            TargetId::Only => "target".to_string(),
        }
    }

    /// How the index and the comparison name the target.
    pub fn label(&self) -> String {
        match self {
            TargetId::Address(a) => format!("address {a}"),
            TargetId::Transponder(t) => format!("transponder {t}"),
            TargetId::Only => "the only target".to_string(),
        }
    }
}

/// The destination addresses of a log's replies with their counts, in
/// address order; replies without an address are under `None`.
pub fn reply_addresses(log: &ModemLog) -> BTreeMap<Option<u32>, usize> {
    let mut counts = BTreeMap::new();
    for r in &log.ranges {
        *counts.entry(r.dst_addr).or_default() += 1;
    }
    counts
}

/// The targets of a modem log: each destination address of its replies,
/// or [`TargetId::Only`] when it prints none.
pub fn modem_targets(log: &ModemLog) -> Vec<TargetId> {
    let addrs: Vec<TargetId> = reply_addresses(log)
        .keys()
        .flatten()
        .map(|a| TargetId::Address(*a))
        .collect();
    if addrs.is_empty() {
        vec![TargetId::Only]
    } else {
        addrs
    }
}

/// The log of target `addr` alone: its replies, and the timeouts of its
/// interrogations and of those naming no address; every other reply
/// (another address, or none printed) and timeout counts as `other` and
/// `other_targets`. The other buckets and the skipped lines are the log's.
pub fn log_for_target(log: &ModemLog, addr: u32) -> ModemLog {
    let ranges: Vec<RangeRecord> = log
        .ranges
        .iter()
        .filter(|r| r.dst_addr == Some(addr))
        .cloned()
        .collect();
    let timeouts: Vec<_> = log
        .timeouts
        .iter()
        .filter(|t| t.dst_addr.is_none_or(|a| a == addr))
        .cloned()
        .collect();
    let moved = (log.ranges.len() - ranges.len()) + (log.timeouts.len() - timeouts.len());
    let mut ledger = log.ledger.clone();
    ledger.ranges -= log.ranges.len() - ranges.len();
    ledger.timeouts -= log.timeouts.len() - timeouts.len();
    ledger.other += moved;
    ledger.other_targets += moved;
    ModemLog {
        ranges,
        timeouts,
        ledger,
        ..log.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ingest::modem::{parse_log, LogOptions};
    use std::path::Path;

    #[test]
    fn each_target_keeps_its_lines_and_the_ledger_partitions() {
        let text = "ATR2\nRange 1 to 2 : 1.5 m (Round-trip 2 ms)\nATR3\nResponse Not Received.\n\
                    ATR3\nRange 1 to 3 : 1.5 m (Round-trip 2 ms)\nResponse Not Received.\n\
                    Range=1500 M\n";
        let log = parse_log(text.as_bytes(), Path::new("t"), &LogOptions::default()).unwrap();
        assert_eq!(
            modem_targets(&log),
            vec![TargetId::Address(2), TargetId::Address(3)]
        );
        let two = log_for_target(&log, 2);
        let l = &two.ledger;
        // Kept: its reply, the timeout naming no address. Moved: reply to 3,
        // the unaddressed ATM-88x reply, the timeout of ATR3.
        assert_eq!(
            (l.ranges, l.timeouts, l.other, l.other_targets),
            (1, 1, 6, 3)
        );
        assert_eq!(l.ranges + l.timeouts + l.malformed + l.other, l.lines_total);
        let three = log_for_target(&log, 3);
        assert_eq!(three.ranges[0].line, 6);
        assert_eq!((three.ledger.timeouts, three.ledger.other_targets), (2, 2));
    }

    #[test]
    fn folder_names_stay_inside() {
        assert_eq!(TargetId::Transponder("../M 11".into()).folder(), "_M_11");
        assert_eq!(TargetId::Transponder("..".into()).folder(), "_");
        assert_eq!(TargetId::Address(7).folder(), "7");
    }
}
