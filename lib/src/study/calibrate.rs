//! `granvdf calibrate`: a fitted reading of the letter. Nelder-Mead (argmin) searches continuous
//! scene parameters (wall friction, tangential damping, scatterer height and fraction, ...) for
//! the smallest chi^2 of the DEM's flatness against the letter's Table 1 rows. Every evaluation
//! runs the rows (times the seeds) in parallel as a sweep would, with the same seeds at every
//! point (common random numbers, so the search sees a deterministic function); each one is
//! appended to `evaluations.jsonl`, and a restarted search replays its log and its finished runs
//! instead of running them again.
//!
//! ```
//! use granvdf::study::calibrate::{check, points_at, rows_of, CalibrationFile};
//! # fn main() -> granvdf::Result {
//! let f: CalibrationFile = toml::from_str(r#"
//! name = "doc"
//! rows = ["paper/steady-1000-6.5", "paper/steady-1000-40"]
//! [[parameter]]
//! key = "contact.bottom.mu"
//! start = 0.5
//! min = 0.05
//! max = 0.8
//! "#)?;
//! check(&f)?;
//! assert_eq!(rows_of(&f)?[1].k_letter, 5.67); // the letter's K at 40 %
//! // the runs of one evaluation: each row, each seed, at mu = 0.3
//! assert_eq!(points_at(&f, &[0.3])?.len(), 2 * f.seeds as usize);
//! # Ok(())
//! # }
//! ```

use crate::analysis::flatness::FlatnessDefinition;
use crate::jobs::dem::RunSummary;
use crate::output::{write_atomic, write_json};
use crate::progress::Progress;
use crate::study::letter::{Row, TABLE1};
use crate::study::sweep::{run_points, spread, Point};
use crate::Result;
use argmin::core::{CostFunction, Executor, State};
use argmin::solver::neldermead::NelderMead;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::Write as _;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// A calibration file (TOML).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CalibrationFile {
    /// Name (default output folder out/calibrate-NAME).
    pub name: String,
    /// Table 1 rows compared, by preset (e.g. "paper/steady-1000-6.5") or label; default the 12
    /// steady rows at N = 1000 and 3000.
    pub rows: Option<Vec<String>>,
    /// Fraction of each row's N simulated (1 = the letter's sizes); the box keeps its area fraction.
    #[serde(default = "one")]
    pub particles_scale: f64,
    /// Run length in drive cycles (the letter: 75).
    #[serde(default = "cycles")]
    pub cycles: f64,
    /// Start of the statistics window, cycles (the letter: 25).
    #[serde(default = "measure_from")]
    pub measure_from_cycles: f64,
    /// Seeds 1 to `seeds` per row; a row's K is their mean, its error their spread (or, for one
    /// seed, the run's jackknife error).
    #[serde(default = "one_u")]
    pub seeds: u64,
    /// The flatness definition compared with the letter's K (`flatness`, `flatness_scaled`,
    /// `flatness_radial`, `flatness_strobe_mean`, `flatness_moving` or `flatness_last5`).
    #[serde(default = "flatness")]
    pub flatness: FlatnessDefinition,
    /// Relative error floor added in quadrature to each row's error: the letter gives K to three
    /// digits and no error, so a row is not fitted more closely than this fraction of its K.
    #[serde(default = "floor")]
    pub error_floor: f64,
    /// Pull^2 given at least to a row whose bed is not steady (the absorbing state) however
    /// large its own error.
    #[serde(default = "dead")]
    pub unsteady_chi2: f64,
    /// Nelder-Mead iterations at most (each takes one to n + 2 evaluations).
    #[serde(default = "iters")]
    pub max_iterations: u64,
    /// Stop when the simplex's chi^2 values spread less than this (sample standard deviation);
    /// below the evaluations' own `chi2_noise` it is met by chance only. Like `max_iterations`,
    /// it may change when a search resumes.
    #[serde(default = "tol")]
    pub tolerance: f64,
    /// Dotted keys set in every run (e.g. a starting reading).
    #[serde(default)]
    pub set: BTreeMap<String, toml::Value>,
    /// The parameters searched.
    pub parameter: Vec<Parameter>,
}

fn one() -> f64 {
    1.0
}
fn one_u() -> u64 {
    1
}
fn cycles() -> f64 {
    75.0
}
fn measure_from() -> f64 {
    25.0
}
fn flatness() -> FlatnessDefinition {
    FlatnessDefinition::Flatness
}
fn floor() -> f64 {
    0.03
}
fn dead() -> f64 {
    100.0
}
fn iters() -> u64 {
    30
}
fn tol() -> f64 {
    0.5
}

