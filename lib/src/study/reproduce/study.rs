//! The figures at the letter's own sizes, the last stage of `reproduce --full`: the study sweeps
//! (embedded from sweeps/) run or resumed under OUT/study, then Figs. 2 and 3 from living beds
//! with the seeds pooled, the vertical VDF, the velocity correlation through free cooling, the
//! undulation scan and its caged state, each curve's K against the letter's in the report.

use crate::output::write_atomic;
use crate::plot::figures;
use crate::plot::runs::mean_se;
use crate::progress::Progress;
use crate::study::letter::TABLE1;
use crate::Result;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The sweeps behind the study figures, as committed in sweeps/ (name, file text).
pub const SWEEPS: [(&str, &str); 11] = [
    (
        "literal-table",
        include_str!("../../../../sweeps/literal-table.toml"),
    ),
    (
        "table-12-best",
        include_str!("../../../../sweeps/table-12-best.toml"),
    ),
    (
        "rows-10000",
        include_str!("../../../../sweeps/rows-10000.toml"),
    ),
    (
        "fig2-literal-10000",
        include_str!("../../../../sweeps/fig2-literal-10000.toml"),
    ),
    (
        "fig3-living",
        include_str!("../../../../sweeps/fig3-living.toml"),
    ),
    (
        "fig3-cooling",
        include_str!("../../../../sweeps/fig3-cooling.toml"),
    ),
    (
        "correlation-decay",
        include_str!("../../../../sweeps/correlation-decay.toml"),
    ),
    (
        "undulation-drive-2d",
        include_str!("../../../../sweeps/undulation-drive-2d.toml"),
    ),
    (
        "undulation-caged",
        include_str!("../../../../sweeps/undulation-caged.toml"),
    ),
    (
        "drive-scan",
        include_str!("../../../../sweeps/drive-scan.toml"),
    ),
    (
        "study-dumps",
        include_str!("../../../../sweeps/study-dumps.toml"),
    ),
];

/// Runs (or resumes: finished runs are kept) every study sweep into `study`/NAME.
pub fn run_sweeps(study: &Path, jobs: usize, progress: &dyn Progress) -> Result {
    std::fs::create_dir_all(study).map_err(|e| format!("{}: {e}", study.display()))?;
    for (name, text) in SWEEPS {
        let file = study.join(format!("{name}.toml"));
        write_atomic(&file, text.as_bytes())?;
        crate::study::sweep::run_sweep(
            &crate::study::sweep::SweepRun {
                file,
                out: Some(study.join(name)),
                jobs: Some(jobs),
                shard: None,
                seeds: None,
                set: Vec::new(),
            },
            progress,
        )?;
    }
    Ok(())
}

/// The seed folders NAME_seed=1.. of a sweep point that exist.
fn seeds(sweep: &Path, point: &str) -> Vec<PathBuf> {
    (1..=20)
        .map(|k| sweep.join(format!("{point}_seed={k}")))
        .filter(|d| d.join("summary.json").exists())
        .collect()
}

/// A curve of a study figure: label, the letter's K (NaN: none), the sweep and its point.
struct Curve {
    label: &'static str,
    letter: f64,
    sweep: &'static str,
    point: &'static str,
    /// Free cooling: no steady state to test (its steady column says so).
    cooling: bool,
}

/// The letter's K of a preset of Table 1.
fn letter_k(preset: &str) -> f64 {
    TABLE1
        .iter()
        .find(|r| r.preset == preset)
        .map_or(f64::NAN, |r| r.k_letter)
}

/// The pooled K of a curve's seeds, how many are steady, and its labelled VDF.
struct Pooled {
    k: (f64, f64),
    steady: usize,
    seeds: usize,
    vdf: figures::ErrSeries,
}

