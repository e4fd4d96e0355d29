//! `granvdf reproduce`: runs what the letter's Table 1 and figures need (every Table 1 row, a
//! drive sweep for Fig. 4, a Langevin ensemble and a Fokker-Planck solve), then writes the
//! figures and a report that sets our numbers beside the letter's, row by row.
//!
//! ```
//! use granvdf::study::reproduce::{run, Reproduce, Size};
//! # fn main() -> granvdf::Result {
//! // the smoke size: every step of the pipeline in seconds (its numbers mean nothing)
//! let dir = std::env::temp_dir().join(format!("granvdf-doc-reproduce-{}", std::process::id()));
//! let r = Reproduce { size: Size::Smoke, out: Some(dir.clone()), figures: None, jobs: Some(2), study: false };
//! let report = run(&r, &granvdf::progress::Quiet)?;
//! assert!(report.contains("Table 1") && dir.join("figures/fig2_vdf_steady.png").exists());
//! # std::fs::remove_dir_all(&dir)?;
//! # Ok(())
//! # }
//! ```

use crate::analysis::{Life, Verdict};
use crate::fit::{self, FitOptions};
use crate::jobs::dem::RunSummary;
use crate::jobs::ensemble::{EnsembleSettings, LangevinSummary};
use crate::jobs::fokker_planck::FpSummary;
use crate::output::write_atomic;
use crate::plot::figures::{self, DiffusionCurves, VdfOverlays};
use crate::plot::runs::vdf_series;
use crate::progress::Progress;
use crate::study::letter::TABLE1;
use crate::study::sweep::{check_points, run_points, Point};
use crate::Result;
use granvdf_langevin::fp::{EdgeRule, FpModel, Friction, Grid};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::Instant;

pub mod study;

/// The size of a reproduction.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Size {
    /// Reduced sizes and lengths, a few minutes on 2 cores (what `cargo run --release` does).
    #[default]
    Quick,
    /// The letter's sizes and lengths (N up to 10000, 75 cycles): the real reproduction.
    Full,
    /// A tiny end-to-end check of the pipeline (CI); its numbers mean nothing.
    Smoke,
}

/// What `granvdf reproduce` was asked.
#[derive(Clone, Debug, Default)]
pub struct Reproduce {
    pub size: Size,
    /// Folder for the runs and report.md (None: out/reproduce-MODE).
    pub out: Option<PathBuf>,
    /// Folder for the PNG figures (None: figures/, or OUT/figures for a smoke run).
    pub figures: Option<PathBuf>,
    /// Runs at once (None: the number of cores).
    pub jobs: Option<usize>,
    /// `--full` only: also the study sweeps and their figures at the letter's own sizes
    /// ([`study`]).
    pub study: bool,
}

/// Sizes and lengths of a mode.
struct Mode {
    name: &'static str,
    /// Fraction of the letter's N (box scaled to keep the area fraction).
    n_scale: f64,
    n_min: usize,
    cycles: f64,
    measure_from: f64,
    amplitudes: &'static [f64],
    langevin: [usize; 2],
}

const QUICK: Mode = Mode {
    name: "quick",
    n_scale: 0.2,
    n_min: 60,
    cycles: 30.0,
    measure_from: 10.0,
    amplitudes: &[0.6, 0.9, 1.2, 1.5],
    langevin: [200_000, 4000],
};
const FULL: Mode = Mode {
    name: "full",
    n_scale: 1.0,
    n_min: 1,
    cycles: 75.0,
    measure_from: 25.0,
    amplitudes: &[0.5, 0.7, 0.9, 1.2, 1.5, 1.8],
    langevin: [1_000_000, 10_000],
};
const SMOKE: Mode = Mode {
    name: "smoke",
    n_scale: 0.02,
    n_min: 30,
    // two cycles in the window: the jackknife errors need two blocks
    cycles: 3.0,
    measure_from: 1.0,
    amplitudes: &[0.9, 1.2, 1.5],
    langevin: [2000, 500],
};

fn tv(x: f64) -> toml::Value {
    toml::Value::Float(x)
}

/// The run settings common to a mode: size, length, window.
fn sized(m: &Mode, name: String, preset: &str, n: usize) -> Point {
    let count = ((n as f64 * m.n_scale).round() as usize)
        .max(m.n_min)
        .min(n);
    let mut set = vec![
        (
            "particles.count".to_string(),
            toml::Value::Integer(count as i64),
        ),
        ("run.cycles".to_string(), tv(m.cycles)),
        ("run.measure_from_cycles".to_string(), tv(m.measure_from)),
    ];
    if preset.contains("undulation") && count < n {
        // keep about six layers: narrow the box with the number of spheres
        set.push((
            "box.lx".to_string(),
            tv((60.0 * count as f64 / n as f64).max(4.0)),
        ));
    }
    if preset.contains("cooling") {
        set.push(("drive.stop_after_cycles".to_string(), tv(m.measure_from)));
        // frames for the structure over free cooling (the letter's growing correlations)
        set.push(("output.dump_interval".to_string(), tv(2.0)));
    }
    Point {
        entry: name.clone(),
        name,
        base: preset.to_string(),
        set,
    }
}

fn points(m: &Mode) -> (Vec<Point>, Vec<(Point, String)>) {
    let rows: Vec<Point> = TABLE1
        .iter()
        .map(|r| {
            sized(
                m,
                r.preset.trim_start_matches("paper/").to_string(),
                r.preset,
                r.n,
            )
        })
        .collect();
    // Fig. 4 in the low-friction reading: in the literal one the dilute beds of the letter's
    // Fig. 4 die (docs/reproduction.md), leaving no diffusion to fit
    let mut fig4 = Vec::new();
    for (preset, n, g) in [
        ("lowfriction/steady-1000-6.5", 1000, "N=1000"),
        ("lowfriction/steady-3000-6.0", 3000, "N=3000"),
    ] {
        for &a in m.amplitudes {
            let mut p = sized(m, format!("fig4-lowfriction-{g}-A={a}"), preset, n);
            p.set.push(("drive.amplitude".to_string(), tv(a)));
            fig4.push((p, g.to_string()));
        }
    }
    (rows, fig4)
}

