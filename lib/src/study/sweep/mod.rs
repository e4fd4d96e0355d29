//! `granvdf sweep`: many runs of a base scene over option values (a product of axes, times a list
//! of named runs), in parallel on the machine's cores, resumable (finished runs are skipped,
//! interrupted ones resume from their checkpoint) and shardable (`--shard i/n` for job arrays);
//! `granvdf sweep merge` collects every summary into one table, `granvdf sweep plot` draws a
//! column of it against an option.
//!
//! ```
//! use granvdf::study::sweep::{points, SweepFile};
//! # fn main() -> granvdf::Result {
//! let f: SweepFile = toml::from_str(r#"
//! name = "doc"
//! base = "paper/steady-1000-40"
//! seeds = 3
//! [[axis]]
//! key = "contact.bottom.mu"
//! values = [0.05, 0.8]
//! "#)?;
//! assert_eq!(points(&f)?.len(), 6); // two values, three seeds each
//! # Ok(())
//! # }
//! ```

pub mod plot;
mod pool;
mod row;

pub use pool::{check_points, run_points, Elsewhere, PointFailure, PointsDone};
pub use row::SweepRow;

use crate::jobs::dem::load_scene;
use crate::output::run_folder::{read_table, CycleRow};
use crate::output::{write_atomic, write_json};
use crate::plot::figures;
use crate::progress::Progress;
use crate::Result;
use granvdf_dem::scene::Scene;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// What `granvdf sweep run` was asked: the sweep file and how to run it.
#[derive(Clone, Debug, Default)]
pub struct SweepRun {
    /// The sweep file (TOML).
    pub file: PathBuf,
    /// Output folder (None: out/sweep-NAME).
    pub out: Option<PathBuf>,
    /// Runs at once (None: the number of cores); each run uses one thread.
    pub jobs: Option<usize>,
    /// Only the runs k with k mod n == i, as (i, n) (for cluster job arrays).
    pub shard: Option<(usize, usize)>,
    /// Every point with the seeds 1 to K (folders NAME_seed=k); overrides the file's `seeds`.
    pub seeds: Option<u64>,
    /// `KEY=VALUE` scene keys set in every point after the file's own (`--set`; not an axis key).
    pub set: Vec<String>,
}

/// A sweep file.
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepFile {
    /// Name (default output folder out/sweep-NAME).
    pub name: String,
    /// Base scene: a preset name or a scene file (relative to the sweep file).
    pub base: Option<String>,
    /// Dotted keys set in every run, e.g. "run.cycles" = 25.
    #[serde(default)]
    pub set: BTreeMap<String, toml::Value>,
    /// Axes: every combination of their values is run.
    #[serde(default)]
    pub axis: Vec<Axis>,
    /// Named runs (each with its own base and settings); the axes apply to each.
    #[serde(default)]
    pub run: Vec<RunEntry>,
    /// Every point is run with the seeds 1 to `seeds` (a `seed` axis in all but name).
    pub seeds: Option<u64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Axis {
    /// Dotted key into the scene, e.g. "contact.bottom.mu".
    pub key: String,
    /// Further keys that take the same value at each point (plate and board friction together).
    #[serde(default)]
    pub also: Vec<String>,
    pub values: Vec<toml::Value>,
    /// Short label for run names (default: the last part of the key).
    pub label: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RunEntry {
    pub name: String,
    pub base: Option<String>,
    #[serde(default)]
    pub set: BTreeMap<String, toml::Value>,
}

/// One resolved run: its folder name, base and every key it sets.
#[derive(Debug, Clone)]
pub struct Point {
    pub name: String,
    /// The named run (`[[run]] name`) it comes from, empty for a sweep without named runs.
    pub entry: String,
    pub base: String,
    pub set: Vec<(String, toml::Value)>,
}

fn text(v: &toml::Value) -> String {
    match v {
        toml::Value::String(s) => s.clone(),
        other => other.to_string(),
    }
}

/// A combination of axis values: the name parts and the keys it sets.
type Combo = (Vec<String>, Vec<(String, toml::Value)>);

/// Every run of a sweep, in a fixed order; with `seeds`, each point once per seed 1..=seeds.
pub fn points(f: &SweepFile) -> Result<Vec<Point>> {
    let mut out = points_one_seed(f)?;
    if let Some(k) = f.seeds {
        if k == 0 {
            return Err(
                "seeds = 0 is out of range: must be >= 1 (the seeds run are 1 to seeds)".into(),
            );
        }
        if let Some(p) = out
            .iter()
            .find(|p| p.set.iter().any(|(key, _)| key == "seed"))
        {
            return Err(format!(
                "run `{}` sets `seed` and the sweep asks for seeds 1 to {k}: keep one of the two",
                p.name
            )
            .into());
        }
        out = out
            .into_iter()
            .flat_map(|p| {
                (1..=k).map(move |seed| {
                    let mut q = p.clone();
                    q.name = format!("{}_seed={seed}", p.name);
                    q.set
                        .push(("seed".to_string(), toml::Value::Integer(seed as i64)));
                    q
                })
            })
            .collect();
    }
    Ok(out)
}

/// Each key has one source: two axes (or an axis and its `also`) may not set the same key, nor
/// may a `set` table set a key an axis varies.
fn check_key_sources(f: &SweepFile, runs: &[RunEntry]) -> Result {
    let mut axis_keys: Vec<&str> = Vec::new();
    for a in &f.axis {
        for k in std::iter::once(&a.key).chain(&a.also) {
            if axis_keys.contains(&k.as_str()) {
                return Err(format!(
                    "key `{k}` is set by two axes (or twice by one); give each key one axis"
                )
                .into());
            }
            axis_keys.push(k);
        }
    }
    for k in f.set.keys().chain(runs.iter().flat_map(|r| r.set.keys())) {
        if axis_keys.contains(&k.as_str()) {
            return Err(
                format!("key `{k}` is both in a `set` table and on an axis; keep one").into(),
            );
        }
    }
    Ok(())
}

/// Every combination of the axes' values, each as its name parts (`label=value`) and the keys it
/// sets (an axis's `also` keys with its value).
fn axis_combinations(f: &SweepFile) -> Result<Vec<Combo>> {
    let mut combos: Vec<Combo> = vec![(Vec::new(), Vec::new())];
    for a in &f.axis {
        if a.values.is_empty() {
            return Err(format!("axis `{}` has no values", a.key).into());
        }
        let label = a
            .label
            .clone()
            .unwrap_or_else(|| a.key.rsplit('.').next().unwrap_or(&a.key).to_string());
        combos = combos
            .into_iter()
            .flat_map(|(names, sets)| {
                let label = &label;
                a.values
                    .iter()
                    .map(move |v| {
                        let mut n = names.clone();
                        n.push(format!("{label}={}", text(v)));
                        let mut s = sets.clone();
                        s.push((a.key.clone(), v.clone()));
                        s.extend(a.also.iter().map(|k| (k.clone(), v.clone())));
                        (n, s)
                    })
                    .collect::<Vec<_>>()
            })
            .collect();
    }
    Ok(combos)
}

/// A run name with every character but ASCII letters, digits and `=._-+` replaced by `-`.
fn file_safe(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || "=._-+".contains(c) {
                c
            } else {
                '-'
            }
        })
        .collect()
}

