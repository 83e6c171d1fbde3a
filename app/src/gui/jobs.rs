//! Background jobs: each runs on a named thread, reports progress, can be cancelled, and is
//! superseded by a newer request. One [`Slot`] holds at most one running job and one pending
//! request; a request made while a job runs cancels it and waits as the pending one (a newer
//! request replaces an older pending one), so rapid slider moves never pile up threads and
//! the last request always runs. The UI thread only polls.
//!
//! Background slots ([`Slot::background`]: the exact pass, the preview) run at a lower
//! scheduling priority, their parallel work on a pool of their own per [`Priority`]
//! ([`background_pool`]), so the live path of a threshold change keeps the cores on rayon's
//! global pool, and the exact pass lands before the preview takes the rest.

use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError, channel};
use std::sync::{Arc, OnceLock};
use std::time::Instant;

/// How a background job yields to the live path.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Priority {
    /// Figures the panel waits for (the exact pass): Linux niceness 8 (the live path keeps
    /// about 83 % of a core it shares with it, and the refinement about 86 % against the
    /// preview: the scheduler's weights for niceness 0, 8 and 15 are 1024, 215 and 36).
    Refine,
    /// Work that runs as long as it is shown (the progressive preview): niceness 15.
    Preview,
}

impl Priority {
    fn nice(self) -> i32 {
        match self {
            Priority::Refine => 8,
            Priority::Preview => 15,
        }
    }
}

/// Lowers the calling thread's scheduling priority to `p`'s niceness (Linux `setpriority`
/// on the thread; elsewhere nothing). A failure leaves it as it was.
pub fn lower_priority(p: Priority) {
    #[cfg(target_os = "linux")]
    {
        let _ = rustix::process::setpriority_process(Some(rustix::thread::gettid()), p.nice());
    }
    #[cfg(not(target_os = "linux"))]
    let _ = p;
}

/// The thread pool of `p`'s background jobs, its threads at that priority; None when no
/// pool could be started (the jobs then use rayon's global pool).
pub fn background_pool(p: Priority) -> Option<&'static rayon::ThreadPool> {
    static POOLS: [OnceLock<Option<rayon::ThreadPool>>; 2] = [OnceLock::new(), OnceLock::new()];
    POOLS[p as usize]
        .get_or_init(|| {
            rayon::ThreadPoolBuilder::new()
                .thread_name(move |i| format!("waverad-{p:?}-{i}").to_lowercase())
                .start_handler(move |_| lower_priority(p))
                .build()
                .ok()
        })
        .as_ref()
}

/// What a running job sees: its cancel flag and its progress counter.
#[derive(Clone)]
pub struct JobCtx {
    cancel: Arc<AtomicBool>,
    progress: Arc<AtomicU32>,
}

impl JobCtx {
    /// Whether the job was cancelled or superseded (check between steps and return early).
    #[must_use]
    pub fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }

    /// Sets the progress, 0..=1.
    pub fn set_progress(&self, p: f32) {
        self.progress
            .store((p.clamp(0.0, 1.0) * 1e6) as u32, Ordering::Relaxed);
    }
}

type Work<T> = Box<dyn FnOnce(&JobCtx) -> Option<anyhow::Result<T>> + Send>;

struct Running<T> {
    rx: Receiver<Option<anyhow::Result<T>>>,
    ctx: JobCtx,
    started: Instant,
}

/// One job slot (see the module docs).
pub struct Slot<T> {
    name: &'static str,
    running: Option<Running<T>>,
    pending: Option<Work<T>>,
    repaint: Option<egui::Context>,
    background: Option<Priority>,
    /// Seconds the last finished job took.
    pub last_secs: f64,
}