fn pooled(study: &Path, c: &Curve) -> Result<Option<Pooled>> {
    let dirs = seeds(&study.join(c.sweep), c.point);
    if dirs.is_empty() {
        return Ok(None);
    }
    let ms: Vec<crate::analysis::MeasureReport> = dirs
        .iter()
        .map(|d| crate::plot::runs::measure(d))
        .collect::<Result<_>>()?;
    let ks: Vec<f64> = ms.iter().map(|m| m.flatness).collect();
    let k = mean_se(&ks);
    let steady = ms
        .iter()
        .filter(|m| m.steady_verdict == crate::analysis::Verdict::Yes)
        .count();
    let label = format!(
        "{} (K = {:.2} ± {:.2}; letter {:.2}){}",
        c.label,
        k.0,
        k.1,
        c.letter,
        if steady < dirs.len() && !c.cooling {
            ", not steady"
        } else {
            ""
        }
    );
    Ok(Some(Pooled {
        k,
        steady,
        seeds: dirs.len(),
        vdf: crate::plot::runs::pooled_vdf_series(&dirs, &label)?,
    }))
}

/// A pooled VDF figure of `curves` and its rows of the report's table.
fn vdf_figure(r: &mut String, study: &Path, path: &Path, title: &str, curves: &[Curve]) -> Result {
    let mut series = Vec::new();
    for c in curves {
        match pooled(study, c)? {
            Some(p) => {
                let dev = (p.k.0 - c.letter) / c.letter;
                writeln!(
                    r,
                    "| {} | {} | {:.2} ± {:.2} | {:.2} | {:+.0} % | {} |",
                    path.file_name()
                        .map_or(String::new(), |f| f.to_string_lossy().into()),
                    c.label,
                    p.k.0,
                    p.k.1,
                    c.letter,
                    100.0 * dev,
                    if c.cooling {
                        format!("cooling, {} seeds", p.seeds)
                    } else {
                        format!("{}/{}", p.steady, p.seeds)
                    }
                )?;
                series.push(p.vdf);
            }
            None => writeln!(
                r,
                "| {} | {} | not run | {:.2} | - | - |",
                path.file_name()
                    .map_or(String::new(), |f| f.to_string_lossy().into()),
                c.label,
                c.letter
            )?,
        }
    }
    if !series.is_empty() {
        figures::fig_vdf(
            path,
            title,
            &series,
            &figures::VdfOverlays {
                bars: "standard error over seeds",
                ..figures::VdfOverlays::letter()
            },
            figures::VDF_SIZE,
        )?;
    }
    Ok(())
}