fn points_one_seed(f: &SweepFile) -> Result<Vec<Point>> {
    let runs: Vec<RunEntry> = if f.run.is_empty() {
        vec![RunEntry {
            name: String::new(),
            base: None,
            set: BTreeMap::new(),
        }]
    } else {
        f.run
            .iter()
            .map(|r| RunEntry {
                name: r.name.clone(),
                base: r.base.clone(),
                set: r.set.clone(),
            })
            .collect()
    };
    check_key_sources(f, &runs)?;
    let mut out = Vec::new();
    for r in &runs {
        let base = r.base.clone().or_else(|| f.base.clone()).ok_or_else(|| {
            format!(
                "run `{}` has no base scene: set `base` in the sweep or the run",
                r.name
            )
        })?;
        let combos = axis_combinations(f)?;
        for (names, sets) in combos {
            let mut set: Vec<(String, toml::Value)> =
                f.set.iter().map(|(k, v)| (k.clone(), v.clone())).collect();
            set.extend(r.set.iter().map(|(k, v)| (k.clone(), v.clone())));
            set.extend(sets);
            let mut parts: Vec<String> = Vec::new();
            if !r.name.is_empty() {
                parts.push(r.name.clone());
            }
            parts.extend(names);
            let name = if parts.is_empty() {
                "run".to_string()
            } else {
                parts.join("_")
            };
            let name = file_safe(&name);
            out.push(Point {
                name,
                entry: r.name.clone(),
                base: base.clone(),
                set,
            });
        }
    }
    let mut seen = std::collections::HashSet::new();
    for p in &out {
        if !seen.insert(p.name.clone()) {
            return Err(format!(
                "two runs are both named `{}`: give the runs distinct names",
                p.name
            )
            .into());
        }
    }
    Ok(out)
}

/// The scene of a point: its base with every key set, checked like a scene file.
pub fn scene_of(p: &Point, rel: &Path) -> Result<Scene> {
    let base = if granvdf_dem::presets::preset(&p.base).is_some() {
        p.base.clone()
    } else {
        rel.join(&p.base).display().to_string()
    };
    let scene = load_scene(&base)?;
    crate::jobs::dem::with_keys(&scene, &p.set)
        .map_err(|e| crate::Error::from(format!("run `{}`: scene file: {e}", p.name)))
}

/// [`points`] with the command line's `--set KEY=VALUE` applied to every point after the file's
/// own keys; a key that an axis varies (or `seed` under `seeds`) is refused, since it would
/// erase the axis.
pub fn points_with(f: &SweepFile, set: &[String]) -> Result<Vec<Point>> {
    let extra: Vec<(String, toml::Value)> = set
        .iter()
        .map(|s| crate::jobs::dem::parse_set(s))
        .collect::<Result<_>>()?;
    for (k, _) in &extra {
        if f.axis.iter().any(|a| &a.key == k || a.also.contains(k)) {
            return Err(format!(
                "--set {k}: the sweep varies `{k}` along an axis; drop the --set or the axis"
            )
            .into());
        }
        if k == "seed" && f.seeds.is_some() {
            return Err(
                "--set seed: the sweep runs the seeds 1 to `seeds`; drop one of the two".into(),
            );
        }
    }
    let mut all = points(f)?;
    for p in &mut all {
        p.set.extend(extra.iter().cloned());
    }
    Ok(all)
}

/// Reads and checks a sweep file.
pub fn load(file: &Path) -> Result<SweepFile> {
    let text = std::fs::read_to_string(file).map_err(|e| format!("{}: {e}", file.display()))?;
    Ok(toml::from_str(&text).map_err(|e| format!("{}: {e}", file.display()))?)
}

