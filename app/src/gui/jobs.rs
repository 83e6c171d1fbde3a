//! Background jobs: each runs on a named thread, reports progress, can be cancelled, and is
//! superseded by a newer request. One [`Slot`] holds at most one running job and one pending
//! request; a request made while a job runs cancels it and waits as the pending one (a newer
//! request replaces an older pending one), so rapid slider moves never pile up threads and
//! the last request always runs. The UI thread only polls.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU32, Ordering};
use std::sync::mpsc::{Receiver, TryRecvError, channel};
use std::time::Instant;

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
            last_secs: 0.0,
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
        let spawned = std::thread::Builder::new()
            .name(format!("waverad-{}", self.name))
            .spawn(move || {
                let r = work(&c2);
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
