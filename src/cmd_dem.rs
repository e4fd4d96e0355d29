//! `granvdf dem ...`, `granvdf scene ...`, `granvdf bench dem`.

use crate::output::CliResult;
use clap::{Args, Subcommand};
use granvdf_dem::presets;
use granvdf_dem::scene::{Scene, ScatterSpec};
use granvdf_dem::System;
use std::time::Instant;

#[derive(Subcommand)]
pub enum DemCmd {
    /// Run a scene.
    Run,
}

#[derive(Subcommand)]
pub enum SceneCmd {
    /// Print a preset as TOML.
    Show,
}

/// `granvdf bench dem`: builds the letter's bed and times it from rest.
#[derive(Args)]
pub struct BenchDemArgs {
    /// A preset or scene file to time instead of the generated bed.
    #[arg(long)]
    preset: Option<String>,
    /// Mobile spheres N.
    #[arg(long, default_value_t = 1000)]
    particles: usize,
    /// Area fraction Psi of the mobile spheres.
    #[arg(long, default_value_t = 0.065)]
    area_fraction: f64,
    /// Projected area fraction of the scatterers (0: none).
    #[arg(long, default_value_t = 0.21)]
    scatterers: f64,
    /// Steps to time.
    #[arg(long, default_value_t = 20_000)]
    steps: u64,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Turn off the spatial sort of the spheres in memory (to measure what it buys).
    #[arg(long)]
    no_sort: bool,
}

/// Loads a scene from a preset name or a TOML file.
pub fn load_scene(what: &str) -> CliResult<Scene> {
    if let Some(s) = presets::preset(what) {
        return Ok(s);
    }
    if what.starts_with("paper/") {
        return Err(format!("unknown preset `{what}`; the presets are:\n  {}", presets::names().join("\n  ")).into());
    }
    let text = std::fs::read_to_string(what).map_err(|e| format!("{what}: {e} (give a scene file or a preset: {})", presets::names().join(", ")))?;
    Ok(Scene::from_toml(&text).map_err(|e| format!("{what}: {e}"))?)
}

/// Runs `f` on a rayon pool of `threads` workers (default: every core), the caller being one of
/// them, so a one-thread run has no hand-over between threads. Returns the thread count too.
pub fn with_threads<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> CliResult<(usize, T)> {
    let n = threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if n == 0 {
        return Err("--threads must be at least 1".into());
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build().map_err(|e| format!("thread pool: {e}"))?;
    Ok((n, pool.install(f)))
}

pub fn bench(a: BenchDemArgs) -> CliResult {
    let scene = match &a.preset {
        Some(p) => load_scene(p)?,
        None => {
            let mut s = presets::bed("bench", a.particles, 100.0 * a.area_fraction);
            s.scatterers = (a.scatterers > 0.0).then(|| ScatterSpec { fraction: a.scatterers, ..s.scatterers.clone().unwrap() });
            s
        }
    };
    let mut built = scene.build()?;
    built.config.spatial_sort = !a.no_sort;
    let mut sys = System::new(built.config, &built.spheres, &built.fixed)?;
    let (threads, secs) = with_threads(a.threads, || {
        let t0 = Instant::now();
        sys.run(a.steps);
        t0.elapsed().as_secs_f64()
    })?;
    let sps = a.steps as f64 / secs;
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    let line = serde_json::json!({
        "bench": "dem",
        "scene": built.name,
        "particles": sys.len(),
        "fixed_spheres": built.fixed.len(),
        "steps": a.steps,
        "threads": threads,
        "cores": cores,
        "wall_seconds": secs,
        "steps_per_second": sps,
        "particle_steps_per_second": sps * sys.len() as f64,
        "neighbor_rebuilds": sys.counters().neighbor_rebuilds,
        "spatial_sort": !a.no_sort,
    });
    println!("{line}");
    Ok(())
}

pub fn default_run() -> CliResult {
    Err("not implemented yet".into())
}
pub fn run(_c: DemCmd) -> CliResult {
    Err("not implemented yet".into())
}
pub fn scene(_c: SceneCmd) -> CliResult {
    Err("not implemented yet".into())
}
