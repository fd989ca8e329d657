//! Exact duplicate rows of an aligned ping table: a table concatenated
//! with itself (or a survey exported twice) doubles every ping, and the
//! solver would take them as independent — the reported DRMS shrinks by
//! √2 with no new information. Exact duplicates (every number equal) are
//! dropped into their own ledger bucket, with a warning. Two genuine pings
//! cannot share a transmit time, both positions and a TWTT to the bit, so
//! nothing real is lost.

use crate::ingest::pings::Ping;
use crate::ingest::Skipped;
use std::collections::HashMap;

/// Every number of a ping, bit for bit: what "exact duplicate" compares.
fn key(p: &Ping) -> Vec<u64> {
    let mut k = vec![p.t0_s.to_bits(), p.t1_s.to_bits(), p.twtt_s.to_bits()];
    k.extend(p.tx_enu_m.iter().chain(&p.rx_enu_m).map(|v| v.to_bits()));
    for s in [&p.tx_sigma_enu_m, &p.rx_sigma_enu_m] {
        k.extend(s.iter().flat_map(|b| b.iter()).map(|v| v.to_bits()));
    }
    k
}

/// The pings without exact duplicates (the first of each kept, order
/// unchanged), and one [`Skipped`] row per dropped duplicate naming the
/// line it repeats.
///
/// ```
/// use rangefit::align::Ping;
/// use rangefit::ingest::duplicates::drop_exact_duplicates;
/// let p = Ping { line: 1, t0_s: 0.0, t1_s: 1.0, twtt_s: 1.0, tx_enu_m: [0.0; 3],
///     rx_enu_m: [0.0; 3], tx_sigma_enu_m: None, rx_sigma_enu_m: None,
///     stats: Default::default(), excluded: None };
/// let q = Ping { line: 2, ..p.clone() };
/// let (kept, dups) = drop_exact_duplicates(vec![p, q], "t.dat");
/// assert_eq!((kept.len(), dups.len(), dups[0].line), (1, 1, 2));
/// ```
pub fn drop_exact_duplicates(pings: Vec<Ping>, file: &str) -> (Vec<Ping>, Vec<Skipped>) {
    let mut seen: HashMap<Vec<u64>, usize> = HashMap::with_capacity(pings.len());
    let mut kept = Vec::with_capacity(pings.len());
    let mut dups = Vec::new();
    for p in pings {
        match seen.get(&key(&p)) {
            Some(&first) => dups.push(Skipped {
                file: file.to_string(),
                line: p.line,
                reason: format!("exact duplicate of line {first}"),
            }),
            None => {
                seen.insert(key(&p), p.line);
                kept.push(p);
            }
        }
    }
    (kept, dups)
}

/// The warning for `n` duplicates of `total` rows, in words.
pub fn warning(n: usize, total: usize) -> String {
    format!(
        "[duplicate_rows] {n} of {total} ping rows are exact duplicates of earlier rows and were dropped (ledger bucket `duplicates`). Likely cause: the table was concatenated with itself or exported twice; counted twice they would shrink the reported uncertainty by up to √2. Fix: none needed; check how the table was made."
    )
}
