//! `granvdf dem ...`, `granvdf scene ...`, `granvdf bench dem`.

use crate::progress::progress_bar;
use clap::{Args, Subcommand};
use granvdf::jobs::dem::{
    self, apply_overrides, load_scene, load_scene_with, OpenRun, RunOptions, RunPlan, RunTarget,
    StageHook,
};
use granvdf::Result;
use granvdf_dem::presets;
use granvdf_dem::scene::ScatterSpec;
use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};

/// `--set KEY=VALUE`, repeatable: any scene key (`granvdf scene keys`), checked like a scene file.
#[derive(Args, Default)]
pub struct SetArgs {
    /// Set a scene key, e.g. --set contact.bottom.mu=0.3 (repeatable; any key of `granvdf scene
    /// keys`, checked like the scene file; applied before --particles, --cycles and --seed). A key
    /// that says what another does replaces it: drive.gamma for drive.amplitude, scatterers.plane
    /// for scatterers.center_offset, run.time for run.cycles.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
}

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
    /// Worker threads at most (default: every core; a bed that steps faster on one thread uses one); the results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Replace the run already in the output folder (after the scene is checked).
    #[arg(long)]
    force: bool,
    /// Override the run length in drive cycles.
    #[arg(long)]
    cycles: Option<f64>,
    /// Override the run length in steps (total, counted from the start).
    #[arg(long)]
    steps: Option<u64>,
    /// Override the number of mobile spheres (the area fraction is kept, so the box shrinks).
    #[arg(long, value_parser = crate::count)]
    particles: Option<usize>,
    /// Override the seed.
    #[arg(long)]
    seed: Option<u64>,
    /// Print summary.json on stdout instead of the one-line result.
    #[arg(long, conflicts_with = "quiet")]
    json: bool,
    /// Print nothing but errors (no plan, no progress, no result line).
    #[arg(long)]
    quiet: bool,
    #[command(flatten)]
    set: SetArgs,
}

#[derive(Subcommand)]
pub enum SceneCmd {
    /// Print a preset (or a scene file, resolved) as TOML, to edit and run.
    Show {
        /// Preset name (see `granvdf dem presets`) or scene file.
        preset: String,
    },
    /// List every key of a scene file with its default, unit and meaning.
    Keys,
    /// Measure a scene's lid: the board area where a mobile sphere's top touches the flat board
    /// without touching a scatterer, the pocket sizes and the connected free regions; writes
    /// lid.json, pockets.csv and the map lid.png into --out.
    Lid(LidArgs),
}

#[derive(Args)]
pub struct LidArgs {
    /// Preset name or scene file.
    scene: String,
    /// Spacing of the grid of points (d); default 0.05, coarser above a 100 d board.
    #[arg(long)]
    resolution: Option<f64>,
    /// Folder for lid.json, pockets.csv and lid.png.
    #[arg(long, default_value = "out/lid")]
    out: PathBuf,
    #[command(flatten)]
    set: SetArgs,
}

/// `granvdf bench traffic`: the AB2 update pass alone (no contacts), in the solver's body layout
/// and as a structure of arrays, per bed size: what its bytes cost on this machine.
#[derive(Args)]
pub struct BenchTrafficArgs {
    /// Bed sizes N to time, comma-separated.
    #[arg(long, value_delimiter = ',', default_values_t = [1000, 10000, 100000, 300000], value_parser = crate::count)]
    particles: Vec<usize>,
    /// Sphere-steps per timed run (each run takes this over N steps); best of three runs.
    #[arg(long, default_value_t = 100_000_000, value_parser = crate::count)]
    sphere_steps: usize,
}

/// Prints one JSON line per bed size: ns per sphere and step in each layout, and the bandwidth
/// the solver's pass reaches at its bytes per sphere.
pub fn bench_traffic(a: BenchTrafficArgs) -> Result {
    use granvdf_dem::traffic::{update_traffic, PASS_BYTES};
    for &n in &a.particles {
        let steps = (a.sphere_steps / n).max(1) as u64;
        let t = update_traffic(n, steps, 3);
        let line = serde_json::json!({
            "bench": "traffic",
            "particles": n,
            "steps": steps,
            "bytes_per_sphere": PASS_BYTES,
            "body_ns_per_sphere": t.body_ns,
            "soa_ns_per_sphere": t.soa_ns,
            "body_gb_per_second": PASS_BYTES as f64 / t.body_ns,
            "vector_unit": granvdf_dem::vector_unit(),
            "cores": dem::cores(),
        });
        println!("{line}");
    }
    Ok(())
}

