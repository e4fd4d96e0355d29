//! The run loop: one owner of stepping, observers, checkpoints and progress. Observers are called
//! every n steps, never inside the numerics; their state goes into the checkpoints, so a resumed
//! run writes exactly what an uninterrupted one would.

use crate::checkpoint::{commit_temporary, write_temporary, Reader, Writer};
use crate::error::DemError;
use crate::health::Health;
use crate::system::System;
use crate::Real;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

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
    /// Whether the observer asks the run to end here (an absorbed bed, say): the loop then ends
    /// as if it had reached its last step, checkpoint and closing outputs included.
    fn done(&self) -> bool {
        false
    }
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

/// Moments of the run loop that a caller can watch (to report, or, in tests, to stop the process
/// at an exact place).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Stage {
    /// A checkpoint's temporary file is written and synced, not yet renamed over the old one.
    CheckpointWritten,
    /// A checkpoint is in place.
    CheckpointDone,
    /// Observer `k` (in order) has written its closing output.
    Finished(usize),
}

/// Steps between two health checks (blow-up detection), besides the one before each checkpoint.
pub const HEALTH_EVERY: u64 = 500;

/// Why a checkpoint of the same scene but other output settings is refused.
const PLAN_DIFFERS: &str = "written with other output or measurement settings (sampling, energy, dump or checkpoint interval, phase bins, window start or seed); restore the scene.toml the run started with";

/// The loop owner.
pub struct Runner<'a> {
    /// The observers, borrowed: the caller keeps them and reads their results after the run.
    pub observers: Vec<&'a mut dyn Observer>,
    pub checkpoint: Option<CheckpointPlan>,
    /// Blow-up detection state (saved in checkpoints).
    pub health: Health,
    /// Called at each [`Stage`].
    pub on_stage: Option<Box<dyn FnMut(Stage) + Send + 'a>>,
    /// Restored from a checkpoint (whose step-0 observations are already made).
    resumed: bool,
    /// A fingerprint of what the caller's observers were set up with (intervals, window, seed):
    /// saved in checkpoints, and a resume with another one is refused.
    pub plan_tag: u64,
    /// Set (by a signal handler, say) to stop the run: it writes a checkpoint at the current step
    /// and returns [`DemError::Interrupted`].
    pub stop: Option<&'a AtomicBool>,
}

impl<'a> Runner<'a> {
    /// A runner with these observers and checkpoint policy.
    pub fn new(observers: Vec<&'a mut dyn Observer>, checkpoint: Option<CheckpointPlan>) -> Self {
        Runner {
            observers,
            checkpoint,
            health: Health::default(),
            on_stage: None,
            resumed: false,
            plan_tag: 0,
            stop: None,
        }
    }

    fn stage(&mut self, s: Stage) {
        if let Some(f) = self.on_stage.as_mut() {
            f(s);
        }
    }

    /// Writes a checkpoint now (after a health check: a bad state never reaches a checkpoint).
    pub fn checkpoint_now(&mut self, sys: &System) -> Result<(), DemError> {
        let Some(plan) = self.checkpoint.clone() else {
            return Ok(());
        };
        self.health.check(sys)?;
        let mut w = Writer::default();
        w.u64(self.observers.len() as u64);
        for o in self.observers.iter_mut() {
            w.bytes(o.name().as_bytes());
            o.save(&mut w)?;
        }
        w.f64(self.health.undriven_min_energy.unwrap_or(f64::NAN));
        w.u64(self.plan_tag);
        let tmp = write_temporary(&plan.path, &sys.checkpoint_bytes(&w.0))?;
        self.stage(Stage::CheckpointWritten);
        commit_temporary(&tmp, &plan.path)?;
        self.stage(Stage::CheckpointDone);
        Ok(())
    }