/// The exact-model checks, through the jobs of their own commands: the 2D Coulomb-Langevin
/// ensemble into OUT/langevin and the 1D Fokker-Planck steady state into OUT/fp (both remade on
/// every call).
fn model_runs(m: &Mode, out: &Path) -> Result<ModelRuns> {
    // Langevin ensemble and Fokker-Planck solves, through their own commands
    let lv = out.join("langevin");
    let fp = out.join("fp");
    // These are the report's own outputs, remade on every call (the DEM runs above are reused).
    for d in [&lv, &fp] {
        if d.exists() {
            std::fs::remove_dir_all(d)?;
        }
    }
    let settings = EnsembleSettings {
        particles: m.langevin[0],
        steps: m.langevin[1],
        ..EnsembleSettings::default()
    };
    let (lv_summary, lv_hist) =
        crate::jobs::ensemble::run_ensemble(settings.job(None, lv.clone()), &|_| {})?;
    // `granvdf fp steady --dim 1 --grid line`: 400 cells, extent 40 D/gamma, edge-mean rule
    let grid = Grid::Line {
        cells: 400,
        extent: 40.0,
    };
    grid.validate()?;
    let mut model = FpModel::with_friction(Friction::Coulomb { gamma: 1.0 }, 1.0)?;
    model.rule = EdgeRule::EdgeMean;
    let (fp_summary, density) = crate::jobs::fokker_planck::solve_steady(grid, &model, false, &fp)?;
    let exact = crate::jobs::fokker_planck::reference(grid, &model);
    Ok(ModelRuns {
        fp_nodes: crate::jobs::fokker_planck::density_nodes(
            &density,
            exact.as_ref().map(|(f, _)| f.as_ref()),
        ),
        lv: lv_summary,
        lv_hist,
        fp: fp_summary,
    })
}

/// Runs the reproduction and returns its report (markdown, also written to OUT/report.md).
pub fn run(a: &Reproduce, progress: &dyn Progress) -> Result<String> {
    let smoke = a.size == Size::Smoke;
    let m = match a.size {
        Size::Full => FULL,
        Size::Smoke => SMOKE,
        Size::Quick => QUICK,
    };
    let out = a
        .out
        .clone()
        .unwrap_or_else(|| PathBuf::from("out").join(format!("reproduce-{}", m.name)));
    let figs = a.figures.clone().unwrap_or_else(|| {
        if smoke {
            out.join("figures")
        } else {
            PathBuf::from("figures")
        }
    });
    let _locks = (
        crate::output::claim_dir(&out)?,
        crate::output::claim_dir(&figs)?,
    );
    let t0 = Instant::now();
    let (rows, fig4) = points(&m);
    let cmp = compare_points(&m);
    let mut all: Vec<&Point> = rows.iter().collect();
    all.extend(fig4.iter().map(|p| &p.0));
    all.extend(cmp.iter());
    let jobs = a
        .jobs
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
    progress.note(&format!(
        "granvdf reproduce --{}: {} DEM runs ({} at a time) into {}, figures into {}",
        m.name,
        all.len(),
        jobs,
        out.display(),
        figs.display()
    ));
    let runs = out.join("runs");
    check_points(&all, Path::new("."))?;
    run_points(&all, Path::new("."), &runs, jobs, progress)?.all_finished()?;
    progress.note(&crate::study::sweep::merge(&runs)?.to_string());
    let dem_seconds = t0.elapsed().as_secs_f64();
    let models = model_runs(&m, &out)?;
    let mut report = write_figures_and_report(&m, &out, &figs, &rows, &fig4, &models)?;
    if m.name == "full" && a.study {
        let dir = out.join("study");
        study::run_sweeps(&dir, jobs, progress)?;
        study::figures_and_report(&mut report, &dir, &figs)?;
    }
    let this_run = format!(
        "\n## This run\n\nOutput folder `{}`, figures in `{}`. DEM wall time {dem_seconds:.0} s, all {:.0} s, on {} cores.\n",
        out.display(),
        figs.display(),
        t0.elapsed().as_secs_f64(),
        std::thread::available_parallelism().map_or(1, |n| n.get())
    );
    write_atomic(
        &out.join("report.md"),
        format!("{report}{this_run}").as_bytes(),
    )?;
    if !smoke {
        // the full study is committed as a result, so it names the build that made it; the
        // quick report is remade by every `cargo run --release` and must not change with HEAD
        let made_by = if m.name == "full" {
            let p = crate::output::provenance::Provenance::current(None);
            format!(
                "\nMade by granvdf {} built from commit {} (`granvdf reproduce --full`).\n",
                p.granvdf_version,
                p.git_commit
                    .as_deref()
                    .unwrap_or("unknown (not built from a checkout)")
            )
        } else {
            String::new()
        };
        write_atomic(
            &figs.join(format!("report-{}.md", m.name)),
            format!("{report}{made_by}").as_bytes(),
        )?;
    }
    progress.note(&format!(
        "granvdf: wrote {}/report.md and the figures in {} ({:.0} s)",
        out.display(),
        figs.display(),
        t0.elapsed().as_secs_f64()
    ));
    Ok(report)
}

/// The figures and the report; the report holds no path and no timing of this machine (it is
/// committed beside the figures), those go into the output folder's copy only.
fn write_figures_and_report(
    m: &Mode,
    out: &Path,
    figs: &Path,
    rows: &[Point],
    fig4: &[(Point, String)],
    models: &ModelRuns,
) -> Result<String> {
    let runs = out.join("runs");
    let mut r = String::new();
    table1(&mut r, m, &runs, rows)?;
    vdf_figures(&runs, figs)?;
    fig4_and_fits(&mut r, m, out, &runs, figs, fig4)?;
    model_test(&mut r, out, &runs, figs)?;
    structure_claims(&mut r, &runs)?;
    langevin_and_fp(&mut r, figs, models)?;
    writeln!(r, "\n## Figures\n\nfig2_vdf_steady.png, fig3_vdf_other.png, fig4_diffusion.png, flatness_per_cycle.png, compare_vdf.png, compare_vdf_literal20.png, compare_vdf_walls_reversing.png, langevin_vs_exact.png, fp_vs_exact.png in the figures folder (`--figures`, default `figures/`).")?;
    Ok(r)
}

