//! Independent tasks shared out between threads one at a time.
//!
//! The re-solving checks of `analyse` and the figures of its report are a
//! handful of independent jobs of very different cost, and which costs
//! most depends on the survey (the costs measured on a month are with
//! [`crate::checks::run_all_with_drift`] and [`crate::plot::report_figures`]).
//! Split into fixed groups, one thread waited 100-200 ms for the other;
//! taken from a queue, longest first, a thread waits at most for the last
//! job the other took.
//!
//! ```
//! use rangefit::queue::in_turn;
//! let squares = in_turn(5, 2, |k| k * k);
//! assert_eq!(squares, vec![Some(0), Some(1), Some(4), Some(9), Some(16)]);
//! ```

use std::sync::atomic::{AtomicUsize, Ordering};

/// Runs `task(0)`, …, `task(n − 1)` on `threads` threads (the caller's one
/// of them), each taking the next task not yet taken, so give the tasks in
/// decreasing cost. Returns each task's result at its index; `None` for a
/// task that panicked (its thread goes on with the queue, so one failing
/// task loses no other).
pub fn in_turn<T: Send>(
    n: usize,
    threads: usize,
    task: impl Fn(usize) -> T + Sync,
) -> Vec<Option<T>> {
    let next = AtomicUsize::new(0);
    let work = || {
        let mut done = Vec::new();
        loop {
            let k = next.fetch_add(1, Ordering::Relaxed);
            if k >= n {
                break done;
            }
            let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| task(k)));
            done.push((k, r.ok()));
        }
    };
    let mut out: Vec<Option<T>> = (0..n).map(|_| None).collect();
    let done: Vec<(usize, Option<T>)> = std::thread::scope(|s| {
        let others: Vec<_> = (1..threads.max(1)).map(|_| s.spawn(work)).collect();
        let mut done = work();
        for h in others {
            // Every task's panic is caught inside, so a join fails only
            // for what cannot be caught; its tasks stay `None`.
            done.extend(h.join().unwrap_or_default());
        }
        done
    });
    for (k, r) in done {
        out[k] = r;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_task_runs_once_and_a_panic_loses_only_its_own() {
        let runs: Vec<AtomicUsize> = (0..40).map(|_| AtomicUsize::new(0)).collect();
        let out = in_turn(40, 3, |k| {
            runs[k].fetch_add(1, Ordering::Relaxed);
            if k == 7 {
                panic!("task 7 fails on purpose");
            }
            k + 100
        });
        assert!(runs.iter().all(|r| r.load(Ordering::Relaxed) == 1));
        for (k, r) in out.iter().enumerate() {
            assert_eq!(*r, (k != 7).then_some(k + 100), "task {k}");
        }
        assert!(in_turn(0, 2, |k| k).is_empty());
        assert_eq!(in_turn(3, 0, |k| k), vec![Some(0), Some(1), Some(2)]);
    }

    #[test]
    fn a_long_task_does_not_hold_back_the_short_ones() {
        // Task 0 waits until every other task has run: with fixed halves
        // on two threads it would wait for ever; from a queue the other
        // thread takes all the rest.
        let others_done = AtomicUsize::new(0);
        let out = in_turn(9, 2, |k| {
            if k == 0 {
                let t = std::time::Instant::now();
                while others_done.load(Ordering::SeqCst) < 8 {
                    assert!(t.elapsed().as_secs() < 20, "the queue stalled");
                    std::thread::yield_now();
                }
            } else {
                others_done.fetch_add(1, Ordering::SeqCst);
            }
            k
        });
        assert!(out.iter().all(Option::is_some));
    }
}