/// One line per run of a sweep file (`granvdf sweep list`): index, name, base and the keys set.
pub fn list(file: &Path, seeds: Option<u64>, set: &[String]) -> Result<Vec<String>> {
    let mut f = load(file)?;
    if seeds.is_some() {
        f.seeds = seeds;
    }
    Ok(points_with(&f, set)?
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let sets: Vec<String> = p
                .set
                .iter()
                .map(|(k, v)| format!("{k}={}", text(v)))
                .collect();
            format!("{k:4} {:40} {} {}", p.name, p.base, sets.join(" "))
        })
        .collect())
}

/// Runs the points of a sweep (of its shard) that are not finished, then merges the folder.
pub fn run_sweep(a: &SweepRun, progress: &dyn Progress) -> Result {
    let mut f = load(&a.file)?;
    if a.seeds.is_some() {
        f.seeds = a.seeds;
    }
    let rel = a.file.parent().unwrap_or(Path::new(".")).to_path_buf();
    let dir = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(format!("sweep-{}", f.name)));
    let (si, sn) = a.shard.unwrap_or((0, 1));
    if sn == 0 || si >= sn {
        return Err(format!("--shard {si}/{sn}: need 0 <= i < n").into());
    }
    let all = points_with(&f, &a.set)?;
    check_points(&all.iter().collect::<Vec<_>>(), &rel)?;
    if a.jobs == Some(0) {
        return Err(
            "--jobs = 0 is out of range: must be >= 1 (omit it for one run per core)".into(),
        );
    }
    let mine: Vec<&Point> = all
        .iter()
        .enumerate()
        .filter(|(k, _)| k % sn == si)
        .map(|(_, p)| p)
        .collect();
    let jobs = a
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1);
    progress.note(&format!(
        "granvdf sweep `{}`: {} runs here (of {}), {} at a time, into {}",
        f.name,
        mine.len(),
        all.len(),
        jobs,
        dir.display()
    ));
    let done = run_points(&mine, &rel, &dir, jobs, progress)?;
    progress.note(&merge(&dir)?.to_string());
    let missing: Vec<&str> = all
        .iter()
        .filter(|p| !dir.join(&p.name).exists())
        .map(|p| p.name.as_str())
        .collect();
    if !missing.is_empty() {
        progress.note(&format!(
            "granvdf: {} of the sweep's {} runs are not started (other shards?): {}",
            missing.len(),
            all.len(),
            missing.join(", ")
        ));
    }
    if !done.elsewhere.is_empty() {
        progress.note(&format!(
            "granvdf: {} runs are running elsewhere (skipped here; run this sweep again once they end to merge them):\n  {}",
            done.elsewhere.len(),
            done.elsewhere
                .iter()
                .map(Elsewhere::to_string)
                .collect::<Vec<_>>()
                .join("\n  ")
        ));
    }
    PointsDone {
        elsewhere: Vec::new(),
        ..done
    }
    .all_finished()
}

/// The dotted keys whose values differ between two scenes (at most five, then a count).
pub(crate) fn scene_differences(a: &Scene, b: &Scene) -> String {
    fn flat(prefix: &str, t: &toml::Table, out: &mut BTreeMap<String, String>) {
        for (k, v) in t {
            let key = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            match v {
                toml::Value::Table(sub) => flat(&key, sub, out),
                other => {
                    out.insert(key, other.to_string());
                }
            }
        }
    }
    let table = |s: &Scene| {
        let mut m = BTreeMap::new();
        flat("", &toml::Table::try_from(s).unwrap_or_default(), &mut m);
        m
    };
    let (ta, tb) = (table(a), table(b));
    let keys: Vec<String> = ta
        .keys()
        .chain(tb.keys())
        .filter(|k| ta.get(*k) != tb.get(*k))
        .cloned()
        .collect::<std::collections::BTreeSet<_>>()
        .into_iter()
        .collect();
    let n = keys.len();
    let shown: Vec<String> = keys
        .iter()
        .take(5)
        .map(|k| {
            format!(
                "{k}: {} then, {} now",
                ta.get(k).map_or("unset", |v| v.as_str()),
                tb.get(k).map_or("unset", |v| v.as_str())
            )
        })
        .collect();
    if n > 5 {
        format!("{} and {} more", shown.join("; "), n - 5)
    } else if shown.is_empty() {
        "the scenes".to_string()
    } else {
        shown.join("; ")
    }
}

/// Columns of groups.csv that are the same for every seed of a point (taken from its first run).
const SAME_IN_GROUP: [&str; 4] = [
    "particles",
    "area_fraction",
    "drive_gamma",
    "flatness_radial_bin",
];

/// The name of a run's seed group: its name without the `seed=...` part.
pub fn group_name(run: &str) -> String {
    let parts: Vec<&str> = run.split('_').filter(|p| !p.starts_with("seed=")).collect();
    if parts.is_empty() {
        "run".to_string()
    } else {
        parts.join("_")
    }
}

