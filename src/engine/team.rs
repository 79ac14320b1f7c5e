//! A persistent team of threads for the short parallel passes of a cycle.
//!
//! A cycle is short (about 0.2 ms for the 4000 disks of the peer benchmark, 1-2 ms for the
//! 10 mm `hf` sample), and each of its parallel passes was a rayon fork-join. Between passes
//! rayon's idle thread soon goes to sleep, and it is woken for the next one; on this virtual
//! machine that cost most of what the second thread gave. Measured on 2026-12-18: two threads
//! gave 1.05-1.2 times one on the peer benchmark (each half of the contact pass taking about
//! half the time) and 1.07 times one on the `hf` scene. A team's helpers instead wait for the
//! next pass spinning, then yielding their core, and sleep only after [`SPIN_BEFORE_SLEEP`]
//! without one; a pass is handed out and joined in well under a microsecond.
//!
//! The passes on the team: the dry cycle's contact stretches and integration
//! (`World::step`), and in the `hf` cycle the pore network's geometry and conductances, the
//! pressure solve beside the contact pass, the fluid forces, the gather and the integration.
//! No pass's bits depend on how it is cut: its elements are computed independently, or (the
//! dry contact stretches) its sums keep contact order whatever the stretches, so the numbers
//! do not depend on the thread count.
//!
//! Parts are claimed, not assigned: a thread takes the next unclaimed part of the pass, so a
//! helper that the operating system has not scheduled (more threads than free cores) leaves
//! its part to the caller instead of holding the pass up.
//!
//! The team is owned by one [`super::World`] and is not shared: a cloned world makes its own
//! when it first needs one. Dropping the team stops and joins its helpers, so no thread of an
//! FMU instance outlives it. A panic in a part is caught there and raised again on the
//! calling thread after every part has finished.

use std::sync::atomic::{AtomicBool, AtomicPtr, AtomicU64, AtomicUsize, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

/// How long a helper spins for the next pass before it sleeps.
pub const SPIN_BEFORE_SLEEP: Duration = Duration::from_micros(500);

/// Spins (a few microseconds) before a waiting thread starts to yield its core.
const SPINS_BEFORE_YIELD: u32 = 4096;

/// A pass as the helpers see it: the caller's closure and its number of parts, on the
/// caller's stack for the length of [`Team::run`].
struct Pass<'a> {
    f: &'a (dyn Fn(usize) + Sync),
}

struct Shared {
    /// Incremented to hand out a pass.
    epoch: AtomicU64,
    /// The pass's epoch (bits 32-63), its number of parts (bits 16-31) and its next
    /// unclaimed part (bits 0-15): a part is claimed by a compare-and-swap that also checks
    /// the epoch, so a helper still looking at an earlier pass can never claim a part of this
    /// one.
    ticket: AtomicU64,
    /// Parts of the current pass finished.
    done: AtomicUsize,
    /// The current pass; read only by a thread holding a claimed part of it (the caller does
    /// not return, so the pass stays alive, until every claimed part is done).
    pass: AtomicPtr<Pass<'static>>,
    /// Helpers asleep (changed under `lock`).
    sleepers: AtomicUsize,
    lock: Mutex<()>,
    wake: Condvar,
    quit: AtomicBool,
    panicked: AtomicBool,
    /// The first panic of the pass, raised again in the caller once every part is done.
    payload: Mutex<Option<Box<dyn std::any::Any + Send>>>,
}

impl Shared {
    /// Note a part's panic, keeping the first one's payload (its message).
    fn keep_panic(&self, p: Box<dyn std::any::Any + Send>) {
        let mut kept = self.payload.lock().unwrap_or_else(|e| e.into_inner());
        kept.get_or_insert(p);
        self.panicked.store(true, Ordering::Relaxed);
    }

    /// Claim and run parts of the pass of `epoch` until none is left.
    fn work(&self, epoch: u64) {
        loop {
            let cur = self.ticket.load(Ordering::Acquire);
            if cur >> 32 != epoch & 0xffff_ffff {
                return;
            }
            let (part, parts) = (cur & 0xffff, (cur >> 16) & 0xffff);
            if part >= parts {
                return;
            }
            if self
                .ticket
                .compare_exchange(cur, cur + 1, Ordering::AcqRel, Ordering::Acquire)
                .is_err()
            {
                continue;
            }
            // SAFETY: this part is claimed and not yet done, so the caller is still in `run`
            let f = unsafe { (*self.pass.load(Ordering::Acquire)).f };
            let part = part as usize;
            if let Err(p) = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(part))) {
                self.keep_panic(p);
            }
            self.done.fetch_add(1, Ordering::Release);
        }
    }
}

