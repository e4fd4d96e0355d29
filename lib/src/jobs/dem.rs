//! DEM runs as library calls: load a scene (preset or file), apply the usual overrides, run or
//! resume it in a folder with its measurements, streamed outputs and checkpoints, and get a typed
//! [`RunSummary`] back (also written to summary.json). Nothing here prints: the caller is told the
//! plan, the progress and each stage through callbacks.
//!
//! ```
//! use granvdf::jobs::dem::{apply_overrides, load_scene};
//! # fn main() -> granvdf::Result {
//! let mut scene = load_scene("paper/steady-1000-40")?;
//! // 100 spheres (the box shrinks to keep 40 % area fraction), 2 drive cycles, seed 7
//! apply_overrides(&mut scene, Some(100), Some(2.0), Some(7))?;
//! let built = scene.build()?;
//! assert_eq!(built.spheres.len(), 100);
//! # Ok(())
//! # }
//! ```

use crate::analysis::stream::EnergyCsv;
use crate::analysis::structure::{StructureConfig, StructureObserver};
use crate::analysis::{nan_null, Measure, MeasureConfig, MeasureReport};
use crate::interop::dump::LammpsDump;
use crate::output::{claim_dir, write_atomic, write_json, FolderLock};
use crate::Result;
use granvdf_dem::presets;
use granvdf_dem::run::{CheckpointPlan, Observer, Runner, Stage};
use granvdf_dem::scene::{Built, Scene};
use granvdf_dem::System;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};
use std::sync::atomic::AtomicBool;
use std::time::Instant;

/// Loads a scene from a preset name or a TOML file.
pub fn load_scene(what: &str) -> Result<Scene> {
    if let Some(s) = presets::preset(what) {
        return Ok(s);
    }
    if what.starts_with("paper/") || what.starts_with("lowfriction/") {
        let names = presets::names();
        let mut near: Vec<(usize, &str)> =
            names.iter().map(|n| (edits(what, n), n.as_str())).collect();
        near.sort();
        let near: Vec<&str> = near.iter().take(3).map(|x| x.1).collect();
        return Err(format!(
            "unknown preset `{what}`; did you mean {}? (`granvdf dem presets` lists all {})",
            near.join(", "),
            names.len()
        )
        .into());
    }
    let text = std::fs::read_to_string(what).map_err(|e| {
        format!(
            "{what}: {e} (give a scene file or a preset: {})",
            presets::names().join(", ")
        )
    })?;
    let mut scene = Scene::from_toml(&text).map_err(|e| format!("{what}: {e}"))?;
    resolve_lid_file(&mut scene, &scene_dir(what)).map_err(|e| format!("{what}: {e}"))?;
    Ok(scene)
}

/// The folder a scene's relative paths start from: the scene file's, or the working folder for
/// a preset.
fn scene_dir(what: &str) -> PathBuf {
    match Path::new(what).parent() {
        Some(p) if presets::preset(what).is_none() && !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    }
}

/// Reads `scatterers.file` (relative to `base`) into `scatterers.positions`, so that the scene a
/// run folder keeps holds the lid itself: one `x,y,d` line per scatterer (d), `#` comments and a
/// header line allowed.
pub fn resolve_lid_file(scene: &mut Scene, base: &Path) -> Result<()> {
    let Some(sc) = scene.scatterers.as_mut() else {
        return Ok(());
    };
    let Some(file) = sc.file.take() else {
        return Ok(());
    };
    let path = base.join(&file);
    let text = std::fs::read_to_string(&path)
        .map_err(|e| format!("scatterers.file = {file:?}: {}: {e}", path.display()))?;
    let mut positions = Vec::new();
    for (k, line) in text.lines().enumerate() {
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let nums: Vec<f64> = fields.iter().filter_map(|f| f.parse().ok()).collect();
        if nums.len() != fields.len() && positions.is_empty() && nums.is_empty() {
            continue; // the header
        }
        if fields.len() != 3 || nums.len() != 3 {
            return Err(format!(
                "scatterers.file = {file:?}, line {}: `{line}` is not `x,y,d` (three numbers, d)",
                k + 1
            )
            .into());
        }
        positions.push([nums[0], nums[1], nums[2]]);
    }
    if positions.is_empty() {
        return Err(format!("scatterers.file = {file:?}: no `x,y,d` line").into());
    }
    sc.positions = Some(positions);
    Ok(())
}

