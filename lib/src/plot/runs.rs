//! Quick-look figures of run folders (granvdf runs, analyses of LAMMPS dumps) and their
//! comparison: `granvdf plot DIR [DIR ...]`.

use super::figures::{self, ErrSeries, LogLogPanel, Series, VdfOverlays};
use crate::analysis::MeasureReport;
use crate::output::run_folder::{read_table, write_table, CycleRow, MsdRow, VdfHRow, VdfZRow};
use crate::output::{claim_dir, write_atomic};
use crate::Result;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The samples behind a run's vdf_h.csv (from its first non-empty bin; 1 for an empty one).
fn vdf_samples(rows: &[VdfHRow]) -> f64 {
    rows.iter()
        .find(|r| r.count > 0.0)
        .map_or(1.0, |r| r.count / (r.density * (r.c_hi - r.c_lo)))
}

/// The scaled VDF of a run for a figure: the logarithmic bins narrower than `W` (near c = 0) are
/// pooled into linear bins of width `W`, the wider tail bins kept; bins with few counts left out.
/// Each point carries its counting error, density / sqrt(count): a lower bound, since the samples
/// of one sphere in successive frames are correlated.
pub fn vdf_series(dir: &Path, label: &str) -> Result<ErrSeries> {
    const W: f64 = 0.2;
    let rows: Vec<VdfHRow> = read_table(dir)?;
    let n = vdf_samples(&rows);
    // narrow bins merged into bins of W: (count, width covered, width-weighted centre), so a
    // merged bin at the edge of the narrow ones is divided by the width it really covers
    let mut lin: std::collections::BTreeMap<i64, (f64, f64, f64)> =
        std::collections::BTreeMap::new();
    let mut pts = Vec::new();
    for r in &rows {
        let (lo, hi, count) = (r.c_lo, r.c_hi, r.count);
        if hi - lo < W {
            let e = lin.entry((0.5 * (lo + hi) / W).floor() as i64).or_default();
            e.0 += count;
            e.1 += hi - lo;
            e.2 += 0.5 * (lo + hi) * (hi - lo);
        } else if count >= 5.0 && lo.abs().min(hi.abs()) <= 12.0 {
            let y = count / (n * (hi - lo));
            pts.push((0.5 * (lo + hi), y, y / count.sqrt()));
        }
    }
    pts.extend(
        lin.values()
            .filter(|e| e.0 >= 5.0 && e.1 > 0.0)
            .map(|&(c, w, cw)| (cw / w, c / (n * w), c / (n * w) / c.sqrt())),
    );
    pts.sort_by(|a, b| a.0.total_cmp(&b.0));
    Ok((label.to_string(), pts))
}

/// The common bins of pooled VDFs, in c (runs bin their own ranges, so their bins differ).
const POOL_BIN: f64 = 0.25;

/// The counts of a run's vdf_h.csv on the common bins of width [`POOL_BIN`] over |c| <= 12 (a
/// bin's count shared by overlap, as if spread evenly over it), and its samples.
fn pooled_bins(dir: &Path) -> Result<(f64, Vec<f64>)> {
    let rows: Vec<VdfHRow> = read_table(dir)?;
    let n = vdf_samples(&rows);
    let m = (24.0 / POOL_BIN).round() as usize;
    let mut counts = vec![0.0; m];
    for r in rows.iter().filter(|r| r.count > 0.0 && r.c_hi > r.c_lo) {
        let (a, b) = ((r.c_lo + 12.0) / POOL_BIN, (r.c_hi + 12.0) / POOL_BIN);
        let per = r.count / (b - a);
        for (k, c) in counts
            .iter_mut()
            .enumerate()
            .take((b.ceil().max(0.0) as usize).min(m))
            .skip(a.floor().max(0.0) as usize)
        {
            let overlap = (b.min(k as f64 + 1.0) - a.max(k as f64)).max(0.0);
            *c += per * overlap;
        }
    }
    Ok((n, counts))
}