/// Figs. 2 and 3 of the two readings at the letter's sizes.
fn vdf_figures(r: &mut String, study: &Path, figs: &Path) -> Result {
    let steady = |label, preset: &'static str, sweep, point| Curve {
        label,
        letter: letter_k(preset),
        sweep,
        point,
        cooling: false,
    };
    writeln!(r, "| figure | curve | K (seeds pooled, ± their SE) | K (letter) | off | steady |\n|---|---|---|---|---|---|")?;
    let rows = |sweep: &'static str, ten: [&'static str; 2]| {
        vec![
            steady(
                "Ψ = 6.0 %, N = 3000",
                "paper/steady-3000-6.0",
                sweep,
                "steady-3000-6.0",
            ),
            steady(
                "Ψ = 10 %, N = 3000",
                "paper/steady-3000-10",
                sweep,
                "steady-3000-10",
            ),
            steady(
                "Ψ = 20 %, N = 3000",
                "paper/steady-3000-20",
                sweep,
                "steady-3000-20",
            ),
            steady(
                "Ψ = 30 %, N = 3000",
                "paper/steady-3000-30",
                sweep,
                "steady-3000-30",
            ),
            steady(
                "Ψ = 40 %, N = 3000",
                "paper/steady-3000-40",
                sweep,
                "steady-3000-40",
            ),
            steady(
                "Ψ = 50 %, N = 3000",
                "paper/steady-3000-50",
                sweep,
                "steady-3000-50",
            ),
            steady(
                "Ψ = 7.2 %, N = 10000",
                "paper/steady-10000-7.2",
                ten[0],
                ten[1],
            ),
        ]
    };
    vdf_figure(
        r,
        study,
        &figs.join("fig2_literal_pooled.png"),
        "Fig. 2, literal reading: steady beds at the letter's sizes, seeds pooled",
        &rows(
            "literal-table",
            ["fig2-literal-10000", "literal_steady-10000-7.2"],
        ),
    )?;
    vdf_figure(
        r,
        study,
        &figs.join("fig2_living_pooled.png"),
        "Fig. 2, the twelve-row search's best reading (dilute beds alive), seeds pooled",
        &rows("table-12-best", ["rows-10000", "best_steady-10000-7.2"]),
    )?;
    let k = letter_k;
    let c = |label, letter, sweep, point: &'static str| Curve {
        label,
        letter,
        sweep,
        point,
        cooling: point.contains("cooling"),
    };
    vdf_figure(
        r,
        study,
        &figs.join("fig3_living_pooled.png"),
        "Fig. 3 from living beds: free cooling (last 5 cycles), no tangential, no slip, undulation",
        &[
            c(
                "cooling, search's best",
                k("paper/cooling-10000-7.2"),
                "fig3-cooling",
                "best_cooling-10000-7.2",
            ),
            c(
                "cooling, walls reversing",
                k("paper/cooling-10000-7.2"),
                "fig3-cooling",
                "walls_cooling-10000-7.2",
            ),
            c(
                "cooling, square lid 0.30",
                k("paper/cooling-10000-7.2"),
                "fig3-cooling",
                "square_cooling-10000-7.2",
            ),
            c(
                "no tangential, literal",
                k("paper/no-tangential-3000-6.0"),
                "fig3-living",
                "literal_no-tangential-3000-6.0",
            ),
            c(
                "no slip, walls reversing",
                k("paper/no-slip-3000-6.0"),
                "fig3-living",
                "walls_no-slip-3000-6.0",
            ),
            c(
                "undulation, A = 1.2, f = 0.5",
                k("paper/undulation-1300"),
                "fig3-living",
                "undulation-1300",
            ),
        ],
    )?;
    Ok(())
}

/// Plots the seed groups of `points` (sweep, point, label) with `plot --pool` into a folder of
/// `study`, and copies the files `pick` (drawn name, name in `figs`) into `figs`.
fn pooled_plot(
    study: &Path,
    figs: &Path,
    name: &str,
    points: &[(&str, &str, &str)],
    pick: &[(&str, &str)],
) -> Result<bool> {
    let (mut groups, mut labels) = (Vec::new(), Vec::new());
    for (sweep, point, label) in points {
        let d = seeds(&study.join(sweep), point);
        if !d.is_empty() {
            let n = d.len();
            labels.push(format!(
                "{label} ({n} seed{})",
                if n == 1 { "" } else { "s" }
            ));
            groups.push(d);
        }
    }
    if groups.is_empty() {
        return Ok(false);
    }
    let out = study.join("plots").join(name);
    crate::plot::runs::plot_runs(&groups, &labels, None, &out)?;
    for (from, to) in pick {
        if out.join(from).exists() {
            std::fs::copy(out.join(from), figs.join(to))
                .map_err(|e| format!("{}: {e}", figs.join(to).display()))?;
        }
    }
    Ok(true)
}