/// Levenshtein distance: the edits that turn `a` into `b` (for "did you mean").
fn edits(a: &str, b: &str) -> usize {
    let b: Vec<char> = b.chars().collect();
    let mut row: Vec<usize> = (0..=b.len()).collect();
    for (i, ca) in a.chars().enumerate() {
        let mut prev = row[0];
        row[0] = i + 1;
        for (j, &cb) in b.iter().enumerate() {
            let sub = prev + usize::from(ca != cb);
            prev = row[j + 1];
            row[j + 1] = sub.min(prev + 1).min(row[j] + 1);
        }
    }
    row[b.len()]
}

/// [`load_scene`] with each `KEY=VALUE` of `--set` applied ([`parse_set`], [`with_keys`]).
pub fn load_scene_with(what: &str, sets: &[String]) -> Result<Scene> {
    let mut scene = with_sets(&load_scene(what)?, sets)?;
    // a file named by --set is read from the scene's folder too
    resolve_lid_file(&mut scene, &scene_dir(what))?;
    Ok(scene)
}

/// The lid of a built scene measured for its mobile spheres (their mean radius) pressed against
/// the board, on a grid of `resolution` d (None: [`granvdf_dem::lid::default_resolution`]);
/// None for a box without a top board or a scene without mobile spheres.
pub fn measure_lid(b: &Built, resolution: Option<f64>) -> Result<Option<granvdf_dem::lid::LidMap>> {
    let c = &b.config.container;
    let (Some(h), false) = (c.height, b.spheres.is_empty()) else {
        return Ok(None);
    };
    let r = 0.5 * b.spheres.iter().map(|s| s.d).sum::<f64>() / b.spheres.len() as f64;
    let res = resolution.unwrap_or_else(|| granvdf_dem::lid::default_resolution(c.lx, c.ly));
    Ok(Some(granvdf_dem::lid::measure(
        c.lx, c.ly, h, r, &b.fixed, res,
    )?))
}

/// The scene with each `KEY=VALUE` of `--set` applied ([`parse_set`], [`with_keys`]).
pub fn with_sets(scene: &Scene, sets: &[String]) -> Result<Scene> {
    let pairs: Vec<(String, toml::Value)> =
        sets.iter().map(|s| parse_set(s)).collect::<Result<_>>()?;
    with_keys(scene, &pairs)
}