/// Mean, sample standard deviation and the standard error of the mean of finite values
/// (the deviation is 0 and the error None for one value).
pub fn spread(v: &[f64]) -> (f64, f64, Option<f64>) {
    let n = v.len() as f64;
    let mean = v.iter().sum::<f64>() / n;
    if v.len() < 2 {
        return (mean, 0.0, None);
    }
    let sd = (v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt();
    (mean, sd, Some(sd / n.sqrt()))
}

/// The identity of a row's seed group: its base scene, the keys its point sets but the seed, and
/// the scene's identity (a run that no sweep made).
fn seed_group_key(point: &serde_json::Value) -> String {
    let mut set = point["set"].as_object().cloned().unwrap_or_default();
    set.remove("seed");
    format!(
        "{}|{}|{}",
        point["base"],
        serde_json::Value::Object(set),
        point["identity"]
    )
}

/// The group's columns: those the same in every seed from its first run, and per numeric
/// quantity its mean over the seeds, `_err` (the spread's standard error, or the jackknife's for
/// one seed), `_sd` and `_jk`; a quantity not finite in every seed is left out.
fn column_means(m: &[&MergedRun], o: &mut serde_json::Map<String, serde_json::Value>) {
    use serde_json::Value;
    let values: Vec<Vec<(&str, Value)>> = m.iter().map(|r| r.row.values()).collect();
    let column = |name: &str| SweepRow::COLUMNS.iter().position(|c| *c == name);
    for (ci, &c) in SweepRow::COLUMNS.iter().enumerate() {
        if SAME_IN_GROUP.contains(&c) {
            o.insert(c.into(), values[0][ci].1.clone());
            continue;
        }
        // the wall clock is no property of the point
        if c.ends_with("_err")
            || [
                "seed",
                "steady",
                "steps_per_second",
                "wall_seconds",
                // the lifetimes are summarised by the survival columns
                "absorbed_at_cycle",
                "cycles_observed",
            ]
            .contains(&c)
        {
            continue;
        }
        let vals: Vec<f64> = values
            .iter()
            .filter_map(|v| v[ci].1.as_f64())
            .filter(|x| x.is_finite())
            .collect();
        if vals.len() != m.len() {
            continue;
        }
        let (mean, sd, sem) = spread(&vals);
        let errs: Vec<f64> = column(&format!("{c}_err"))
            .map(|ei| values.iter().filter_map(|v| v[ei].1.as_f64()).collect())
            .unwrap_or_default();
        let jk = (errs.len() == m.len() && !errs.is_empty())
            .then(|| errs.iter().map(|e| e * e).sum::<f64>().sqrt() / errs.len() as f64);
        o.insert(c.into(), mean.into());
        o.insert(
            format!("{c}_err"),
            sem.or(jk).map_or(Value::Null, Value::from),
        );
        o.insert(format!("{c}_sd"), sd.into());
        o.insert(format!("{c}_jk"), jk.map_or(Value::Null, Value::from));
    }
}

/// The seed groups of merged rows (rows differing only in `seed`): for each numeric column its
/// mean over the seeds, `_err` the standard error of that mean from the spread over seeds (for a
/// single seed, the run's own jackknife error, and `error_from` says which), `_sd` the spread,
/// `_jk` the jackknife error of the mean (sqrt of the summed squared errors over n); `count`,
/// `seeds`, and `steady_count` the seeds whose run was steady.
pub fn groups(rows: &[MergedRun]) -> Vec<serde_json::Value> {
    use crate::analysis::Life;
    use serde_json::{json, Map, Value};
    let mut order: Vec<String> = Vec::new();
    let mut members: BTreeMap<String, Vec<&MergedRun>> = BTreeMap::new();
    for r in rows {
        let key = seed_group_key(&r.point);
        if !members.contains_key(&key) {
            order.push(key.clone());
        }
        members.entry(key).or_default().push(r);
    }
    order
        .iter()
        .map(|key| {
            let m = &members[key];
            let first = m[0];
            let mut set = first.point["set"].as_object().cloned().unwrap_or_default();
            set.remove("seed");
            let mut o = Map::new();
            o.insert("run".into(), group_name(&first.run).into());
            o.insert(
                "point".into(),
                json!({"base": first.point["base"], "entry": first.point["entry"], "set": set}),
            );
            o.insert("count".into(), m.len().into());
            o.insert(
                "seeds".into(),
                m.iter().map(|r| r.row.seed).collect::<Vec<_>>().into(),
            );
            o.insert(
                "error_from".into(),
                if m.len() > 1 { "seeds" } else { "jackknife" }.into(),
            );
            let steady = m.iter().filter(|r| r.row.steady).count();
            o.insert("steady_count".into(), steady.into());
            o.insert("steady".into(), (steady == m.len()).into());
            for (name, life) in [
                ("alive_count", Life::Alive),
                ("absorbed_count", Life::Absorbed),
            ] {
                let n = m.iter().filter(|r| r.row.life == life).count();
                o.insert(name.into(), n.into());
            }
            survival_columns(m, &mut o);
            column_means(m, &mut o);
            Value::Object(o)
        })
        .collect()
}

/// A run merged into the sweep's table: its folder's name, its point (point.json, or its
/// scene's identity for a run that no sweep made) and its row.
#[derive(Clone, Debug, PartialEq)]
pub struct MergedRun {
    pub run: String,
    pub point: serde_json::Value,
    pub row: SweepRow,
}

impl MergedRun {
    /// Its object in table.json: the run, its point and every column.
    fn json(&self) -> serde_json::Value {
        let mut o = serde_json::Map::new();
        o.insert("run".into(), self.run.clone().into());
        o.insert("point".into(), self.point.clone());
        for (c, v) in self.row.values() {
            o.insert(c.to_string(), v);
        }
        serde_json::Value::Object(o)
    }
}

/// The lifetimes of a group's runs as (cycles, died): the cycle a bed was absorbed, or the
/// cycles a run observed with its bed alive (censored); and the longest run's cycles. None when
/// a run was written before lifetimes were measured.
fn lifetimes(m: &[&MergedRun]) -> Option<(Vec<(f64, bool)>, f64)> {
    let obs = m
        .iter()
        .map(|r| {
            let seen = Some(r.row.cycles_observed).filter(|&c| c > 0)? as f64;
            Some(match r.row.absorbed_at_cycle {
                Some(c) => (c as f64, true),
                None => (seen, false),
            })
        })
        .collect::<Option<Vec<_>>>()?;
    let horizon = m.iter().map(|r| r.row.cycles_observed).max().unwrap_or(0) as f64;
    Some((obs, horizon))
}

/// The Kaplan-Meier survival of a group's beds over its seeds
/// ([`crate::analysis::survival`]): at the longest run's end (`survival_cycles`), with
/// Greenwood's error, and the median lifetime (null: more than half still alive); nothing for
/// runs written before lifetimes were measured.
fn survival_columns(m: &[&MergedRun], o: &mut serde_json::Map<String, serde_json::Value>) {
    use crate::analysis::survival::{kaplan_meier, median_lifetime, survival_at};
    let Some((obs, horizon)) = lifetimes(m) else {
        return;
    };
    let curve = kaplan_meier(&obs);
    let (s, e) = survival_at(&curve, horizon);
    o.insert("survival_cycles".into(), horizon.into());
    o.insert("survival".into(), s.into());
    o.insert("survival_err".into(), e.into());
    o.insert(
        "lifetime_median".into(),
        median_lifetime(&curve).map_or(serde_json::Value::Null, Into::into),
    );
    o.insert(
        "survival_curve".into(),
        serde_json::to_value(&curve).unwrap_or_default(),
    );
}

/// survival.csv and survival.png, for sweeps whose groups have two seeds or more with measured
/// lifetimes: each group's Kaplan-Meier curve (`survival_curve` of [`groups`]) with Greenwood's
/// error; moving_fraction.png and k_per_cycle.png, the moving fraction and K per cycle of every
/// run (from its cycles.csv).
fn write_survival(dir: &Path, rows: &[MergedRun], groups: &[serde_json::Value]) -> Result {
    use crate::analysis::survival::SurvivalStep;
    let mut csv = crate::output::csv_head(
        "granvdf survival.csv: the Kaplan-Meier share of each group's beds still alive (not absorbed)\nafter t cycles, one line per cycle at which some bed died, with Greenwood's standard error.",
        &[
            ("group", "the seed group"),
            ("seeds", "runs in the group"),
            ("t", "cycle of the deaths"),
            ("at_risk", "beds alive and observed at t"),
            ("events", "beds that died at t"),
            ("survival", "estimated share alive after t"),
            ("survival_err", "its standard error"),
        ],
    );
    let mut curves: Vec<figures::ErrSeries> = Vec::new();
    for g in groups {
        let seeds = g["count"].as_u64().unwrap_or(0);
        let curve: Option<Vec<SurvivalStep>> =
            serde_json::from_value(g["survival_curve"].clone()).ok();
        let (Some(curve), true) = (curve, seeds >= 2) else {
            continue;
        };
        let name = g["run"].as_str().unwrap_or("run");
        let mut pts = vec![(0.0, 1.0, 0.0)];
        for st in &curve {
            csv.push_str(&format!(
                "{name},{seeds},{},{},{},{:.6},{:.6}\n",
                st.t, st.at_risk, st.events, st.survival, st.err
            ));
            let before = pts.last().map_or((1.0, 0.0), |p| (p.1, p.2));
            pts.push((st.t, before.0, before.1));
            pts.push((st.t, st.survival, st.err));
        }
        let last = pts.last().copied().unwrap_or((0.0, 1.0, 0.0));
        pts.push((
            g["survival_cycles"].as_f64().unwrap_or(last.0),
            last.1,
            last.2,
        ));
        curves.push((format!("{name} ({seeds} seeds)"), pts));
    }
    if curves.is_empty() {
        return Ok(());
    }
    write_atomic(&dir.join("survival.csv"), csv.as_bytes())?;
    figures::fig_timeseries(
        &dir.join("survival.png"),
        "Beds still alive (Kaplan-Meier over seeds, Greenwood error)",
        "drive cycles",
        "share of beds not absorbed",
        &curves,
        // the axis from 0, so that a sweep whose beds all live shows 1 against it
        &[("all absorbed".to_string(), 0.0)],
        false,
        figures::TIMESERIES_SIZE,
    )?;
    draw_runs_per_cycle(dir, rows)
}

/// moving_fraction.png and k_per_cycle.png: the moving fraction and K per cycle of every run of
/// the sweep, coloured by seed group.
fn draw_runs_per_cycle(dir: &Path, rows: &[MergedRun]) -> Result {
    // every run's cycles.csv read once, with its seed group
    let mut cycles: Vec<(String, Vec<CycleRow>)> = Vec::new();
    for r in rows {
        if let Ok(c) = read_table::<CycleRow>(&dir.join(&r.run)) {
            cycles.push((group_name(&r.run), c));
        }
    }
    let absorbed = vec![(
        "absorbed below".to_string(),
        crate::analysis::ABSORBED_FRACTION,
    )];
    // per cycle of every run: (the quantity, file, title, axis label, log y, references)
    let per_cycle = [
        (
            (|r| r.moving_fraction) as fn(&CycleRow) -> f64,
            "moving_fraction.png",
            "Moving fraction per cycle of every run, coloured by seed group (absorbed under 0.1 for three cycles)",
            "moving fraction",
            false,
            absorbed,
        ),
        (
            |r| r.flatness,
            "k_per_cycle.png",
            "K per cycle of every run, coloured by seed group (pooled over the cycle's samples)",
            "K = <v_x^4>/<v_x^2>^2",
            true,
            vec![],
        ),
    ];
    for (of, file, title, y_label, log_y, lines) in per_cycle {
        // one colour per seed group, in the order of the rows
        let mut series: Vec<figures::RunGroup> = Vec::new();
        for (group, c) in &cycles {
            let pts: Vec<(f64, f64)> = c.iter().map(|r| (r.block as f64, of(r))).collect();
            match series.iter_mut().find(|s| &s.0 == group) {
                Some(s) => s.1.push(pts),
                None => series.push((group.clone(), vec![pts])),
            }
        }
        // a bed at rest from the start has no finite K: no figure rather than a failed merge
        crate::plot::runs::unless_empty(figures::fig_runs_by_group(
            &dir.join(file),
            title,
            "drive cycle",
            y_label,
            &series,
            &lines,
            log_y,
            figures::TIMESERIES_SIZE,
        ))?;
    }
    Ok(())
}

/// A JSON value as a CSV cell: empty for null, strings without quotes.
fn cell(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::Null => String::new(),
        serde_json::Value::String(s) => s.clone(),
        o => o.to_string(),
    }
}

