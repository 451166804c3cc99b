//! One time loop for every job.
//!
//! A job (a particle run, a laboratory test's stages) is not a loop of its own: it is a set
//! of hooks that the driver calls at fixed points of every step, top to bottom:
//!
//! 1. `before_forces`: controllers act on the world (the lab's servo-controlled walls, the
//!    specimen generator's radius servo);
//! 2. the step itself, `World::step_with` (forces, breaks, coupling, then `after_forces`,
//!    then integration, finite elements, ledger, walls, neighbours: see `step.rs`);
//! 3. `end_of_step`: measurements, records and outputs of the new level; it says whether
//!    the job goes on, stops (with its status) or has gone unstable (in a split run it sees
//!    the whole world where `reads_particles` says it reads it, and checkpoints always do);
//! 4. a stop asked from outside (Ctrl-C, SIGTERM): a final `checkpoint`, then the stop;
//! 5. `checkpoint`, when `checkpoint_due` says so;
//! 6. `progress`.
//!
//! Jobs differ only by their hooks, so that a new job (a cutting tool's advance, a
//! calibration's series of tests) adds hooks, not another loop.

use crate::math::Dim;
use crate::world::{SimError, World};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;
use std::time::Instant;

/// A request to stop a run from outside it (a signal handler stores into the counter), and
/// why.
#[derive(Clone, Debug, Default)]
pub struct StopRequest(pub Arc<AtomicUsize>);

impl StopRequest {
    pub const NONE: usize = 0;
    /// Ctrl-C (SIGINT).
    pub const INTERRUPT: usize = 1;
    /// A scheduler's or a user's SIGTERM.
    pub const TERMINATE: usize = 2;
    /// The run's status once stopped: "interrupted" or "terminated"; none while running on.
    pub fn status(&self) -> Option<&'static str> {
        match self.0.load(Ordering::Relaxed) {
            Self::NONE => None,
            Self::TERMINATE => Some("terminated"),
            _ => Some("interrupted"),
        }
    }
}

/// What a job says after a step.
#[derive(Debug)]
pub enum Control {
    Continue,
    /// The job is done, with this status.
    Stop(&'static str),
    /// A measurement failed as the step would (the all-particle reference diverged).
    Unstable(SimError),
}

/// The hooks of a job; every one but `end_of_step` does nothing by default.
pub trait Job<D: Dim> {
    /// The job's own errors (writing outputs): they end the run at once.
    type Error;
    /// Whether the job is done before the next step (its length reached).
    fn done(&mut self, _w: &World<D>) -> Option<&'static str> {
        None
    }
    fn before_forces(&mut self, _w: &mut World<D>) {}
    /// The forces at x^n are complete and nothing has moved yet.
    fn after_forces(&mut self, _w: &mut World<D>) {}
    fn end_of_step(&mut self, w: &World<D>) -> Result<Control, Self::Error>;
    /// Whether `end_of_step` after this step reads the particles, pairs or bonds (records,
    /// frames, probes). In a split run the driver then hands it the whole world
    /// (`World::with_whole`, a collective gather); at the other steps it gets the rank's share,
    /// and reads only what every rank holds whole: time, steps, the ledger, the walls'
    /// forces and motions, `bonds_broken`. Always, by default.
    fn reads_particles(&self, _w: &World<D>) -> bool {
        true
    }
    fn checkpoint_due(&self, _w: &World<D>) -> bool {
        false
    }
    /// Writes a checkpoint of the job with the world (the last one, `last`, when stopped
    /// from outside).
    fn checkpoint(&mut self, _w: &World<D>, _last: bool) -> Result<(), Self::Error> {
        Ok(())
    }
    fn progress(&mut self, _w: &World<D>) {}
}

/// The plainest job: `n` more steps, nothing else (the benchmarks, a script's `step(n)`).
pub struct Steps {
    pub until: u64,
}

impl Steps {
    /// `n` steps from the world's current one.
    pub fn more<D: Dim>(w: &World<D>, n: u64) -> Self {
        Self { until: w.steps + n }
    }
}

impl<D: Dim> Job<D> for Steps {
    type Error = std::convert::Infallible;

