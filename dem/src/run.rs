//! The run loop: one owner of stepping, observers, checkpoints and progress. Observers are called
//! every n steps, never inside the numerics; their state goes into the checkpoints, so a resumed
//! run writes exactly what an uninterrupted one would.

use crate::checkpoint::{Reader, Writer};
use crate::error::DemError;
use crate::system::System;
use std::path::PathBuf;

/// A measurement or output called every `interval()` steps (and at step 0).
pub trait Observer: Send {
    /// Short name, used in checkpoint blobs.
    fn name(&self) -> &'static str;
    /// Call interval in steps (>= 1).
    fn interval(&self) -> u64;
    /// Takes a look at the system.
    fn observe(&mut self, sys: &System) -> Result<(), DemError>;
    /// Flushes files and appends the observer's state for a checkpoint.
    fn save(&mut self, w: &mut Writer) -> Result<(), DemError>;
    /// Restores the state saved by [`Observer::save`] (truncating its files to what they held).
    fn restore(&mut self, r: &mut Reader) -> Result<(), DemError>;
    /// Called once at the end of the run.
    fn finish(&mut self, _sys: &System) -> Result<(), DemError> {
        Ok(())
    }
}

/// Checkpoint policy: every `every` steps to `path`, and at the end.
#[derive(Clone, Debug)]
pub struct CheckpointPlan {
    pub every: u64,
    pub path: PathBuf,
}

/// The loop owner.
pub struct Runner<'a> {
    pub observers: Vec<Box<dyn Observer + 'a>>,
    pub checkpoint: Option<CheckpointPlan>,
}

impl<'a> Runner<'a> {
    /// Writes a checkpoint now.
    pub fn checkpoint_now(&mut self, sys: &System) -> Result<(), DemError> {
        let Some(plan) = &self.checkpoint else { return Ok(()) };
        let mut w = Writer::default();
        w.u64(self.observers.len() as u64);
        for o in self.observers.iter_mut() {
            w.bytes(o.name().as_bytes());
            o.save(&mut w)?;
        }
        sys.write_checkpoint(&plan.path, &w.0)
    }

    /// Restores the system and every observer from the checkpoint file.
    pub fn resume(&mut self, sys: &mut System) -> Result<(), DemError> {
        let Some(plan) = &self.checkpoint else {
            return Err(DemError::Checkpoint("no checkpoint path to resume from".into()));
        };
        let blob = sys.read_checkpoint(&plan.path)?;
        let mut r = Reader::new(&blob);
        let n = r.u64()? as usize;
        if n != self.observers.len() {
            return Err(DemError::Checkpoint(format!("holds {n} observers, this run has {}", self.observers.len())));
        }
        for o in self.observers.iter_mut() {
            let name = r.bytes()?;
            if name != o.name().as_bytes() {
                return Err(DemError::Checkpoint(format!("observer `{}` where `{}` was expected", String::from_utf8_lossy(name), o.name())));
            }
            o.restore(&mut r)?;
        }
        Ok(())
    }

    /// Steps until `sys.steps() == until`, calling observers, checkpointing and reporting progress
    /// (the callback gets the step count about every `progress_every` steps).
    pub fn run(&mut self, sys: &mut System, until: u64, progress_every: u64, progress: &mut dyn FnMut(u64)) -> Result<(), DemError> {
        if sys.steps() == 0 {
            for o in self.observers.iter_mut() {
                o.observe(sys)?;
            }
        }
        while sys.steps() < until {
            sys.step();
            let s = sys.steps();
            for o in self.observers.iter_mut() {
                if s % o.interval() == 0 {
                    o.observe(sys)?;
                }
            }
            if let Some(plan) = &self.checkpoint {
                if s % plan.every == 0 && s < until {
                    self.checkpoint_now(sys)?;
                }
            }
            if s % progress_every == 0 {
                progress(s);
            }
        }
        progress(sys.steps());
        // checkpoint before the observers' closing output (a last snapshot, say), so a resumed
        // run cuts that output off and writes only what an uninterrupted run would
        self.checkpoint_now(sys)?;
        for o in self.observers.iter_mut() {
            o.finish(sys)?;
        }
        Ok(())
    }
}