    /// Restores the system and every observer from the checkpoint file. Nothing on disk changes
    /// here: the observers' files are cut back to the checkpoint at their first write.
    pub fn resume(&mut self, sys: &mut System) -> Result<(), DemError> {
        let Some(plan) = &self.checkpoint else {
            return Err(DemError::Checkpoint(
                "no checkpoint path to resume from".into(),
            ));
        };
        let blob = sys.read_checkpoint(&plan.path)?;
        // the plan tag closes the blob: settings that differ are named before any observer
        // reads state laid out for other settings
        let tag = blob
            .len()
            .checked_sub(8)
            .map(|k| u64::from_le_bytes(blob[k..].try_into().expect("8 bytes")));
        if tag.is_some_and(|t| t != self.plan_tag) {
            return Err(DemError::Checkpoint(PLAN_DIFFERS.into()));
        }
        let mut r = Reader::new(&blob);
        let n = r.u64()?;
        if n != self.observers.len() as u64 {
            return Err(DemError::Checkpoint(format!(
                "holds {n} observers, this run has {}",
                self.observers.len()
            )));
        }
        for o in self.observers.iter_mut() {
            let name = r.bytes()?;
            if name != o.name().as_bytes() {
                return Err(DemError::Checkpoint(format!(
                    "observer `{}` where `{}` was expected",
                    String::from_utf8_lossy(name),
                    o.name()
                )));
            }
            o.restore(&mut r)?;
        }
        let e = r.f64()?;
        if r.u64()? != self.plan_tag {
            return Err(DemError::Checkpoint(PLAN_DIFFERS.into()));
        }
        if r.remaining() != 0 {
            return Err(DemError::Checkpoint(format!(
                "file is damaged: {} bytes after the observers' state",
                r.remaining()
            )));
        }
        self.health.undriven_min_energy = (!e.is_nan()).then_some(e);
        self.resumed = true;
        Ok(())
    }

    /// Steps until `sys.steps() == until` (or an observer is [`Observer::done`]), calling observers, checking for blow-ups,
    /// checkpointing (also at step 0, so a run folder always holds one) and reporting progress
    /// (the callback gets the step count and the horizontal temperature m <v_x^2>, m g d, about
    /// every `progress_every` steps).
    pub fn run(
        &mut self,
        sys: &mut System,
        until: u64,
        progress_every: u64,
        progress: &mut dyn FnMut(u64, Real),
    ) -> Result<(), DemError> {
        if sys.steps() == 0 && !self.resumed {
            for o in self.observers.iter_mut() {
                o.observe(sys)?;
            }
            if until > 0 {
                self.checkpoint_now(sys)?;
            }
        }
        while sys.steps() < until {
            if self.observers.iter().any(|o| o.done()) {
                break;
            }
            // step in blocks up to the next step where something happens (an observer, a health
            // check, a checkpoint, progress, the end), so the engine's team of threads runs a
            // block, not a step, per parallel region; every event falls on the same step as if
            // stepping one at a time
            let s0 = sys.steps();
            let next = |every: u64| (s0 / every.max(1) + 1).saturating_mul(every.max(1));
            let mut target = until.min(next(HEALTH_EVERY)).min(next(progress_every));
            for o in &self.observers {
                target = target.min(next(o.interval()));
            }
            if let Some(plan) = &self.checkpoint {
                target = target.min(next(plan.every));
            }
            sys.run(target - s0);
            let s = sys.steps();
            for o in self.observers.iter_mut() {
                if s.is_multiple_of(o.interval()) {
                    o.observe(sys)?;
                }
            }
            if s.is_multiple_of(HEALTH_EVERY) {
                self.health.check(sys)?;
            }
            if let Some(plan) = &self.checkpoint {
                if s.is_multiple_of(plan.every) && s < until {
                    self.checkpoint_now(sys)?;
                }
            }
            if s.is_multiple_of(progress_every) {
                progress(s, temperature_h(sys));
            }
            if self.stop.is_some_and(|f| f.load(Ordering::Relaxed)) && s < until {
                self.checkpoint_now(sys)?;
                return Err(DemError::Interrupted { step: s });
            }
        }
        progress(sys.steps(), temperature_h(sys));
        // checkpoint before the observers' closing output (a last snapshot, say), so a resumed
        // run cuts that output off and writes only what an uninterrupted run would
        self.checkpoint_now(sys)?;
        for k in 0..self.observers.len() {
            self.observers[k].finish(sys)?;
            self.stage(Stage::Finished(k));
        }
        Ok(())
    }
}

/// The horizontal temperature m <v_x^2> (x and y pooled) of the mobile spheres, m g d.
fn temperature_h(sys: &System) -> Real {
    let (mut sum, mut n) = (0.0, 0usize);
    sys.for_each_sphere(|id, _, v, _, _| {
        sum += sys.mass(id) * (v.x * v.x + v.y * v.y);
        n += 2;
    });
    sum / n.max(1) as Real
}
