//! Work on a thread whose result the window polls each frame: opening a file, a rebake, the
//! platform's file dialog, an autosave. One type for all of them, so each gets the same
//! answers to the same questions (is it done, how far is it, did its thread die, when did it
//! start) and none can be forgotten on a dropped channel.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Receiver, Sender, TryRecvError};
use std::sync::Arc;
use std::time::Instant;

/// What a job's thread sends: progress notes, then its result.
enum Message<T> {
    Step(String),
    Done(T),
}

/// Progress a job reports from its thread.
#[derive(Clone)]
pub struct Progress<T> {
    tx: Sender<Message<T>>,
    cancel: Arc<AtomicBool>,
}

impl<T> Progress<T> {
    /// Notes the step the job is in (shown while it runs).
    pub fn step(&self, step: &str) {
        let _ = self.tx.send(Message::Step(step.to_string()));
    }

    /// Whether the window asked the job to stop ([`Background::cancel`]): a job that can
    /// stop checks it between its steps and returns without finishing its work.
    pub fn cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }
}

/// What polling a job found.
#[derive(Debug, PartialEq)]
pub enum Poll<T> {
    /// Still running.
    Running,
    /// Finished with this result.
    Done(T),
    /// Its thread ended without a result (it panicked).
    Lost,
}

/// A job running on its own thread.
pub struct Background<T> {
    rx: Receiver<Message<T>>,
    started: Instant,
    step: String,
    cancel: Arc<AtomicBool>,
}

impl<T: Send + 'static> Background<T> {
    /// Runs `work` on a new thread; it may report progress through its argument.
    pub fn spawn(work: impl FnOnce(&Progress<T>) -> T + Send + 'static) -> Background<T> {
        let (tx, rx) = channel();
        let cancel = Arc::new(AtomicBool::new(false));
        let progress = Progress {
            tx,
            cancel: cancel.clone(),
        };
        std::thread::spawn(move || {
            let result = work(&progress);
            let _ = progress.tx.send(Message::Done(result));
        });
        Background {
            rx,
            started: Instant::now(),
            step: String::new(),
            cancel,
        }
    }
}

impl<T> std::fmt::Debug for Background<T> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Background")
            .field("step", &self.step)
            .field("seconds", &self.seconds())
            .finish()
    }
}

impl<T> Background<T> {
    /// Takes the progress notes sent so far and the result if it has come.
    pub fn poll(&mut self) -> Poll<T> {
        loop {
            match self.rx.try_recv() {
                Ok(Message::Step(s)) => self.step = s,
                Ok(Message::Done(t)) => return Poll::Done(t),
                Err(TryRecvError::Empty) => return Poll::Running,
                Err(TryRecvError::Disconnected) => return Poll::Lost,
            }
        }
    }

    /// Waits for the result (None: the thread died).
    pub fn wait(self) -> Option<T> {
        loop {
            match self.rx.recv() {
                Ok(Message::Step(_)) => {}
                Ok(Message::Done(t)) => return Some(t),
                Err(_) => return None,
            }
        }
    }

    /// Asks the job to stop (it sees [`Progress::cancelled`]).
    pub fn cancel(&self) {
        self.cancel.store(true, Ordering::Relaxed);
    }

    /// Whether [`Background::cancel`] was called.
    pub fn is_cancelled(&self) -> bool {
        self.cancel.load(Ordering::Relaxed)
    }

    /// Seconds since it started.
    pub fn seconds(&self) -> f64 {
        self.started.elapsed().as_secs_f64()
    }

    /// The last step it reported ("" before the first).
    pub fn step(&self) -> &str {
        &self.step
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_job_reports_its_steps_then_its_result() {
        let (go_tx, go_rx) = channel::<()>();
        let mut job = Background::spawn(move |p| {
            p.step("first");
            go_rx.recv().unwrap();
            41 + 1
        });
        // the step arrives while the job waits
        while job.step() != "first" {
            assert_eq!(job.poll(), Poll::Running);
            std::thread::yield_now();
        }
        go_tx.send(()).unwrap();
        let result = loop {
            match job.poll() {
                Poll::Running => std::thread::yield_now(),
                other => break other,
            }
        };
        assert_eq!(result, Poll::Done(42));
    }

    #[test]
    fn a_job_whose_thread_dies_is_lost_not_pending_forever() {
        let mut job: Background<u32> = Background::spawn(|_| panic!("boom"));
        let result = loop {
            match job.poll() {
                Poll::Running => std::thread::yield_now(),
                other => break other,
            }
        };
        assert_eq!(result, Poll::Lost);
        let job: Background<u32> = Background::spawn(|_| panic!("boom"));
        assert_eq!(job.wait(), None);
    }
}