/// The scaled VDF of several runs (seeds) pooled on common bins of width 0.25 in c: each
/// bin's density from the summed counts over the summed samples, its error the standard error of
/// the runs' densities in that bin (their spread over seeds, which holds the correlations of
/// successive frames); bins of fewer than 5 samples in all left out. One run gives
/// [`vdf_series`].
pub fn pooled_vdf_series(dirs: &[PathBuf], label: &str) -> Result<ErrSeries> {
    if dirs.len() == 1 {
        return vdf_series(&dirs[0], label);
    }
    let runs: Vec<(f64, Vec<f64>)> = dirs.iter().map(|d| pooled_bins(d)).collect::<Result<_>>()?;
    let total: f64 = runs.iter().map(|r| r.0).sum();
    let pts = (0..runs[0].1.len())
        .filter_map(|i| {
            let count: f64 = runs.iter().map(|r| r.1[i]).sum();
            if count < 5.0 {
                return None;
            }
            let ys: Vec<f64> = runs.iter().map(|r| r.1[i] / (r.0 * POOL_BIN)).collect();
            let c = -12.0 + (i as f64 + 0.5) * POOL_BIN;
            Some((c, count / (total * POOL_BIN), mean_se(&ys).1))
        })
        .collect();
    Ok((label.to_string(), pts))
}

/// The mean of `v` and its standard error, sd / sqrt(n) (NaN for fewer than two values): what
/// pooling seeds gives each point and each measured quantity.
pub fn mean_se(v: &[f64]) -> (f64, f64) {
    let k = v.len() as f64;
    let m = v.iter().sum::<f64>() / k;
    if v.len() < 2 {
        return (m, f64::NAN);
    }
    let var = v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (k - 1.0);
    (m, (var / k).sqrt())
}

/// Series of several runs pooled point by point: at each x that every run has, the mean and
/// its standard error over the runs (one run: its own series).
pub fn pool_series(label: &str, runs: &[ErrSeries]) -> ErrSeries {
    if runs.len() == 1 {
        return (label.to_string(), runs[0].1.clone());
    }
    let key = |x: f64| (x * 1e6).round() as i64;
    let mut at: std::collections::BTreeMap<i64, (f64, Vec<f64>)> =
        std::collections::BTreeMap::new();
    for r in runs {
        for p in &r.1 {
            at.entry(key(p.0)).or_insert((p.0, Vec::new())).1.push(p.1);
        }
    }
    let k = runs.len();
    let pts = at
        .values()
        .filter(|(_, ys)| ys.len() == k)
        .map(|(x, ys)| {
            let (m, se) = mean_se(ys);
            (*x, m, se)
        })
        .collect();
    (label.to_string(), pts)
}

/// A series per group: `per_run` of each of the group's runs (labelled with the group's label),
/// pooled point by point with [`pool_series`].
fn pooled_per_group(
    groups: &[Vec<PathBuf>],
    labels: &[String],
    per_run: &dyn Fn(&Path, &str) -> Result<ErrSeries>,
) -> Result<Vec<ErrSeries>> {
    groups
        .iter()
        .zip(labels)
        .map(|(g, l)| {
            let runs: Vec<ErrSeries> = g.iter().map(|d| per_run(d, l)).collect::<Result<_>>()?;
            Ok(pool_series(l, &runs))
        })
        .collect()
}

/// Run folders grouped for `plot --pool`: folders named NAME_seed=K share the group NAME (in
/// the order of their first folder); any other folder is a group of its own.
pub fn seed_groups(dirs: &[PathBuf]) -> Vec<(String, Vec<PathBuf>)> {
    let mut groups: Vec<(String, Vec<PathBuf>)> = Vec::new();
    for d in dirs {
        let name = d
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| d.display().to_string());
        let stem = match name.rsplit_once("_seed=") {
            Some((stem, k)) if !k.is_empty() && k.chars().all(|c| c.is_ascii_digit()) => {
                let parent = d.parent().map(|p| p.join(stem)).unwrap_or(stem.into());
                parent.display().to_string()
            }
            _ => d.display().to_string(),
        };
        match groups.iter_mut().find(|g| g.0 == stem) {
            Some(g) => g.1.push(d.clone()),
            None => groups.push((stem, vec![d.clone()])),
        }
    }
    groups
}

/// The vertical VDF of a run (vdf_z.csv) at its bin centres, bins of fewer than 5 samples left
/// out.
pub fn vdf_z_series(dir: &Path, label: &str) -> Result<Series> {
    let rows: Vec<VdfZRow> = read_table(dir)?;
    let pts = rows
        .iter()
        .filter(|r| r.count >= 5.0)
        .map(|r| (0.5 * (r.vz_lo + r.vz_hi), r.density))
        .collect();
    Ok((label.to_string(), pts))
}