/// One `KEY=VALUE` of `--set`: a dotted scene key (e.g. `contact.bottom.mu`) and its value as
/// TOML (`0.8`, `true`, `[1, 2]`, `"text"`); a bare word that is no TOML value is a string.
///
/// ```
/// let (k, v) = granvdf::jobs::dem::parse_set("box.top=false").unwrap();
/// assert_eq!((k.as_str(), v), ("box.top", toml::Value::Boolean(false)));
/// assert!(granvdf::jobs::dem::parse_set("box.top").is_err());
/// ```
pub fn parse_set(text: &str) -> Result<(String, toml::Value)> {
    let (key, value) = text.split_once('=').ok_or_else(|| {
        format!("--set `{text}`: give KEY=VALUE, e.g. --set contact.bottom.mu=0.8")
    })?;
    let key = key.trim();
    if key.is_empty() || key.split('.').any(|p| p.trim().is_empty()) {
        return Err(format!(
            "--set `{text}`: the key must be a dotted scene key such as contact.bottom.mu (`granvdf scene keys` lists them)"
        )
        .into());
    }
    let value = value.trim();
    let parsed = toml::from_str::<toml::Table>(&format!("v = {value}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(value.to_string()));
    Ok((key.to_string(), parsed))
}

/// Sets the dotted `key` in a scene's TOML table, making the tables on its way.
fn set_key(root: &mut toml::Table, key: &str, v: toml::Value) -> Result {
    let parts: Vec<&str> = key.split('.').collect();
    let mut t = root;
    for p in &parts[..parts.len() - 1] {
        let e = t
            .entry(p.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = e
            .as_table_mut()
            .ok_or_else(|| format!("`{key}`: `{p}` is not a table in the scene"))?;
    }
    t.insert(parts[parts.len() - 1].to_string(), v);
    Ok(())
}

/// Removes the dotted `key` from a scene's TOML table, if it is there.
fn remove_key(root: &mut toml::Table, key: &str) {
    let (path, last) = key.rsplit_once('.').unwrap_or(("", key));
    let mut t = root;
    for p in path.split('.').filter(|p| !p.is_empty()) {
        match t.get_mut(p).and_then(toml::Value::as_table_mut) {
            Some(next) => t = next,
            None => return,
        }
    }
    t.remove(last);
}

/// Scene keys that say the same thing two ways (a scene gives one of each pair): setting one
/// replaces the other in the base, so `--set drive.gamma=3` works on a preset that gives
/// `drive.amplitude`.
const ALTERNATIVE_KEYS: [(&str, &str); 5] = [
    ("drive.amplitude", "drive.gamma"),
    ("drive.stop_after_cycles", "drive.stop_time"),
    ("run.cycles", "run.time"),
    ("run.measure_from_cycles", "run.measure_from_time"),
    ("scatterers.center_offset", "scatterers.plane"),
];

/// The scene with each dotted key set, checked like a scene file after each one (an unknown
/// key or a wrong type is named with the `key = value` that caused it; ranges are checked when
/// the scene is built). A key that says what another does (`drive.gamma` and
/// `drive.amplitude`, `scatterers.plane` and `scatterers.center_offset`, `run.time` and
/// `run.cycles`, ...) drops the other from the base unless both are set. Setting `run.cycles` without a measurement window keeps one, as
/// [`apply_overrides`] does.
///
/// ```
/// use granvdf::jobs::dem::{load_scene, parse_set, with_keys};
/// # fn main() -> granvdf::Result {
/// let base = load_scene("paper/steady-1000-40")?;
/// let s = with_keys(&base, &[parse_set("contact.bottom.mu=0.3")?])?;
/// assert_eq!(s.contact.as_ref().unwrap().bottom.as_ref().unwrap().mu, Some(0.3));
/// let typo = with_keys(&base, &[parse_set("box.heigth=2")?]).unwrap_err().to_string();
/// assert!(typo.contains("box.heigth") && typo.contains("height"), "{typo}");
/// # Ok(())
/// # }
/// ```
pub fn with_keys(scene: &Scene, sets: &[(String, toml::Value)]) -> Result<Scene> {
    let mut table = toml::Table::try_from(scene)?;
    let sets_key = |k: &str| sets.iter().any(|(key, _)| key == k);
    for (a, b) in ALTERNATIVE_KEYS {
        for (given, other) in [(a, b), (b, a)] {
            if sets_key(given) && !sets_key(other) {
                remove_key(&mut table, other);
            }
        }
    }
    let mut out = scene.clone();
    for (k, v) in sets {
        set_key(&mut table, k, v.clone())?;
        out = toml::Value::Table(table.clone()).try_into().map_err(|e| {
            format!(
                "`{k} = {v}`: {}",
                e.to_string().trim_end().replace('\n', " ")
            )
        })?;
    }
    if sets_key("run.cycles")
        && !sets_key("run.measure_from_cycles")
        && !sets_key("run.measure_from_time")
    {
        if let Some(c) = out.run.as_ref().and_then(|r| r.cycles) {
            out.set_cycles(c);
        }
    }
    Ok(out)
}

/// Where a run goes: a new run of a scene into a folder that holds none, or the continuation of
/// the run in a folder (its own scene.toml and checkpoint).
#[derive(Clone, Debug)]
pub enum RunTarget {
    New { scene: Box<Scene>, out: PathBuf },
    Resume(PathBuf),
}

/// A run ready to start: its folder and scene, whether it starts from step 0, whether that
/// is a restart of a folder stopped before its first checkpoint, and the folder's lock when the
/// folder exists (hold it until the run ends; a new folder is locked when the run creates it).
#[derive(Clone, Debug)]
pub struct OpenRun {
    pub dir: PathBuf,
    pub scene: Scene,
    pub fresh: bool,
    pub restarted: bool,
    pub lock: Option<FolderLock>,
}

/// The default output folder of a scene given by name: out/NAME with / as -.
pub fn default_out(scene: &str) -> PathBuf {
    PathBuf::from("out").join(scene.trim_end_matches(".toml").replace('/', "-"))
}

/// Resolves a run target; refuses a folder that another process writes (a resume of a running
/// run, a new run into it), a new run into a folder that holds one (nothing is overwritten)
/// unless `force` (the caller then replaces it with [`crate::output::replace_existing`] once the
/// scene is checked), and a resume of a folder that is not a run.
pub fn open_run(t: RunTarget, force: bool) -> Result<OpenRun> {
    match t {
        RunTarget::Resume(d) => {
            let path = d.join("scene.toml");
            let text = std::fs::read_to_string(&path)
                .map_err(|e| format!("{}: {e} (is it a granvdf run folder?)", path.display()))?;
            let lock = FolderLock::acquire(&d)?;
            // read again under the lock: the scene a writer may have just rewritten
            let text = std::fs::read_to_string(&path).unwrap_or(text);
            let scene = Scene::from_toml(&text).map_err(|e| format!("{}: {e}", path.display()))?;
            // stopped before its first checkpoint (during set-up): nothing was recorded, start over
            let has_checkpoint = d.join("checkpoint.bin").exists();
            Ok(OpenRun {
                dir: d,
                scene,
                fresh: !has_checkpoint,
                restarted: !has_checkpoint,
                lock: Some(lock),
            })
        }
        RunTarget::New { scene, out } => {
            let lock = out
                .is_dir()
                .then(|| FolderLock::acquire(&out))
                .transpose()?;
            if !force && (out.join("checkpoint.bin").exists() || out.join("summary.json").exists())
            {
                return Err(format!("{} already holds a run; continue it with --resume {0}, choose another --out, or --force to replace it (nothing was overwritten)", out.display()).into());
            }
            Ok(OpenRun {
                dir: out,
                scene: *scene,
                fresh: true,
                restarted: false,
                lock,
            })
        }
    }
}

/// Most worker threads `--threads` accepts.
pub const MAX_THREADS: usize = 1024;

/// A rayon pool of `threads` workers (default: every core) and its size; refuses 0 and absurd
/// counts, so callers check it before they write anything.
pub fn thread_pool(threads: Option<usize>) -> Result<(usize, rayon::ThreadPool)> {
    let n = threads.unwrap_or_else(cores);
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
) -> Result<(usize, T)> {
    let (n, pool) = thread_pool(threads)?;
    Ok((n, pool.install(f)))
}

/// The machine's core count.
pub fn cores() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// Applies the command-line overrides `--particles`, `--cycles` and `--seed` to a scene.
pub fn apply_overrides(
    scene: &mut Scene,
    particles: Option<usize>,
    cycles: Option<f64>,
    seed: Option<u64>,
) -> Result {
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

/// The structure settings of a scene's box: the defaults of [`StructureConfig::for_box`], the
/// centres kept a mean radius from the side walls.
pub fn structure_config(b: &Built) -> StructureConfig {
    let c = &b.config.container;
    let mut cfg = StructureConfig::for_box(c.lx, c.ly);
    let dmean = b.spheres.iter().map(|p| p.d).sum::<f64>() / b.spheres.len().max(1) as f64;
    cfg.wall_gap = 0.5 * dmean;
    cfg
}

/// The kinetic energies and temperature at the end of a run.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FinalEnergies {
    /// Sum of m v^2 / 2 (m g d).
    pub translational: f64,
    /// Sum of I w^2 / 2 (m g d).
    pub rotational: f64,
    /// Horizontal temperature m <v_x^2> at the last step (m g d).
    #[serde(with = "nan_null")]
    pub temperature_h: f64,
}

/// What `granvdf dem run` writes to summary.json: the run, its cost, and its measurements
/// (flattened into the same object). Written and read by this struct only.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunSummary {
    pub scene: String,
    pub seed: u64,
    /// Steps taken in all (from the start) and in this call.
    pub steps: u64,
    pub steps_this_run: u64,
    /// The step this call resumed from (None: a fresh run).
    pub resumed_from_step: Option<u64>,
    /// Time reached (sqrt(d/g)) and the time step.
    pub simulated_time: f64,
    pub dt: f64,
    /// "ab2" or "verlet".
    pub scheme: String,
    /// Wall time of this call and its rates.
    pub wall_seconds: f64,
    #[serde(with = "nan_null")]
    pub steps_per_second: f64,
    #[serde(with = "nan_null")]
    pub particle_steps_per_second: f64,
    pub particles: usize,
    /// Psi = sum of pi d^2/4 over the moving spheres / (Lx Ly): Table 1's area fraction, whether
    /// the scene gave it or a box.
    pub area_fraction: f64,
    pub fixed_spheres: usize,
    pub scatterers: usize,
    pub scatterer_fraction: f64,
    /// Lx, Ly and the board height (None: open top), in d.
    #[serde(rename = "box")]
    pub box_size: (f64, f64, Option<f64>),
    /// Gamma = A (2 pi f)^2 / g (null without gravity).
    #[serde(with = "nan_null")]
    pub drive_gamma: f64,
    pub threads: usize,
    pub cores: usize,
    pub integrates_rotation: bool,
    pub neighbor_rebuilds: u64,
    pub fixed_slot_overflows: u64,
    #[serde(rename = "final")]
    pub final_energies: FinalEnergies,
    #[serde(flatten)]
    pub measure: MeasureReport,
    /// The spatial structure's headline numbers over the window (with
    /// `output.structure_interval`; structure.json has the rest).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub structure: Option<StructureSummary>,
    /// What the lid leaves free for a mobile sphere pressed against the board (scenes with
    /// scatterers; `granvdf scene lid` draws it).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub lid: Option<granvdf_dem::lid::LidReport>,
    /// granvdf's version and commit, the command line and the scene's fingerprint.
    #[serde(default)]
    pub provenance: Option<crate::output::provenance::Provenance>,
}

/// The structure's numbers in summary.json: those the letter's claims are judged by.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StructureSummary {
    pub frames: u64,
    /// Variance of the cell counts over the Poisson value (1: uniform and independent).
    #[serde(with = "nan_null")]
    pub density_variance_ratio: f64,
    /// |mean velocity| and the rms of the cells' mean velocity, over the thermal speed.
    #[serde(with = "nan_null")]
    pub mean_flow_over_thermal: f64,
    #[serde(with = "nan_null")]
    pub cell_flow_rms_over_thermal: f64,
    #[serde(with = "nan_null")]
    pub largest_cluster_fraction: f64,
    /// Where <v.v>(r)/<v^2> falls below 1/e (d; null: beyond r_max).
    pub velocity_correlation_length: Option<f64>,
    /// Width of the layer at the side walls where the density departs from its mean (d).
    #[serde(with = "nan_null")]
    pub wall_layer_width: f64,
    /// S(k) at the box's smallest k (1: independent positions).
    #[serde(with = "nan_null")]
    pub s_k_min: f64,
}

impl StructureSummary {
    pub fn of(r: &crate::analysis::structure::StructureReport) -> StructureSummary {
        StructureSummary {
            frames: r.frames,
            density_variance_ratio: r.density_variance_ratio,
            mean_flow_over_thermal: r.mean_flow_over_thermal,
            cell_flow_rms_over_thermal: r.cell_flow_rms_over_thermal,
            largest_cluster_fraction: r.largest_cluster_fraction,
            velocity_correlation_length: r.velocity_correlation_length,
            wall_layer_width: r.wall_layer_width,
            s_k_min: r.s_k_min,
        }
    }
}

impl RunSummary {
    /// Reads DIR/summary.json.
    pub fn read(dir: &Path) -> Result<RunSummary> {
        let p = dir.join("summary.json");
        let bytes = std::fs::read(&p).map_err(|e| format!("{}: {e}", p.display()))?;
        Ok(serde_json::from_slice(&bytes).map_err(|e| format!("{}: {e}", p.display()))?)
    }
}

/// A callback told the name of each stage of a run: `checkpoint-written`, `checkpoint-done`,
/// `finished-K` (observer K wrote its closing output) and `outputs-written` (every file but
/// summary.json written).
pub type StageHook = Box<dyn FnMut(&str) + Send>;

/// What a run will do, told to the caller before the first step.
pub struct RunPlan<'a> {
    pub built: &'a Built,
    pub particles: usize,
    pub start_step: u64,
    pub until: u64,
}