/// A bed of the model test: its run, its preset and reading, the report's name for it, and the
/// figure its predicted VDFs go to.
struct CompareBed {
    run: &'static str,
    preset: &'static str,
    set: &'static [(&'static str, f64)],
    label: &'static str,
    figure: &'static str,
}

/// The beds of the model test: the dense literal rows (40 % and 20 %), and the dilute row under
/// the one reading of the Table 1 study that keeps it steady (walls whose tangential spring
/// reverses a sticking impact: k_t = 1.4e4, eta_t = 0 at plate, board and side walls).
const COMPARE_BEDS: [CompareBed; 3] = [
    CompareBed {
        run: COMPARE_RUN,
        preset: "paper/steady-1000-40",
        set: &[],
        label: "40 % literal row",
        figure: "compare_vdf.png",
    },
    CompareBed {
        run: "compare-1000-20",
        preset: "paper/steady-1000-20",
        set: &[],
        label: "20 % literal row",
        figure: "compare_vdf_literal20.png",
    },
    CompareBed {
        run: "compare-1000-6.5-walls-reversing",
        preset: "paper/steady-1000-6.5",
        set: &[
            ("contact.bottom.kt", 14000.0),
            ("contact.top.kt", 14000.0),
            ("contact.side.kt", 14000.0),
            ("contact.bottom.eta_t", 0.0),
            ("contact.top.eta_t", 0.0),
            ("contact.side.eta_t", 0.0),
        ],
        label: "6.5 % row under walls reversing, the study's one steady dilute reading",
        figure: "compare_vdf_walls_reversing.png",
    },
];

/// The runs of the model test, each with a dump every 0.05 over its window and ten cycles past
/// its start (the velocity-space estimators need close frames).
fn compare_points(m: &Mode) -> Vec<Point> {
    COMPARE_BEDS
        .iter()
        .map(|bed| {
            let mut p = sized(m, bed.run.into(), bed.preset, 1000);
            let cycles = m.cycles.min(m.measure_from + 10.0);
            for (k, v) in p.set.iter_mut() {
                if k == "run.cycles" {
                    *v = tv(cycles);
                }
            }
            p.set.push(("output.dump_interval".into(), tv(0.05)));
            p.set
                .extend(bed.set.iter().map(|(k, v)| (k.to_string(), tv(*v))));
            p
        })
        .collect()
}

const COMPARE_RUN: &str = "compare-1000-40";

/// Does the Coulomb-Langevin model describe the bed? `granvdf compare` on each bed of
/// [`COMPARE_BEDS`]: both models at the coefficients measured in velocity space against the bed.
fn model_test(r: &mut String, out: &Path, runs: &Path, figs: &Path) -> Result {
    for bed in &COMPARE_BEDS {
        let dir = runs.join(bed.run);
        writeln!(
            r,
            "\n## Does the Coulomb-Langevin model describe the bed? (`granvdf compare`, {})\n",
            bed.label
        )?;
        let settings = crate::interop::analyze::AnalyzeSettings::of_run(&dir)?;
        let cmp_out = out.join(bed.run);
        if cmp_out.exists() {
            std::fs::remove_dir_all(&cmp_out)?;
        }
        match crate::fit::compare::compare(&settings, &cmp_out, 0.1) {
            Err(e) => writeln!(r, "Not measured: {e}")?,
            Ok(c) => {
                writeln!(r, "Measured in velocity space from frames {:.2} apart: gamma_eff = {:.3} ± {:.3}, D_v = {:.3} ± {:.3}; kicks |dv_h| > 0.1 at {}.\n", c.lag, c.gamma_eff, c.gamma_eff_err, c.noise_v, c.noise_v_err, c.kicks.as_ref().map_or("-".into(), |k| format!("{:.2} ± {:.2} per sphere per unit time", k.rate, k.rate_err)))?;
                write!(r, "{}", crate::fit::compare::table(&c, 3))?;
                writeln!(r)?;
                for v in &c.verdict {
                    writeln!(r, "- {v}")?;
                }
                std::fs::copy(cmp_out.join("compare_vdf.png"), figs.join(bed.figure))?;
            }
        }
    }
    Ok(())
}

/// The claim that correlations grow in free cooling: the velocity decay length (the exponential
/// fit over shells of 1 d) and S(k_min) of the last quarter of the blocks after the drive's
/// `stop` against the first quarter's, each quarter's mean with the standard error of its blocks.
fn cooling_claim(
    r: &mut String,
    stop: f64,
    rows: &[crate::analysis::structure::SeriesRow],
) -> Result {
    // blocks after the drive stops, with a fitted decay length
    let cool: Vec<_> = rows
        .iter()
        .filter(|b| b.t_start > stop && b.velocity_decay_length.is_finite())
        .collect();
    let n = cool.len();
    if n >= 8 {
        let q = n / 4;
        let mean_se =
            |b: &[&crate::analysis::structure::SeriesRow],
             f: &dyn Fn(&crate::analysis::structure::SeriesRow) -> f64| {
                crate::plot::runs::mean_se(&b.iter().map(|r| f(r)).collect::<Vec<_>>())
            };
        let xi = |r: &crate::analysis::structure::SeriesRow| r.velocity_decay_length;
        let sk = |r: &crate::analysis::structure::SeriesRow| r.s_k_min;
        let ((x0, e0), (x1, e1)) = (mean_se(&cool[..q], &xi), mean_se(&cool[n - q..], &xi));
        let ((s0, f0), (s1, f1)) = (mean_se(&cool[..q], &sk), mean_se(&cool[n - q..], &sk));
        // grown: the last quarter above the first by more than 3 combined errors
        let grew = |a: f64, ea: f64, b: f64, eb: f64| b - a > 3.0 * (ea * ea + eb * eb).sqrt();
        let holds = match (grew(x0, e0, x1, e1), grew(s0, f0, s1, f1)) {
            (true, true) => "yes, in velocity and density",
            (true, false) => "yes, in velocity",
            (false, true) => "yes, in density",
            (false, false) => "no",
        };
        writeln!(r, "| correlations grow in free cooling (cooling row) | the velocity decay length xi or S(k_min), last quarter of the blocks against the first, above it by more than 3 errors (errors: the spread of the quarter's blocks) | xi {x0:.2} ± {e0:.2} d to {x1:.2} ± {e1:.2} d, S(k_min) {s0:.2} ± {f0:.2} to {s1:.2} ± {f1:.2}, over {n} blocks | {holds} |")?;
    } else {
        writeln!(r, "| correlations grow in free cooling (cooling row) | - | too few blocks with a fitted decay length ({n}, at least 8) | - |")?;
    }
    Ok(())
}

