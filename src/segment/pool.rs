//! The threads one clip's novelty may use: a pool made once and kept, its threads kept
//! awake while a clip is on its way (see [`wake`]).

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};

/// Threads one clip's novelty may use (1 unless [`set_threads`](super::set_threads) says otherwise).
static THREADS: AtomicUsize = AtomicUsize::new(1);
/// The pool those threads live in: made by [`set_threads`](super::set_threads), so they are running on their
/// cores by the time a clip arrives (a thread made for one short clip often starts only
/// after the clip is done, on the core of the thread that made it).
static POOL: Mutex<Option<Arc<rayon::ThreadPool>>> = Mutex::new(None);

/// Makes the pool of `n - 1` threads (the caller is the n-th), each running `warm` first
/// (to touch its buffers), and keeps it: see [`set_threads`](super::set_threads).
pub(crate) fn start(n: usize, warm: fn()) {
    let n = n.max(1);
    let mut pool = POOL.lock().unwrap_or_else(|e| e.into_inner());
    // the calling thread is one of the n: the pool holds the others
    if pool.as_ref().map(|p| p.current_num_threads() + 1) != Some(n) {
        *pool = if n > 1 {
            rayon::ThreadPoolBuilder::new().num_threads(n - 1).thread_name(|i| format!("novelty-{i}")).build().ok().map(
                |pool| {
                    // the threads make their buffers now, while the caller goes on (loading
                    // a file, most often), then stay awake for the clip
                    let since = STARTS.load(Ordering::Relaxed);
                    pool.spawn_broadcast(move |_| {
                        warm();
                        stay_awake(since);
                    });
                    Arc::new(pool)
                },
            )
        } else {
            None
        };
    }
    THREADS.store(if pool.is_some() { n } else { 1 }, Ordering::Relaxed);
}

/// Tells the pool's threads (if any) that a clip's novelty is coming soon: they stay awake
/// for it, spinning for at most [`AWAKE`], rather than sleep. On a virtual machine a
/// sleeping thread's core is woken in 0.1 to 1 ms and starts cold, a sizeable share of a
/// minute-long clip's 2 ms of work; `analyze` calls this before it computes the features,
/// and [`set_threads`](super::set_threads) before the caller loads its file. Work queued in the pool meanwhile
/// (another caller's clip) is run by the waiting threads.
pub fn wake() {
    if threads() <= 1 {
        return;
    }
    let pool = POOL.lock().unwrap_or_else(|e| e.into_inner()).clone();
    if let Some(pool) = pool {
        let since = STARTS.load(Ordering::Relaxed);
        pool.spawn_broadcast(move |_| stay_awake(since));
    }
}

/// The longest the pool's threads wait awake for a clip after [`wake`].
pub const AWAKE: std::time::Duration = std::time::Duration::from_millis(30);

/// How many clips' novelties have started: the threads kept awake for the next one go to
/// work when it moves.
static STARTS: AtomicUsize = AtomicUsize::new(0);

/// Spins until a clip's novelty starts after the `since`-th or [`AWAKE`] has passed, running
/// whatever work the pool is given meanwhile.
fn stay_awake(since: usize) {
    let start = std::time::Instant::now();
    while STARTS.load(Ordering::Relaxed) == since && start.elapsed() < AWAKE {
        if rayon::yield_now() != Some(rayon::Yield::Executed) {
            std::hint::spin_loop();
        }
    }
}

/// The number of threads set by [`set_threads`](super::set_threads).
pub fn threads() -> usize {
    THREADS.load(Ordering::Relaxed)
}

/// A clip's novelty starts: the threads kept awake for it go to work; the pool, if any.
pub(crate) fn begin_clip() -> Option<Arc<rayon::ThreadPool>> {
    STARTS.fetch_add(1, Ordering::Relaxed);
    POOL.lock().unwrap_or_else(|e| e.into_inner()).clone()
}
