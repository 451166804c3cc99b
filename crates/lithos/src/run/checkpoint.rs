//! Checkpoints of a running job and its resumption (`[output] checkpoint_every_steps`,
//! `checkpoint_every_s`, `lithos run CASE --out OUT --resume`).
//!
//! A job checkpoints its whole evolving state (the world's, its outputs' and its
//! controllers') at the end of a step, after that step's outputs. A resumed job builds its
//! model from the case as a fresh run does, puts the newest checkpoint's state into it, and
//! steps on: every output it writes from there is the byte of the uninterrupted run's.

use super::{RunError, RunOptions};
use crate::io::case::CaseFile;
use crate::io::checkpoint;
use serde::{de::DeserializeOwned, Serialize};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// When a job writes its checkpoints, and what they cost.
pub(crate) struct Checkpoints {
    dir: PathBuf,
    every_steps: Option<u64>,
    every_s: Option<f64>,
    last: Instant,
    dimension: usize,
    job: String,
    /// Checkpoints written by this process, their last size and their total write time.
    pub written: u64,
    pub last_bytes: usize,
    pub write_time: Duration,
}

impl Checkpoints {
    pub fn new(cf: &CaseFile, opts: &RunOptions, dimension: usize) -> Result<Self, RunError> {
        let o = &cf.case.output;
        if o.checkpoint_every_steps == Some(0) {
            return Err(cf
                .err(
                    "output.checkpoint_every_steps",
                    "is 0; give a number of steps of at least 1, or leave the key out",
                )
                .into());
        }
        Ok(Self {
            dir: checkpoint::dir_of(&opts.out_dir),
            every_steps: o.checkpoint_every_steps,
            every_s: o.checkpoint_every_s.map(|s| s.get()),
            last: Instant::now(),
            dimension,
            job: cf.case.job.name().to_string(),
            written: 0,
            last_bytes: 0,
            write_time: Duration::ZERO,
        })
    }

    /// Whether the end of `step` is a checkpoint's time.
    pub fn due(&self, step: u64) -> bool {
        self.every_steps.is_some_and(|k| step.is_multiple_of(k))
            || self
                .every_s
                .is_some_and(|s| self.last.elapsed().as_secs_f64() >= s)
    }

    /// Writes a checkpoint of `body` at the end of `step`.
    pub fn write<T: Serialize>(&mut self, step: u64, body: &T) -> Result<(), RunError> {
        let t0 = Instant::now();
        let header = checkpoint::header(self.dimension, &self.job, step);
        let (_, bytes) = checkpoint::write(&self.dir, &header, body)?;
        self.written += 1;
        self.last_bytes = bytes;
        self.write_time += t0.elapsed();
        self.last = Instant::now();
        Ok(())
    }

    /// The state of the newest checkpoint in the output folder.
    pub fn resume<T: DeserializeOwned>(&self) -> Result<T, RunError> {
        let (_, body) = checkpoint::read_newest(&self.dir, self.dimension as u32, &self.job)?;
        Ok(body)
    }
}