/// The letter's four claims on the bed's structure, yes or no with the numbers: on the dense
/// steady row (the model test's run) and over the free cooling of the cooling row.
fn structure_claims(r: &mut String, runs: &Path) -> Result {
    writeln!(
        r,
        "\n## The letter's claims on the bed's structure (`granvdf analyze --structure`)\n"
    )?;
    let steady = crate::interop::analyze::structure_of_dump(
        &crate::interop::analyze::AnalyzeSettings::of_run(&runs.join(COMPARE_RUN))?,
        &|_| {},
    );
    let cooling = TABLE1
        .iter()
        .find(|row| row.last)
        .map(|row| runs.join(row.preset.trim_start_matches("paper/")));
    let series = cooling.as_ref().map(|d| {
        crate::interop::analyze::AnalyzeSettings::of_run(d).and_then(|s| {
            let stop = s
                .scene
                .as_ref()
                .map_or(0.0, |b| b.config.container.drive.stop_time);
            Ok((
                stop,
                crate::interop::analyze::structure_of_dump(&s, &|_| {})?,
            ))
        })
    });
    writeln!(
        r,
        "| claim | criterion | measured | holds |\n|---|---|---|---|"
    )?;
    let yes = |b: bool| if b { "yes" } else { "no" };
    match steady {
        Ok((st, _)) => {
            let uniform = st.density_variance_ratio <= 1.5
                && st.mean_flow_over_thermal <= 0.1
                && st.largest_cluster_fraction <= 0.5;
            writeln!(r, "| uniform density, no flow, no cluster (40 % row) | cell-count variance <= 1.5 Poisson, mean flow <= 0.1 thermal speed, largest cluster <= half the spheres | {:.2} Poisson, flow {:.3}, cluster {:.2} | {} |", st.density_variance_ratio, st.mean_flow_over_thermal, st.largest_cluster_fraction, yes(uniform))?;
            match st
                .correlation_decay
                .as_ref()
                .and_then(|d| d.velocity.as_ref().zip(d.density.as_ref()))
            {
                Some((v, h)) => {
                    // the velocity's decay length and tail; the density's tail only: within a
                    // sphere's displacement over the reference's lag (2-4 d) its reference keeps
                    // a memory of the neighbours (analysis::structure::profile)
                    let short = !v.at_bound && v.length <= 2.0 && v.tail_is_zero(3.0);
                    writeln!(r, "| no long-range correlation (40 % row) | <v.v>(r)/<v^2> = A exp(-r/xi) over shells of 1 d at 1-20 d: xi <= 2 d and its tail at 5, 10, 20 d zero within 3 errors over the window's cycles; h(r) = g(r) - 1 against the pairs of different spheres in frames a quarter of the window apart (the mean profile): its tail zero there too | velocity: {}; density: {} | {} |", v.line(), h.line(), yes(short && h.tail_is_zero(3.0)))?;
                }
                None => writeln!(r, "| no long-range correlation (40 % row) | - | not measured: fewer than {} cycles in the window | - |", crate::analysis::structure::decay::MIN_BLOCKS)?,
            }
            writeln!(r, "| side walls negligible (40 % row) | layer of density or T off by 20 % at most 2 d wide | {:.2} d | {} |", st.wall_layer_width, yes(st.wall_layer_width <= 2.0))?;
        }
        Err(e) => writeln!(r, "| steady-state claims | - | not measured: {e} | - |")?,
    }
    match series {
        Some(Ok((stop, (_, rows)))) => cooling_claim(r, stop, &rows)?,
        Some(Err(e)) => writeln!(
            r,
            "| correlations grow in free cooling | - | not measured: {e} | - |"
        )?,
        None => {}
    }
    Ok(())
}