/// K over the undulation scan (f, Gamma), a curve per frequency with the seeds' error, and
/// the drive nearest the letter's K = 4.10.
fn undulation_scan(r: &mut String, study: &Path, figs: &Path) -> Result {
    let sweep = study.join("undulation-drive-2d");
    let target = letter_k("paper/undulation-1300");
    // the sweep's points f=F_Gamma=G, from its finished seed folders, in order of f then Gamma
    let finished: Vec<PathBuf> = std::fs::read_dir(&sweep)
        .map(|rd| {
            rd.filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|d| d.join("summary.json").exists())
                .collect()
        })
        .unwrap_or_default();
    type Point = (f64, f64, String, String, Vec<PathBuf>);
    // (f, Gamma, f as named, the point, its seeds)
    let mut points: Vec<Point> = crate::plot::runs::seed_groups(&finished)
        .into_iter()
        .filter_map(|(stem, dirs)| {
            let name = Path::new(&stem).file_name()?.to_string_lossy().into_owned();
            let (f, g) = name.strip_prefix("f=")?.split_once("_Gamma=")?;
            Some((f.parse().ok()?, g.parse().ok()?, f.to_string(), name, dirs))
        })
        .collect();
    points.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    // a (frequency, points) series per f
    let drives = points.len();
    let mut by_f: Vec<figures::ErrSeries> = Vec::new();
    let mut best: Option<(f64, String, f64, f64)> = None;
    for (_, gamma, f, point, dirs) in points {
        let ks: Vec<f64> = dirs
            .iter()
            .map(|d| crate::plot::runs::measure(d).map(|m| m.flatness))
            .collect::<Result<_>>()?;
        let (k, e) = mean_se(&ks);
        match by_f.last_mut() {
            Some(last) if last.0 == f => last.1.push((gamma, k, e)),
            _ => by_f.push((f, vec![(gamma, k, e)])),
        }
        let off = (k - target).abs();
        if best.as_ref().is_none_or(|b| off < b.0) {
            best = Some((off, point, k, e));
        }
    }
    if by_f.is_empty() {
        return Ok(());
    }
    let series: Vec<figures::ErrSeries> = by_f
        .into_iter()
        .map(|(f, pts)| (format!("f = {f}"), pts))
        .collect();
    figures::fig_timeseries(
        &figs.join("undulation_scan.png"),
        "Undulation bed: K over the drive's peak acceleration Gamma, a curve per frequency (3 seeds)",
        "Gamma = A (2 pi f)^2 / g",
        "K",
        &series,
        &[
            ("letter 4.10".to_string(), target),
            ("Gaussian".to_string(), 3.0),
        ],
        true,
        figures::TIMESERIES_SIZE,
    )?;
    if let Some((_, point, k, e)) = best {
        writeln!(r, "\nUndulation scan (`undulation_scan.png`, {drives} drives, 3 seeds each): the drive nearest the letter's K = {target:.2} is {point} with K = {k:.2} ± {e:.2}.")?;
    }
    Ok(())
}

/// The caged state: the side view of each undulation-caged run at four phases, and their MSD.
fn caged(r: &mut String, study: &Path, figs: &Path) -> Result {
    let sweep = study.join("undulation-caged");
    let mut slopes = Vec::new();
    for (point, fig) in [
        ("default-drive", "undulation_side_default.png"),
        ("nearest-K", "undulation_side_nearest.png"),
    ] {
        let dirs = seeds(&sweep, point);
        if dirs.is_empty() {
            continue;
        }
        let fits = seed_shapes(&dirs, |s, clock, shape| {
            let mut side = crate::interop::analyze::SideViewSink::new(s, clock, 4)?;
            crate::interop::analyze::pass(s, clock, &mut [&mut side, shape])?;
            side.draw(&figs.join(fig))
        })?;
        writeln!(r, "- `{fig}`: the {point} undulation bed from the side at four phases of its last cycle (seed 1). {}", shape_line(&fits))?;
        let least: Vec<f64> = dirs
            .iter()
            .map(|d| least_msd_slope(d))
            .collect::<Result<_>>()?;
        slopes.push(match least.len() {
            1 => format!("{point} {:.2}", least[0]),
            n => {
                let (m, e) = mean_se(&least);
                format!("{point} {m:.2} ± {e:.2} ({n} seeds)")
            }
        });
    }
    if pooled_plot(
        study,
        figs,
        "undulation-caged",
        &[
            ("undulation-caged", "default-drive", "A = 1.2, f = 0.5"),
            (
                "undulation-caged",
                "nearest-K",
                "the drive nearest K = 4.10",
            ),
        ],
        &[("msd.png", "undulation_msd.png")],
    )? {
        writeln!(r, "- `undulation_msd.png`: their mean-square displacement. A cage shows as a plateau, a local slope d ln MSD / d ln tau well below 1 between the ballistic start (2) and the diffusive end (1); the least local slope from tau = 0.1 to a third of the longest lag: {}.", slopes.join(", "))?;
    }
    Ok(())
}

