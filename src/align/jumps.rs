//! Clock jumps in a modem log: a logger that rebooted, a modem clock that
//! was reset. The pings after a jump are placed at the wrong track time, so
//! they land outside the track (excluded) or at the wrong place (outliers);
//! either way the user should hear that the clock jumped, and where.
//!
//! A jump is a step between consecutive replies (by their transmit time, or
//! their reply stamp) that goes backwards by more than a second, or forwards
//! by more than 20 times the median interval and at least 10 minutes.
//!
//! ```
//! use rangefit::align::jumps::find_jumps;
//! let t = [0.0, 30.0, 60.0, 3660.0, 3690.0, 3720.0];
//! let lines = [10, 20, 30, 40, 50, 60];
//! let j = find_jumps(&t, &lines);
//! assert_eq!(j.len(), 1);
//! assert!(j[0].contains("line 30") && j[0].contains("line 40"));
//! ```

use crate::ingest::RangeRecord;

/// Descriptions of the jumps in times `t_s` (seconds) of replies at `lines`.
pub fn find_jumps(t_s: &[f64], lines: &[usize]) -> Vec<String> {
    let steps: Vec<(usize, f64)> = t_s
        .windows(2)
        .enumerate()
        .filter(|(_, w)| w[0].is_finite() && w[1].is_finite())
        .map(|(i, w)| (i, w[1] - w[0]))
        .collect();
    let mut pos: Vec<f64> = steps.iter().map(|s| s.1).filter(|d| *d > 0.0).collect();
    if pos.is_empty() {
        return Vec::new();
    }
    pos.sort_by(f64::total_cmp);
    let median = pos[pos.len() / 2];
    let forward_limit = (20.0 * median).max(600.0);
    steps
        .iter()
        .filter(|(_, d)| *d < -1.0 || *d > forward_limit)
        .map(|&(i, d)| {
            format!(
                "the log's clock jumps {} by {:.1} s between the replies at line {} and line {}: check for a logger reboot or a clock reset; pings after it may be excluded or rejected",
                if d < 0.0 { "backwards" } else { "forwards" },
                d.abs(),
                lines[i],
                lines[i + 1]
            )
        })
        .collect()
}

/// Jumps among range replies, in file order.
pub fn record_jumps(records: &[&RangeRecord]) -> Vec<String> {
    let t: Vec<f64> = records
        .iter()
        .map(|r| r.stamp_s().unwrap_or(f64::NAN))
        .collect();
    let lines: Vec<usize> = records.iter().map(|r| r.line).collect();
    find_jumps(&t, &lines)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn backwards_step_is_a_jump_and_steady_pings_are_not() {
        let t = [100.0, 130.0, 160.0, 20.0, 50.0];
        let j = find_jumps(&t, &[1, 2, 3, 4, 5]);
        assert_eq!(j.len(), 1);
        assert!(j[0].contains("backwards by 140.0 s"), "{j:?}");
        assert!(find_jumps(&[0.0, 30.0, 61.0, 90.0], &[1, 2, 3, 4]).is_empty());
    }

    #[test]
    fn a_telemetry_pause_of_a_few_minutes_is_not_a_jump() {
        // 30 s pings with one 5-minute pause: under the 10-minute floor.
        let t = [0.0, 30.0, 60.0, 360.0, 390.0];
        assert!(find_jumps(&t, &[1, 2, 3, 4, 5]).is_empty());
    }
}
