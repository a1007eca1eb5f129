//! Work with a home thread: each pool thread first runs the items it owns, then steals.
//!
//! rayon hands each task to whichever thread steals it, so from pass to pass (the drift,
//! then the force phases) an element's data can be touched by different cores and move
//! between their caches. Measured on the settle case at 20 000 elements, 2 threads: the
//! force tasks ran ~1.4× slower per task than on one thread, while two separate one-thread
//! processes side by side each ran at full speed. Here every pass gives the same thread the
//! same elements (the slabs its thread owns, [`Team`]): a thread takes its own items from the
//! front, in order, and only when they are gone steals from the back of another's, so a
//! slow or descheduled thread still gets helped. Only the schedule depends on this: each
//! item is computed the same way by whoever runs it, and results are combined in item
//! order, so they stay bit-identical for any thread count.

use std::ops::Range;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;

/// Fewest slabs an owner gets.
pub(crate) const SLABS_PER_OWNER: usize = 2;

/// Which thread owns which slabs: contiguous ranges balanced by work (elements plus
/// neighbour-list entries), recomputed at every neighbour build.
#[derive(Clone, Debug, Default)]
pub(crate) struct Team {
    /// Slab bounds of the owners: thread t owns slabs `slabs[t]..slabs[t + 1]`.
    pub slabs: Vec<usize>,
}

impl Team {
    /// Splits slabs among at most `threads` owners so that each gets about the same weight
    /// (`weight(s)` of slab s), with fewer owners when there is too little to split: each
    /// owner gets at least [`SLABS_PER_OWNER`] slabs (so that both phases of the force pass
    /// have a task for it) and, unless `min_weight` is 0, at least `min_weight` of weight.
    pub fn balanced(threads: usize, n_slabs: usize, min_weight: u64, weight: impl Fn(usize) -> u64) -> Team {
        let weights: Vec<u64> = (0..n_slabs).map(&weight).collect();
        let total: u64 = weights.iter().sum();
        let by_work = total.checked_div(min_weight).map_or(usize::MAX, |w| w as usize);
        let threads = threads.min(n_slabs / SLABS_PER_OWNER).min(by_work).max(1);
        let mut slabs = vec![0usize; threads + 1];
        let mut acc = 0u64;
        let mut s = 0usize;
        for (t, bound) in slabs.iter_mut().enumerate().take(threads).skip(1) {
            let target = total * t as u64 / threads as u64;
            while s < n_slabs && acc + weights[s] / 2 < target {
                acc += weights[s];
                s += 1;
            }
            *bound = s;
        }
        slabs[threads] = n_slabs;
        // Monotone even when the weight is concentrated in a few slabs.
        for t in 1..=threads {
            slabs[t] = slabs[t].max(slabs[t - 1]);
        }
        Team { slabs }
    }

    /// Number of owners.
    pub fn owners(&self) -> usize {
        self.slabs.len().saturating_sub(1).max(1)
    }

    /// Owner of slab s.
    pub fn owner_of_slab(&self, s: usize) -> usize {
        let t = self.slabs.partition_point(|&b| b <= s);
        t.saturating_sub(1).min(self.owners() - 1)
    }

    /// For items that each start at one slab (`slab_of_item`, non-decreasing in the item
    /// index), the item range of each owner.
    pub fn queues(&self, n_items: usize, slab_of_item: impl Fn(usize) -> usize) -> Vec<Range<usize>> {
        let owners = self.owners();
        let mut out = Vec::with_capacity(owners);
        let mut start = 0;
        for t in 0..owners {
            let mut end = start;
            while end < n_items && (t + 1 == owners || self.owner_of_slab(slab_of_item(end)) <= t) {
                end += 1;
            }
            out.push(start..end);
            start = end;
        }
        out
    }
}