/// One searched parameter: a dotted scene key (and keys tied to it), its start, its range and the
/// initial step of the simplex.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct Parameter {
    pub key: String,
    #[serde(default)]
    pub also: Vec<String>,
    /// Short label (default: the key's last part).
    pub label: Option<String>,
    pub start: f64,
    pub min: f64,
    pub max: f64,
    /// Initial simplex step (default a quarter of the range).
    pub step: Option<f64>,
}

impl Parameter {
    fn label(&self) -> String {
        self.label
            .clone()
            .unwrap_or_else(|| self.key.rsplit('.').next().unwrap_or(&self.key).to_string())
    }
}

/// One Table 1 row at one evaluation.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct RowResult {
    pub label: String,
    pub preset: String,
    pub particles: u64,
    #[serde(deserialize_with = "crate::output::nan_or_number")]
    pub k_letter: f64,
    /// Mean over the seeds of the chosen flatness.
    #[serde(deserialize_with = "crate::output::nan_or_number")]
    pub k: f64,
    /// Its error: the standard error from the spread over seeds (or one run's jackknife error).
    #[serde(deserialize_with = "crate::output::nan_or_number")]
    pub k_err: f64,
    pub error_from: String,
    /// Seeds whose run was steady, of `seeds`.
    pub steady: usize,
    pub seeds: usize,
    /// (K - K_letter) / sqrt(k_err^2 + (floor K_letter)^2).
    #[serde(deserialize_with = "crate::output::nan_or_number")]
    pub pull: f64,
    /// This row's term of chi^2 (pull^2, at least `unsteady_chi2` if a seed was not steady).
    #[serde(deserialize_with = "crate::output::nan_or_number")]
    pub chi2: f64,
}

/// One evaluation of the objective.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Evaluation {
    pub index: usize,
    /// The parameters as run (clamped into their ranges).
    pub x: Vec<f64>,
    /// The point the search asked for (may lie outside the ranges).
    pub asked: Vec<f64>,
    /// Sum of the rows' chi^2, plus a penalty for leaving the ranges.
    #[serde(deserialize_with = "crate::output::nan_or_number")]
    pub chi2: f64,
    /// The standard deviation of `chi2` that the seeds' noise alone gives ([`chi2_noise`]): a
    /// difference between two evaluations below it says nothing, and so does a simplex spread.
    #[serde(default, deserialize_with = "crate::output::nan_or_number")]
    pub chi2_noise: f64,
    pub rows: Vec<RowResult>,
    /// Wall-clock seconds of its runs (0 when replayed).
    #[serde(deserialize_with = "crate::output::nan_or_number")]
    pub seconds: f64,
}

/// The outcome of a calibration.
#[derive(Debug, Clone, Serialize)]
pub struct CalibrationReport {
    pub name: String,
    pub parameters: Vec<Parameter>,
    pub flatness: FlatnessDefinition,
    pub particles_scale: f64,
    pub seeds: u64,
    pub best: Evaluation,
    /// Rows minus parameters.
    pub dof: i64,
    pub chi2_per_dof: f64,
    /// Rows of the best reading off by more than 2 errors.
    pub missed: Vec<String>,
    pub evaluations: usize,
    pub iterations: u64,
    pub termination: String,
    /// Whether the best reading fits most rows (more than half within 2 errors).
    pub fits_most_rows: bool,
}

/// Reads a calibration file (TOML); a mistake names the file.
pub fn load(file: &Path) -> Result<CalibrationFile> {
    let text = std::fs::read_to_string(file).map_err(|e| format!("{}: {e}", file.display()))?;
    Ok(toml::from_str(&text).map_err(|e| format!("{}: {e}", file.display()))?)
}

/// The Table 1 rows a calibration compares (by preset or label).
pub fn rows_of(f: &CalibrationFile) -> Result<Vec<&'static Row>> {
    match &f.rows {
        None => Ok(TABLE1
            .iter()
            .filter(|r| r.preset.starts_with("paper/steady-") && (r.n == 1000 || r.n == 3000))
            .collect()),
        Some(names) => names
            .iter()
            .map(|n| {
                TABLE1
                    .iter()
                    .find(|r| r.preset == n || r.label == n)
                    .ok_or_else(|| {
                        let known: Vec<&str> = TABLE1.iter().map(|r| r.preset).collect();
                        format!(
                            "rows: `{n}` is not a Table 1 row; the rows are {}",
                            known.join(", ")
                        )
                        .into()
                    })
            })
            .collect(),
    }
}