/// How to run: worker threads (default every core), the last step (default the scene's end),
/// and a stage hook.
#[derive(Default)]
pub struct RunOptions {
    pub threads: Option<usize>,
    pub steps: Option<u64>,
    pub on_stage: Option<StageHook>,
    /// Set to stop the run with a checkpoint of the current step ([`granvdf_dem::DemError::Interrupted`]).
    pub stop: Option<&'static AtomicBool>,
}

fn stage_name(s: Stage) -> String {
    match s {
        Stage::CheckpointWritten => "checkpoint-written".into(),
        Stage::CheckpointDone => "checkpoint-done".into(),
        Stage::Finished(k) => format!("finished-{k}"),
    }
}

/// The observers of a run, in a fixed order (the checkpoint relies on it). Nothing is written
/// here: the streamed files are created, or cut back to the checkpoint on a resume, at their first
/// flush.
struct Observers {
    energy: EnergyCsv,
    dump: LammpsDump,
    measure: Measure,
    /// With `output.structure_interval` only.
    structure: Option<StructureObserver>,
}

impl Observers {
    fn new(dir: &Path, b: &Built, fresh: bool) -> Result<Observers> {
        let steps = |t: f64| ((t / b.config.dt).round() as u64).max(1);
        let dump_every = b.dump_interval.map_or(u64::MAX, steps);
        let (e, d, se) = (
            dir.join("energy.csv"),
            dir.join(crate::interop::dump::DUMP_FILE),
            dir.join("series.csv"),
        );
        if !fresh {
            for p in [&e, &d, &se] {
                if !p.exists() {
                    return Err(
                        format!("{} is missing: cannot resume this run", p.display()).into(),
                    );
                }
            }
        }
        Ok(Observers {
            energy: EnergyCsv::new(&e, steps(b.energy_interval))?,
            dump: LammpsDump::new(&d, dump_every, (b.dump_from / b.config.dt).round() as u64)?,
            measure: Measure::new(measure_config(b), steps(b.sample_interval), dir)?
                .stop_when_absorbed(b.stop_when_absorbed),
            structure: b
                .structure_interval
                .map(|t| StructureObserver::new(structure_config(b), &measure_config(b), steps(t)))
                .transpose()?,
        })
    }