/// The report's title and its Table 1 (K of every row beside the letter's, with the steady verdict).
fn table1(r: &mut String, m: &Mode, runs: &Path, rows: &[Point]) -> Result {
    writeln!(
        r,
        "# granvdf reproduction of Kawarada & Hayakawa, Table 1 and Figs. 2-4 (`--{}`)\n",
        m.name
    )?;
    writeln!(r, "Mode `{}`: N = {} x the letter's (at least {}), {} cycles, statistics from cycle {}. Every run's settings are in `runs/*/scene.toml` of the output folder (`--out`, default `out/reproduce-{}`); rerun with `granvdf reproduce --{}`.\n", m.name, m.n_scale, m.n_min, m.cycles, m.measure_from, m.name, m.name)?;
    writeln!(r, "## Table 1: flatness K = <v_x^4>/<v_x^2>^2\n")?;
    writeln!(r, "| state | N | K (letter) | K (granvdf) | (ours - letter)/err | K of the moving spheres | T | D | moving | steady | life |")?;
    writeln!(r, "|---|---|---|---|---|---|---|---|---|---|---|")?;
    let mut notes = Vec::new();
    for (row, p) in TABLE1.iter().zip(rows) {
        let s = RunSummary::read(&runs.join(&p.name))?;
        let m = &s.measure;
        let (k, e) = if row.last {
            (m.flatness_last5, m.flatness_last5_err)
        } else {
            (m.flatness, m.flatness_err)
        };
        let z = (k - row.k_letter) / e;
        writeln!(
            r,
            "| {}{} | {} | {:.2} | {:.2} ± {:.2} | {:+.1} | {:.2} ± {:.2} | {:.4} | {:.4} ± {:.4} | {:.2} | {} | {} |",
            row.label,
            if row.last { " (last 5 cycles)" } else { "" },
            s.particles,
            row.k_letter,
            k,
            e,
            z,
            m.flatness_moving,
            m.flatness_moving_err,
            m.temperature,
            m.diffusion,
            m.diffusion_err,
            m.moving_fraction,
            m.steady_verdict.name(),
            m.life.name()
        )?;
        if !m.steady && !row.last {
            notes.push(format!("- {}: {}", row.label, m.steady_reason));
        }
        // an absorbed bed is already named by its steady reason ("horizontal motion dies out")
        if !row.last && m.life == Life::Dying {
            notes.push(format!(
                "- {}: {}: {}",
                row.label,
                m.life.name(),
                m.life_reason
            ));
        }
    }
    if !notes.is_empty() {
        writeln!(
            r,
            "\nRows whose window was not a steady state, or whose bed was dying or absorbed (their K is not comparable):\n\n{}",
            notes.join("\n")
        )?;
    }
    definitions(r, runs, rows)?;
    Ok(())
}

/// Table 1 under each reading of the letter's flatness, and which reading fits the
/// letter's column best (chi^2 over the rows, with each run's jackknife error).
fn definitions(r: &mut String, runs: &Path, rows: &[Point]) -> Result {
    writeln!(
        r,
        "\n### Table 1 under each reading of the letter's flatness (docs/model.md, \"Which flatness\")\n"
    )?;
    writeln!(r, "Pooled: <v_x^4>/<v_x^2>^2 over all samples (the table above). Snapshot-scaled: each sample's own K, averaged. Radial: K_r = <c^3><c^-1>/<c>^2 of the speed histogram with bins of 0.1 in c (at 0.05 and 0.2 in brackets; <c^-1> grows as spheres rest). Stroboscopic: the pooled K in each of 20 drive-phase bins, their mean [min, max]. Speed: <|v|^4>/<|v|^2>^2. Errors: jackknife over cycles of one run (one seed).\n")?;
    writeln!(
        r,
        "| state | K (letter) | pooled | snapshot-scaled | radial [0.05, 0.2] | stroboscopic [min, max] | speed |"
    )?;
    writeln!(r, "|---|---|---|---|---|---|---|")?;
    let names = ["pooled", "snapshot-scaled", "radial", "stroboscopic mean"];
    let mut chi2 = [0.0f64; 4];
    let mut used = [0usize; 4];
    for (row, p) in TABLE1.iter().zip(rows).filter(|(row, _)| !row.last) {
        let m = RunSummary::read(&runs.join(&p.name))?.measure;
        writeln!(
            r,
            "| {} | {:.2} | {:.2} ± {:.2} | {:.2} ± {:.2} | {:.2} ± {:.2} [{:.2}, {:.2}] | {:.2} ± {:.2} [{:.2}, {:.2}] | {:.2} ± {:.2} |",
            row.label,
            row.k_letter,
            m.flatness,
            m.flatness_err,
            m.flatness_scaled,
            m.flatness_scaled_err,
            m.flatness_radial,
            m.flatness_radial_err,
            m.flatness_radial_half_bin,
            m.flatness_radial_double_bin,
            m.flatness_strobe_mean,
            m.flatness_strobe_mean_err,
            m.flatness_strobe_min,
            m.flatness_strobe_max,
            m.speed_flatness,
            m.speed_flatness_err
        )?;
        for (k, (v, e)) in [
            (m.flatness, m.flatness_err),
            (m.flatness_scaled, m.flatness_scaled_err),
            (m.flatness_radial, m.flatness_radial_err),
            (m.flatness_strobe_mean, m.flatness_strobe_mean_err),
        ]
        .into_iter()
        .enumerate()
        {
            if v.is_finite() && e.is_finite() && e > 0.0 {
                chi2[k] += ((v - row.k_letter) / e).powi(2);
                used[k] += 1;
            }
        }
    }
    writeln!(r)?;
    for k in 0..4 {
        writeln!(
            r,
            "- {}: chi^2 = {:.0} over {} rows",
            names[k], chi2[k], used[k]
        )?;
    }
    let best = (0..4)
        .filter(|&k| used[k] > 0)
        .min_by(|&a, &b| (chi2[a] / used[a] as f64).total_cmp(&(chi2[b] / used[b] as f64)));
    if let Some(b) = best {
        writeln!(r, "\nClosest to the letter's column: the {} reading (chi^2 per row {:.1}); with one seed and jackknife errors only, a chi^2 per row far above 1 means no reading reproduces the column at this N and length.", names[b], chi2[b] / used[b] as f64)?;
    }
    Ok(())
}

/// A number for the report: three significant digits in scientific notation ("-" if undefined).
fn sci<T: Into<Option<f64>>>(x: T) -> String {
    match x.into() {
        Some(v) if v.is_finite() => format!("{v:.2e}"),
        _ => "-".into(),
    }
}

/// "N = n" of the run in `dir`, with the letter's N beside it when the mode scaled it.
fn n_label(dir: &Path, letter: usize) -> Result<String> {
    let n = RunSummary::read(dir)?.particles;
    Ok(if n == letter {
        format!("N = {n}")
    } else {
        format!("N = {n} (letter {letter})")
    })
}