/// Runs `f(i, item)` for every item on the current pool, thread t first taking the items
/// of `queues[t]` from the front, then stealing from the back of the other queues; returns
/// the results in item order. `queues` must partition `0..items.len()` in order.
pub(crate) fn run_owned<T: Send, R: Send>(
    queues: &[Range<usize>],
    items: Vec<T>,
    f: impl Fn(usize, T) -> R + Sync,
) -> Vec<R> {
    let n = items.len();
    debug_assert_eq!(queues.iter().map(|q| q.len()).sum::<usize>(), n);
    let slots: Vec<Mutex<Option<T>>> = items.into_iter().map(|t| Mutex::new(Some(t))).collect();
    let results: Vec<Mutex<Option<R>>> = (0..n).map(|_| Mutex::new(None)).collect();
    // Front and back of each queue packed in one word: (front << 32) | back.
    let bounds: Vec<AtomicU64> = queues
        .iter()
        .map(|q| AtomicU64::new(((q.start as u64) << 32) | q.end as u64))
        .collect();
    let run = |i: usize| {
        let item = slots[i].lock().map(|mut s| s.take()).ok().flatten();
        if let Some(item) = item {
            let r = f(i, item);
            if let Ok(mut slot) = results[i].lock() {
                *slot = Some(r);
            }
        }
    };
    let claim = |q: &AtomicU64, from_front: bool| -> Option<usize> {
        let mut cur = q.load(Ordering::Acquire);
        loop {
            let (front, back) = ((cur >> 32) as usize, (cur & 0xFFFF_FFFF) as usize);
            if front >= back {
                return None;
            }
            let (next, i) = if from_front {
                ((((front + 1) as u64) << 32) | back as u64, front)
            } else {
                (((front as u64) << 32) | (back - 1) as u64, back - 1)
            };
            match q.compare_exchange_weak(cur, next, Ordering::AcqRel, Ordering::Acquire) {
                Ok(_) => return Some(i),
                Err(now) => cur = now,
            }
        }
    };
    let worker = || {
        let owners = bounds.len();
        let home = rayon::current_thread_index().unwrap_or(0) % owners.max(1);
        while let Some(i) = claim(&bounds[home], true) {
            run(i);
        }
        for k in 1..owners {
            let victim = &bounds[(home + k) % owners];
            while let Some(i) = claim(victim, false) {
                run(i);
            }
        }
    };
    on_owners(bounds.len(), worker);
    into_results(results)
}

/// Runs `worker` on the calling thread and on as many more of the current pool's threads
/// as make `owners` in all (or the pool has).
fn on_owners(owners: usize, worker: impl Fn() + Sync) {
    if owners <= 1 || rayon::current_num_threads() <= 1 {
        worker();
    } else {
        rayon::scope(|s| {
            for _ in 1..owners.min(rayon::current_num_threads()) {
                s.spawn(|_| worker());
            }
            worker();
        });
    }
}

/// The results of items that each ran exactly once, in item order.
fn into_results<R>(results: Vec<Mutex<Option<R>>>) -> Vec<R> {
    results
        .into_iter()
        .map(|r| {
            r.into_inner()
                .ok()
                .flatten()
                .expect("every item is claimed exactly once and run")
        })
        .collect()
}