/// Refuses values out of range, by field name and range.
pub fn check(f: &CalibrationFile) -> Result {
    let bad = |field: &str, range: &str, v: String| -> Result {
        Err(format!("{field} = {v} is out of range: must be {range}").into())
    };
    if !(f.particles_scale > 0.0 && f.particles_scale <= 1.0) {
        bad(
            "particles_scale",
            "in (0, 1]",
            f.particles_scale.to_string(),
        )?;
    }
    if !(f.cycles > 0.0) {
        bad("cycles", "> 0", f.cycles.to_string())?;
    }
    if !(f.measure_from_cycles >= 0.0 && f.measure_from_cycles < f.cycles) {
        bad(
            "measure_from_cycles",
            ">= 0 and below cycles",
            f.measure_from_cycles.to_string(),
        )?;
    }
    if f.seeds == 0 {
        bad("seeds", ">= 1", "0".into())?;
    }
    if !(f.error_floor >= 0.0) {
        bad("error_floor", ">= 0", f.error_floor.to_string())?;
    }
    if f.parameter.is_empty() {
        return Err("no [[parameter]]: give at least one parameter to search".into());
    }
    for (k, p) in f.parameter.iter().enumerate() {
        let name = format!("parameter[{k}] ({})", p.key);
        if !(p.min < p.max) {
            return Err(format!("{name}: min = {} must be below max = {}", p.min, p.max).into());
        }
        if !(p.start >= p.min && p.start <= p.max) {
            bad(
                &format!("{name}.start"),
                &format!("in [{}, {}]", p.min, p.max),
                p.start.to_string(),
            )?;
        }
        if let Some(s) = p.step {
            if !(s > 0.0 && s <= p.max - p.min) {
                bad(
                    &format!("{name}.step"),
                    &format!("in (0, {}]", p.max - p.min),
                    s.to_string(),
                )?;
            }
        }
    }
    rows_of(f)?;
    Ok(())
}

/// The folder label of a parameter vector (4 decimals each).
fn label_of(params: &[Parameter], x: &[f64]) -> String {
    params
        .iter()
        .zip(x)
        .map(|(p, v)| format!("{}={v:.4}", p.label()))
        .collect::<Vec<_>>()
        .join("_")
}

/// The runs of one evaluation: every row times every seed, largest beds first.
pub fn points_at(f: &CalibrationFile, x: &[f64]) -> Result<Vec<Point>> {
    let mut pts = Vec::new();
    for r in rows_of(f)? {
        let n = ((r.n as f64 * f.particles_scale).round() as i64).max(1);
        for seed in 1..=f.seeds {
            let mut set: Vec<(String, toml::Value)> =
                f.set.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
            set.push(("particles.count".into(), toml::Value::Integer(n)));
            set.push(("run.cycles".into(), toml::Value::Float(f.cycles)));
            set.push((
                "run.measure_from_cycles".into(),
                toml::Value::Float(f.measure_from_cycles),
            ));
            set.push(("seed".into(), toml::Value::Integer(seed as i64)));
            for (p, v) in f.parameter.iter().zip(x) {
                for k in std::iter::once(&p.key).chain(&p.also) {
                    set.push((k.clone(), toml::Value::Float(*v)));
                }
            }
            pts.push((
                n,
                Point {
                    name: format!("{}_seed={seed}", r.preset.trim_start_matches("paper/")),
                    entry: r.preset.to_string(),
                    base: r.preset.to_string(),
                    set,
                },
            ));
        }
    }
    pts.sort_by_key(|(n, _)| std::cmp::Reverse(*n));
    Ok(pts.into_iter().map(|(_, p)| p).collect())
}

/// A row's error in its pull: its own error and the floor's share of the letter's K, in
/// quadrature.
fn row_sigma(k_err: f64, k_letter: f64, error_floor: f64) -> f64 {
    (k_err.powi(2) + (error_floor * k_letter).powi(2)).sqrt()
}

/// A row's term of chi^2: pull^2 (`unsteady_chi2` if the pull is not a number), and at least
/// `unsteady_chi2` unless every seed's bed was steady.
fn row_chi2(pull: f64, all_steady: bool, unsteady_chi2: f64) -> f64 {
    let chi2 = if pull.is_finite() {
        pull * pull
    } else {
        unsteady_chi2
    };
    if all_steady {
        chi2
    } else {
        chi2.max(unsteady_chi2)
    }
}

/// Reads one evaluation's rows from its finished runs and scores them.
fn score(f: &CalibrationFile, dir: &Path) -> Result<Vec<RowResult>> {
    let mut out = Vec::new();
    for r in rows_of(f)? {
        let mut ks = Vec::new();
        let mut errs = Vec::new();
        let mut steady = 0;
        let mut particles = 0;
        for seed in 1..=f.seeds {
            let p = dir.join(format!(
                "{}_seed={seed}",
                r.preset.trim_start_matches("paper/")
            ));
            let s = RunSummary::read(&p)?;
            let (k, err) = f.flatness.of(&s.measure);
            ks.push(k);
            errs.push(err);
            steady += usize::from(s.measure.steady);
            particles = s.particles as u64;
        }
        let (k, _, sem) = spread(&ks);
        let (k_err, from) = match sem {
            Some(e) => (e, "seeds"),
            None => (errs[0], "jackknife"),
        };
        let sigma = row_sigma(k_err, r.k_letter, f.error_floor);
        let pull = (k - r.k_letter) / sigma;
        let chi2 = row_chi2(pull, steady == ks.len(), f.unsteady_chi2);
        out.push(RowResult {
            label: r.label.to_string(),
            preset: r.preset.to_string(),
            particles,
            k_letter: r.k_letter,
            k,
            k_err,
            error_from: from.to_string(),
            steady,
            seeds: ks.len(),
            pull,
            chi2,
        });
    }
    Ok(out)
}