/// One measured quantity of every folder, with its difference from the first folder's in
/// combined standard errors (NaN where an error is unknown).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct CompareRow {
    pub key: String,
    pub values: Vec<f64>,
    pub errors: Vec<f64>,
    /// (x_i - x_0) / sqrt(e_i^2 + e_0^2); the first entry 0.
    pub z_to_first: Vec<f64>,
}

/// What `granvdf plot` made.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlotReport {
    pub folders: Vec<String>,
    pub labels: Vec<String>,
    pub figures: Vec<String>,
    pub rows: Vec<CompareRow>,
    /// Per folder, its steady and life verdicts (`yes`/`no`/`undetermined`,
    /// `alive`/`dying`/`absorbed`/`undetermined`).
    #[serde(default)]
    pub verdicts: Vec<[String; 2]>,
}

impl PlotReport {
    /// The comparison as a Markdown table.
    pub fn table(&self) -> String {
        let mut s = format!("| quantity | {} |\n|---|", self.labels.join(" | "));
        s.push_str(&"---|".repeat(self.labels.len()));
        s.push('\n');
        for r in &self.rows {
            let _ = write!(s, "| {} |", r.key);
            for k in 0..r.values.len() {
                let z = r.z_to_first[k];
                let z = if k > 0 && z.is_finite() {
                    format!(" ({z:+.1} σ)")
                } else {
                    String::new()
                };
                let e = r.errors[k];
                let e = if e.is_finite() && e > 0.0 {
                    format!(" ± {e:.4}")
                } else {
                    String::new()
                };
                let _ = write!(s, " {:.4}{e}{z} |", r.values[k]);
            }
            s.push('\n');
        }
        if self.verdicts.len() == self.labels.len() {
            for (k, name) in ["steady", "life"].iter().enumerate() {
                let _ = write!(s, "| {name} |");
                for v in &self.verdicts {
                    let _ = write!(s, " {} |", v[k]);
                }
                s.push('\n');
            }
        }
        s
    }
}

pub(crate) fn measure(dir: &Path) -> Result<MeasureReport> {
    let p = dir.join("summary.json");
    let text = std::fs::read_to_string(&p).map_err(|e| {
        format!(
            "{}: {e} (is it a finished run or analysis folder?)",
            p.display()
        )
    })?;
    Ok(serde_json::from_str(&text).map_err(|e| format!("{}: {e}", p.display()))?)
}

/// The quantity `of` of every block of a run's cycles.csv against the block's start (blocks
/// where it is undefined left out).
pub fn per_cycle(dir: &Path, label: &str, of: fn(&CycleRow) -> f64) -> Result<ErrSeries> {
    let rows: Vec<CycleRow> = read_table(dir)?;
    Ok((
        label.to_string(),
        rows.iter()
            .map(|r| (r.t_start, of(r)))
            .filter(|p| p.1.is_finite())
            .map(|(t, v)| (t, v, 0.0))
            .collect(),
    ))
}

/// Draws the figures of the run groups into `out` (each group one curve: a folder alone, or the
/// seeds of one point pooled, see [`seed_groups`]): vdf.png (the scaled VDFs on log-y against
/// the Gaussian and the 2D Coulomb-Langevin marginal), temperature.png and flatness.png (per drive
/// cycle), msd.png (the MSD with the line 4 D tau of each fitted D); returns the comparison of
/// T, K, K of the moving spheres, the moving fraction and D (a group's mean over its runs with
/// the standard error of that mean; a folder alone with its own jackknife error).
/// `title` replaces vdf.png's own title.
pub fn plot_runs(
    groups: &[Vec<PathBuf>],
    labels: &[String],
    title: Option<&str>,
    out: &Path,
) -> Result<PlotReport> {
    if groups.is_empty() || groups.iter().any(|g| g.is_empty()) {
        return Err("give at least one run folder".into());
    }
    if labels.len() != groups.len() {
        return Err(format!(
            "--labels: {} labels for {} {}",
            labels.len(),
            groups.len(),
            if groups.iter().any(|g| g.len() > 1) {
                "groups of seeds"
            } else {
                "folders"
            }
        )
        .into());
    }
    let ms: Vec<Vec<MeasureReport>> = groups
        .iter()
        .map(|g| g.iter().map(|d| measure(d)).collect::<Result<_>>())
        .collect::<Result<_>>()?;
    let _lock = claim_dir(out)?;
    let mut made = Vec::new();
    draw_vdfs(groups, labels, title, out, &mut made)?;
    draw_per_cycle(groups, labels, out, &mut made)?;
    draw_msd(groups, labels, &ms, out)?;
    made.push("msd.png".to_string());
    draw_decay_series(groups, labels, out, &mut made)?;
    let verdict = |g: &[MeasureReport], f: &dyn Fn(&MeasureReport) -> String| -> String {
        let names: Vec<String> = g.iter().map(f).collect();
        if names.iter().all(|n| *n == names[0]) {
            names[0].clone()
        } else {
            names.join("/")
        }
    };
    let rep = PlotReport {
        folders: groups
            .iter()
            .flatten()
            .map(|d| d.display().to_string())
            .collect(),
        labels: labels.to_vec(),
        figures: made,
        rows: compare_rows(&ms),
        verdicts: ms
            .iter()
            .map(|g| {
                [
                    verdict(g, &|m| m.steady_verdict.name().into()),
                    verdict(g, &|m| m.life.name().into()),
                ]
            })
            .collect(),
    };
    write_atomic(&out.join("compare.md"), rep.table().as_bytes())?;
    Ok(rep)
}