/// Runs tasks `0..n` on the current pool where some tasks must wait for others: `deps(k)`
/// are the tasks that must be done before task k starts, and they have no dependencies
/// themselves. `orders[t]` lists thread t's tasks (every task in exactly one list, each
/// after its dependencies where they are in the same list). A thread takes its own tasks
/// in order, then steals from the back of the others' lists; before running a task it
/// runs any dependency nobody has claimed yet and waits for the claimed ones (which are
/// running, and never wait themselves). Returns the results in task order. Only the
/// schedule depends on the threads: each task is computed the same way by whoever runs it.
pub(crate) fn run_wavefront<R: Send>(
    orders: &[Vec<usize>],
    n: usize,
    deps: impl Fn(usize) -> [Option<usize>; 2] + Sync,
    f: impl Fn(usize) -> R + Sync,
) -> Vec<R> {
    use std::sync::atomic::AtomicBool;
    debug_assert_eq!(orders.iter().map(|o| o.len()).sum::<usize>(), n);
    let claimed: Vec<AtomicBool> = (0..n).map(|_| AtomicBool::new(false)).collect();
    let done: Vec<AtomicBool> = (0..n).map(|_| AtomicBool::new(false)).collect();
    let results: Vec<Mutex<Option<R>>> = (0..n).map(|_| Mutex::new(None)).collect();
    let claim = |k: usize| !claimed[k].swap(true, Ordering::AcqRel);
    let run_one = |k: usize| {
        // Marked done also when `f` panics, so that no waiter spins for ever (the panic
        // reaches the caller through the scope).
        struct Done<'a>(&'a AtomicBool);
        impl Drop for Done<'_> {
            fn drop(&mut self) {
                self.0.store(true, Ordering::Release);
            }
        }
        let _done = Done(&done[k]);
        let r = f(k);
        if let Ok(mut slot) = results[k].lock() {
            *slot = Some(r);
        }
    };
    let run_task = |k: usize| {
        for d in deps(k).into_iter().flatten() {
            debug_assert!(deps(d).iter().all(Option::is_none), "dependencies have none");
            if claim(d) {
                run_one(d);
            } else {
                let mut spins = 0u32;
                while !done[d].load(Ordering::Acquire) {
                    spins += 1;
                    if spins.is_multiple_of(64) {
                        std::thread::yield_now();
                    } else {
                        std::hint::spin_loop();
                    }
                }
            }
        }
        run_one(k);
    };
    let worker = || {
        let owners = orders.len();
        let home = rayon::current_thread_index().unwrap_or(0) % owners.max(1);
        for &k in &orders[home] {
            if claim(k) {
                run_task(k);
            }
        }
        for j in 1..owners {
            for &k in orders[(home + j) % owners].iter().rev() {
                if claim(k) {
                    run_task(k);
                }
            }
        }
    };
    on_owners(orders.len(), worker);
    into_results(results)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn balanced_owners_split_the_weight() {
        let team = Team::balanced(2, 10, 0, |_| 5);
        assert_eq!(team.slabs, vec![0, 5, 10]);
        // Too little weight, or too few slabs, for two owners.
        assert_eq!(Team::balanced(2, 10, 30, |_| 5).owners(), 1);
        assert_eq!(Team::balanced(2, 3, 0, |_| 5).owners(), 1);
        let team = Team::balanced(3, 12, 0, |s| if s == 0 { 100 } else { 1 });
        assert_eq!(team.slabs.len(), 4);
        assert!(team.slabs.windows(2).all(|w| w[0] <= w[1]));
        assert_eq!(team.owners(), 3);
        for s in 0..12 {
            let t = team.owner_of_slab(s);
            assert!(
                team.slabs[t] <= s && s < team.slabs[t + 1],
                "slab {s} owner {t}: {:?}",
                team.slabs
            );
        }
    }

    #[test]
    fn every_item_runs_once_in_order_for_any_pool() {
        for threads in [1, 2, 3, 7] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let team = Team::balanced(threads, 40, 0, |s| 1 + (s % 3) as u64);
            assert_eq!(team.owners(), threads.min(20));
            let queues = team.queues(40, |i| i);
            assert_eq!(queues.first().map(|q| q.start), Some(0));
            assert_eq!(queues.last().map(|q| q.end), Some(40));
            let items: Vec<u64> = (0..40).collect();
            let out = pool.install(|| run_owned(&queues, items, |i, x| (i as u64) * 1000 + x));
            assert_eq!(out, (0..40u64).map(|i| i * 1001).collect::<Vec<_>>());
        }
    }

    #[test]
    fn wavefront_runs_every_task_once_after_its_dependencies() {
        use std::sync::atomic::AtomicUsize;
        // Task k odd depends on k − 1 and (k + 1) mod n; even tasks on nothing: the force
        // pass's pattern. Orders as the force pass builds them, and adversarial ones (a
        // task listed before its dependencies, or on another thread's list).
        let n = 24;
        let deps = |k: usize| {
            if k % 2 == 1 {
                [Some(k - 1), Some((k + 1) % n)]
            } else {
                [None, None]
            }
        };
        let natural: Vec<usize> = (0..n).collect();
        let odd_first: Vec<usize> = (0..n)
            .filter(|k| k % 2 == 1)
            .chain((0..n).filter(|k| k % 2 == 0))
            .collect();
        for threads in [1, 2, 3, 7] {
            let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            for order in [&natural, &odd_first] {
                let orders: Vec<Vec<usize>> = (0..threads)
                    .map(|t| order.iter().copied().filter(|k| k % threads == t).collect())
                    .collect();
                let clock = AtomicUsize::new(0);
                let stamps: Vec<AtomicUsize> = (0..n).map(|_| AtomicUsize::new(usize::MAX)).collect();
                let out = pool.install(|| {
                    run_wavefront(&orders, n, deps, |k| {
                        for d in deps(k).into_iter().flatten() {
                            assert_ne!(stamps[d].load(Ordering::Acquire), usize::MAX, "task {k} ran before {d}");
                        }
                        stamps[k].store(clock.fetch_add(1, Ordering::AcqRel), Ordering::Release);
                        k * 10
                    })
                });
                assert_eq!(out, (0..n).map(|k| k * 10).collect::<Vec<_>>());
            }
        }
    }
}