/// The least local slope d ln MSD / d ln tau of a run's msd.csv over lags from 0.1 to a third of
/// the longest, each slope over a factor of about 1.5 in tau (a plateau: well below 1).
fn least_msd_slope(dir: &Path) -> Result<f64> {
    let rows: Vec<crate::output::run_folder::MsdRow> = crate::output::run_folder::read_table(dir)?;
    let pts: Vec<(f64, f64)> = rows
        .iter()
        .filter(|r| r.tau > 0.0 && r.msd > 0.0)
        .map(|r| (r.tau.ln(), r.msd.ln()))
        .collect();
    let last = pts.last().map_or(0.0, |p| p.0);
    let hi = last - 3f64.ln();
    let mut least = f64::NAN;
    for (i, a) in pts
        .iter()
        .enumerate()
        .filter(|(_, a)| a.0 >= 0.1f64.ln() && a.0 <= hi)
    {
        if let Some(b) = pts[i..].iter().find(|b| b.0 >= a.0 + 1.5f64.ln()) {
            least = least.min((b.1 - a.1) / (b.0 - a.0));
        }
    }
    Ok(least)
}

/// The VDF's shape fits of the seed folders `dirs`, each from one pass over its dump: the first
/// seed's pass is `first` (given the shape sink, it adds the sinks of a figure and draws it), the
/// others' the shape sink alone.
fn seed_shapes(
    dirs: &[PathBuf],
    first: impl FnOnce(
        &crate::interop::analyze::AnalyzeSettings,
        &crate::interop::analyze::DumpClock,
        &mut crate::interop::analyze::ShapeSink,
    ) -> Result,
) -> Result<Vec<crate::analysis::vdf_shape::VdfShape>> {
    let mut first = Some(first);
    let mut fits = Vec::with_capacity(dirs.len());
    for d in dirs {
        let s = crate::interop::analyze::AnalyzeSettings::of_run(d)?;
        let clock = crate::interop::analyze::DumpClock::of(&s)?;
        let mut shape = crate::interop::analyze::ShapeSink::new(&clock);
        match first.take() {
            Some(f) => f(&s, &clock, &mut shape)?,
            None => crate::interop::analyze::pass(&s, &clock, &mut [&mut shape])?,
        }
        fits.push(shape.finish(&s)?);
    }
    Ok(fits)
}

/// The VDF's shape fits of a point's seeds in a sentence: alpha of the stretched exponential
/// (the seeds' mean with its standard error, and each seed's) against the experiments' 1.5, the
/// form each seed prefers, the Sonine a2. Seeds whose fits ran to a bound are counted apart.
fn shape_line(fits: &[crate::analysis::vdf_shape::VdfShape]) -> String {
    let n = fits.len();
    let fitted: Vec<&crate::analysis::vdf_shape::VdfShape> =
        fits.iter().filter(|s| !s.stretched.at_bound).collect();
    let (a2, a2_se) = mean_se(&fits.iter().map(|s| s.sonine_a2).collect::<Vec<_>>());
    let a2 = if n > 1 {
        format!("Sonine a2 = {a2:.2} ± {a2_se:.2}")
    } else {
        format!("Sonine a2 = {a2:.2}")
    };
    if fitted.is_empty() {
        return format!("Its VDF's shape ({n} seed{}): the stretched fit ran to its bound in every seed (the atom of resting spheres at c = 0 is neither form), so alpha is undetermined; {a2}.", if n == 1 { "" } else { "s" });
    }
    let alphas: Vec<f64> = fitted.iter().map(|s| s.stretched.params[1]).collect();
    let (alpha, se) = mean_se(&alphas);
    let each: Vec<String> = fitted
        .iter()
        .map(|s| {
            format!(
                "{:.2} ± {:.2}",
                s.stretched.params[1], s.stretched.errors[1]
            )
        })
        .collect();
    let mut prefer: Vec<(&str, usize)> = Vec::new();
    for s in fits {
        match prefer.iter_mut().find(|p| p.0 == s.preferred) {
            Some(p) => p.1 += 1,
            None => prefer.push((s.preferred, 1)),
        }
    }
    let prefer: Vec<String> = prefer.iter().map(|(f, k)| format!("{f} {k}/{n}")).collect();
    let margins: Vec<String> = fits
        .iter()
        .map(|s| format!("{:.0}", s.aic_margin))
        .collect();
    let spread = if alphas.len() > 1 {
        format!(
            "alpha = {alpha:.2} ± {se:.2} over {} seeds (the seeds' spread; each seed's fit: {})",
            alphas.len(),
            each.join(", ")
        )
    } else {
        format!("alpha = {} (one seed, its likelihood error)", each[0])
    };
    let bound = n - fitted.len();
    let bound = if bound > 0 {
        format!("; {bound} of {n} seeds ran to the fit's bound and are left out")
    } else {
        String::new()
    };
    format!("Its VDF's shape, one stretched exponential exp(-A |c|^alpha): {spread}{bound} (experiments: 1.5); the form preferred: {} (AIC margins {}); {a2}.", prefer.join(", "), margins.join(", "))
}