    fn all(&mut self) -> Vec<&mut dyn Observer> {
        let mut v: Vec<&mut dyn Observer> =
            vec![&mut self.energy, &mut self.dump, &mut self.measure];
        if let Some(s) = self.structure.as_mut() {
            v.push(s);
        }
        v
    }
}

/// FNV-1a of the settings the observers are made with (not the run length, which a resume may
/// extend).
fn plan_tag(b: &Built) -> u64 {
    let m = measure_config(b);
    let text = format!(
        "{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{:?}{}",
        b.sample_interval,
        b.energy_interval,
        b.dump_interval,
        b.checkpoint_interval,
        b.phase_bins,
        b.t_measure,
        m.block,
        b.seed,
        // absent from the tags of runs without them, so that their checkpoints stay valid
        b.structure_interval
            .map_or(String::new(), |t| format!("|structure {t:?}"))
            + &(if b.dump_from > 0.0 {
                format!("|dump from {:?}", b.dump_from)
            } else {
                String::new()
            })
    );
    granvdf_dem::checkpoint::fnv1a(text.as_bytes())
}

/// The step a run ends at: `steps` when given (at least 1 for a fresh run), else the scene's end.
fn last_step(built: &Built, steps: Option<u64>, fresh: bool) -> Result<u64> {
    if fresh && steps == Some(0) {
        return Err("--steps must be at least 1".into());
    }
    Ok(steps.unwrap_or_else(|| (built.t_end / built.config.dt).round() as u64))
}