/// `granvdf bench dem`: builds the letter's bed and times it from rest.
#[derive(Args)]
#[command(allow_negative_numbers = true)]
pub struct BenchDemArgs {
    /// A preset or scene file to time instead of the generated bed.
    scene: Option<String>,
    /// Mobile spheres N.
    #[arg(long, default_value_t = 1000, value_parser = crate::count)]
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
    /// Worker threads at most (default: every core; a bed that steps faster on one thread uses one); the results do not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    #[command(flatten)]
    set: SetArgs,
    /// Turn off the spatial sort of the spheres in memory (to measure what it buys).
    #[arg(long)]
    no_sort: bool,
    /// Also time the same bed in LAMMPS (1 rank, and every core with mpirun where present) and
    /// print both engines' speeds and their ratios (the deck in out/bench-lammps).
    #[arg(long)]
    lammps: bool,
    /// The LAMMPS binary for --lammps (default: lmp, lmp_serial, lmp_stable or lmp_mpi on the PATH).
    #[arg(long)]
    lammps_bin: Option<PathBuf>,
}

pub fn bench(a: BenchDemArgs) -> Result {
    let scene = match &a.scene {
        Some(p) => load_scene_with(p, &a.set.set)?,
        None => {
            let mut s = presets::bed("bench", a.particles, 100.0 * a.area_fraction);
            s.scatterers = (a.scatterers > 0.0).then(|| ScatterSpec {
                fraction: Some(a.scatterers),
                ..s.scatterers.clone().unwrap()
            });
            dem::with_sets(&s, &a.set.set)?
        }
    };
    if !a.lammps {
        let line = granvdf::jobs::dem::bench(&scene, a.steps, a.threads, !a.no_sort)?;
        println!("{}", serde_json::to_string(&line)?);
        return Ok(());
    }
    let lmp = match &a.lammps_bin {
        Some(p) => p.clone(),
        None => granvdf::interop::bench::find_lammps().ok_or("--lammps: no LAMMPS binary on the PATH (lmp, lmp_serial, lmp_stable, lmp_mpi); install it (Debian: apt-get install lammps) or give --lammps-bin")?,
    };
    let cores = dem::cores();
    let mut ranks = vec![1];
    if granvdf::interop::bench::runs("mpirun", "--version") && cores > 1 {
        ranks.push(cores);
    }
    let lammps = granvdf::interop::bench::bench_lammps(
        &scene,
        a.steps,
        &lmp,
        &ranks,
        &PathBuf::from("out").join("bench-lammps"),
    )?;
    let mut line = serde_json::json!({"bench": "dem-vs-lammps", "cores": cores});
    let mut engines = Vec::new();
    for l in &lammps {
        let g = granvdf::jobs::dem::bench(&scene, a.steps, Some(l.ranks), !a.no_sort)?;
        engines.push(serde_json::json!({
            "workers": l.ranks,
            "granvdf_steps_per_second": g.steps_per_second,
            "lammps_steps_per_second": l.steps_per_second,
            "ratio": g.steps_per_second / l.steps_per_second,
            "granvdf": g,
            "lammps": l,
        }));
    }
    line["runs"] = serde_json::Value::Array(engines);
    println!("{}", serde_json::to_string_pretty(&line)?);
    Ok(())
}

/// The flag a first Ctrl-C (SIGINT or SIGTERM) sets: the run writes a checkpoint and stops; a
/// second one ends the process at once.
fn interrupt_flag() -> &'static AtomicBool {
    static FLAG: AtomicBool = AtomicBool::new(false);
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let _ = ctrlc::set_handler(|| {
            if FLAG.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
            eprintln!("\ngranvdf: stopping at the next step with a checkpoint (Ctrl-C again to quit at once)");
        });
    });
    &FLAG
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