/// A calling thread and `size - 1` helper threads that run each pass together.
pub struct Team {
    shared: Arc<Shared>,
    helpers: Vec<std::thread::JoinHandle<()>>,
    /// Serialises `run` (a world is stepped by one thread at a time; this makes it certain).
    running: Mutex<()>,
}

impl Team {
    /// A team of `size` threads (the caller and `size - 1` helpers; at least 1).
    pub fn new(size: usize) -> std::io::Result<Team> {
        let shared = Arc::new(Shared {
            epoch: AtomicU64::new(0),
            ticket: AtomicU64::new(0),
            done: AtomicUsize::new(0),
            pass: AtomicPtr::new(std::ptr::null_mut()),
            sleepers: AtomicUsize::new(0),
            lock: Mutex::new(()),
            wake: Condvar::new(),
            quit: AtomicBool::new(false),
            panicked: AtomicBool::new(false),
            payload: Mutex::new(None),
        });
        let mut team = Team {
            shared,
            helpers: Vec::new(),
            running: Mutex::new(()),
        };
        for _ in 1..size.max(1) {
            let s = team.shared.clone();
            let h = std::thread::Builder::new()
                .name("hbsfrac-team".into())
                .spawn(move || helper(s))?;
            team.helpers.push(h);
        }
        Ok(team)
    }

    /// The number of threads that run each pass (the caller included).
    pub fn size(&self) -> usize {
        self.helpers.len() + 1
    }

    /// Run `f(0)`, ..., `f(parts - 1)`, each once, on the calling thread and the helpers, and
    /// return when all have finished. Parts are claimed as threads come free, so a helper that
    /// is not running (more threads than free cores) leaves its parts to the others. A panic
    /// in any part is raised here, after all have finished.
    pub fn run<F: Fn(usize) + Sync>(&self, parts: usize, f: F) {
        assert!(parts <= 0xffff, "at most 65535 parts a pass");
        let _one = self.running.lock().unwrap_or_else(|e| e.into_inner());
        let s = &*self.shared;
        let pass = Pass { f: &f };
        // SAFETY: the pointer is read only while a part of this pass is claimed and not done,
        // and this function does not return (nor unwind) before every part is done
        let ptr = unsafe { std::mem::transmute::<*const Pass<'_>, *mut Pass<'static>>(&pass) };
        s.done.store(0, Ordering::Relaxed);
        s.pass.store(ptr, Ordering::Release);
        let epoch = s.epoch.load(Ordering::Relaxed).wrapping_add(1);
        // the caller takes part 0 itself, before the helpers can claim it: so part 0 runs on
        // the calling thread in every pass, and the other parts mostly on the same helpers,
        // which keeps each part's data in one core's cache from pass to pass (a part that
        // moves between cores reads what the other core wrote). The tickets start at 1.
        let first = parts.min(1) as u64;
        s.ticket.store(
            (epoch & 0xffff_ffff) << 32 | (parts as u64) << 16 | first,
            Ordering::Release,
        );
        s.epoch.store(epoch, Ordering::SeqCst);
        if !self.helpers.is_empty() && s.sleepers.load(Ordering::SeqCst) > 0 {
            let _g = s.lock.lock().unwrap_or_else(|e| e.into_inner());
            s.wake.notify_all();
        }
        if parts > 0 {
            if let Err(p) = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| f(0))) {
                s.keep_panic(p);
            }
            s.done.fetch_add(1, Ordering::Release);
        }
        s.work(epoch);
        let mut spins = 0u32;
        while s.done.load(Ordering::Acquire) < parts {
            spins = spins.wrapping_add(1);
            if spins < SPINS_BEFORE_YIELD {
                std::hint::spin_loop();
            } else {
                // a helper holding a part is not running: let it have a core
                std::thread::yield_now();
            }
        }
        if s.panicked.swap(false, Ordering::Relaxed) {
            // the part's own panic, with its message, on the calling thread
            let p = s.payload.lock().unwrap_or_else(|e| e.into_inner()).take();
            match p {
                Some(p) => std::panic::resume_unwind(p),
                None => panic!("a parallel part of the cycle panicked"),
            }
        }
    }
}