/// The standard deviation of an evaluation's chi^2 from its rows' seed noise. A row's pull is
/// taken as normal with mean `pull` and standard deviation s = k_err / sigma, so its pull^2 has
/// variance v = 2 s^4 + 4 pull^2 s^2. Whether a bed counts as steady is a yes/no per seed: with
/// p = steady / seeds, every seed is steady with chance q = p^seeds, and the row scores pull^2
/// (chance q) or max(pull^2, `unsteady_chi2`). Not counted: the noise of k_err itself (one
/// degree of freedom with two seeds), which for a row whose error is its seeds' spread rather
/// than the floor (a dying bed's) can be larger than all of this; only more seeds measure it.
pub fn chi2_noise(rows: &[RowResult], error_floor: f64, unsteady_chi2: f64) -> f64 {
    rows.iter()
        .map(|r| {
            let sigma = row_sigma(r.k_err, r.k_letter, error_floor);
            let s2 = (r.k_err / sigma).powi(2);
            let (v, jump) = if r.pull.is_finite() && s2.is_finite() {
                let p2 = r.pull * r.pull;
                (2.0 * s2 * s2 + 4.0 * p2 * s2, (unsteady_chi2 - p2).max(0.0))
            } else {
                (0.0, 0.0)
            };
            let q = (r.steady as f64 / r.seeds.max(1) as f64).powi(r.seeds as i32);
            // a row held at unsteady_chi2 varies only where its pull^2 is above it
            let held = if jump > 0.0 { 0.0 } else { v };
            q * v + (1.0 - q) * held + q * (1.0 - q) * jump * jump
        })
        .sum::<f64>()
        .sqrt()
}

/// What is told about the search as it goes (the CLI prints it).
pub type OnEvaluation<'a> = dyn FnMut(&Evaluation, bool) + Send + 'a;

struct Objective<'a> {
    f: &'a CalibrationFile,
    rel: PathBuf,
    dir: PathBuf,
    jobs: usize,
    /// Counts the runs of each evaluation.
    progress: &'a dyn Progress,
    log: Mutex<Log<'a>>,
}

struct Log<'a> {
    done: Vec<Evaluation>,
    /// Index of the next evaluation (replayed ones count).
    next: usize,
    on_eval: Box<OnEvaluation<'a>>,
}

impl CostFunction for Objective<'_> {
    type Param = Vec<f64>;
    type Output = f64;

    fn cost(&self, asked: &Vec<f64>) -> std::result::Result<f64, argmin::core::Error> {
        let params = &self.f.parameter;
        let x: Vec<f64> = params
            .iter()
            .zip(asked)
            .map(|(p, v)| v.clamp(p.min, p.max))
            .collect();
        // leaving the box costs the squared distance in steps, on top of the boundary's chi^2
        let penalty: f64 = params
            .iter()
            .zip(asked.iter().zip(&x))
            .map(|(p, (a, c))| {
                let step = p.step.unwrap_or((p.max - p.min) / 4.0);
                100.0 * ((a - c) / step).powi(2)
            })
            .sum();
        let label = label_of(params, &x);
        let replay = {
            let log = self.log.lock().unwrap();
            log.done
                .iter()
                .find(|e| label_of(params, &e.x) == label)
                .cloned()
        };
        let (rows, seconds, replayed) = match replay {
            Some(e) => (e.rows, 0.0, true),
            None => {
                let t0 = std::time::Instant::now();
                let dir = self.dir.join("runs").join(&label);
                let pts =
                    points_at(self.f, &x).map_err(|e| argmin::core::Error::msg(e.to_string()))?;
                let refs: Vec<&Point> = pts.iter().collect();
                run_points(&refs, &self.rel, &dir, self.jobs, self.progress)
                    .and_then(|done| done.all_finished())
                    .map_err(|e| argmin::core::Error::msg(e.to_string()))?;
                let rows =
                    score(self.f, &dir).map_err(|e| argmin::core::Error::msg(e.to_string()))?;
                (rows, t0.elapsed().as_secs_f64(), false)
            }
        };
        let chi2 = rows.iter().map(|r| r.chi2).sum::<f64>() + penalty;
        let mut log = self.log.lock().unwrap();
        let e = Evaluation {
            index: log.next,
            x,
            asked: asked.clone(),
            chi2,
            chi2_noise: chi2_noise(&rows, self.f.error_floor, self.f.unsteady_chi2),
            rows,
            seconds,
        };
        log.next += 1;
        if !replayed {
            append_line(&self.dir.join("evaluations.jsonl"), &e)
                .map_err(|err| argmin::core::Error::msg(err.to_string()))?;
            log.done.push(e.clone());
        }
        (log.on_eval)(&e, replayed);
        Ok(chi2)
    }
}

