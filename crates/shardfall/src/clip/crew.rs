//! The threads of one parallel fracture: the thread it runs on and rayon's other
//! threads, kept awake for the length of the call, sharing out its stages.
//!
//! A parallel fracture shares out several short stages (tens to hundreds of
//! microseconds each). On a busy or virtual machine, a thread that falls asleep costs
//! tens of microseconds to wake, as much as a stage saves, and rayon puts a thread to
//! sleep a few microseconds after it runs out of work, a thread waiting in a `join` for
//! its other half included. So for the length of a call rayon's other threads spin (in
//! [`rayon::yield_now`], which runs any rayon job the moment it turns up), and a stage
//! is shared out by [`Crew::map`]: its items are taken one at a time by whichever thread
//! is free, and the thread that shared it waits for the last one spinning, never
//! sleeping. The helpers stop when the call returns (or unwinds).
//!
//! The call runs on the calling thread when that is one of rayon's (a program that sets
//! its main thread in the pool, with rayon's `use_current_thread`, saves a hand-off per
//! call), else on one of the pool's threads while the caller waits.

/// The threads a fracture shares its stages with (see the module docs). Without helpers
/// (a sequential fracture, one thread in rayon's pool, or the `parallel` feature off),
/// [`Crew::map`] runs every item on the calling thread.
pub(crate) struct Crew<'a> {
    #[cfg(feature = "parallel")]
    board: Option<&'a board::Board>,
    #[cfg(not(feature = "parallel"))]
    _board: std::marker::PhantomData<&'a ()>,
}

impl Crew<'_> {
    /// A crew of the calling thread alone.
    pub const SOLO: Crew<'static> = Crew {
        #[cfg(feature = "parallel")]
        board: None,
        #[cfg(not(feature = "parallel"))]
        _board: std::marker::PhantomData,
    };

    /// Threads in the crew: the caller (member 0) and its helpers.
    pub fn members(&self) -> usize {
        #[cfg(feature = "parallel")]
        if let Some(b) = self.board {
            return b.members;
        }
        1
    }

    /// `f(member, item)` for every item, the results in item order; `member` (below
    /// [`Crew::members`]) is the thread's place in the crew, for per-thread scratch. The
    /// calling thread takes items too, and returns when every item is done. A panic in
    /// an item is raised again on the calling thread once every item has finished.
    pub fn map<I: Send, T: Send>(&self, items: Vec<I>, f: impl Fn(usize, I) -> T + Sync) -> Vec<T> {
        #[cfg(feature = "parallel")]
        if let Some(b) = self.board.filter(|_| items.len() > 1) {
            return b.map(items, f);
        }
        items.into_iter().map(|item| f(0, item)).collect()
    }
}

/// Runs `f` with a crew: with `parallel` (and the `parallel` feature), on rayon's pool
/// with its other threads helping for the length of the call (see the module docs);
/// otherwise on this thread with [`Crew::SOLO`].
pub(crate) fn awake<R: Send>(parallel: bool, f: impl FnOnce(&Crew) -> R + Send) -> R {
    #[cfg(feature = "parallel")]
    if parallel && rayon::current_num_threads() > 1 {
        return board::with_helpers(rayon::current_num_threads(), f);
    }
    let _ = parallel;
    f(&Crew::SOLO)
}

#[cfg(feature = "parallel")]
mod board {
    use super::Crew;
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
    use std::sync::Mutex;

    /// Locks `m`, taking the value of a poisoned lock as it is (every value here is
    /// written whole or not at all).
    fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
        m.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// Spin-loop hints between two looks for work by an idle helper: a look reads the
    /// other threads' queues, which slows the thread at work (through the cache lines it
    /// shares); a microsecond or so between looks costs a stage far less.
    const SPINS: usize = 16;

    /// What the crew shares for the length of one call.
    pub(super) struct Board {
        pub(super) members: usize,
        /// Set when the call is over: the helpers leave.
        done: AtomicBool,
    }

    /// Runs `f` with `threads - 1` helpers from rayon's pool: on this thread when it is
    /// one of the pool's, else on one of the pool's (this thread waits; were `f` to run
    /// here, every stage offered to the helpers would also wake the pool's idle thread,
    /// a third thread on two cores).
    pub(super) fn with_helpers<R: Send>(threads: usize, f: impl FnOnce(&Crew) -> R + Send) -> R {
        let board = Board {
            members: threads,
            done: AtomicBool::new(false),
        };
        let board = &board;
        if rayon::current_thread_index().is_some() {
            rayon::in_place_scope(|s| crewed(s, board, f))
        } else {
            rayon::scope(|s| crewed(s, board, f))
        }
    }