/// `granvdf dem run`.
pub fn run(c: DemCmd) -> Result {
    match c {
        DemCmd::Presets => {
            let out: String = presets::names()
                .iter()
                .map(|n| format!("{n:40} {}\n", presets::about(n).unwrap_or_default()))
                .collect();
            print_listing(&out);
            Ok(())
        }
        DemCmd::Run(a) => run_scene(a),
    }
}

fn run_scene(a: RunArgs) -> Result {
    let target = run_target(&a)?;
    let OpenRun {
        dir,
        mut scene,
        fresh,
        restarted,
        lock: held,
    } = dem::open_run(target, a.force && a.resume.is_none())?;
    let quiet = a.quiet;
    if restarted && !quiet {
        eprintln!("granvdf: {} has no checkpoint yet (the run stopped during its set-up): starting it again from step 0", dir.display());
    }
    adjust_scene(&a, &mut scene)?;
    if a.force && a.resume.is_none() {
        scene.build()?; // a bad scene replaces nothing
        granvdf::output::replace_existing(&dir, &["checkpoint.bin", "summary.json"], true)?;
    }
    let pb = if quiet {
        crate::progress::hidden_bar()
    } else {
        progress_bar(0, "steps")
    };
    let opts = RunOptions {
        threads: a.threads,
        steps: a.steps,
        on_stage: pause_hook(),
        stop: Some(interrupt_flag()),
    };
    let mut on_plan = |p: &RunPlan| {
        pb.set_length(p.until);
        pb.set_position(p.start_step);
        if !quiet {
            announce_plan(p);
        }
    };
    let pb2 = pb.clone();
    let run = dem::run_scene(&dir, &scene, fresh, opts, &mut on_plan, &mut |s, t| {
        pb2.set_message(format!("T = {t:.4}"));
        pb2.set_position(s)
    });
    let summary = match run {
        Err(granvdf::Error::Dem(granvdf_dem::DemError::Interrupted { step })) => {
            pb.finish_and_clear();
            eprintln!(
                "granvdf: interrupted at step {step}; the checkpoint of that step is written: continue with `granvdf dem run --resume {}`",
                dir.display()
            );
            drop(held); // exit skips destructors: the lock file goes now
            std::process::exit(130);
        }
        other => other?,
    };
    drop(held);
    pb.finish_and_clear();
    if a.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&serde_json::to_value(&summary)?)?
        );
        return Ok(());
    }
    if !quiet {
        print_result(&summary, &dir);
    }
    Ok(())
}

/// What `dem run` is asked to do: a new run of the scene into --out (default out/NAME) or the
/// continuation of the run in --resume; refuses both, or neither.
fn run_target(a: &RunArgs) -> Result<RunTarget> {
    Ok(match (&a.resume, &a.out, &a.scene) {
        (Some(_), Some(_), _) | (Some(_), _, Some(_)) => {
            return Err("--resume DIR continues the run in DIR with its own scene.toml: give no scene and no --out".into())
        }
        (Some(d), None, None) => RunTarget::Resume(d.clone()),
        (None, out, Some(s)) => RunTarget::New {
            scene: Box::new(load_scene_with(s, &a.set.set)?),
            out: out.clone().unwrap_or_else(|| dem::default_out(s)),
        },
        (None, _, None) => return Err("give a scene (a preset such as paper/steady-1000-6.5, or a TOML file), or --resume DIR".into()),
    })
}

/// Applies --particles, --cycles and --seed to a new run's scene; on --resume only --cycles may
/// change (the checkpoint belongs to the scene as it was).
fn adjust_scene(a: &RunArgs, scene: &mut granvdf_dem::scene::Scene) -> Result {
    if a.resume.is_none() {
        apply_overrides(scene, a.particles, a.cycles, a.seed)?;
    } else if a.particles.is_some() || a.seed.is_some() || !a.set.set.is_empty() {
        return Err("--particles, --seed and --set cannot change on --resume (the checkpoint belongs to the scene as it was)".into());
    } else if let Some(c) = a.cycles {
        scene.set_cycles(c);
    }
    Ok(())
}