fn helper(s: Arc<Shared>) {
    let mut seen = 0u64;
    loop {
        // wait for the next pass: spin, then yield, then sleep
        let t0 = Instant::now();
        let mut spins = 0u32;
        loop {
            if s.quit.load(Ordering::Acquire) {
                return;
            }
            let e = s.epoch.load(Ordering::Acquire);
            if e != seen {
                seen = e;
                break;
            }
            spins = spins.wrapping_add(1);
            if spins < SPINS_BEFORE_YIELD {
                std::hint::spin_loop();
                continue;
            }
            if t0.elapsed() < SPIN_BEFORE_SLEEP {
                // past the first microseconds, let any other thread that wants this core
                // have it (the caller's serial work, another run's threads)
                std::thread::yield_now();
                continue;
            }
            let mut g = s.lock.lock().unwrap_or_else(|e| e.into_inner());
            s.sleepers.fetch_add(1, Ordering::SeqCst);
            while s.epoch.load(Ordering::SeqCst) == seen && !s.quit.load(Ordering::SeqCst) {
                g = s.wake.wait(g).unwrap_or_else(|e| e.into_inner());
            }
            s.sleepers.fetch_sub(1, Ordering::SeqCst);
            drop(g);
        }
        s.work(seen);
    }
}

impl Drop for Team {
    fn drop(&mut self) {
        self.shared.quit.store(true, Ordering::SeqCst);
        {
            let _g = self.shared.lock.lock().unwrap_or_else(|e| e.into_inner());
            self.shared.wake.notify_all();
        }
        for h in self.helpers.drain(..) {
            let _ = h.join();
        }
    }
}

/// A world's team, made when first needed; a clone starts without one (a team is never
/// shared between worlds).
#[derive(Default)]
pub struct TeamSlot(Option<Team>);

impl Clone for TeamSlot {
    fn clone(&self) -> Self {
        TeamSlot(None)
    }
}

impl TeamSlot {
    /// The team of `size` threads, made (or remade, if its size differs) now; `None` for one
    /// thread, or if a helper thread cannot be started (the caller then runs serially).
    pub fn get(&mut self, size: usize) -> Option<&Team> {
        if size <= 1 {
            self.0 = None;
            return None;
        }
        if self.0.as_ref().is_none_or(|t| t.size() != size) {
            self.0 = Team::new(size).ok();
        }
        self.0.as_ref()
    }
    /// The team, if one has been made.
    pub fn current(&self) -> Option<&Team> {
        self.0.as_ref()
    }
    /// Take the team out (to run parts that need the world mutably); [`Self::put`] it back.
    pub fn take(&mut self) -> Option<Team> {
        self.0.take()
    }
    pub fn put(&mut self, t: Option<Team>) {
        self.0 = t;
    }
}

/// `f(0)`, ..., `f(parts - 1)` on the threads of `team`, or through rayon without one; the
/// results in part order. `f` must not itself use rayon (a team's helpers are not rayon's
/// threads).
pub fn map_parts<T: Send + Default>(
    team: Option<&Team>,
    parts: usize,
    f: impl Fn(usize) -> T + Sync,
) -> Vec<T> {
    use rayon::prelude::*;
    match team {
        Some(t) => {
            let slots: Vec<Mutex<T>> = (0..parts).map(|_| Default::default()).collect();
            t.run(parts, |k| {
                let r = f(k);
                *slots[k].lock().unwrap_or_else(|e| e.into_inner()) = r;
            });
            slots
                .into_iter()
                .map(|m| m.into_inner().unwrap_or_else(|e| e.into_inner()))
                .collect()
        }
        None => (0..parts).into_par_iter().map(&f).collect(),
    }
}

/// `0..n` cut into contiguous ranges: one a thread of `team`, each boundary a multiple of
/// `align`, or, without a team, ranges of `chunk` (a multiple of `align`) for rayon.
pub fn ranges(
    team: Option<&Team>,
    n: usize,
    align: usize,
    chunk: usize,
) -> Vec<std::ops::Range<usize>> {
    match team {
        Some(t) => split(n, t.size(), align).collect(),
        None => {
            let chunk = chunk.max(1);
            (0..n.div_ceil(chunk))
                .map(|c| c * chunk..((c + 1) * chunk).min(n))
                .collect()
        }
    }
}

/// Run `f` over the [`ranges`] of `0..n` ([`map_parts`]). For passes whose every element is
/// computed on its own, so that the cut does not change a bit.
pub fn for_ranges(
    team: Option<&Team>,
    n: usize,
    align: usize,
    chunk: usize,
    f: impl Fn(std::ops::Range<usize>) + Sync,
) {
    let rs = ranges(team, n, align, chunk);
    map_parts(team, rs.len(), |k| f(rs[k].clone()));
}