/// Readies the locked folder `dir` of a run: a fresh run removes what an earlier run left
/// (checkpoint, summary, phase.csv); scene.toml gets the scene as run (on a resume, with the new
/// run length if one was given). Returns the scene's TOML.
fn prepare_folder(dir: &Path, scene: &Scene, built: &Built, fresh: bool) -> Result<String> {
    if fresh {
        for f in ["checkpoint.bin", "summary.json", "phase.csv"] {
            let _ = std::fs::remove_file(dir.join(f));
        }
    }
    let mut text = format!(
        "# granvdf scene `{}`, as run (resolved with overrides)\n",
        built.name
    );
    let scene_toml = scene.to_toml();
    text.push_str(&scene_toml);
    write_atomic(&dir.join("scene.toml"), text.as_bytes())?;
    Ok(scene_toml)
}

/// Runs (or resumes, `fresh` false) `scene` in `dir`; returns the summary, also written to
/// dir/summary.json. Every input is checked before the first byte is written, and the folder is
/// locked for the run (refused if another process writes it; see [`crate::output::FolderLock`]). `on_plan` is told
/// the plan before the first step, `progress` the step count and the horizontal temperature
/// about every 1000 steps.
pub fn run_scene(
    dir: &Path,
    scene: &Scene,
    fresh: bool,
    mut opts: RunOptions,
    on_plan: &mut dyn FnMut(&RunPlan),
    progress: &mut (dyn FnMut(u64, f64) + Send),
) -> Result<RunSummary> {
    let (threads, pool) = thread_pool(opts.threads)?;
    let built = scene.build()?;
    let mut sys = System::new(built.config, &built.spheres, &built.fixed)?;
    let until = last_step(&built, opts.steps, fresh)?;
    let mut hook = opts.on_stage.take();
    // a resume reads the folder under its lock; a fresh run locks it once the scene is checked
    let resume_lock = (!fresh).then(|| FolderLock::acquire(dir)).transpose()?;
    let mut obs = Observers::new(dir, &built, fresh)?;
    let plan = CheckpointPlan {
        every: ((built.checkpoint_interval / built.config.dt).round() as u64).max(1),
        path: dir.join("checkpoint.bin"),
    };
    let mut runner = Runner::new(obs.all(), Some(plan));
    runner.stop = opts.stop;
    runner.plan_tag = plan_tag(&built);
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
    let _lock = match resume_lock {
        Some(l) => l,
        None => claim_dir(dir)?,
    };
    let scene_toml = prepare_folder(dir, scene, &built, fresh)?;
    if let Some(h) = hook.as_mut() {
        let h: &mut (dyn FnMut(&str) + Send) = h.as_mut();
        runner.on_stage = Some(Box::new(move |s: Stage| h(&stage_name(s))));
    }
    on_plan(&RunPlan {
        built: &built,
        particles: sys.len(),
        start_step,
        until,
    });
    let t0 = Instant::now();
    pool.install(|| runner.run(&mut sys, until, 1000, progress))?;
    drop(runner);
    let measure = obs
        .measure
        .report()
        .cloned()
        .ok_or("the measurement observer gave no report")?;
    let this_call = ThisCall {
        fresh,
        start_step,
        wall: t0.elapsed().as_secs_f64(),
        threads,
    };
    let mut summary = RunSummary::of_run(&built, &sys, &this_call, measure, &scene_toml)?;
    if let Some((rep, series)) = obs.structure.as_ref().and_then(|s| s.result()) {
        if let Some(rep) = rep {
            crate::plot::runs::write_structure(rep, dir)?;
            summary.structure = Some(StructureSummary::of(rep));
        }
        crate::plot::runs::write_structure_series(series, dir)?;
    }
    if let Some(h) = hook.as_mut() {
        h("outputs-written");
    }
    write_json(&dir.join("summary.json"), &serde_json::to_value(&summary)?)?;
    Ok(summary)
}