/// Appends one JSON line and syncs it (a line cut by a kill is skipped when the log is read).
fn append_line(p: &Path, e: &Evaluation) -> Result {
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(p)?;
    let mut line = serde_json::to_string(e)?;
    line.push('\n');
    f.write_all(line.as_bytes())?;
    f.sync_all()?;
    Ok(())
}

/// The evaluations of an earlier search in `dir` (whole lines only).
pub fn read_log(dir: &Path) -> Vec<Evaluation> {
    std::fs::read_to_string(dir.join("evaluations.jsonl"))
        .unwrap_or_default()
        .lines()
        .filter_map(|l| serde_json::from_str(l).ok())
        .collect()
}

/// The starting simplex: the start and one step along each parameter (inward at a bound).
fn simplex(params: &[Parameter]) -> Vec<Vec<f64>> {
    let x0: Vec<f64> = params.iter().map(|p| p.start).collect();
    let mut s = vec![x0.clone()];
    for (i, p) in params.iter().enumerate() {
        let step = p.step.unwrap_or((p.max - p.min) / 4.0);
        let mut x = x0.clone();
        x[i] = if p.start + step <= p.max {
            p.start + step
        } else {
            p.start - step
        };
        s.push(x);
    }
    s
}

/// A folder holds one calibration: its file is kept there (calibration.toml) and compared on a
/// restart; another calibration's folder is refused. The stop rule (`max_iterations`,
/// `tolerance`) may change between restarts: it decides when the search ends, not what an
/// evaluation runs or where the search goes, so a running search can be given more iterations.
fn keep_file(f: &CalibrationFile, dir: &Path) -> Result {
    let text = toml::to_string(f)?;
    let kept = dir.join("calibration.toml");
    let without_stop_rule = |c: &CalibrationFile| {
        let mut c = c.clone();
        (c.max_iterations, c.tolerance) = (0, 0.0);
        toml::to_string(&c).ok()
    };
    if let Ok(old) = std::fs::read_to_string(&kept) {
        let same = old == text
            || toml::from_str::<CalibrationFile>(&old)
                .ok()
                .and_then(|o| without_stop_rule(&o))
                .is_some_and(|o| Some(o) == without_stop_rule(f));
        if !same {
            return Err(format!(
                "{}: this folder holds another calibration (its file differs); remove the folder or use another --out",
                kept.display()
            )
            .into());
        }
    }
    Ok(write_atomic(&kept, text.as_bytes())?)
}

impl CalibrationReport {
    /// The report of a search whose best evaluation is `best`, after (evaluations, iterations):
    /// chi^2 per degree of freedom and the rows it misses (off by more than 2 errors or not
    /// steady in every seed).
    fn of_best(
        f: &CalibrationFile,
        best: Evaluation,
        (evaluations, iterations): (usize, u64),
        termination: String,
    ) -> CalibrationReport {
        let dof = best.rows.len() as i64 - f.parameter.len() as i64;
        let missed: Vec<String> = best
            .rows
            .iter()
            .filter(|r| !(r.pull.abs() <= 2.0) || r.steady < r.seeds)
            .map(|r| format!("{} ({:+.1} errors)", r.label, r.pull))
            .collect();
        let fits_most_rows = 2 * missed.len() < best.rows.len();
        CalibrationReport {
            name: f.name.clone(),
            parameters: f.parameter.clone(),
            flatness: f.flatness,
            particles_scale: f.particles_scale,
            seeds: f.seeds,
            chi2_per_dof: best.chi2 / dof.max(1) as f64,
            dof,
            missed,
            evaluations,
            iterations,
            termination,
            fits_most_rows,
            best,
        }
    }
}

