//! Keeping rayon's threads awake for the length of one parallel fracture.
//!
//! A parallel fracture shares out several short stages (a few hundred microseconds
//! each). Waking a sleeping pool thread costs tens of microseconds per stage on a busy or
//! virtual machine, as much as the stage saves, so for the length of the call the other
//! threads spin in [`rayon::yield_now`], which runs any job the moment it is shared.
//! They stop when the call returns (or unwinds).

/// Spin-loop hints between two looks for work by an idle thread: a look reads the other
/// threads' queues, which slows the thread at work (on the same core's other hardware
/// thread, or through the cache lines it shares); a microsecond or so between looks
/// costs a stage far less.
#[cfg(feature = "parallel")]
const SPINS: usize = 16;

/// Runs `f`, with rayon's other threads kept awake when `parallel` (and the `parallel`
/// feature) is on; `f` then runs on a pool thread (the caller's, when it is one).
pub(crate) fn awake<R: Send>(parallel: bool, f: impl FnOnce() -> R + Send) -> R {
    #[cfg(feature = "parallel")]
    if parallel && rayon::current_num_threads() > 1 {
        use std::sync::atomic::{AtomicBool, Ordering};
        /// Sets the flag when dropped: the spinners stop even if `f` unwinds.
        struct Done<'a>(&'a AtomicBool);
        impl Drop for Done<'_> {
            fn drop(&mut self) {
                self.0.store(true, Ordering::Release);
            }
        }
        let done = AtomicBool::new(false);
        return rayon::scope(|s| {
            let _stop = Done(&done);
            for _ in 1..rayon::current_num_threads() {
                s.spawn(|_| {
                    while !done.load(Ordering::Acquire) {
                        if rayon::yield_now() != Some(rayon::Yield::Executed) {
                            for _ in 0..SPINS {
                                std::hint::spin_loop();
                            }
                        }
                    }
                });
            }
            f()
        });
    }
    let _ = parallel;
    f()
}