/// The point of a run folder that no sweep wrote (no point.json): its scene's name as the base,
/// and its identity, a hash of its scene.toml with every `seed` key removed, so that runs of one
/// scene group by seed and runs of different scenes never do.
fn scene_point(run: &Path) -> serde_json::Value {
    let text = std::fs::read_to_string(run.join("scene.toml")).unwrap_or_default();
    let name = text
        .parse::<toml::Table>()
        .ok()
        .and_then(|t| t.get("name").and_then(|n| n.as_str()).map(String::from))
        .unwrap_or_else(|| "unnamed scene".to_string());
    let (_, identity) = crate::output::provenance::scene_hashes(&text);
    serde_json::json!({"base": name, "set": {}, "identity": identity})
}

pub fn merge(dir: &Path) -> Result<Merged> {
    let mut rows = Vec::new();
    let mut keys: Vec<String> = Vec::new();
    let mut entries: Vec<PathBuf> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.join("summary.json").exists())
        .collect();
    entries.sort();
    let pending = pending_runs(dir)?;
    for e in &entries {
        let row = SweepRow::of(&crate::jobs::dem::RunSummary::read(e)?);
        let point: serde_json::Value = match std::fs::read(e.join("point.json"))
            .ok()
            .and_then(|b| serde_json::from_slice(&b).ok())
        {
            Some(p) => p,
            // a run that no sweep made: it is its own point, named by its scene
            None => scene_point(e),
        };
        if let Some(m) = point["set"].as_object() {
            for k in m.keys() {
                if !keys.contains(k) {
                    keys.push(k.clone());
                }
            }
        }
        rows.push(MergedRun {
            run: e.file_name().unwrap().to_string_lossy().to_string(),
            point,
            row,
        });
    }
    let mut header: Vec<&str> = vec!["run", "base"];
    header.extend(keys.iter().map(String::as_str));
    header.extend(SweepRow::COLUMNS);
    let mut lines = Vec::new();
    for r in &rows {
        let mut line = vec![r.run.clone(), cell(&r.point["base"])];
        line.extend(keys.iter().map(|k| cell(&r.point["set"][k])));
        line.extend(r.row.values().iter().map(|(_, v)| cell(v)));
        lines.push(line);
    }
    let csv = format!(
        "# granvdf table.csv: one row per sweep point: its run folder, base scene and the keys the sweep\n# set, then values of its summary.json (same names and units as `dem run`; _err columns are\n# jackknife errors over cycles)\n{}",
        crate::output::csv::write_rows(&header, lines)
    );
    write_atomic(&dir.join("table.csv"), csv.as_bytes())?;
    let groups = groups(&rows);
    let scenes: std::collections::BTreeSet<String> = rows
        .iter()
        .map(|r| format!("{}|{}", r.point["base"], r.point["identity"]))
        .collect();
    write_survival(dir, &rows, &groups)?;
    let json: Vec<serde_json::Value> = rows.iter().map(MergedRun::json).collect();
    write_json(&dir.join("table.json"), &serde_json::Value::Array(json))?;
    write_groups(dir, &keys, &groups)?;
    Ok(Merged {
        dir: dir.to_path_buf(),
        merged: rows.len(),
        groups: groups.len(),
        scenes: scenes.len(),
        running: pending
            .iter()
            .filter(|p| p.1)
            .map(|p| p.0.clone())
            .collect(),
        unfinished: pending
            .iter()
            .filter(|p| !p.1)
            .map(|p| p.0.clone())
            .collect(),
    })
}