/// Figs. 2 and 3 (scaled VDFs) and the flatness per drive cycle.
fn vdf_figures(runs: &Path, figs: &Path) -> Result {
    let series = |names: &[(&str, &str)]| -> Result<Vec<figures::ErrSeries>> {
        names
            .iter()
            .map(|(n, l)| {
                // "{N}" in a label: the run's own N (the quick and smoke modes scale it)
                let letter: usize = n
                    .split('-')
                    .find_map(|w| w.parse().ok().filter(|&x: &usize| x >= 100))
                    .unwrap_or(0);
                let l = l.replace("{N}", &n_label(&runs.join(n), letter)?);
                vdf_series(&runs.join(n), &l)
            })
            .collect()
    };
    // the rows that stay alive in the literal reading (the dilute ones fall into the absorbing state)
    let f2 = series(&[
        ("steady-1000-20", "{N}, Ψ = 20 %"),
        ("steady-1000-30", "{N}, Ψ = 30 %"),
        ("steady-1000-50", "{N}, Ψ = 50 %"),
        ("steady-3000-40", "{N}, Ψ = 40 %"),
    ])?;
    figures::fig_vdf(
        &figs.join("fig2_vdf_steady.png"),
        "Driven beds (paper/ reading): scaled horizontal VDF",
        &f2,
        &VdfOverlays::letter(),
        figures::VDF_SIZE,
    )?;
    let f3 = series(&[
        ("cooling-10000-7.2", "free cooling"),
        ("no-tangential-3000-6.0", "no tangential"),
        ("no-slip-3000-6.0", "no slip"),
        ("undulation-1300", "undulation"),
    ])?;
    figures::fig_vdf(
        &figs.join("fig3_vdf_other.png"),
        "Cooling, no tangential force, no slip, undulation",
        &f3,
        &VdfOverlays::letter(),
        figures::VDF_SIZE,
    )?;
    // K per cycle
    let per_cycle = |n: &str, label: &str| -> Result<figures::ErrSeries> {
        let letter: usize = n
            .split('-')
            .find_map(|w| w.parse().ok().filter(|&x: &usize| x >= 100))
            .unwrap_or(0);
        let label = label.replace("{N}", &n_label(&runs.join(n), letter)?);
        // K of a dead bed runs to the thousands: capped where the axis ends
        let (label, pts) = crate::plot::runs::per_cycle(&runs.join(n), &label, |r| r.flatness)?;
        Ok((
            label,
            pts.into_iter()
                .map(|(t, k, e)| (t, k.min(50.0), e))
                .collect(),
        ))
    };
    let ks = vec![
        per_cycle("steady-1000-6.5", "driven {N}, 6.5 %")?,
        per_cycle("steady-1000-40", "driven {N}, 40 %")?,
        per_cycle("cooling-10000-7.2", "cooling {N}, 7.2 %")?,
    ];
    figures::fig_timeseries(
        &figs.join("flatness_per_cycle.png"),
        "Flatness per drive cycle (capped at 50)",
        "time (sqrt(d/g))",
        "K",
        &ks,
        &[("Gaussian".into(), 3.0), ("Laplace".into(), 6.0)],
        false,
        figures::TIMESERIES_SIZE,
    )?;
    Ok(())
}

/// The D and T of the twelve Fig. 4 runs of `reproduce --full` (`lowfriction/` reading, 3 of
/// them steady), as committed in docs/fig4_lowfriction_points.csv: the quick mode draws and fits
/// them beside its own points, labelled as the full study's, since its own four or eight short
/// runs cannot determine a fit.
const FULL_STUDY_FIG4: &str = include_str!("../../../../docs/fig4_lowfriction_points.csv");

/// The Fig. 4 runs as fit points: only those whose steady verdict is "yes" (a drifting run, or
/// one too short or noisy to judge, never enters a fit; it is drawn apart), and how many were
/// left out as drifting and as undetermined.
#[allow(clippy::type_complexity)] // the fitted points, the drawn-only ones, the counts
fn fig4_points(
    runs: &Path,
    fig4: &[(Point, String)],
) -> Result<(Vec<fit::Point>, Vec<fit::Point>, [usize; 2])> {
    let rows = fig4
        .iter()
        .map(|(p, g)| {
            let m = RunSummary::read(&runs.join(&p.name))?.measure;
            let values = [
                m.temperature,
                m.temperature_err,
                m.diffusion,
                m.diffusion_err,
            ];
            Ok((m.steady_verdict, values, g.clone()))
        })
        .collect::<Result<Vec<_>>>()?;
    Ok(steady_points(&rows))
}

/// The points of the `rows` (steady verdict, [T, T_err, D, D_err], group) with finite values
/// and a positive D error, the steady ones first, then the others with their group renamed
/// [`NOT_STEADY`] (drawn, never fitted); and the counts left out as drifting and undetermined.
fn steady_points(
    rows: &[(Verdict, [f64; 4], String)],
) -> (Vec<fit::Point>, Vec<fit::Point>, [usize; 2]) {
    let mut left = [0, 0];
    let (mut pts, mut out) = (Vec::new(), Vec::new());
    for (verdict, [t, te, d, de], g) in rows {
        match verdict {
            Verdict::Yes => {}
            Verdict::No => left[0] += 1,
            Verdict::Undetermined => left[1] += 1,
        }
        if [t, te, d, de].iter().all(|x| x.is_finite()) && *de > 0.0 {
            let steady = *verdict == Verdict::Yes;
            let p = fit::Point {
                t: *t,
                t_err: *te,
                d: *d,
                d_err: *de,
                group: if steady { g.clone() } else { NOT_STEADY.into() },
            };
            if steady {
                pts.push(p)
            } else {
                out.push(p)
            }
        }
    }
    (pts, out, left)
}

/// The group of the Fig. 4 points that are drawn but not fitted.
const NOT_STEADY: &str = "not steady (left out of the fits)";

