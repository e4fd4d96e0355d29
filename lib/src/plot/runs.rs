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

/// The scaled VDF of a run for a figure: the logarithmic bins narrower than `W` (near c = 0) are
/// pooled into linear bins of width `W`, the wider tail bins kept; bins with few counts left out.
/// Each point carries its counting error, density / sqrt(count): a lower bound, since the samples
/// of one sphere in successive frames are correlated.
pub fn vdf_series(dir: &Path, label: &str) -> Result<ErrSeries> {
    const W: f64 = 0.2;
    let rows: Vec<VdfHRow> = read_table(dir)?;
    let n = rows
        .iter()
        .find(|r| r.count > 0.0)
        .map_or(1.0, |r| r.count / (r.density * (r.c_hi - r.c_lo)));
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

fn measure(dir: &Path) -> Result<MeasureReport> {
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

/// Draws the figures of `dirs` into `out`: vdf.png (the scaled VDFs on log-y against the
/// Gaussian and the 2D Coulomb-Langevin marginal), temperature.png and flatness.png (per drive
/// cycle), msd.png (the MSD with the line 4 D tau of each fitted D); returns the comparison of
/// T, K, K of the moving spheres, the moving fraction and D.
pub fn plot_runs(dirs: &[PathBuf], labels: &[String], out: &Path) -> Result<PlotReport> {
    if dirs.is_empty() {
        return Err("give at least one run folder".into());
    }
    if labels.len() != dirs.len() {
        return Err(format!(
            "--labels: {} labels for {} folders",
            labels.len(),
            dirs.len()
        )
        .into());
    }
    let ms: Vec<MeasureReport> = dirs.iter().map(|d| measure(d)).collect::<Result<_>>()?;
    let _lock = claim_dir(out)?;
    let mut made = Vec::new();
    draw_vdfs(dirs, labels, out, &mut made)?;
    draw_per_cycle(dirs, labels, out, &mut made)?;
    draw_msd(dirs, labels, &ms, out)?;
    made.push("msd.png".to_string());
    let rep = PlotReport {
        folders: dirs.iter().map(|d| d.display().to_string()).collect(),
        labels: labels.to_vec(),
        figures: made,
        rows: compare_rows(&ms),
        verdicts: ms
            .iter()
            .map(|m| [m.steady_verdict.name().into(), m.life.name().into()])
            .collect(),
    };
    write_atomic(&out.join("compare.md"), rep.table().as_bytes())?;
    Ok(rep)
}

/// vdf.png (the scaled VDFs against the letter's forms) and vdf_z.png (the vertical VDFs, when
/// a run has one to draw) of the runs `dirs`; the names drawn go to `made`.
fn draw_vdfs(dirs: &[PathBuf], labels: &[String], out: &Path, made: &mut Vec<String>) -> Result {
    let fig = |name: &str| out.join(name);
    let vdfs: Vec<ErrSeries> = dirs
        .iter()
        .zip(labels)
        .map(|(d, l)| vdf_series(d, l))
        .collect::<Result<_>>()?;
    figures::fig_vdf(
        &fig("vdf.png"),
        "Scaled horizontal VDF, c = v_x / sqrt(<v_x^2>)",
        &vdfs,
        &VdfOverlays::letter(),
        figures::VDF_SIZE,
    )?;
    made.push("vdf.png".to_string());
    // the vertical VDF, unscaled: lifting and falling spheres make two peaks in a driven bed
    let vz: Vec<Series> = dirs
        .iter()
        .zip(labels)
        .map(|(d, l)| vdf_z_series(d, l))
        .collect::<Result<_>>()?;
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

/// temperature.png and flatness.png: T and K per drive cycle of the runs `dirs`.
fn draw_per_cycle(
    dirs: &[PathBuf],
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
        let series: Vec<ErrSeries> = dirs
            .iter()
            .zip(labels)
            .map(|(d, l)| per_cycle(d, l, of))
            .collect::<Result<_>>()?;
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

/// msd.png: the MSD of each run with the line 4 D tau of its fitted D.
fn draw_msd(dirs: &[PathBuf], labels: &[String], ms: &[MeasureReport], out: &Path) -> Result {
    let fig = |name: &str| out.join(name);
    let mut curves = Vec::new();
    let mut lines = Vec::new();
    for ((d, l), m) in dirs.iter().zip(labels).zip(ms) {
        let rows: Vec<MsdRow> = read_table(d)?;
        let pts: Vec<(f64, f64)> = rows.iter().map(|r| (r.tau, r.msd)).collect();
        if m.diffusion.is_finite() {
            lines.push((
                format!("{l}: 4 D tau, D = {:.4}", m.diffusion),
                pts.iter()
                    .map(|&(t, _)| (t, 4.0 * m.diffusion * t))
                    .collect(),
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
/// each run, with each run's distance from the first in combined errors.
fn compare_rows(ms: &[MeasureReport]) -> Vec<CompareRow> {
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
    picks
        .iter()
        .map(|(key, f)| {
            let (values, errors): (Vec<f64>, Vec<f64>) = ms.iter().map(f).unzip();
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
/// velocity_correlation.png and walls.png.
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
