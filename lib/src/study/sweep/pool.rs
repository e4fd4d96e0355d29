//! The pool that runs a list of sweep points (for `sweep run`, `reproduce` and `calibrate`):
//! every scene checked first, then the points in parallel, one thread each, each resumable,
//! with a typed list of what failed and what another process runs.

use super::{scene_differences, scene_of, Point};
use crate::jobs::dem::{run_scene, RunOptions};
use crate::output::write_json;
use crate::progress::Progress;
use crate::Result;
use granvdf_dem::scene::Scene;
use std::path::Path;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

/// Builds every point's scene and its initial state (values, time step against the contact
/// stiffness, overlapping spheres) before anything runs; the error names the point.
pub fn check_points(points: &[&Point], rel: &Path) -> Result {
    for p in points {
        let b = scene_of(p, rel)?
            .build()
            .map_err(|e| format!("run `{}`: {e}", p.name))?;
        granvdf_dem::System::new(b.config, &b.spheres, &b.fixed)
            .map_err(|e| format!("run `{}`: {e}", p.name))?;
    }
    Ok(())
}

/// A point whose run failed: its name and the error (also in the point's error.txt).
#[derive(Debug)]
pub struct PointFailure {
    pub name: String,
    pub error: crate::Error,
}

impl std::fmt::Display for PointFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.name, self.error)
    }
}

/// A point another process is running (skipped here): its name and who holds its folder.
#[derive(Clone, Debug, PartialEq)]
pub struct Elsewhere {
    pub name: String,
    pub holder: String,
}

impl std::fmt::Display for Elsewhere {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}: {}", self.name, self.holder)
    }
}

/// What became of the points of one [`run_points`] call.
#[derive(Debug, Default)]
pub struct PointsDone {
    /// The points that failed.
    pub failures: Vec<PointFailure>,
    /// The points another process is running (skipped here).
    pub elsewhere: Vec<Elsewhere>,
}

impl PointsDone {
    /// The failures and the points running elsewhere as one error, for callers that need every
    /// point finished (reproduce, calibrate).
    pub fn all_finished(self) -> Result {
        let mut bad: Vec<String> = self.failures.iter().map(PointFailure::to_string).collect();
        bad.extend(
            self.elsewhere
                .iter()
                .map(|e| format!("{e} (running elsewhere)")),
        );
        if bad.is_empty() {
            return Ok(());
        }
        Err(format!("{} runs failed:\n  {}", bad.len(), bad.join("\n  ")).into())
    }
}

/// Runs `points` into `dir`, `jobs` at a time (one thread each), skipping finished ones and ones
/// another process is running; `progress` counts the runs.
pub fn run_points(
    points: &[&Point],
    rel: &Path,
    dir: &Path,
    jobs: usize,
    progress: &dyn Progress,
) -> Result<PointsDone> {
    std::fs::create_dir_all(dir)?;
    progress.start(points.len() as u64, "runs");
    let next = AtomicUsize::new(0);
    let done = Mutex::new(PointsDone::default());
    std::thread::scope(|s| {
        for _ in 0..jobs.max(1) {
            s.spawn(|| loop {
                let k = next.fetch_add(1, Ordering::Relaxed);
                let Some(p) = points.get(k) else { break };
                let outcome = run_point(p, rel, dir);
                let mut d = done.lock().unwrap();
                match outcome {
                    Ok(PointRun::Ran) => {}
                    Ok(PointRun::Elsewhere(holder)) => d.elsewhere.push(Elsewhere {
                        name: p.name.clone(),
                        holder,
                    }),
                    Err(error) => d.failures.push(PointFailure {
                        name: p.name.clone(),
                        error,
                    }),
                }
                drop(d);
                progress.advance(1);
            });
        }
    });
    progress.finish();
    Ok(done.into_inner().unwrap())
}

/// A point run to its end (now or before), or left to the process that holds its folder.
enum PointRun {
    Ran,
    Elsewhere(String),
}

/// Runs one point unless finished or running elsewhere; resumes it from its checkpoint if
/// interrupted. A failure is also written to the point's error.txt, under its lock.
fn run_point(p: &Point, rel: &Path, dir: &Path) -> Result<PointRun> {
    let d = dir.join(&p.name);
    let _lock = match crate::output::claim_dir(&d) {
        Ok(l) => l,
        Err(crate::output::LockError::Busy(b)) => {
            return Ok(PointRun::Elsewhere(b.holder.describe()))
        }
        Err(e) => return Err(e.into()),
    };
    run_locked_point(p, rel, &d).inspect_err(|e| {
        let _ = std::fs::write(d.join("error.txt"), format!("{}: {e}", p.name));
    })?;
    Ok(PointRun::Ran)
}

/// [`run_point`] in its locked folder `d`.
fn run_locked_point(p: &Point, rel: &Path, d: &Path) -> Result {
    let scene = scene_of(p, rel)?;
    // A folder of this name that ran another scene (an earlier sweep file, other settings) is
    // never reused: the scenes are compared, not the names.
    if let Ok(text) = std::fs::read_to_string(d.join("scene.toml")) {
        let old = Scene::from_toml(&text)
            .map_err(|e| format!("{}: {e}", d.join("scene.toml").display()))?;
        if old != scene {
            return Err(format!(
                "{}: this run was started with another scene ({} differ); remove the folder or use another --out",
                d.display(),
                scene_differences(&old, &scene)
            )
            .into());
        }
    }
    if d.join("summary.json").exists() {
        return Ok(());
    }
    let sets: serde_json::Map<String, serde_json::Value> = p
        .set
        .iter()
        .map(|(k, v)| {
            (
                k.clone(),
                serde_json::to_value(v).unwrap_or(serde_json::Value::Null),
            )
        })
        .collect();
    write_json(
        &d.join("point.json"),
        &serde_json::json!({"name": p.name, "entry": p.entry, "base": p.base, "set": sets}),
    )?;
    // a point with its checkpoint and scene resumes; any other starts afresh
    let fresh = !(d.join("checkpoint.bin").exists() && d.join("scene.toml").exists());
    run_scene(
        d,
        &scene,
        fresh,
        RunOptions {
            threads: Some(1),
            ..Default::default()
        },
        &mut |_| {},
        &mut |_, _| {},
    )?;
    Ok(())
}