    /// `f` on this thread, with the helpers spawned in scope `s`.
    fn crewed<'s, R>(s: &rayon::Scope<'s>, board: &'s Board, f: impl FnOnce(&Crew) -> R) -> R {
        /// Ends the call when dropped: the helpers leave even if `f` unwinds.
        struct Done<'a>(&'a AtomicBool);
        impl Drop for Done<'_> {
            fn drop(&mut self) {
                self.0.store(true, Ordering::Release);
            }
        }
        let _done = Done(&board.done);
        for _ in 1..board.members {
            s.spawn(move |_| {
                // Runs the stages' shares (rayon jobs) as soon as they are offered.
                while !board.done.load(Ordering::Acquire) {
                    if rayon::yield_now() != Some(rayon::Yield::Executed) {
                        for _ in 0..SPINS {
                            std::hint::spin_loop();
                        }
                    }
                }
            });
        }
        f(&Crew { board: Some(board) })
    }

    /// Counts an item done when dropped, even one that panicked: the sharer's wait for
    /// the count ends either way (the panic is raised again by rayon's scope).
    struct Finish<'a>(&'a AtomicUsize);
    impl Drop for Finish<'_> {
        fn drop(&mut self) {
            self.0.fetch_add(1, Ordering::Release);
        }
    }

    impl Board {
        /// [`Crew::map`] with the helpers: a share per helper is offered as a rayon job,
        /// and each share, like this thread, takes items until none are left.
        pub(super) fn map<I: Send, T: Send>(
            &self,
            items: Vec<I>,
            f: impl Fn(usize, I) -> T + Sync,
        ) -> Vec<T> {
            let n = items.len();
            let slots: Vec<Mutex<Option<I>>> =
                items.into_iter().map(|i| Mutex::new(Some(i))).collect();
            let outs: Vec<Mutex<Option<T>>> = (0..n).map(|_| Mutex::new(None)).collect();
            let next = AtomicUsize::new(0);
            let finished = AtomicUsize::new(0);
            let work = |member: usize| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                if i >= n {
                    break;
                }
                let _finish = Finish(&finished);
                if let Some(item) = lock(&slots[i]).take() {
                    let out = f(member, item);
                    *lock(&outs[i]) = Some(out);
                }
            };
            let work = &work;
            rayon::in_place_scope(|s| {
                for member in 1..self.members {
                    s.spawn(move |_| work(member));
                }
                work(0);
                // Every item is taken: wait for the last spinning, not asleep in the
                // scope (the shares left then end at once).
                while finished.load(Ordering::Acquire) < n {
                    std::hint::spin_loop();
                }
            });
            outs.into_iter()
                .filter_map(|o| o.into_inner().unwrap_or_else(|e| e.into_inner()))
                .collect()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{awake, Crew};
    use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

    /// Results come back in item order, whoever ran them, and no two items run at once
    /// under one member number (the per-thread scratch relies on it).
    #[test]
    fn map_keeps_item_order_and_members_apart() {
        for parallel in [false, true] {
            let out = awake(parallel, |crew: &Crew| {
                let members = crew.members();
                let busy: Vec<AtomicBool> = (0..members).map(|_| AtomicBool::new(false)).collect();
                let clashes = AtomicUsize::new(0);
                let items: Vec<u64> = (0..500).collect();
                let out = crew.map(items, |member, i| {
                    assert!(member < members, "member {member} of {members}");
                    if busy[member].swap(true, Ordering::AcqRel) {
                        clashes.fetch_add(1, Ordering::Relaxed);
                    }
                    // A little work, so the helpers take some items.
                    let mut x = i;
                    for _ in 0..2000 {
                        x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
                    }
                    busy[member].store(false, Ordering::Release);
                    (i, x)
                });
                assert_eq!(clashes.load(Ordering::Relaxed), 0);
                out
            });
            assert_eq!(out.len(), 500);
            for (k, &(i, _)) in out.iter().enumerate() {
                assert_eq!(i, k as u64);
            }
        }
    }

    /// A panic in an item reaches the caller once the other items are done, and does not
    /// leave the wait for them hanging.
    #[test]
    fn a_panicking_item_is_raised_on_the_caller() {
        for parallel in [false, true] {
            let done = AtomicUsize::new(0);
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                awake(parallel, |crew: &Crew| {
                    crew.map((0..64).collect::<Vec<u32>>(), |_, i| {
                        if i == 17 {
                            panic!("item 17");
                        }
                        done.fetch_add(1, Ordering::Relaxed);
                        i
                    })
                })
            }));
            assert!(result.is_err(), "parallel {parallel}: the panic was lost");
            // Sequentially the items after the panic are never reached.
            if parallel {
                assert!(done.load(Ordering::Relaxed) >= 1);
            }
        }
    }

    #[test]
    fn the_solo_crew_runs_everything_as_member_zero() {
        let out = Crew::SOLO.map(vec![3, 1, 2], |member, x| (member, x * 10));
        assert_eq!(out, vec![(0, 30), (0, 10), (0, 20)]);
        assert_eq!(Crew::SOLO.members(), 1);
    }
}