/// vdf.png (the scaled VDFs against the letter's forms) and vdf_z.png (the vertical VDFs, when
/// a run has one to draw) of the run groups; the names drawn go to `made`.
fn draw_vdfs(
    groups: &[Vec<PathBuf>],
    labels: &[String],
    title: Option<&str>,
    out: &Path,
    made: &mut Vec<String>,
) -> Result {
    let fig = |name: &str| out.join(name);
    let vdfs: Vec<ErrSeries> = groups
        .iter()
        .zip(labels)
        .map(|(g, l)| pooled_vdf_series(g, l))
        .collect::<Result<_>>()?;
    let pooled = groups.iter().any(|g| g.len() > 1);
    figures::fig_vdf(
        &fig("vdf.png"),
        if let Some(t) = title {
            t
        } else if pooled {
            "Scaled horizontal VDF, c = v_x / sqrt(<v_x^2>), seeds pooled"
        } else {
            "Scaled horizontal VDF, c = v_x / sqrt(<v_x^2>)"
        },
        &vdfs,
        &VdfOverlays {
            bars: match (pooled, groups.iter().all(|g| g.len() > 1)) {
                (false, _) => "counting error",
                (true, true) => "standard error over seeds",
                (true, false) => "standard error over seeds; a run alone: counting error",
            },
            ..VdfOverlays::letter()
        },
        figures::VDF_SIZE,
    )?;
    made.push("vdf.png".to_string());
    // the vertical VDF, unscaled: lifting and falling spheres make two peaks in a driven bed
    let vz: Vec<Series> = pooled_per_group(groups, labels, &|d, l| {
        let (l, p) = vdf_z_series(d, l)?;
        Ok((l, p.iter().map(|&(x, y)| (x, y, 0.0)).collect()))
    })?
    .into_iter()
    .map(|(l, p)| (l, p.iter().map(|&(x, y, _)| (x, y)).collect()))
    .collect();
    unless_empty(figures::fig_density_vs_exact(
        &fig("vdf_z.png"),
        "Vertical VDF in the lab frame, statistics window (unscaled; bins of 5 samples or more)",
        "v_z  (sqrt(g d))",
        "density  (1/sqrt(g d))",
        &vz,
        &[],
        false,
        figures::DENSITY_SIZE,
    ))?;
    if fig("vdf_z.png").exists() {
        made.push("vdf_z.png".to_string());
    }
    Ok(())
}

/// temperature.png and flatness.png: T and K per drive cycle of the run groups (a group's mean
/// over its seeds with its standard error).
fn draw_per_cycle(
    groups: &[Vec<PathBuf>],
    labels: &[String],
    out: &Path,
    made: &mut Vec<String>,
) -> Result {
    let fig = |name: &str| out.join(name);
    for (col, of, name, title, refs) in [
        (
            "temperature",
            (|r| r.temperature) as fn(&CycleRow) -> f64,
            "temperature.png",
            "Temperature T = m <v_x^2> per drive cycle",
            vec![],
        ),
        (
            "flatness",
            |r| r.flatness,
            "flatness.png",
            "Flatness K per drive cycle",
            vec![
                ("Gaussian".to_string(), 3.0),
                ("2D Coulomb-Langevin".to_string(), 5.0),
            ],
        ),
    ] {
        let series = pooled_per_group(groups, labels, &|d, l| per_cycle(d, l, of))?;
        figures::fig_timeseries(
            &fig(name),
            title,
            "time (sqrt(d/g))",
            col,
            &series,
            &refs,
            false,
            figures::TIMESERIES_SIZE,
        )?;
        made.push(name.to_string());
    }
    Ok(())
}