/// A slice written by several threads at disjoint indices.
#[derive(Clone, Copy)]
pub struct SharedSlice<T> {
    ptr: *mut T,
    len: usize,
}
// SAFETY: the users write disjoint elements from each thread and read none written by another
unsafe impl<T> Send for SharedSlice<T> {}
unsafe impl<T> Sync for SharedSlice<T> {}
impl<T> SharedSlice<T> {
    pub fn new(s: &mut [T]) -> Self {
        SharedSlice {
            ptr: s.as_mut_ptr(),
            len: s.len(),
        }
    }
    /// Element `i` (bounds-checked).
    ///
    /// # Safety
    /// No other thread touches element `i` while the reference lives.
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn at(&self, i: usize) -> &mut T {
        assert!(i < self.len);
        unsafe { &mut *self.ptr.add(i) }
    }
    /// Elements `r` (bounds-checked).
    ///
    /// # Safety
    /// No other thread touches these elements while the reference lives.
    #[allow(clippy::mut_from_ref)]
    pub unsafe fn range(&self, r: std::ops::Range<usize>) -> &mut [T] {
        assert!(r.start <= r.end && r.end <= self.len);
        unsafe { std::slice::from_raw_parts_mut(self.ptr.add(r.start), r.end - r.start) }
    }
}

/// Split `0..n` into `parts` contiguous ranges, each boundary a multiple of `align`.
pub fn split(n: usize, parts: usize, align: usize) -> impl Iterator<Item = std::ops::Range<usize>> {
    let per = n
        .div_ceil(parts.max(1))
        .next_multiple_of(align.max(1))
        .max(align.max(1));
    (0..parts).map(move |t| (t * per).min(n)..((t + 1) * per).min(n))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicU64;

    #[test]
    fn every_part_runs_once_per_pass() {
        let team = Team::new(3).unwrap();
        let hits: Vec<AtomicU64> = (0..3).map(|_| AtomicU64::new(0)).collect();
        for _ in 0..1000 {
            team.run(3, |t| {
                hits[t].fetch_add(1, Ordering::Relaxed);
            });
        }
        assert!(hits.iter().all(|h| h.load(Ordering::Relaxed) == 1000));
        // after a sleep the helpers wake for the next pass
        std::thread::sleep(SPIN_BEFORE_SLEEP * 4);
        team.run(3, |t| {
            hits[t].fetch_add(1, Ordering::Relaxed);
        });
        assert!(hits.iter().all(|h| h.load(Ordering::Relaxed) == 1001));
        // more parts than threads, and fewer
        for parts in [0, 1, 7, 100] {
            let n: Vec<AtomicU64> = (0..parts).map(|_| AtomicU64::new(0)).collect();
            for _ in 0..50 {
                team.run(parts, |t| {
                    n[t].fetch_add(1, Ordering::Relaxed);
                });
            }
            assert!(n.iter().all(|h| h.load(Ordering::Relaxed) == 50));
        }
        // part 0 always runs on the calling thread
        let caller = std::thread::current().id();
        let elsewhere = AtomicU64::new(0);
        for _ in 0..200 {
            team.run(3, |t| {
                if t == 0 && std::thread::current().id() != caller {
                    elsewhere.fetch_add(1, Ordering::Relaxed);
                }
            });
        }
        assert_eq!(elsewhere.load(Ordering::Relaxed), 0);
    }

    #[test]
    fn a_helper_panic_reaches_the_caller_and_the_team_survives() {
        let team = Team::new(2).unwrap();
        let r = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            team.run(2, |t| {
                if t == 1 {
                    panic!("part 1");
                }
            })
        }));
        // with the part's own message, which the FMU logs
        let p = r.expect_err("the panic reaches the caller");
        assert_eq!(p.downcast_ref::<&str>(), Some(&"part 1"));
        let n = AtomicU64::new(0);
        team.run(2, |_| {
            n.fetch_add(1, Ordering::Relaxed);
        });
        assert_eq!(n.load(Ordering::Relaxed), 2);
    }

    #[test]
    fn split_covers_the_range_in_aligned_parts() {
        let r: Vec<_> = split(100, 3, 8).collect();
        assert_eq!(r, vec![0..40, 40..80, 80..100]);
        let r: Vec<_> = split(5, 2, 8).collect();
        assert_eq!(r, vec![0..5, 5..5]);
    }
}
