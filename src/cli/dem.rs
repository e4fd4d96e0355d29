//! `granvdf dem ...`, `granvdf scene ...`, `granvdf bench dem`.

use crate::analysis::stream::EnergyCsv;
use crate::analysis::{Measure, MeasureConfig};
use crate::interop::dump::LammpsDump;
use crate::output::{ensure_dir, progress_bar, write_atomic, write_json, CliResult};
use clap::{Args, Subcommand};
use granvdf_dem::presets;
use granvdf_dem::run::{CheckpointPlan, Observer, Runner, Stage};
use granvdf_dem::scene::{Built, RunSpec, ScatterSpec, Scene};
use granvdf_dem::System;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Instant;

#[derive(Subcommand)]
pub enum DemCmd {
    /// Run a scene (a preset name such as paper/steady-1000-6.5, or a TOML file) into --out DIR,
    /// or continue one with --resume DIR.
    Run(RunArgs),
    /// List the presets.
    Presets,
}

#[derive(Args)]
#[command(allow_negative_numbers = true)]
pub struct RunArgs {
    /// Preset name or scene file (omit with --resume).
    scene: Option<String>,
    /// Output folder (summary.json, energy.csv, dump.lammpstrj, checkpoint.bin, scene.toml).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Continue the run in this folder from its checkpoint.
    #[arg(long)]
    resume: Option<PathBuf>,
    /// Worker threads (default: all cores); results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Override the run length in drive cycles.
    #[arg(long)]
    cycles: Option<f64>,
    /// Override the run length in steps (total, counted from the start).
    #[arg(long)]
    steps: Option<u64>,
    /// Override the number of mobile spheres (the area fraction is kept, so the box shrinks).
    #[arg(long)]
    particles: Option<usize>,
    /// Override the seed.
    #[arg(long)]
    seed: Option<u64>,
}

#[derive(Subcommand)]
pub enum SceneCmd {
    /// Print a preset (or a scene file, resolved) as TOML, to edit and run.
    Show {
        /// Preset name (see `granvdf dem presets`) or scene file.
        preset: String,
    },
}

/// `granvdf bench dem`: builds the letter's bed and times it from rest.
#[derive(Args)]
#[command(allow_negative_numbers = true)]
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
    if what.starts_with("paper/") || what.starts_with("lowfriction/") {
        return Err(format!(
            "unknown preset `{what}`; the presets are:\n  {}",
            presets::names().join("\n  ")
        )
        .into());
    }
    let text = std::fs::read_to_string(what).map_err(|e| {
        format!(
            "{what}: {e} (give a scene file or a preset: {})",
            presets::names().join(", ")
        )
    })?;
    Ok(Scene::from_toml(&text).map_err(|e| format!("{what}: {e}"))?)
}

/// Most worker threads `--threads` accepts.
pub const MAX_THREADS: usize = 1024;

/// A rayon pool of `threads` workers (default: every core) and its size; refuses 0 and absurd
/// counts, so callers check it before they write anything.
pub fn thread_pool(threads: Option<usize>) -> CliResult<(usize, rayon::ThreadPool)> {
    let n = threads.unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    if !(1..=MAX_THREADS).contains(&n) {
        return Err(format!("--threads = {n} is out of range: must be in [1, {MAX_THREADS}] (omit it to use every core)").into());
    }
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .map_err(|e| format!("thread pool: {e}"))?;
    Ok((n, pool))
}

/// Runs `f` on a rayon pool of `threads` workers (default: every core), the caller being one of
/// them, so a one-thread run has no hand-over between threads. Returns the thread count too.
pub fn with_threads<T: Send>(
    threads: Option<usize>,
    f: impl FnOnce() -> T + Send,
) -> CliResult<(usize, T)> {
    let (n, pool) = thread_pool(threads)?;
    Ok((n, pool.install(f)))
}