/// What one call of [`run_scene`] did: whether it started afresh, the step it started from, its
/// wall time (s) and its threads.
#[derive(Clone, Copy, Debug)]
struct ThisCall {
    fresh: bool,
    start_step: u64,
    wall: f64,
    threads: usize,
}

impl RunSummary {
    /// The summary of a run that stopped at `sys`: the scene, this call's cost, the measurements
    /// and the lid (scenes with scatterers; the structure is added by the caller).
    fn of_run(
        built: &Built,
        sys: &System,
        this_call: &ThisCall,
        measure: MeasureReport,
        scene_toml: &str,
    ) -> Result<RunSummary> {
        let ThisCall {
            fresh,
            start_step,
            wall,
            threads,
        } = *this_call;
        let done = sys.steps() - start_step;
        let e = sys.energies();
        let c = &built.config.container;
        Ok(RunSummary {
            scene: built.name.clone(),
            seed: built.seed,
            steps: sys.steps(),
            steps_this_run: done,
            resumed_from_step: (!fresh).then_some(start_step),
            simulated_time: sys.time(),
            dt: built.config.dt,
            scheme: built.config.scheme.name().to_string(),
            wall_seconds: wall,
            steps_per_second: done as f64 / wall,
            particle_steps_per_second: done as f64 * sys.len() as f64 / wall,
            particles: sys.len(),
            area_fraction: granvdf_dem::bed::disc_area(
                &(0..sys.len())
                    .map(|i| 2.0 * sys.radius(i))
                    .collect::<Vec<_>>(),
            ) / (c.lx * c.ly),
            fixed_spheres: built.fixed.len(),
            scatterers: built.scatterer_count,
            scatterer_fraction: built.scatterer_fraction,
            box_size: (c.lx, c.ly, c.height),
            drive_gamma: c.drive.gamma(built.config.gravity),
            threads,
            cores: cores(),
            integrates_rotation: sys.integrates_rotation(),
            neighbor_rebuilds: sys.counters().neighbor_rebuilds,
            fixed_slot_overflows: sys.counters().fixed_slot_overflows,
            final_energies: FinalEnergies {
                translational: e.translational,
                rotational: e.rotational,
                temperature_h: e.temperature_h,
            },
            measure,
            structure: None,
            lid: if built.scatterer_count > 0 {
                measure_lid(built, None)?.map(|m| m.report)
            } else {
                None
            },
            provenance: Some(crate::output::provenance::Provenance::current(Some(
                scene_toml,
            ))),
        })
    }
}