/// decay_length.png and velocity_at_5.png, when every run has a structure series: the velocity
/// correlation's decay length and its value at 5 d per block (a group's mean over its seeds
/// with its standard error; blocks without a fitted length left out), e.g. through free cooling.
fn draw_decay_series(
    groups: &[Vec<PathBuf>],
    labels: &[String],
    out: &Path,
    made: &mut Vec<String>,
) -> Result {
    use crate::analysis::structure::SeriesRow;
    if !groups
        .iter()
        .flatten()
        .all(|d| d.join("structure_series.csv").exists())
    {
        return Ok(());
    }
    for (name, title, y, of) in [
        (
            "decay_length.png",
            "Velocity correlation length per block: <v.v>(r)/<v^2> = A exp(-r/xi) over shells of 1 d",
            "xi (d)",
            // a length at the fit's bound is no decay (series written before it was left NaN)
            (|r: &SeriesRow| {
                let (lo, hi) = crate::analysis::structure::decay::XI_RANGE;
                let xi = r.velocity_decay_length;
                if xi > lo * 1.01 && xi < hi / 1.01 {
                    xi
                } else {
                    f64::NAN
                }
            }) as fn(&SeriesRow) -> f64,
        ),
        (
            "velocity_at_5.png",
            "Velocity correlation <v.v>(r)/<v^2> in the shell at 5 d, per block",
            "correlation at 5 d",
            |r: &SeriesRow| r.velocity_at_5,
        ),
    ] {
        let series = pooled_per_group(groups, labels, &|d, l| {
            let rows: Vec<SeriesRow> = read_table(d)?;
            Ok((
                l.to_string(),
                rows.iter()
                    .filter(|r| of(r).is_finite())
                    .map(|r| (r.t_start, of(r), 0.0))
                    .collect(),
            ))
        })?;
        unless_empty(figures::fig_timeseries(
            &out.join(name),
            title,
            "time (sqrt(d/g))",
            y,
            &series,
            &[("none".to_string(), 0.0)],
            false,
            figures::TIMESERIES_SIZE,
        ))?;
        if out.join(name).exists() {
            made.push(name.to_string());
        }
    }
    Ok(())
}

/// msd.png: the MSD of each run group (its seeds' mean) with the line 4 D tau of its mean D.
fn draw_msd(
    groups: &[Vec<PathBuf>],
    labels: &[String],
    ms: &[Vec<MeasureReport>],
    out: &Path,
) -> Result {
    let fig = |name: &str| out.join(name);
    let mut curves = Vec::new();
    let mut lines = Vec::new();
    for ((g, l), m) in groups.iter().zip(labels).zip(ms) {
        let runs: Vec<ErrSeries> = g
            .iter()
            .map(|d| {
                let rows: Vec<MsdRow> = read_table(d)?;
                Ok((
                    l.clone(),
                    rows.iter().map(|r| (r.tau, r.msd, 0.0)).collect(),
                ))
            })
            .collect::<Result<_>>()?;
        let pts: Vec<(f64, f64)> = pool_series(l, &runs)
            .1
            .iter()
            .map(|&(t, y, _)| (t, y))
            .collect();
        let d = m.iter().map(|m| m.diffusion).sum::<f64>() / m.len() as f64;
        if d.is_finite() {
            lines.push((
                format!("{l}: 4 D tau, D = {d:.4}"),
                pts.iter().map(|&(t, _)| (t, 4.0 * d * t)).collect(),
            ));
        }
        curves.push((l.clone(), pts));
    }
    figures::fig_loglog_panels(
        &fig("msd.png"),
        &[LogLogPanel {
            title: "Horizontal mean squared displacement".into(),
            x_label: "lag tau (sqrt(d/g))".into(),
            y_label: "<|r(t + tau) - r(t)|^2> (d^2)".into(),
            curves,
            references: lines,
        }],
        (900, 620),
    )?;
    Ok(())
}