pub fn bench(a: BenchDemArgs) -> CliResult {
    let scene = match &a.preset {
        Some(p) => load_scene(p)?,
        None => {
            let mut s = presets::bed("bench", a.particles, 100.0 * a.area_fraction);
            s.scatterers = (a.scatterers > 0.0).then(|| ScatterSpec {
                fraction: a.scatterers,
                ..s.scatterers.clone().unwrap()
            });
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

/// Applies the command-line overrides `--particles`, `--cycles` and `--seed` to a scene.
pub fn apply_overrides(
    scene: &mut Scene,
    particles: Option<usize>,
    cycles: Option<f64>,
    seed: Option<u64>,
) -> CliResult {
    if let Some(n) = particles {
        let p = scene
            .particles
            .as_mut()
            .ok_or("--particles needs a scene with a [particles] table")?;
        if n == 0 {
            return Err("--particles must be at least 1".into());
        }
        p.count = n;
    }
    if let Some(c) = cycles {
        if !(c > 0.0) {
            return Err(format!("--cycles = {c} must be > 0").into());
        }
        scene.set_cycles(c);
    }
    if let Some(s) = seed {
        scene.seed = Some(s);
    }
    Ok(())
}

/// The measurement settings of a built scene.
pub fn measure_config(b: &Built) -> MeasureConfig {
    let d = b.config.container.drive;
    let moving = d.amplitude > 0.0 && d.frequency > 0.0;
    MeasureConfig {
        t_measure: b.t_measure,
        t_end: b.t_end,
        block: if moving { d.period() } else { 2.0 },
        frequency: d.frequency,
        phase: d.phase,
        phase_bins: b.phase_bins,
        stop_time: d.stop_time,
        vz_range: (5.0 * d.amplitude * std::f64::consts::TAU * d.frequency).max(10.0),
    }
}

type Report = Arc<Mutex<Option<serde_json::Value>>>;

/// A callback told the name of each stage of a run.
type StageHook = Box<dyn FnMut(&str) + Send>;

/// Observers of a run, in a fixed order (the checkpoint relies on it). Nothing is written here:
/// the streamed files are created, or cut back to the checkpoint on a resume, at their first flush.
fn observers(
    dir: &Path,
    b: &Built,
    fresh: bool,
    report: &Report,
) -> CliResult<Vec<Box<dyn Observer>>> {
    let steps = |t: f64| ((t / b.config.dt).round() as u64).max(1);
    let dump_every = b.dump_interval.map_or(u64::MAX, steps);
    let (e, d, se) = (
        dir.join("energy.csv"),
        dir.join("dump.lammpstrj"),
        dir.join("series.csv"),
    );
    if !fresh {
        for p in [&e, &d, &se] {
            if !p.exists() {
                return Err(format!("{} is missing: cannot resume this run", p.display()).into());
            }
        }
    }
    let energy = EnergyCsv::new(&e, steps(b.energy_interval))?;
    let dump = LammpsDump::new(&d, dump_every)?;
    let measure = Measure::new(
        measure_config(b),
        steps(b.sample_interval),
        dir,
        report.clone(),
    )?;
    Ok(vec![Box::new(energy), Box::new(dump), Box::new(measure)])
}

/// A test hook: `GRANVDF_PAUSE_AT=STAGE[:N]` stops the process (it sleeps until killed) at the
/// N-th (default first) moment STAGE of the run loop, after printing `granvdf: paused at STAGE`
/// on stderr, so that tests can SIGKILL it at an exact place. STAGE is `checkpoint-written`
/// (temporary file synced, not renamed), `checkpoint-done`, `finished-K` (observer K wrote its
/// closing output) or `outputs-written` (every file but summary.json written).
fn pause_hook() -> Option<StageHook> {
    let spec = std::env::var("GRANVDF_PAUSE_AT").ok()?;
    let (want, mut left) = match spec.split_once(':') {
        Some((s, n)) => (s.to_string(), n.parse::<u64>().unwrap_or(1)),
        None => (spec.clone(), 1),
    };
    Some(Box::new(move |stage: &str| {
        if stage == want {
            left = left.saturating_sub(1);
            if left == 0 {
                eprintln!("granvdf: paused at {stage}");
                loop {
                    std::thread::sleep(std::time::Duration::from_secs(3600));
                }
            }
        }
    }))
}

fn stage_name(s: Stage) -> String {
    match s {
        Stage::CheckpointWritten => "checkpoint-written".into(),
        Stage::CheckpointDone => "checkpoint-done".into(),
        Stage::Finished(k) => format!("finished-{k}"),
    }
}

/// `granvdf dem run`.
pub fn run(c: DemCmd) -> CliResult {
    match c {
        DemCmd::Presets => {
            for n in presets::names() {
                println!("{n}");
            }
            Ok(())
        }
        DemCmd::Run(a) => run_scene(a),
    }
}

fn run_scene(a: RunArgs) -> CliResult {
    let (dir, mut scene, fresh) = match (&a.resume, &a.out, &a.scene) {
        (Some(_), Some(_), _) | (Some(_), _, Some(_)) => {
            return Err("--resume DIR continues the run in DIR with its own scene.toml: give no scene and no --out".into())
        }
        (Some(d), None, None) => {
            let text = std::fs::read_to_string(d.join("scene.toml")).map_err(|e| format!("{}: {e} (is it a granvdf run folder?)", d.join("scene.toml").display()))?;
            let scene = Scene::from_toml(&text).map_err(|e| format!("{}: {e}", d.join("scene.toml").display()))?;
            // stopped before its first checkpoint (during set-up): nothing was recorded, start over
            let has_checkpoint = d.join("checkpoint.bin").exists();
            if !has_checkpoint {
                eprintln!("granvdf: {} has no checkpoint yet (the run stopped during its set-up): starting it again from step 0", d.display());
            }
            (d.clone(), scene, !has_checkpoint)
        }
        (None, out, Some(s)) => {
            let dir = out.clone().unwrap_or_else(|| PathBuf::from("out").join(s.trim_end_matches(".toml").replace('/', "-")));
            if dir.join("checkpoint.bin").exists() || dir.join("summary.json").exists() {
                return Err(format!("{} already holds a run; continue it with --resume {0} or choose another --out (nothing was overwritten)", dir.display()).into());
            }
            (dir, load_scene(s)?, true)
        }
        (None, _, None) => return Err("give a scene (a preset such as paper/steady-1000-6.5, or a TOML file), or --resume DIR".into()),
    };
    if a.resume.is_none() {
        apply_overrides(&mut scene, a.particles, a.cycles, a.seed)?;
    } else if a.particles.is_some() || a.seed.is_some() {
        return Err("--particles and --seed cannot change on --resume (the checkpoint belongs to the scene as it was)".into());
    } else if let Some(c) = a.cycles {
        scene.run.get_or_insert_with(RunSpec::default).cycles = Some(c);
    }
    let summary = execute(&dir, &scene, fresh, a.threads, a.steps, false)?;
    println!("{}", serde_json::to_string_pretty(&summary)?);
    Ok(())
}

/// Runs (or resumes, `fresh` false) `scene` in `dir` until `steps` (default: the scene's end);
/// returns the summary, also written to dir/summary.json. `quiet`: no progress bar or messages.
pub fn execute(
    dir: &Path,
    scene: &Scene,
    fresh: bool,
    threads: Option<usize>,
    steps: Option<u64>,
    quiet: bool,
) -> CliResult<serde_json::Value> {
    // every input is checked before the first byte is written
    let pool = thread_pool(threads)?;
    let built = scene.build()?;
    let mut sys = System::new(built.config, &built.spheres, &built.fixed)?;
    let until = steps.unwrap_or_else(|| (built.t_end / built.config.dt).round() as u64);
    if fresh && steps.is_some_and(|s| s == 0) {
        return Err("--steps must be at least 1".into());
    }
    let mut runner = Runner::new(
        Vec::new(),
        Some(CheckpointPlan {
            every: ((built.checkpoint_interval / built.config.dt).round() as u64).max(1),
            path: dir.join("checkpoint.bin"),
        }),
    );
    let report: Report = Arc::new(Mutex::new(None));
    runner.observers = observers(dir, &built, fresh, &report)?;
    if !fresh {
        runner.resume(&mut sys)?;
    }
    let start_step = sys.steps();
    if until < start_step {
        return Err(format!(
            "the run is already at step {start_step}, past the requested end {until}"
        )
        .into());
    }
    ensure_dir(dir)?;
    if fresh {
        let mut text = format!(
            "# granvdf scene `{}`, as run (resolved with overrides)\n",
            built.name
        );
        text.push_str(&scene.to_toml());
        write_atomic(&dir.join("scene.toml"), text.as_bytes())?;
    }
    if let Some(mut hook) = pause_hook() {
        runner.on_stage = Some(Box::new(move |s: Stage| hook(&stage_name(s))));
    }
    if !quiet {
        eprintln!(
        "granvdf: {} — {} spheres, {} fixed ({} scatterers covering {:.3}), box {:.2} x {:.2}, Gamma = {:.2}; steps {} -> {}",
        built.name,
        sys.len(),
        built.fixed.len(),
        built.scatterer_count,
        built.scatterer_fraction,
        built.config.container.lx,
        built.config.container.ly,
        built.config.container.drive.gamma(built.config.gravity),
        start_step,
        until
    );
    }
    let pb = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        progress_bar(until, "steps")
    };
    pb.set_position(start_step);
    let t0 = Instant::now();
    let (threads, pool) = pool;
    pool.install(|| runner.run(&mut sys, until, 1000, &mut |s| pb.set_position(s)))?;
    drop(runner);
    pb.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    let done = sys.steps() - start_step;
    let e = sys.energies();
    let mut summary = serde_json::json!({
        "scene": built.name,
        "seed": built.seed,
        "steps": sys.steps(),
        "steps_this_run": done,
        "resumed_from_step": if fresh { serde_json::Value::Null } else { start_step.into() },
        "simulated_time": sys.time(),
        "dt": built.config.dt,
        "scheme": built.config.scheme.name(),
        "wall_seconds": wall,
        "steps_per_second": done as f64 / wall,
        "particle_steps_per_second": done as f64 * sys.len() as f64 / wall,
        "particles": sys.len(),
        "fixed_spheres": built.fixed.len(),
        "scatterers": built.scatterer_count,
        "scatterer_fraction": built.scatterer_fraction,
        "box": [built.config.container.lx, built.config.container.ly, built.config.container.height],
        "drive_gamma": built.config.container.drive.gamma(built.config.gravity),
        "threads": threads,
        "cores": std::thread::available_parallelism().map_or(1, |n| n.get()),
        "integrates_rotation": sys.integrates_rotation(),
        "neighbor_rebuilds": sys.counters().neighbor_rebuilds,
        "fixed_slot_overflows": sys.counters().fixed_slot_overflows,
        "final": {
            "translational": e.translational,
            "rotational": e.rotational,
            "temperature_h": e.temperature_h,
        },
    });
    if let (Some(serde_json::Value::Object(m)), serde_json::Value::Object(out)) =
        (report.lock().expect("report").take(), &mut summary)
    {
        out.extend(m);
    }
    if let Some(mut hook) = pause_hook() {
        hook("outputs-written");
    }
    write_json(&dir.join("summary.json"), &summary)?;
    if !quiet {
        eprintln!("granvdf: wrote {}/{{summary.json, vdf_h.csv, vdf_z.csv, cycles.csv, series.csv, msd.csv, energy.csv, dump.lammpstrj, checkpoint.bin, scene.toml}}", dir.display());
    }
    Ok(summary)
}

/// `granvdf scene show`.
pub fn scene(c: SceneCmd) -> CliResult {
    match c {
        SceneCmd::Show { preset } => {
            let s = load_scene(&preset)?;
            s.build()?; // refuse to print a scene that does not build
            println!("# granvdf scene `{preset}`: edit and run with `granvdf dem run FILE --out DIR`\n{}", s.to_toml());
            Ok(())
        }
    }
}