/// What [`merge`] collected, and the run folders it left out because they have no summary yet.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Merged {
    /// The sweep folder.
    pub dir: PathBuf,
    /// Runs merged into table.csv and table.json.
    pub merged: usize,
    /// Seed groups in groups.csv and groups.json.
    pub groups: usize,
    /// Different base scenes among the runs (a run without point.json counts by its scene.toml,
    /// seed aside); seeds are grouped within a scene only.
    pub scenes: usize,
    /// Run folders that a live process is writing.
    pub running: Vec<String>,
    /// Run folders that stopped or failed before their summary (a later `sweep run` continues them).
    pub unfinished: Vec<String>,
}

impl std::fmt::Display for Merged {
    /// What `granvdf sweep merge` says: what went where, and what was left out.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "granvdf: merged {} runs into {}/table.csv and table.json, {} seed groups into groups.csv and groups.json",
            self.merged,
            self.dir.display(),
            self.groups
        )?;
        if self.scenes > 1 {
            write!(
                f,
                " ({} different base scenes: seeds are grouped within a scene only)",
                self.scenes
            )?;
        }
        if !self.running.is_empty() || !self.unfinished.is_empty() {
            write!(
                f,
                "; not merged: {} running now, {} stopped or failed",
                self.running.len(),
                self.unfinished.len()
            )?;
        }
        Ok(())
    }
}