/// Runs the search in `dir` (resuming from its log), `jobs` DEM runs at a time.
pub fn calibrate(
    f: &CalibrationFile,
    rel: &Path,
    dir: &Path,
    jobs: usize,
    on_eval: Box<OnEvaluation<'_>>,
    progress: &dyn Progress,
) -> Result<CalibrationReport> {
    check(f)?;
    // every scene of the first evaluation is built and checked before anything runs
    let first = points_at(f, &simplex(&f.parameter)[0])?;
    crate::study::sweep::check_points(&first.iter().collect::<Vec<_>>(), rel)?;
    // one search per folder: a second `calibrate` on the same log is refused here
    let _lock = crate::output::claim_dir(dir)?;
    keep_file(f, dir)?;
    let obj = Objective {
        f,
        rel: rel.to_path_buf(),
        dir: dir.to_path_buf(),
        jobs,
        progress,
        log: Mutex::new(Log {
            // chi2_noise is computed again from the logged rows (a log from before it, or from
            // before it counted the steadiness yes/no, gets today's)
            done: read_log(dir)
                .into_iter()
                .map(|mut e| {
                    e.chi2_noise = chi2_noise(&e.rows, f.error_floor, f.unsteady_chi2);
                    e
                })
                .collect(),
            next: 0,
            on_eval,
        }),
    };
    let solver = NelderMead::new(simplex(&f.parameter))
        .with_sd_tolerance(f.tolerance)
        .map_err(|e| e.to_string())?;
    let res = Executor::new(obj, solver)
        .configure(|s| s.max_iters(f.max_iterations))
        .run()
        .map_err(|e| e.to_string())?;
    let iterations = res.state().get_iter();
    let termination = res.state().get_termination_status().to_string();
    let obj = res
        .problem
        .problem
        .ok_or("calibrate: the search lost its problem")?;
    let log = obj.log.into_inner().unwrap();
    let evaluations = log.next;
    let best = log
        .done
        .iter()
        .min_by(|a, b| a.chi2.total_cmp(&b.chi2))
        .cloned()
        .ok_or("calibrate: no evaluation")?;
    let report = CalibrationReport::of_best(f, best, (evaluations, iterations), termination);
    write_json(
        &dir.join("calibration.json"),
        &serde_json::to_value(&report)?,
    )?;
    write_atomic(&dir.join("calibration.md"), markdown(&report).as_bytes())?;
    Ok(report)
}