/// The comparison rows of `plot`: T, K, K of the moving spheres, D and the moving fraction of
/// each run group, with each one's distance from the first in combined errors. A group of seeds
/// gives its mean and the standard error of the mean over the seeds; a folder alone its own
/// (jackknife) error.
fn compare_rows(ms: &[Vec<MeasureReport>]) -> Vec<CompareRow> {
    type Pick = fn(&MeasureReport) -> (f64, f64);
    let picks: [(&str, Pick); 5] = [
        ("T", |m| (m.temperature, m.temperature_err)),
        ("K", |m| (m.flatness, m.flatness_err)),
        ("K of the moving spheres", |m| {
            (m.flatness_moving, m.flatness_moving_err)
        }),
        ("D", |m| (m.diffusion, m.diffusion_err)),
        ("moving fraction", |m| (m.moving_fraction, f64::NAN)),
    ];
    let of_group = |g: &[MeasureReport], f: Pick| -> (f64, f64) {
        if g.len() == 1 {
            return f(&g[0]);
        }
        mean_se(&g.iter().map(|m| f(m).0).collect::<Vec<_>>())
    };
    picks
        .iter()
        .map(|(key, f)| {
            let (values, errors): (Vec<f64>, Vec<f64>) = ms.iter().map(|g| of_group(g, *f)).unzip();
            let z_to_first = (0..values.len())
                .map(|k| {
                    if k == 0 {
                        0.0
                    } else {
                        (values[k] - values[0]) / errors[k].hypot(errors[0])
                    }
                })
                .collect();
            CompareRow {
                key: key.to_string(),
                values,
                errors,
                z_to_first,
            }
        })
        .collect()
}

/// A figure that may have nothing to draw (a bed at rest has no velocity correlations, a short
/// run no wall profile of 100 samples): left out then; its CSV and structure.json keep the numbers.
pub(crate) fn unless_empty(r: std::result::Result<(), figures::FigureError>) -> Result {
    match r {
        Err(figures::FigureError::Empty(_)) => Ok(()),
        other => Ok(other?),
    }
}

/// Writes a structure report: structure.json (last), gr.csv, walls.csv, and the figures gr.png,
/// velocity_correlation.png, correlation_decay.png and walls.png.
pub fn write_structure(st: &crate::analysis::structure::StructureReport, out: &Path) -> Result {
    structure_tables(st, out)?;
    structure_figures(st, out)?;
    crate::output::write_json(&out.join("structure.json"), &serde_json::to_value(st)?)?;
    Ok(())
}

/// gr.csv, walls.csv and sk.csv of a structure report.
fn structure_tables(st: &crate::analysis::structure::StructureReport, out: &Path) -> Result {
    write_table(out, &st.bins)?;
    write_table(out, &st.walls)?;
    write_table(out, &st.structure_factor)?;
    Ok(())
}

/// gr.png, velocity_correlation.png and walls.png of a structure report (each left out when it
/// has nothing to draw).
fn structure_figures(st: &crate::analysis::structure::StructureReport, out: &Path) -> Result {
    let pts = |f: &dyn Fn(&crate::analysis::structure::CorrBin) -> f64| -> Vec<(f64, f64, f64)> {
        st.bins
            .iter()
            .filter(|b| b.pairs >= 100)
            .map(|b| (b.r, f(b), 0.0))
            .collect()
    };
    unless_empty(figures::fig_timeseries(
        &out.join("gr.png"),
        "Pair correlation g(r) in the plane (bins of at least 100 pairs)",
        "r (d)",
        "g(r)",
        &[("g(r)".to_string(), pts(&|b| b.g))],
        &[("uniform".to_string(), 1.0)],
        false,
        figures::TIMESERIES_SIZE,
    ))?;
    unless_empty(figures::fig_timeseries(
        &out.join("velocity_correlation.png"),
        "Velocity correlations against distance",
        "r (d)",
        "correlation",
        &[
            ("<v_i . v_j> / <v^2>".to_string(), pts(&|b| b.vv)),
            ("longitudinal".to_string(), pts(&|b| b.vl)),
            ("transverse".to_string(), pts(&|b| b.vt)),
        ],
        &[("none".to_string(), 0.0)],
        false,
        figures::TIMESERIES_SIZE,
    ))?;
    if let Some(d) = &st.correlation_decay {
        draw_decay(d, &out.join("correlation_decay.png"))?;
    }
    let w = |f: &dyn Fn(&crate::analysis::structure::WallBin) -> f64| -> Vec<(f64, f64, f64)> {
        st.walls
            .iter()
            .filter(|w| w.samples >= 100 && f(w).is_finite())
            .map(|w| (w.distance, f(w), 0.0))
            .collect()
    };
    unless_empty(figures::fig_timeseries(
        &out.join("walls.png"),
        "Density and T against the distance from the side walls (bins of 100 samples or more)",
        "distance from the nearest side wall (d)",
        "ratio to the mean",
        &[
            ("density".to_string(), w(&|w| w.density_ratio)),
            ("temperature".to_string(), w(&|w| w.temperature_ratio)),
        ],
        &[("uniform".to_string(), 1.0)],
        false,
        figures::TIMESERIES_SIZE,
    ))?;
    Ok(())
}