/// From the runs that keep a dump: the vertical VDF by drive phase of a dense and a dilute
/// steady bed (vdf_z_phase_*.png), and the VDF's shape of those and of the free cooling.
fn dump_figures(r: &mut String, study: &Path, figs: &Path) -> Result {
    let sweep = study.join("study-dumps");
    for (point, what, fig) in [
        (
            "literal_steady-1000-40",
            "literal 40 % bed (N = 1000)",
            Some("vdf_z_phase_literal40.png"),
        ),
        (
            "best_steady-1000-6.5",
            "search's best 6.5 % bed (N = 1000)",
            Some("vdf_z_phase_best6.5.png"),
        ),
        (
            "best_cooling-10000-7.2",
            "free cooling of the search's best (N = 10000, last 5 cycles)",
            None,
        ),
    ] {
        let dirs = seeds(&sweep, point);
        if dirs.is_empty() {
            continue;
        }
        let fits = seed_shapes(&dirs, |s, clock, shape| match fig {
            Some(fig) => {
                let mut vz = crate::interop::analyze::VzPhaseSink::new(clock, 4)?;
                crate::interop::analyze::pass(s, clock, &mut [shape, &mut vz])?;
                vz.draw(&figs.join(fig))
            }
            None => crate::interop::analyze::pass(s, clock, &mut [shape]),
        })?;
        match fig {
            Some(fig) => writeln!(r, "- `{fig}`: the vertical VDF of the {what} in four phases of the drive cycle (seed 1). {}", shape_line(&fits))?,
            None => writeln!(r, "- The {what}: {}", shape_line(&fits))?,
        }
    }
    Ok(())
}