/// The report of a calibration as Markdown: the best reading, its rows, what it misses.
pub fn markdown(r: &CalibrationReport) -> String {
    use std::fmt::Write as _;
    let mut s = String::new();
    let _ = writeln!(s, "# Calibration `{}`\n", r.name);
    let _ = writeln!(
        s,
        "Nelder-Mead over {} parameters: {} evaluations in {} iterations ({}); `{}` against the letter's K; N at {} of the letter's; {} seed(s) per row.\n",
        r.parameters.len(),
        r.evaluations,
        r.iterations,
        r.termination,
        r.flatness,
        r.particles_scale,
        r.seeds
    );
    let _ = writeln!(s, "Best reading (evaluation {}):\n", r.best.index);
    for (p, v) in r.parameters.iter().zip(&r.best.x) {
        let _ = writeln!(
            s,
            "- `{}` = {v:.4}{}",
            p.key,
            if p.also.is_empty() {
                String::new()
            } else {
                format!(" (also {})", p.also.join(", "))
            }
        );
    }
    let _ = writeln!(
        s,
        "\nchi^2 = {:.1} (± {:.1} from the seeds' noise) over {} rows, {} dof: chi^2/dof = {:.2}. Rows off by more than 2 errors or not steady: {}.\n",
        r.best.chi2,
        r.best.chi2_noise,
        r.best.rows.len(),
        r.dof,
        r.chi2_per_dof,
        if r.missed.is_empty() { "none".to_string() } else { r.missed.join("; ") }
    );
    let _ = writeln!(
        s,
        "| row | N run | letter K | K | error | from | steady | pull |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|");
    for row in &r.best.rows {
        let _ = writeln!(
            s,
            "| {} | {} | {:.2} | {:.2} | {:.2} | {} | {}/{} | {:+.1} |",
            row.label,
            row.particles,
            row.k_letter,
            row.k,
            row.k_err,
            row.error_from,
            row.steady,
            row.seeds,
            row.pull
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    fn file(extra: &str) -> CalibrationFile {
        toml::from_str(&format!(
            "name = \"t\"\n{extra}\n[[parameter]]\nkey = \"contact.bottom.mu\"\nalso = [\"contact.top.mu\"]\nlabel = \"mu_w\"\nstart = 0.3\nmin = 0.0\nmax = 1.0\nstep = 0.2\n"
        ))
        .unwrap()
    }

    /// The default rows are the 12 steady rows at N = 1000 and 3000; an unknown row is refused
    /// with the rows there are; bad values name their field and range.
    #[test]
    fn rows_and_ranges_are_checked() {
        let f = file("");
        let rows = rows_of(&f).unwrap();
        assert_eq!(rows.len(), 12);
        assert!(rows.iter().all(|r| r.n == 1000 || r.n == 3000));
        let e = check(&file("rows = [\"paper/steady-1000-7\"]"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`paper/steady-1000-7` is not a Table 1 row"),
            "{e}"
        );
        assert!(e.contains("paper/steady-1000-6.5"), "{e}");
        let e = check(&file("particles_scale = 1.5"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("particles_scale = 1.5 is out of range: must be in (0, 1]"),
            "{e}"
        );
        // a flatness that is not one of the letter's definitions is refused as the file is read,
        // with the definitions there are
        let e = toml::from_str::<CalibrationFile>(
            "name = \"t\"\nflatness = \"kurtosis\"\nparameter = []\n",
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("flatness = \"kurtosis\""), "{e}");
        assert!(e.contains("unknown variant `kurtosis`"), "{e}");
        for d in FlatnessDefinition::ALL {
            assert!(e.contains(&format!("`{d}`")), "{e}");
        }
        let mut g = file("");
        g.parameter[0].start = 2.0;
        let e = check(&g).unwrap_err().to_string();
        assert!(
            e.contains("parameter[0] (contact.bottom.mu).start = 2 is out of range"),
            "{e}"
        );
    }

    /// A row's K is the mean over its seeds with the spread's standard error; its pull uses the
    /// error floor, and a row with an unsteady seed costs at least `unsteady_chi2`.
    #[test]
    fn rows_are_scored_from_their_summaries() {
        let f = file("rows = [\"paper/steady-1000-40\", \"paper/steady-1000-6.5\"]\nseeds = 2\nerror_floor = 0.0");
        let dir = std::env::temp_dir().join(format!("granvdf-cal-score-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        // a real summary of a tiny run, its flatness and verdict then set per seed
        let mut scene = crate::jobs::dem::load_scene("paper/steady-1000-40").unwrap();
        crate::jobs::dem::apply_overrides(&mut scene, Some(12), Some(0.1), None).unwrap();
        let opts = crate::jobs::dem::RunOptions {
            threads: Some(1),
            ..Default::default()
        };
        let run = crate::jobs::dem::run_scene(
            &dir.join("tiny"),
            &scene,
            true,
            opts,
            &mut |_| {},
            &mut |_, _| {},
        )
        .unwrap();
        let put = |name: &str, k: f64, steady: bool| {
            let d = dir.join(name);
            std::fs::create_dir_all(&d).unwrap();
            let mut s = run.clone();
            (s.measure.flatness, s.measure.flatness_err) = (k, 0.1);
            s.measure.steady = steady;
            s.particles = 1000;
            std::fs::write(d.join("summary.json"), serde_json::to_string(&s).unwrap()).unwrap();
        };
        put("steady-1000-40_seed=1", 5.5, true);
        put("steady-1000-40_seed=2", 5.7, true);
        put("steady-1000-6.5_seed=1", 8.0, true);
        put("steady-1000-6.5_seed=2", 8.2, false);
        let rows = score(&f, &dir).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        let r = &rows[0];
        assert!(
            (r.k - 5.6).abs() < 1e-12 && (r.k_err - 0.1).abs() < 1e-12,
            "{r:?}"
        );
        assert!((r.pull - (5.6 - 5.67) / 0.1).abs() < 1e-9, "{r:?}");
        assert!((r.chi2 - r.pull * r.pull).abs() < 1e-9);
        let u = &rows[1];
        assert_eq!((u.steady, u.chi2), (1, 100.0));
        assert!((u.pull - (8.1 - 8.0) / 0.1).abs() < 1e-9, "{u:?}");
        // with no floor s = 1: pull^2 has variance 2 + 4 pull^2; the row with one steady seed of
        // two is all steady with chance 1/4, scoring pull^2 = 1 instead of 100
        let steady_row = 2.0 + 4.0 * r.pull * r.pull;
        let flip_row = 0.25 * (2.0 + 4.0) + 0.25 * 0.75 * 99f64.powi(2);
        let noise = chi2_noise(&rows, 0.0, 100.0);
        assert!(
            (noise - (steady_row + flip_row).sqrt()).abs() < 1e-9,
            "{noise}"
        );
        // a row whose seeds are all unsteady adds nothing while its chi^2 is held at 100, and
        // its pull's noise once pull^2 is above that
        let mut dead = rows[1].clone();
        dead.steady = 0;
        assert_eq!(chi2_noise(std::slice::from_ref(&dead), 0.0, 100.0), 0.0);
        dead.pull = 12.0;
        let noise = chi2_noise(&[dead], 0.0, 100.0);
        assert!(
            (noise - (2.0f64 + 4.0 * 144.0).sqrt()).abs() < 1e-9,
            "{noise}"
        );
    }

    /// The noise of chi^2 is what the seeds give it: over many draws of two-seed rows of known
    /// spread, one of them at the edge of the absorbing state (each seed steady with chance 1/2),
    /// the standard deviation of chi^2 comes out as `chi2_noise` says with the true error and
    /// chance, to 3 standard errors of a standard deviation over 4000 draws (from their fourth
    /// moment: 1.1 % for a normal chi^2).
    #[test]
    fn the_noise_of_chi2_is_its_spread_over_seed_draws() {
        use rand::{RngExt, SeedableRng};
        use rand_distr::{Distribution, Normal};
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(7);
        let (floor, sd_seed, seeds) = (0.03, 0.06, 2usize);
        // (letter, mean K, chance that a seed's bed is steady)
        let truth = [
            (8.0, 7.4, 1.0),
            (6.9, 4.8, 1.0),
            (5.36, 5.2, 1.0),
            (9.57, 10.6, 0.5),
        ];
        let row = |k_letter: f64, k: f64, k_err: f64, steady: usize| {
            let sigma = row_sigma(k_err, k_letter, floor);
            let pull = (k - k_letter) / sigma;
            let chi2 = row_chi2(pull, steady == seeds, 100.0);
            RowResult {
                label: String::new(),
                preset: String::new(),
                particles: 1000,
                k_letter,
                k,
                k_err,
                error_from: "seeds".into(),
                steady,
                seeds,
                pull,
                chi2,
            }
        };
        let k_err = sd_seed / (seeds as f64).sqrt();
        // the row as one evaluation would see it if its seeds' share of steady beds were exact
        let expected = chi2_noise(
            &truth.map(|(l, k, p)| row(l, k, k_err, (p * seeds as f64) as usize)),
            floor,
            100.0,
        );
        let draws = 4000;
        let chi2: Vec<f64> = (0..draws)
            .map(|_| {
                truth
                    .iter()
                    .map(|&(l, k, p)| {
                        let n = Normal::new(k, k_err).unwrap();
                        let steady = (0..seeds).filter(|_| rng.random_bool(p)).count();
                        row(l, n.sample(&mut rng), k_err, steady).chi2
                    })
                    .sum()
            })
            .collect();
        let (mean, sd, _) = spread(&chi2);
        let moment = |k: i32| chi2.iter().map(|c| (c - mean).powi(k)).sum::<f64>() / draws as f64;
        let rel_se = ((moment(4) / moment(2).powi(2) - 1.0) / (4.0 * draws as f64)).sqrt();
        let rel = (sd / expected - 1.0).abs();
        assert!(
            rel < 3.0 * rel_se,
            "{sd} vs {expected} (relative error {rel}, se {rel_se})"
        );
        // the edge row's yes/no is most of it: without it the noise would be a third
        let steady: Vec<RowResult> = truth[..3]
            .iter()
            .map(|&(l, k, _)| row(l, k, k_err, seeds))
            .collect();
        let smooth = chi2_noise(&steady, floor, 100.0);
        assert!(smooth < expected / 3.0, "{smooth} vs {expected}");
    }

    /// A tiny search runs, logs every evaluation, and a restart replays the log without running
    /// anything again (same evaluations, same best).
    #[test]
    fn a_restarted_search_replays_its_log() {
        let mut f = file("rows = [\"paper/steady-1000-40\"]\nparticles_scale = 0.012\ncycles = 1.0\nmeasure_from_cycles = 0.5\nmax_iterations = 2");
        f.tolerance = 0.0;
        let dir = std::env::temp_dir().join(format!("granvdf-cal-replay-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        // the search's report and how many evaluations it ran (not replayed from the log)
        let search = |f: &CalibrationFile| {
            let mut fresh = 0;
            let r = calibrate(
                f,
                Path::new("."),
                &dir,
                1,
                Box::new(|_, replayed| fresh += usize::from(!replayed)),
                &crate::progress::Quiet,
            );
            (r, fresh)
        };
        let (a, fresh) = search(&f);
        let a = a.unwrap();
        assert!(a.evaluations >= 3, "{a:?}");
        assert_eq!(read_log(&dir).len(), fresh);
        let (b, rerun) = search(&f);
        let b = b.unwrap();
        assert_eq!(rerun, 0);
        assert_eq!(
            (a.best.x.clone(), a.best.chi2),
            (b.best.x.clone(), b.best.chi2)
        );
        assert_eq!(a.evaluations, b.evaluations);
        assert_eq!(a.best.rows[0].particles, 12);
        // more iterations resume the same search: the logged evaluations are replayed and
        // only the new ones run
        f.max_iterations = 4;
        let (c, more) = search(&f);
        let c = c.unwrap();
        assert_eq!(read_log(&dir).len(), fresh + more);
        assert!(
            c.iterations > a.iterations && c.best.chi2 <= a.best.chi2,
            "{c:?}"
        );
        // another calibration in the same folder is refused
        f.seeds = 2;
        let e = search(&f).0.unwrap_err().to_string();
        assert!(e.contains("holds another calibration"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