/// The run folders of `dir` without a summary, each with whether a live process holds it (read
/// from its lock file, without taking the lock).
fn pending_runs(dir: &Path) -> Result<Vec<(String, bool)>> {
    let mut v: Vec<(String, bool)> = std::fs::read_dir(dir)?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| {
            !p.join("summary.json").exists()
                && (p.join("point.json").exists() || p.join("scene.toml").exists())
        })
        .map(|p| {
            let alive = crate::output::lock::Holder::read(&p).is_some_and(|h| h.is_alive());
            (
                p.file_name()
                    .unwrap_or_default()
                    .to_string_lossy()
                    .into_owned(),
                alive,
            )
        })
        .collect();
    v.sort();
    Ok(v)
}

/// groups.csv: a line per seed group with the sweep's keys (but the seed) and, per quantity, the
/// mean, its error (from the spread over seeds) and the jackknife error of the mean.
fn write_groups(dir: &Path, keys: &[String], groups: &[serde_json::Value]) -> Result {
    let keys: Vec<&String> = keys.iter().filter(|k| *k != "seed").collect();
    let quantities: Vec<&str> = SweepRow::COLUMNS
        .iter()
        .copied()
        .filter(|c| {
            !c.ends_with("_err")
                && !SAME_IN_GROUP.contains(c)
                && groups.iter().any(|g| g.get(format!("{c}_sd")).is_some())
        })
        .collect();
    let mut header: Vec<String> = vec!["group".into(), "base".into()];
    header.extend(keys.iter().map(|k| k.to_string()));
    const COUNTS: [&str; 9] = [
        "count",
        "steady_count",
        "alive_count",
        "absorbed_count",
        "survival_cycles",
        "survival",
        "survival_err",
        "lifetime_median",
        "error_from",
    ];
    header.extend(COUNTS.map(String::from));
    header.extend(SAME_IN_GROUP.map(String::from));
    for q in &quantities {
        header.extend([
            q.to_string(),
            format!("{q}_err"),
            format!("{q}_sd"),
            format!("{q}_jk"),
        ]);
    }
    let lines: Vec<Vec<String>> = groups
        .iter()
        .map(|g| {
            let mut line = vec![cell(&g["run"]), cell(&g["point"]["base"])];
            line.extend(keys.iter().map(|k| cell(&g["point"]["set"][k.as_str()])));
            line.extend(COUNTS.map(|c| cell(&g[c])));
            line.extend(SAME_IN_GROUP.map(|c| cell(&g[c])));
            for q in &quantities {
                for suffix in ["", "_err", "_sd", "_jk"] {
                    line.push(cell(&g[format!("{q}{suffix}")]));
                }
            }
            line
        })
        .collect();
    let header: Vec<&str> = header.iter().map(String::as_str).collect();
    let csv = format!(
        "# granvdf groups.csv: the runs of a sweep that differ only in their seed, one line per group:\n# X is the mean over the seeds, X_err the standard error of that mean from their spread\n# (sd / sqrt(count); the run's jackknife error when count = 1, see error_from), X_sd the spread,\n# X_jk the jackknife error of the mean; steady_count the seeds whose run was steady, alive_count\n# and absorbed_count those whose bed lived or fell into the absorbing state; survival the\n# Kaplan-Meier share of beds still alive after survival_cycles cycles (Greenwood error\n# survival_err), lifetime_median the cycle by which half had died (empty: fewer); particles,\n# area_fraction, drive_gamma and flatness_radial_bin are the same for every seed of a group\n{}",
        crate::output::csv::write_rows(&header, lines)
    );
    write_atomic(&dir.join("groups.csv"), csv.as_bytes())?;
    write_json(
        &dir.join("groups.json"),
        &serde_json::Value::Array(groups.to_vec()),
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Every sweep, calibration and scene file the repository ships resolves: each point's scene
    /// takes its keys and values, and each distinct scene of up to 3000 spheres builds (its lid,
    /// its ranges), so that a study a page of the docs names does not stop at its first run.
    #[test]
    fn every_shipped_sweep_and_calibration_resolves() {
        let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
        let mut files: Vec<PathBuf> = ["sweeps", "calibrations"]
            .iter()
            .flat_map(|d| std::fs::read_dir(root.join(d)).unwrap())
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect();
        files.sort();
        assert!(files.len() > 40, "{} files", files.len());
        let mut built = std::collections::BTreeSet::new();
        for file in &files {
            let rel = file.parent().unwrap();
            let pts = if rel.ends_with("calibrations") {
                let f = crate::study::calibrate::load(file).unwrap();
                crate::study::calibrate::check(&f).unwrap_or_else(|e| panic!("{file:?}: {e}"));
                let x: Vec<f64> = f.parameter.iter().map(|p| p.start).collect();
                crate::study::calibrate::points_at(&f, &x).unwrap()
            } else if let Ok(f) = load(file) {
                points(&f).unwrap_or_else(|e| panic!("{file:?}: {e}"))
            } else {
                // a scene file that sweeps take as their base
                let text = std::fs::read_to_string(file).unwrap();
                let scene = Scene::from_toml(&text).unwrap_or_else(|e| panic!("{file:?}: {e}"));
                scene.build().unwrap_or_else(|e| panic!("{file:?}: {e}"));
                continue;
            };
            for p in &pts {
                let scene = scene_of(p, rel).unwrap_or_else(|e| panic!("{file:?}: {e}"));
                let mut key = p.set.clone();
                key.retain(|(k, _)| k != "seed");
                let key = format!("{} {key:?}", p.base);
                let n = scene.particles.as_ref().map_or(0, |q| q.count);
                if n <= 3000 && built.insert(key) {
                    scene
                        .build()
                        .unwrap_or_else(|e| panic!("{file:?}, run {}: {e}", p.name));
                }
            }
        }
    }

    /// An axis with `also` sets its further keys to the same value at each point.
    #[test]
    fn an_axis_sets_its_tied_keys_to_the_same_value() {
        let f: SweepFile = toml::from_str(
            r#"
name = "t"
base = "paper/steady-1000-6.5"
[[axis]]
key = "contact.bottom.mu"
also = ["contact.top.mu"]
label = "mu_w"
values = [0.05, 0.1]
"#,
        )
        .unwrap();
        let p = points(&f).unwrap();
        assert_eq!(p.len(), 2);
        assert!(p[1].name.contains("mu_w=0.1"), "{}", p[1].name);
        let v = |pt: &Point, k: &str| {
            pt.set
                .iter()
                .find(|(key, _)| key == k)
                .map(|(_, v)| v.as_float().unwrap())
        };
        assert_eq!(
            (v(&p[1], "contact.bottom.mu"), v(&p[1], "contact.top.mu")),
            (Some(0.1), Some(0.1))
        );
    }

    /// A key set by two axes, or by an axis and a `set` table, is refused by name.
    #[test]
    fn a_key_with_two_sources_is_refused() {
        let file = |extra: &str| -> SweepFile {
            toml::from_str(&format!(
                "name = \"t\"\nbase = \"paper/steady-1000-6.5\"\n{extra}\n[[axis]]\nkey = \"contact.bottom.mu\"\nalso = [\"contact.top.mu\"]\nvalues = [0.05]\n"
            ))
            .unwrap()
        };
        let e = points(&file("set = { \"contact.top.mu\" = 0.3 }"))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`contact.top.mu` is both in a `set` table and on an axis"),
            "{e}"
        );
        let e = points(&file("[[axis]]\nkey = \"contact.top.mu\"\nvalues = [0.1]"))
            .unwrap_err()
            .to_string();
        assert!(e.contains("`contact.top.mu` is set by two axes"), "{e}");
    }

    /// `seeds = K` runs each point with the seeds 1..=K, and refuses a point that sets its seed.
    #[test]
    fn seeds_replicate_every_point() {
        let f: SweepFile = toml::from_str(
            "name = \"t\"\nbase = \"paper/steady-1000-6.5\"\nseeds = 3\n[[axis]]\nkey = \"contact.bottom.mu\"\nlabel = \"mu\"\nvalues = [0.05, 0.1]\n",
        )
        .unwrap();
        let p = points(&f).unwrap();
        assert_eq!(p.len(), 6);
        assert_eq!(p[2].name, "mu=0.05_seed=3");
        assert_eq!(group_name(&p[2].name), "mu=0.05");
        let seed = |q: &Point| {
            q.set
                .iter()
                .find(|(k, _)| k == "seed")
                .map(|(_, v)| v.as_integer())
        };
        assert_eq!(
            p.iter().map(seed).collect::<Vec<_>>()[..3],
            [Some(Some(1)), Some(Some(2)), Some(Some(3))]
        );
        let g: SweepFile = toml::from_str(
            "name = \"t\"\nbase = \"paper/steady-1000-6.5\"\nseeds = 2\n[[axis]]\nkey = \"seed\"\nvalues = [4]\n",
        )
        .unwrap();
        let e = points(&g).unwrap_err().to_string();
        assert!(
            e.contains("sets `seed` and the sweep asks for seeds 1 to 2"),
            "{e}"
        );
    }

    /// Runs that differ only in the seed are grouped: mean, sample spread, its standard error and
    /// the jackknife error of the mean; a lone run keeps its own jackknife error.
    #[test]
    fn groups_give_the_mean_and_spread_over_seeds() {
        use serde_json::json;
        let row = |name: &str, mu: f64, seed: u64, k: f64, err: f64, steady: bool| MergedRun {
            run: name.into(),
            point: json!({"base": "b", "set": {"mu": mu, "seed": seed}}),
            row: SweepRow {
                seed,
                flatness: k,
                flatness_err: err,
                steady,
                particles: 1000,
                ..Default::default()
            },
        };
        let rows = vec![
            row("mu=0.1_seed=1", 0.1, 1, 5.0, 0.3, true),
            row("mu=0.1_seed=2", 0.1, 2, 6.0, 0.4, true),
            row("mu=0.1_seed=3", 0.1, 3, 7.0, 0.0, false),
            row("mu=0.2_seed=1", 0.2, 1, 4.0, 0.2, true),
        ];
        let g = groups(&rows);
        assert_eq!(g.len(), 2);
        assert_eq!(g[0]["run"], "mu=0.1");
        assert_eq!(g[0]["count"], 3);
        assert_eq!(g[0]["steady_count"], 2);
        assert_eq!(g[0]["steady"], false);
        assert_eq!(g[0]["particles"], 1000);
        let f = |v: &serde_json::Value| v.as_f64().unwrap();
        assert!((f(&g[0]["flatness"]) - 6.0).abs() < 1e-12);
        assert!((f(&g[0]["flatness_sd"]) - 1.0).abs() < 1e-12);
        assert!((f(&g[0]["flatness_err"]) - 1.0 / 3f64.sqrt()).abs() < 1e-12);
        assert!((f(&g[0]["flatness_jk"]) - 0.5 / 3.0).abs() < 1e-12);
        assert_eq!(g[0]["error_from"], "seeds");
        assert_eq!(g[1]["error_from"], "jackknife");
        assert!((f(&g[1]["flatness_err"]) - 0.2).abs() < 1e-12);
        assert!(g[1]["point"]["set"].get("seed").is_none());
    }
}