impl<T: Send + 'static> Slot<T> {
    /// An empty slot whose threads are named `waverad-NAME`; finished jobs ask `repaint` for
    /// a new frame.
    #[must_use]
    pub fn new(name: &'static str, repaint: Option<egui::Context>) -> Slot<T> {
        Slot {
            name,
            running: None,
            pending: None,
            repaint,
            background: None,
            last_secs: 0.0,
        }
    }

    /// [`Slot::new`] for background work: its jobs run at priority `p`, their parallel work
    /// on its [`background_pool`].
    #[must_use]
    pub fn background(name: &'static str, p: Priority, repaint: Option<egui::Context>) -> Slot<T> {
        Slot {
            background: Some(p),
            ..Slot::new(name, repaint)
        }
    }

    /// Requests a job: runs it now when the slot is idle, else cancels the running one and
    /// keeps this as the pending request (replacing an older pending one). A job returns
    /// `None` when it saw its cancel flag.
    pub fn request(
        &mut self,
        work: impl FnOnce(&JobCtx) -> Option<anyhow::Result<T>> + Send + 'static,
    ) {
        if let Some(r) = &self.running {
            r.ctx.cancel.store(true, Ordering::Relaxed);
            self.pending = Some(Box::new(work));
        } else {
            self.spawn(Box::new(work));
        }
    }

    /// Cancels the running job and drops the pending one.
    pub fn cancel(&mut self) {
        self.pending = None;
        if let Some(r) = &self.running {
            r.ctx.cancel.store(true, Ordering::Relaxed);
        }
    }

    fn spawn(&mut self, work: Work<T>) {
        let (tx, rx) = channel();
        let ctx = JobCtx {
            cancel: Arc::new(AtomicBool::new(false)),
            progress: Arc::new(AtomicU32::new(0)),
        };
        let c2 = ctx.clone();
        let repaint = self.repaint.clone();
        let background = self.background;
        let spawned = std::thread::Builder::new()
            .name(format!("waverad-{}", self.name))
            .spawn(move || {
                let r = match background.and_then(|p| Some((p, background_pool(p)?))) {
                    Some((p, pool)) => {
                        lower_priority(p);
                        pool.install(|| work(&c2))
                    }
                    None => work(&c2),
                };
                let _ = tx.send(r);
                if let Some(ctx) = repaint {
                    ctx.request_repaint();
                }
            });
        match spawned {
            Ok(_) => {
                self.running = Some(Running {
                    rx,
                    ctx,
                    started: Instant::now(),
                })
            }
            Err(e) => {
                // No thread: report it as the job's result at the next poll.
                let (tx, rx) = channel();
                let _ = tx.send(Some(Err(anyhow::anyhow!(
                    "cannot start a worker thread: {e}"
                ))));
                self.running = Some(Running {
                    rx,
                    ctx,
                    started: Instant::now(),
                });
            }
        }
    }

    /// Collects a finished job's result (None while running, when idle, or when the finished
    /// job was cancelled) and starts the pending request.
    pub fn poll(&mut self) -> Option<anyhow::Result<T>> {
        let r = self.running.as_ref()?;
        let got = match r.rx.try_recv() {
            Ok(v) => v,
            Err(TryRecvError::Empty) => return None,
            Err(TryRecvError::Disconnected) => Some(Err(anyhow::anyhow!(
                "the {} job stopped without a result (a bug: see the log)",
                self.name
            ))),
        };
        let cancelled = r.ctx.cancelled();
        self.last_secs = r.started.elapsed().as_secs_f64();
        self.running = None;
        if let Some(w) = self.pending.take() {
            self.spawn(w);
        }
        if cancelled { None } else { got }
    }

    /// Whether a job runs or waits.
    #[must_use]
    pub fn busy(&self) -> bool {
        self.running.is_some() || self.pending.is_some()
    }

    /// Progress of the running job, 0..=1, and its elapsed seconds.
    #[must_use]
    pub fn progress(&self) -> Option<(f32, f64)> {
        self.running.as_ref().map(|r| {
            (
                r.ctx.progress.load(Ordering::Relaxed) as f32 / 1e6,
                r.started.elapsed().as_secs_f64(),
            )
        })
    }

    /// Waits for the running and pending jobs and returns the last result (tests only; the
    /// UI never waits).
    #[cfg(test)]
    pub fn wait(&mut self) -> Option<anyhow::Result<T>> {
        let mut last = None;
        while self.busy() {
            match self.poll() {
                Some(r) => last = Some(r),
                None => std::thread::sleep(std::time::Duration::from_millis(1)),
            }
        }
        last
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::sync::atomic::AtomicUsize;

    #[test]
    fn newer_requests_supersede_and_the_last_one_runs() {
        let mut slot: Slot<usize> = Slot::new("test", None);
        let started = Arc::new(AtomicUsize::new(0));
        for i in 0..20 {
            let s = started.clone();
            slot.request(move |ctx| {
                s.fetch_add(1, Ordering::SeqCst);
                for _ in 0..50 {
                    if ctx.cancelled() {
                        return None;
                    }
                    std::thread::sleep(std::time::Duration::from_millis(1));
                }
                Some(Ok(i))
            });
        }
        let last = slot.wait().unwrap().unwrap();
        assert_eq!(last, 19);
        // The first ran (and was cancelled), the middle ones were replaced while pending.
        assert_eq!(started.load(Ordering::SeqCst), 2);
        assert!(!slot.busy());
    }

    #[test]
    fn background_jobs_run_their_parallel_work_on_the_background_pool() {
        use rayon::prelude::*;
        let mut slot: Slot<(bool, u64)> = Slot::background("test", Priority::Refine, None);
        slot.request(|_| {
            // The work runs inside the pool's `install`: on one of its threads.
            let inside = background_pool(Priority::Refine)
                .is_some_and(|p| p.current_thread_index().is_some());
            let sum = (0..1000u64).into_par_iter().sum();
            Some(Ok((inside, sum)))
        });
        let (inside, sum) = slot.wait().unwrap().unwrap();
        assert!(inside);
        assert_eq!(sum, 499_500);
    }

    #[test]
    fn errors_come_back_and_cancel_drops_results() {
        let mut slot: Slot<u8> = Slot::new("test", None);
        slot.request(|_| Some(Err(anyhow::anyhow!("broken input"))));
        let e = slot.wait().unwrap().unwrap_err();
        assert_eq!(e.to_string(), "broken input");
        slot.request(|ctx| {
            while !ctx.cancelled() {
                std::thread::yield_now();
            }
            Some(Ok(1))
        });
        slot.cancel();
        assert!(slot.wait().is_none());
    }
}
