//! Side-by-side execution of independent verification runs.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Run `f` on every job, `available_parallelism` jobs at a time, each on a one-thread rayon
/// pool (the jobs are small: running them side by side uses the cores better than splitting
/// each one); the most expensive first (by `cost`); results in job order. Each job's result
/// does not depend on the thread count (the solver is deterministic).
pub fn run_parallel<J: Sync, O: Send>(
    jobs: &[J],
    cost: impl Fn(&J) -> f64,
    f: impl Fn(&J) -> O + Sync,
) -> Vec<O> {
    let mut order: Vec<usize> = (0..jobs.len()).collect();
    order.sort_by(|&a, &b| cost(&jobs[b]).total_cmp(&cost(&jobs[a])));
    let workers = std::thread::available_parallelism()
        .map_or(1, |n| n.get())
        .clamp(1, jobs.len().max(1));
    let next = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<O>>> = Mutex::new((0..jobs.len()).map(|_| None).collect());
    std::thread::scope(|s| {
        for _ in 0..workers {
            s.spawn(|| {
                let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().ok();
                loop {
                    let k = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&j) = order.get(k) else { break };
                    let run = || f(&jobs[j]);
                    let out = match &pool {
                        Some(p) => p.install(run),
                        None => run(),
                    };
                    if let Ok(mut r) = results.lock() {
                        r[j] = Some(out);
                    }
                }
            });
        }
    });
    results
        .into_inner()
        .unwrap_or_default()
        .into_iter()
        .map(|o| o.expect("every job ran"))
        .collect()
}

/// CPU seconds used so far by the calling thread (user + system), or `None` where the clock
/// is not available. A job run by [`run_parallel`] stays on one thread, so the difference
/// of two readings around it is its own cost, whatever else the machine runs (the wall
/// time of a job on a shared machine is not).
pub fn thread_cpu_seconds() -> Option<f64> {
    #[cfg(unix)]
    {
        let mut ts = libc::timespec {
            tv_sec: 0,
            tv_nsec: 0,
        };
        // SAFETY: `ts` is a valid, writable timespec for the duration of the call, and
        // CLOCK_THREAD_CPUTIME_ID is a clock id every supported unix defines.
        let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
        (rc == 0).then_some(ts.tv_sec as f64 + 1e-9 * ts.tv_nsec as f64)
    }
    #[cfg(not(unix))]
    {
        None
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thread_cpu_time_grows_with_work_and_not_with_sleep() {
        let Some(t0) = thread_cpu_seconds() else { return };
        std::thread::sleep(std::time::Duration::from_millis(50));
        let t1 = thread_cpu_seconds().expect("clock available");
        let mut x = 0.0f64;
        for i in 0..20_000_000u64 {
            x += (i as f64).sqrt();
        }
        std::hint::black_box(x);
        let t2 = thread_cpu_seconds().expect("clock available");
        assert!(t1 - t0 < 0.04, "sleeping used {} s of CPU", t1 - t0);
        assert!(t2 - t1 > 0.005, "the loop used only {} s of CPU", t2 - t1);
    }
}