/// The D(T) fits of `pts` as report rows, fit.json in `out`, and the curves Fig. 4 draws (an
/// undetermined fit is not drawn: a line would look like a result); `m` says where to look next.
fn fit_rows(
    r: &mut String,
    m: &Mode,
    out: &Path,
    pts: &[fit::Point],
    curves: &mut DiffusionCurves,
) -> Result {
    match fit::report::fit_all(pts, &FitOptions::default(), 1.0) {
        Ok(rep) => {
            let (a, ae) = rep.sqrt_fit.param("a").unwrap_or((f64::NAN, f64::NAN));
            let (b, be) = rep.sqrt_fit.param("b").unwrap_or((f64::NAN, f64::NAN));
            // a coefficient whose error exceeds its size is not a result: say so and why
            let t_span = pts.iter().map(|p| p.t).fold(f64::INFINITY, f64::min)
                ..=pts.iter().map(|p| p.t).fold(0.0, f64::max);
            let undetermined = rep.undetermined.is_some();
            writeln!(r, "| fit | granvdf | letter |\n|---|---|---|")?;
            if let Some(why) = &rep.undetermined {
                writeln!(r, "| D = a sqrt(T) + b | undetermined ({why}): a = {a:.4} ± {ae:.4}, b = {b:.4} ± {be:.4}, from {} steady points over T = {:.3} to {:.3} | a = 0.0744, b = -0.0054 |", pts.len(), t_span.start(), t_span.end())?;
            } else {
                writeln!(r, "| D = a sqrt(T) + b | a = {a:.4} ± {ae:.4}, b = {b:.4} ± {be:.4} (chi2/dof {}) | a = 0.0744, b = -0.0054 |", rep.sqrt_fit.reduced_chi2.map_or("-".into(), |x| format!("{x:.1}")))?;
            }
            if let Some(pf) = &rep.power_fit {
                writeln!(r, "| D = a T^b + c | a = {:.4} ± {:.4}, b = {:.3} ± {:.3}, c = {:.4} ± {:.4} | 0.0735, 0.452, -0.0078 |", pf.params[0], pf.stderr[0], pf.params[1], pf.stderr[1], pf.params[2], pf.stderr[2])?;
                curves.power_fit = Some([pf.params[0], pf.params[1], pf.params[2]]);
            } else if let Some(e) = &rep.power_fit_error {
                writeln!(
                    r,
                    "| D = a T^b + c | not fitted: {e} | 0.0735, 0.452, -0.0078 |"
                )?;
            }
            if undetermined {
                writeln!(
                    r,
                    "| gamma = a sqrt(3) g (the letter's reading) | undetermined (a is): {:.4} ± {:.4} | 0.129 |",
                    rep.gamma.gamma, rep.gamma.gamma_err
                )?;
                writeln!(r, "\nThe sqrt(T) fit is undetermined, so fig4_diffusion.png draws the points and the letter's curves without it: {} steady points (a fit of D(T) needs at least {}) over too narrow a range of T. {} and `granvdf compare RUN_DIR` measures gamma in velocity space instead of from the MSD.", pts.len(), fit::report::MIN_FIT_POINTS, if m.name == "full" { "`sweeps/drive-scan.toml` scans eight amplitudes in the literal dense rows and the dilute beds' best living reading, three seeds each;" } else { "`granvdf reproduce --full` runs the letter's lengths," })?;
            } else {
                writeln!(
                    r,
                    "| gamma = a sqrt(3) g (the letter's reading) | {:.4} ± {:.4} | 0.129 |",
                    rep.gamma.gamma, rep.gamma.gamma_err
                )?;
            }
            writeln!(
                r,
                "\nThe Langevin model at that gamma predicts a spatial diffusion D_x = 10.5 (T/3m)^(3/2)/gamma (exact result of `granvdf-langevin`); measured D / D_x ranges over [{:.3}, {:.3}]. A ratio far from 1 means the letter's identification of the MSD slope with the velocity-noise strength does not hold.",
                rep.langevin_summary.ratio_min, rep.langevin_summary.ratio_max
            )?;
            // an undetermined fit is not drawn: a line would look like a result
            if !undetermined {
                curves.sqrt_fit = Some([a, b]);
                curves.langevin_gamma = Some(rep.gamma.gamma);
            }
            write_atomic(
                &out.join("fit.json"),
                serde_json::to_string_pretty(&rep)?.as_bytes(),
            )?;
        }
        // too few points for any fit: the same rows, undetermined
        Err(e) if pts.len() < fit::report::MIN_FIT_POINTS => {
            writeln!(r, "| fit | granvdf | letter |\n|---|---|---|")?;
            writeln!(r, "| D = a sqrt(T) + b | undetermined: {} steady points (a fit of D(T) needs at least {}; {e}) | a = 0.0744, b = -0.0054 |", pts.len(), fit::report::MIN_FIT_POINTS)?;
            writeln!(
                r,
                "| gamma = a sqrt(3) g (the letter's reading) | undetermined (no fit) | 0.129 |"
            )?;
        }
        Err(e) => writeln!(r, "No fit: {e}")?,
    }
    Ok(())
}

/// The committed full study's Fig. 4 points, relabelled as such, with their fit in the report;
/// their fit is drawn when the quick points' own fit is not.
fn full_study_points(r: &mut String, curves: &mut DiffusionCurves) -> Result<Vec<fit::Point>> {
    let mut full = fit::table::parse_table(FULL_STUDY_FIG4)
        .map_err(|e| format!("docs/fig4_lowfriction_points.csv: {e}"))?;
    full.iter_mut()
        .for_each(|p| p.group = format!("full study, {} (committed)", p.group));
    let rep = fit::report::fit_all(&full, &FitOptions::default(), 1.0)?;
    let (a, ae) = rep.sqrt_fit.param("a").unwrap_or((f64::NAN, f64::NAN));
    let (b, be) = rep.sqrt_fit.param("b").unwrap_or((f64::NAN, f64::NAN));
    writeln!(
        r,
        "\nBeside these, fig4_diffusion.png draws the {} runs of the committed full study (`granvdf reproduce --full`, the same reading at the letter's N and 75 cycles; docs/fig4_lowfriction_points.csv, of which 3 passed the steadiness test) and their fit, labelled as the full study's: D = a sqrt(T) + b with a = {a:.4} ± {ae:.4}, b = {b:.4} ± {be:.4} (chi2/dof {}: the law does not describe the points within their errors; the letter: a = 0.0744, b = -0.0054).",
        full.len(),
        rep.sqrt_fit.reduced_chi2.map_or("-".into(), |x| format!("{x:.1}"))
    )?;
    if curves.sqrt_fit.is_none() && rep.undetermined.is_none() {
        curves.sqrt_fit = Some([a, b]);
        curves.fit_label = "full-study fit".into();
    }
    Ok(full)
}