/// The report section and figures of the study: run after [`run_sweeps`].
pub fn figures_and_report(r: &mut String, study: &Path, figs: &Path) -> Result {
    writeln!(
        r,
        "\n## The figures at the letter's own sizes (study sweeps, seeds pooled)\n"
    )?;
    writeln!(r, "Each curve pools the seeds of one sweep point (the VDF from their summed counts, its error the seeds' spread; K their mean with its standard error). The sweeps are sweeps/*.toml, run under `OUT/study`.\n")?;
    vdf_figures(r, study, figs)?;
    writeln!(r)?;
    if pooled_plot(
        study,
        figs,
        "vertical",
        &[
            ("literal-table", "steady-3000-40", "literal 40 %, N = 3000"),
            (
                "table-12-best",
                "steady-3000-40",
                "search's best 40 %, N = 3000",
            ),
            (
                "table-12-best",
                "steady-3000-6.0",
                "search's best 6.0 %, N = 3000",
            ),
        ],
        &[("vdf_z.png", "vdf_z_pooled.png")],
    )? {
        writeln!(r, "- `vdf_z_pooled.png`: the vertical VDF of a dense and a dilute steady bed, seeds pooled: the double peak of the bed lifted and falling with the box.")?;
    }
    if pooled_plot(
        study,
        figs,
        "rows-10000",
        &[
            (
                "rows-10000",
                "best_steady-10000-7.2",
                "steady, search's best",
            ),
            (
                "rows-10000",
                "best_cooling-10000-7.2",
                "cooling, search's best",
            ),
            (
                "rows-10000",
                "walls_cooling-10000-7.2",
                "cooling, walls reversing",
            ),
            (
                "rows-10000",
                "square_cooling-10000-7.2",
                "cooling, square lid 0.30",
            ),
        ],
        &[("flatness.png", "rows10000_k_per_cycle.png")],
    )? {
        writeln!(r, "- `rows10000_k_per_cycle.png`: K per cycle of the 10000-sphere rows, steady and through the drive's stop after 25 cycles (t = 50), seeds pooled.")?;
    }
    if pooled_plot(
        study,
        figs,
        "cooling-correlation",
        &[
            ("correlation-decay", "literal_cooling-10000-7.2", "literal"),
            (
                "correlation-decay",
                "best_cooling-10000-7.2",
                "search's best",
            ),
        ],
        &[
            ("decay_length.png", "cooling_decay_length.png"),
            ("velocity_at_5.png", "cooling_velocity_at_5.png"),
        ],
    )? {
        writeln!(r, "- `cooling_decay_length.png`, `cooling_velocity_at_5.png`: the velocity correlation's decay length and its value at 5 d per block through the free cooling of the 10000-sphere bed (the drive stops at t = 50).")?;
    }
    dump_figures(r, study, figs)?;
    drive_scan(r, study, figs)?;
    undulation_scan(r, study, figs)?;
    caged(r, study, figs)?;
    Ok(())
}

/// Fig. 4 from steady beds: D = a sqrt(T) + b per row of the drive scan (its runs, each with its
/// jackknife errors; a run that is not steady never enters), `fig4_drive_scan.png`.
fn drive_scan(r: &mut String, study: &Path, figs: &Path) -> Result {
    let table = study.join("drive-scan").join("table.csv");
    if !table.exists() {
        return Ok(());
    }
    let out = study.join("plots").join("drive-scan");
    let fit = crate::fit::job::fit_table(&crate::fit::job::FitJob {
        table,
        columns: crate::fit::table::ColumnNames {
            group: Some("base".into()),
            ..Default::default()
        },
        mass: 1.0,
        effective_variance: false,
        scale_errors: false,
        letter: true,
        out: out.clone(),
    })?;
    std::fs::copy(out.join("fig4.png"), figs.join("fig4_drive_scan.png"))
        .map_err(|e| format!("{}: {e}", figs.join("fig4_drive_scan.png").display()))?;
    let rep = &fit.report;
    writeln!(r, "\nFig. 4 from the drive scan (`fig4_drive_scan.png`; A = 0.5-2.4 at f = 0.5, {} steady runs of {} entered, {} left out): D = a sqrt(T) + b per row (letter: a = {:.4}). The rows are named by their base scene: the 6.5 % and 6.0 % rows run the twelve-row search's best reading, the others the literal one.\n", rep.points, rep.points + fit.dropped.len(), fit.dropped.len(), rep.letter.sqrt_fit[0])?;
    writeln!(r, "| row | a | b | chi^2/dof |\n|---|---|---|---|")?;
    for g in &rep.sqrt_fit_by_group {
        let f = &g.fit;
        writeln!(
            r,
            "| {} | {:.4} ± {:.4} | {:.4} ± {:.4} | {:.1} |",
            g.group,
            f.params[0],
            f.stderr[0],
            f.params[1],
            f.stderr[1],
            f.chi2 / f.dof.max(1) as f64
        )?;
    }
    Ok(())
}