/// correlation_decay.png: the velocity and density correlations over shells 1 d wide with their
/// errors over blocks, and the fitted A exp(-r / xi) of each (the density's against independent
/// spheres with the bed's mean profile).
fn draw_decay(d: &crate::analysis::structure::CorrelationDecay, path: &Path) -> Result {
    let (mut series, mut fits) = (Vec::new(), Vec::new());
    for (name, c) in [
        ("<v.v>(r) / <v^2>", &d.velocity),
        ("g(r) - 1 against the mean profile", &d.density),
    ] {
        let Some(c) = c else { continue };
        series.push((
            format!("{name}, shells of 1 d"),
            c.shells
                .iter()
                .filter(|s| s.value.is_finite())
                .map(|s| (s.r, s.value, s.err))
                .collect::<Vec<_>>(),
        ));
        let xs = (0..=38).map(|i| c.r_from + (c.r_to - c.r_from) * i as f64 / 38.0);
        fits.push((
            format!(
                "{:.3} exp(-r / {:.2} d), xi ± {:.2}",
                c.amplitude, c.length, c.length_err
            ),
            xs.map(|r| (r, c.amplitude * (-r / c.length).exp(), 0.0))
                .collect::<Vec<_>>(),
        ));
    }
    unless_empty(figures::fig_series_with_fits(
        path,
        [
            "Correlations against distance, with errors over the window's cycles, and their fitted decay",
            "r (d)",
            "correlation",
        ],
        &series,
        &fits,
        &[("none".to_string(), 0.0)],
        figures::TIMESERIES_SIZE,
    ))
}

/// structure_series.csv and structure_series.png: the structure block by block over the run.
pub fn write_structure_series(
    rows: &[crate::analysis::structure::SeriesRow],
    out: &Path,
) -> Result {
    write_table(out, rows)?;
    let series = |label: &str, f: &dyn Fn(&crate::analysis::structure::SeriesRow) -> f64| {
        (
            label.to_string(),
            rows.iter()
                .filter(|r| f(r).is_finite())
                .map(|r| (r.t_start, f(r), 0.0))
                .collect::<Vec<_>>(),
        )
    };
    unless_empty(figures::fig_timeseries(
        &out.join("structure_series.png"),
        "Structure per block: density variance / Poisson, cell flow, largest cluster, g peak, S(k_min)",
        "time (sqrt(d/g))",
        "value",
        &[
            series("density variance / Poisson", &|r| r.density_variance_ratio),
            series("cell flow / thermal speed", &|r| {
                r.cell_flow_rms_over_thermal
            }),
            series("largest cluster fraction", &|r| r.largest_cluster_fraction),
            series("g(r) peak", &|r| r.g_peak),
            series("S(k) at the smallest k", &|r| r.s_k_min),
        ],
        &[("Poisson, uniform".to_string(), 1.0)],
        false,
        figures::TIMESERIES_SIZE,
    ))?;
    draw_density_maps(rows, out)
}