/// Fig. 4 (D against T) and the D(T) fits, with fit.json in the output folder.
fn fig4_and_fits(
    r: &mut String,
    m: &Mode,
    out: &Path,
    runs: &Path,
    figs: &Path,
    fig4: &[(Point, String)],
) -> Result {
    let (pts, not_steady, [drifting, undetermined]) = fig4_points(runs, fig4)?;
    writeln!(
        r,
        "\n## Fig. 4: D against T over drive amplitudes {:?} at f = 0.5 (`lowfriction/` reading)\n",
        m.amplitudes
    )?;
    writeln!(r, "In the literal `paper/` reading the dilute beds of Fig. 4 fall into the absorbing state, so the sweep uses the `lowfriction/` presets (plate and board mu = 0.05, scatterers 0.15 below the board).\n")?;
    writeln!(
        r,
        "{} runs of {} enter the fits: only steady ones ({drifting} drifting and {undetermined} too short or noisy to judge are left out).\n",
        pts.len(),
        fig4.len(),
    )?;
    let mut curves = DiffusionCurves {
        letter: true,
        mass: 1.0,
        ..Default::default()
    };
    fit_rows(r, m, out, &pts, &mut curves)?;
    let mut drawn = pts.clone();
    drawn.extend(not_steady);
    if m.name == QUICK.name {
        drawn.extend(full_study_points(r, &mut curves)?);
    }
    if !drawn.is_empty() {
        figures::fig_diffusion(
            &figs.join("fig4_diffusion.png"),
            &drawn,
            &curves,
            figures::DIFFUSION_SIZE,
        )?;
    }
    Ok(())
}

/// The exact-model checks of the report: the Langevin ensemble with its component histogram,
/// and the Fokker-Planck steady state at its nodes (u, P, P_st).
struct ModelRuns {
    lv: LangevinSummary,
    lv_hist: crate::jobs::ensemble::Histogram,
    fp: FpSummary,
    fp_nodes: Vec<([f64; 2], f64, f64)>,
}

fn langevin_and_fp(r: &mut String, figs: &Path, m: &ModelRuns) -> Result {
    let (s, fs, h) = (&m.lv, &m.fp, &m.lv_hist);
    writeln!(
        r,
        "\n## The Coulomb-friction Langevin model (d = 2, gamma = D = 1, Strang, dt = 0.01)\n"
    )?;
    writeln!(
        r,
        "Per-component flatness {:.4} ± {:.4} (exact 5: a 2D exponential gives 5, not the 6 of a 1D Laplace law); <u_x^2> = {:.4} ± {:.4} (exact 3).",
        s.flatness, s.flatness_err, s.var_component, s.var_component_err
    )?;
    let sim: Vec<(f64, f64)> = (0..h.x.len())
        .filter(|&k| h.density[k].is_finite() && h.density[k] > 0.0)
        .map(|k| (h.x[k], h.density[k]))
        .collect();
    let st = granvdf_langevin::exact::Stationary::new(2, 1.0, 1.0)?;
    let exact = figures::exact_curve(|u| st.component_pdf(u), -15.0, 15.0, 600, false);
    figures::fig_density_vs_exact(
        &figs.join("langevin_vs_exact.png"),
        "Langevin ensemble, d = 2: x-marginal",
        "u_x (D/γ units)",
        "density",
        &[("ensemble".into(), sim)],
        &[("(a²/π)|u|K₁(a|u|)".into(), exact)],
        false,
        figures::DENSITY_SIZE,
    )?;
    let num: Vec<(f64, f64)> = m
        .fp_nodes
        .iter()
        .filter(|n| n.1 > 0.0)
        .map(|n| (n.0[0], n.1))
        .step_by(4)
        .collect();
    let ex: Vec<(f64, f64)> = m
        .fp_nodes
        .iter()
        .filter(|n| n.2 > 0.0)
        .map(|n| (n.0[0], n.2))
        .collect();
    figures::fig_density_vs_exact(
        &figs.join("fp_vs_exact.png"),
        "Fokker-Planck steady state, d = 1",
        "u (D/γ units)",
        "density",
        &[("Scharfetter-Gummel".into(), num)],
        &[("P_st = (a/2) e^(-a|u|)".into(), ex)],
        false,
        figures::DENSITY_SIZE,
    )?;
    writeln!(
        r,
        "\nFokker-Planck (line grid, d = 1): largest relative error at the nodes {}, L1 error {}.",
        sci(fs.max_rel_error_nodes),
        sci(fs.l1_error)
    )?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Only a steady run enters the Fig. 4 fit: a drifting one and one too short to judge are
    /// counted out (and drawn apart), and a steady one without a D error is neither.
    #[test]
    fn a_run_that_is_not_steady_never_enters_a_fit() {
        let v = [0.2, 0.01, 0.03, 0.002];
        let rows = vec![
            (Verdict::Yes, v, "a".to_string()),
            (Verdict::No, v, "b".to_string()),
            (Verdict::Undetermined, v, "c".to_string()),
            (Verdict::Yes, [0.3, 0.01, 0.04, 0.0], "d".to_string()),
            (Verdict::Yes, [0.4, 0.01, 0.05, 0.003], "e".to_string()),
        ];
        let (pts, drawn, left) = steady_points(&rows);
        let groups: Vec<&str> = pts.iter().map(|p| p.group.as_str()).collect();
        assert_eq!(groups, ["a", "e"]);
        assert_eq!(left, [1, 1]);
        // the two that are not steady are drawn apart; the one without a D error is not drawn
        assert_eq!(drawn.len(), 2);
        assert!(drawn.iter().all(|p| p.group == NOT_STEADY));
    }
}
