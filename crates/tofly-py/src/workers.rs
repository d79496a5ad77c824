//! Plain threads that outlive their calls, for the optimiser's runs (`waypoints.rs`).
//!
//! Starting a thread per call cost about 40 µs, most of a small plan's time. rayon's pool
//! would avoid that, but a job whose outermost frame is on a rayon worker can be buried
//! there: while it waits in a `join`, the worker takes other queued jobs, another Python
//! thread's whole plan included, and cannot return before that one ends (Ctrl-C then waited
//! for the other thread's plan). So each run gets a thread of its own, an idle one if any.

use std::sync::mpsc::{self, Receiver, Sender};
use std::sync::{Mutex, PoisonError};
use std::time::{Duration, Instant};

/// A run handed to a worker.
pub type Job = Box<dyn FnOnce() + Send + 'static>;

/// Idle workers at most: more than the calls that ran at once leave as they finish.
const MAX_IDLE: usize = 8;

/// How long an idle worker looks for its next job before it sleeps.
const IDLE_SPIN: Duration = Duration::from_micros(200);

/// The idle workers, each by the sender of its queue.
static IDLE: Mutex<Vec<Sender<Job>>> = Mutex::new(Vec::new());

/// Runs `job` on an idle worker, or on a new thread if none is idle.
pub fn run(job: Job) -> std::io::Result<()> {
    let idle = IDLE.lock().unwrap_or_else(PoisonError::into_inner).pop();
    // An idle worker waits on its own queue, whose sender it keeps: the send goes through (and
    // were it refused, the job would come back to a new thread).
    let job = match idle {
        Some(worker) => match worker.send(job) {
            Ok(()) => return Ok(()),
            Err(mpsc::SendError(back)) => back,
        },
        None => job,
    };
    let (queue, jobs) = mpsc::channel::<Job>();
    // The receiver is alive: this cannot fail.
    let _ = queue.send(job);
    std::thread::Builder::new()
        .name("tofly-optimiser".into())
        .spawn(move || serve(queue, jobs))
        .map(|_| ())
}

/// A worker's life: each job, then back to the idle list (or away, if it is full).
fn serve(queue: Sender<Job>, jobs: Receiver<Job>) {
    while let Some(job) = next(&jobs) {
        job();
        let mut idle = IDLE.lock().unwrap_or_else(PoisonError::into_inner);
        if idle.len() >= MAX_IDLE {
            return;
        }
        idle.push(queue.clone());
    }
}

/// The next job: looked for, yielding, for [`IDLE_SPIN`] (a planning loop's next call comes
/// sooner, and waking a sleeping thread took about 25 µs here), then waited for.
fn next(jobs: &Receiver<Job>) -> Option<Job> {
    let began = Instant::now();
    while began.elapsed() < IDLE_SPIN {
        match jobs.try_recv() {
            Ok(job) => return Some(job),
            Err(mpsc::TryRecvError::Empty) => std::thread::yield_now(),
            Err(mpsc::TryRecvError::Disconnected) => return None,
        }
    }
    jobs.recv().ok()
}