/// density_maps.png: the density per cell of four blocks (the first, a third and two thirds in,
/// the last), for a series of two blocks or more.
fn draw_density_maps(rows: &[crate::analysis::structure::SeriesRow], out: &Path) -> Result {
    // density maps of four blocks: the first, a third and two thirds in, the last
    if rows.len() >= 2 {
        let n = rows.len();
        let mut picks: Vec<usize> = vec![0, n / 3, 2 * n / 3, n - 1];
        picks.dedup();
        let maps: Vec<(String, usize, Vec<f64>)> = picks
            .iter()
            .map(|&k| {
                let r = &rows[k];
                (
                    format!("t = {:.0}", r.t_start),
                    r.cells,
                    r.density_map.clone(),
                )
            })
            .collect();
        figures::fig_density_maps(
            &out.join("density_maps.png"),
            "Density per cell / mean (white 0, blue 1.5, black 3) through the run",
            &maps,
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_distr::{Distribution, StandardNormal};

    /// A run folder holding only vdf_h.csv: `n` Gaussian samples histogrammed in bins of
    /// width `w` starting at `lo` (runs bin their own ranges, as measured runs do).
    fn gaussian_run(dir: &Path, n: usize, lo: f64, w: f64, seed: u64) {
        let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(seed);
        let m = ((-2.0 * lo) / w).ceil() as usize;
        let mut counts = vec![0.0; m];
        for _ in 0..n {
            let c: f64 = StandardNormal.sample(&mut rng);
            let k = ((c - lo) / w).floor();
            if k >= 0.0 && (k as usize) < m {
                counts[k as usize] += 1.0;
            }
        }
        let rows: Vec<VdfHRow> = (0..m)
            .map(|k| {
                let (a, b) = (lo + k as f64 * w, lo + (k + 1) as f64 * w);
                VdfHRow {
                    c_lo: a,
                    c_hi: b,
                    c: 0.5 * (a + b),
                    density: counts[k] / (n as f64 * w),
                    count: counts[k],
                }
            })
            .collect();
        std::fs::create_dir_all(dir).unwrap();
        write_table(dir, &rows).unwrap();
    }

    #[test]
    fn seeds_of_a_point_are_grouped_and_other_folders_stand_alone() {
        let p = |v: &[&str]| v.iter().map(PathBuf::from).collect::<Vec<_>>();
        let g = seed_groups(&p(&[
            "s/a_seed=1",
            "s/b_seed=1",
            "s/a_seed=2",
            "x",
            "s/c_seed=x",
        ]));
        let names: Vec<(&str, usize)> = g.iter().map(|(n, d)| (n.as_str(), d.len())).collect();
        assert_eq!(names, [("s/a", 2), ("s/b", 1), ("x", 1), ("s/c_seed=x", 1)]);
    }

    #[test]
    fn pooled_gaussian_runs_give_the_gaussian_within_their_spread() {
        let root = std::env::temp_dir().join(format!("granvdf-pool-{}", std::process::id()));
        // three runs with bins of their own (offsets and widths differ)
        let dirs: Vec<PathBuf> = (0..3)
            .map(|k| {
                let d = root.join(format!("g_seed={k}"));
                gaussian_run(
                    &d,
                    200_000,
                    -6.0 - 0.13 * k as f64,
                    0.1 + 0.05 * k as f64,
                    k,
                );
                d
            })
            .collect();
        let (_, pts) = pooled_vdf_series(&dirs, "g").unwrap();
        // the pooled density integrates to the share inside, and meets the Gaussian's bin mean
        // within 4 standard errors where the bins hold many samples; the spread of three seeds
        // is an error of its own (its SE uncertain by 50 %), hence 4
        let area: f64 = pts.iter().map(|p| p.1 * POOL_BIN).sum();
        assert!((area - 1.0).abs() < 1e-3, "{area}");
        let mut checked = 0;
        for &(c, y, e) in pts.iter().filter(|p| p.0.abs() < 2.5) {
            // the exact mean density over the bin [c - 1/8, c + 1/8]
            let (a, b) = (c - 0.5 * POOL_BIN, c + 0.5 * POOL_BIN);
            let cdf = |x: f64| 0.5 * (1.0 + statrs::function::erf::erf(x / 2f64.sqrt()));
            let exact = (cdf(b) - cdf(a)) / POOL_BIN;
            // a source bin shared between common bins by overlap smears the density by up to a
            // bin's width: allowed for by the curvature over the widest source bin (0.2)
            let smear = 0.2f64.powi(2) / 24.0 * (c * c - 1.0).abs() * exact;
            assert!(
                (y - exact).abs() < 4.0 * e + smear,
                "c = {c}: {y} ± {e} against {exact}"
            );
            checked += 1;
        }
        assert!(checked >= 18, "{checked}");
        std::fs::remove_dir_all(&root).unwrap();
    }

    #[test]
    fn point_by_point_pooling_gives_the_mean_and_its_standard_error() {
        let a = ("a".to_string(), vec![(1.0, 2.0, 0.0), (2.0, 4.0, 0.0)]);
        let b = ("b".to_string(), vec![(1.0, 4.0, 0.0), (3.0, 1.0, 0.0)]);
        let (_, p) = pool_series("ab", &[a.clone(), b]);
        // only x = 1 is in both: mean 3, SE sd/sqrt(2) = 1
        assert_eq!(p, vec![(1.0, 3.0, 1.0)]);
        assert_eq!(pool_series("a", std::slice::from_ref(&a)).1, a.1);
    }
}
