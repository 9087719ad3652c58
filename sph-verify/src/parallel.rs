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