    fn done(&mut self, w: &World<D>) -> Option<&'static str> {
        (w.steps >= self.until).then_some("completed")
    }

    fn reads_particles(&self, _w: &World<D>) -> bool {
        false
    }

    fn end_of_step(&mut self, _w: &World<D>) -> Result<Control, Self::Error> {
        Ok(Control::Continue)
    }
}

/// Advances `w` by `n` steps through the driver; an instability ends it early.
pub fn advance<D: Dim>(w: &mut World<D>, n: u64) -> Result<(), SimError> {
    let Ok(o) = drive(w, &mut Steps::more(w, n), &StopRequest::default());
    o.failure.map_or(Ok(()), Err)
}

/// How a drive ended.
#[derive(Debug)]
pub struct Outcome {
    pub status: &'static str,
    /// The instability that ended it (status "unstable").
    pub failure: Option<SimError>,
}

/// Steps `w` through the job's hooks until the job is done, stops, goes unstable or is
/// stopped from outside.
pub fn drive<D: Dim, J: Job<D>>(
    w: &mut World<D>,
    job: &mut J,
    stop: &StopRequest,
) -> Result<Outcome, J::Error> {
    let ended = |status| {
        Ok(Outcome {
            status,
            failure: None,
        })
    };
    loop {
        if let Some(status) = job.done(w) {
            return ended(status);
        }
        let t0 = Instant::now();
        job.before_forces(w);
        w.timers.hooks += t0.elapsed();
        let control = match w.step_with(|w| job.after_forces(w)) {
            Ok(()) => {
                let t0 = Instant::now();
                let c = if w.is_split() && job.reads_particles(w) {
                    w.with_whole(|whole| job.end_of_step(whole))
                } else {
                    job.end_of_step(w)
                };
                w.timers.hooks += t0.elapsed();
                c
            }
            Err(e) => Ok(Control::Unstable(e)),
        };
        // a split run's ranks agree on both: a hook failed on one, a stop asked of one
        let (failed_elsewhere, asked) = agree(w, control.is_err(), stop);
        match control? {
            _ if failed_elsewhere => return ended(ELSEWHERE),
            Control::Continue => {}
            Control::Stop(status) => return ended(status),
            Control::Unstable(e) => {
                return Ok(Outcome {
                    status: "unstable",
                    failure: Some(e),
                })
            }
        }
        if let Some(why) = asked {
            let c = checkpoint(w, job, true);
            let (failed_elsewhere, _) = agree(w, c.is_err(), &StopRequest::default());
            c?;
            return ended(if failed_elsewhere { ELSEWHERE } else { why });
        }
        if job.checkpoint_due(w) {
            let c = checkpoint(w, job, false);
            let (failed_elsewhere, _) = agree(w, c.is_err(), &StopRequest::default());
            c?;
            if failed_elsewhere {
                return ended(ELSEWHERE);
            }
        }
        let t0 = Instant::now();
        job.progress(w);
        w.timers.hooks += t0.elapsed();
    }
}

/// The status of a split run's rank whose job went on while another rank's failed (writing
/// its outputs): every rank leaves the loop at the same step, the failed one with its error.
pub const ELSEWHERE: &str = "failed_on_another_rank";

/// Whether another rank's hook failed (this one's did if `failed`), and the stop asked
/// from outside of any rank (a signal may reach one process first): one reduction, so that
/// every rank leaves the loop at the same step. On one process: no, and this one's stop.
fn agree<D: Dim>(w: &World<D>, failed: bool, stop: &StopRequest) -> (bool, Option<&'static str>) {
    let asked = stop.0.load(Ordering::Relaxed);
    if !w.is_split() {
        return (false, stop.status());
    }
    let mut v = [
        failed as i64,
        (asked == StopRequest::INTERRUPT) as i64,
        (asked == StopRequest::TERMINATE) as i64,
    ];
    w.sum_over_ranks(&mut v);
    let why = if v[2] > 0 {
        Some("terminated")
    } else if v[1] > 0 {
        Some("interrupted")
    } else {
        None
    };
    (v[0] > failed as i64, why)
}

/// The job's checkpoint of the world, whole (gathered, in a split run: written once, in the
/// format of one process, it resumes on any number of ranks).
fn checkpoint<D: Dim, J: Job<D>>(
    w: &mut World<D>,
    job: &mut J,
    last: bool,
) -> Result<(), J::Error> {
    w.with_whole(|whole| job.checkpoint(whole, last))
}