/// Prints the plan of a run on stderr: the bed (spheres, fixed spheres, scatterers, box in d,
/// Gamma) and the steps it will go through.
fn announce_plan(p: &RunPlan) {
    let b = p.built;
    eprintln!(
        "granvdf: {} — {} spheres, {} fixed ({} scatterers covering {:.3}), box {:.2} x {:.2}, Gamma = {:.2}; steps {} -> {}",
        b.name,
        p.particles,
        b.fixed.len(),
        b.scatterer_count,
        b.scatterer_fraction,
        b.config.container.lx,
        b.config.container.ly,
        b.config.container.drive.gamma(b.config.gravity),
        p.start_step,
        p.until
    );
}

/// Prints a finished run's one-line result on stdout (T, K, D with their errors, the verdicts
/// and the window) and the files it wrote in `dir` on stderr.
fn print_result(summary: &dem::RunSummary, dir: &std::path::Path) {
    let m = &summary.measure;
    println!(
        "T = {:.4} ± {:.4}, K = {:.3} ± {:.3} (moving spheres {:.3}, moving fraction {:.3}), D = {:.4} ± {:.4}; steady: {} ({}); {} ({}); window t = {:.1} to {:.1}",
        m.temperature,
        m.temperature_err,
        m.flatness,
        m.flatness_err,
        m.flatness_moving,
        m.moving_fraction,
        m.diffusion,
        m.diffusion_err,
        m.steady_verdict.name(),
        m.steady_reason,
        m.life.name(),
        m.life_reason,
        m.window[0],
        m.window[1]
    );
    eprintln!("granvdf: wrote {}/{{summary.json, vdf_h.csv, vdf_z.csv, cycles.csv, series.csv, msd.csv, energy.csv, dump.lammpstrj, checkpoint.bin, scene.toml}} (--json prints the summary)", dir.display());
}

/// Prints a listing to stdout; a closed pipe (`| head`) ends it quietly instead of panicking.
fn print_listing(text: &str) {
    use std::io::Write;
    let _ = std::io::stdout().lock().write_all(text.as_bytes());
}

/// `granvdf scene show`.
pub fn scene(c: SceneCmd) -> Result {
    match c {
        SceneCmd::Keys => {
            let mut out = format!(
                "{:34} {:26} {:14} {:27} meaning\n",
                "key", "default", "unit", "range"
            );
            for k in granvdf_dem::defaults::table() {
                out.push_str(&format!(
                    "{:34} {:26} {:14} {:27} {}\n",
                    k.key, k.default, k.unit, k.range, k.meaning
                ));
            }
            print_listing(&out);
            Ok(())
        }
        SceneCmd::Lid(a) => {
            let built = load_scene_with(&a.scene, &a.set.set)?.build()?;
            let Some(map) = dem::measure_lid(&built, a.resolution)? else {
                return Err(format!(
                    "{}: the scene has no top board (or no mobile sphere), so no lid",
                    a.scene
                )
                .into());
            };
            dem::write_lid(&map, &built, &a.out)?;
            let r = &map.report;
            println!(
                "granvdf: the lid of {} ({} scatterers covering {:.3} of the board, {} fixed spheres in all), for a sphere of radius {:.3} against the board {:.3} above the plate, on a grid of {:.4} d:",
                built.name,
                built.scatterer_count,
                built.scatterer_fraction,
                built.fixed.len(),
                r.sphere_radius,
                built.config.container.height.unwrap_or(f64::NAN),
                r.resolution
            );
            println!(
                "  free: {:.4} of the board ({:.1} d^2); pockets (the largest free disc around a free point) {:.3} / {:.3} / {:.3} d at 10 / 50 / 90 %, up to {:.3}",
                r.free_fraction, r.free_area, r.pocket_quantiles[0], r.pocket_quantiles[1], r.pocket_quantiles[2], r.pocket_max
            );
            println!(
                "  {} connected free regions, the largest {:.1} d^2 ({:.0} % of the free area)",
                r.regions,
                r.largest_region_area,
                100.0 * r.largest_region_share
            );
            println!("  wrote {}", a.out.join("lid.png").display());
            Ok(())
        }
        SceneCmd::Show { preset } => {
            let s = load_scene(&preset)?;
            s.build()?; // refuse to print a scene that does not build
            println!("# granvdf scene `{preset}`: edit and run with `granvdf dem run FILE --out DIR`\n{}", s.to_toml());
            Ok(())
        }
    }
}