/// Writes a measured lid into `dir`: lid.json (the report and the regions' areas), pockets.csv
/// (the distribution of the pocket radius over the free points) and the map lid.png.
pub fn write_lid(map: &granvdf_dem::lid::LidMap, b: &Built, dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)?;
    let mut json = serde_json::to_value(&map.report)?;
    json["region_areas"] = serde_json::to_value(&map.region_areas)?;
    json["scene"] = b.name.clone().into();
    json["scatterers"] = b.scatterer_count.into();
    json["scatterer_fraction"] = b.scatterer_fraction.into();
    write_json(&dir.join("lid.json"), &json)?;
    let free: Vec<f32> = map.pocket.iter().copied().filter(|p| !p.is_nan()).collect();
    let width = 0.02;
    let top = free.iter().copied().fold(0.0f32, f32::max) as f64;
    let bins = ((top / width).floor() as usize + 1).max(1);
    let mut count = vec![0u64; bins];
    for &p in &free {
        count[((p as f64 / width) as usize).min(bins - 1)] += 1;
    }
    let mut csv = crate::output::csv_head(
        "granvdf pockets.csv: the pocket radius (the largest disc around a free point of the board that
stays free, the side walls included) over the free points of the lid's grid.",
        &[
            ("radius_lo", "lower edge of the bin, d"),
            ("radius_hi", "upper edge of the bin, d"),
            ("points", "free grid points in the bin"),
            ("share_of_board", "their share of all grid points"),
        ],
    );
    for (k, c) in count.iter().enumerate() {
        csv.push_str(&format!(
            "{:.3},{:.3},{c},{:.6e}\n",
            k as f64 * width,
            (k + 1) as f64 * width,
            *c as f64 / map.pocket.len() as f64
        ));
    }
    write_atomic(&dir.join("pockets.csv"), csv.as_bytes())?;
    let r = &map.report;
    let title = format!(
        "{}: the lid, free {:.1} % of the board, {} connected free regions",
        b.name,
        100.0 * r.free_fraction,
        r.regions
    );
    crate::plot::figures::fig_lid_map(&dir.join("lid.png"), &title, map, 1.0, 900)?;
    Ok(())
}

/// What `granvdf bench dem` prints: the speed of a scene stepped from rest, one line.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct DemBench {
    pub bench: String,
    pub scene: String,
    pub particles: usize,
    pub fixed_spheres: usize,
    pub steps: u64,
    pub threads: usize,
    pub cores: usize,
    pub wall_seconds: f64,
    pub steps_per_second: f64,
    pub particle_steps_per_second: f64,
    pub neighbor_rebuilds: u64,
    pub spatial_sort: bool,
    /// The vector unit the steps ran on ([`granvdf_dem::vector_unit`]).
    pub vector_unit: String,
}

/// Times `steps` steps of `scene` from rest on `threads` workers (default: every core), with or
/// without the spatial sort of the spheres in memory; no observer, no output.
pub fn bench(
    scene: &Scene,
    steps: u64,
    threads: Option<usize>,
    spatial_sort: bool,
) -> Result<DemBench> {
    let mut built = scene.build()?;
    built.config.spatial_sort = spatial_sort;
    let mut sys = System::new(built.config, &built.spheres, &built.fixed)?;
    let (threads, secs) = with_threads(threads, || {
        let t0 = Instant::now();
        sys.run(steps);
        t0.elapsed().as_secs_f64()
    })?;
    let sps = steps as f64 / secs;
    Ok(DemBench {
        bench: "dem".into(),
        scene: built.name,
        particles: sys.len(),
        fixed_spheres: built.fixed.len(),
        steps,
        threads,
        cores: cores(),
        wall_seconds: secs,
        steps_per_second: sps,
        particle_steps_per_second: sps * sys.len() as f64,
        neighbor_rebuilds: sys.counters().neighbor_rebuilds,
        spatial_sort,
        vector_unit: granvdf_dem::vector_unit().into(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Setting one key of an alternative pair on a preset that gives the other replaces it, and
    /// the scene builds; setting both is still refused by the scene's own check.
    #[test]
    fn a_set_key_replaces_its_alternative_in_the_base() {
        let base = load_scene("paper/steady-1000-6.5").unwrap();
        let lid = base.scatterers.as_ref().unwrap();
        assert!(lid.center_offset.is_some() && lid.plane.is_none());
        let s = with_sets(&base, &["scatterers.plane=1.95".into()]).unwrap();
        let lid = s.scatterers.as_ref().unwrap();
        assert_eq!((lid.center_offset, lid.plane), (None, Some(1.95)));
        s.build().unwrap();
        let drive = base.drive.as_ref().unwrap();
        assert!(drive.amplitude.is_some());
        let s = with_sets(&base, &["drive.gamma=3".into()]).unwrap();
        let drive = s.drive.as_ref().unwrap();
        assert_eq!((drive.amplitude, drive.gamma), (None, Some(3.0)));
        let both = with_sets(
            &base,
            &[
                "scatterers.plane=1.95".into(),
                "scatterers.center_offset=0.15".into(),
            ],
        )
        .unwrap();
        let err = both.build().unwrap_err().to_string();
        assert!(err.contains("give one"), "{err}");
    }
}
