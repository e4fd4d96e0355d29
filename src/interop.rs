//! `granvdf export lammps` and `granvdf analyze --lammps-dump`: LAMMPS interoperability.
//! The export writes a data file and a deck that build the scene in LAMMPS (see [`export`] for the
//! mapping and what is refused); the analysis runs granvdf's measurements on a LAMMPS dump.

use granvdf::interop::analyze::{
    analyze_dump_with, AnalyzeSettings, DumpClock, FrameSink, ShapeSink, SideViewSink,
    StructureSink, VelocitySpaceSink, VzPhaseSink,
};
use granvdf::interop::export;
use granvdf::interop::DumpAnalysis;

use clap::{Args, Subcommand};
use granvdf::output::{claim_dir, refuse_existing, replace_existing, write_atomic};
use granvdf::Result;
use std::path::{Path, PathBuf};

#[derive(Subcommand)]
pub enum ExportCmd {
    /// Write a LAMMPS data file and input deck (data.granvdf, in.granvdf) that build the scene.
    Lammps(ExportArgs),
}

#[derive(Args)]
pub struct ExportArgs {
    /// Preset name (see `granvdf dem presets`) or scene file.
    scene: String,
    /// Output folder (data.granvdf, in.granvdf, scene.toml); default out/lammps-SCENE.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace an earlier export in the output folder.
    #[arg(long)]
    force: bool,
    #[command(flatten)]
    set: crate::dem::SetArgs,
    /// Override the number of mobile spheres (area fraction kept).
    #[arg(long, value_parser = crate::count)]
    particles: Option<usize>,
    /// Override the run length in drive cycles (the window starts at a third of it if it would not fit).
    #[arg(long)]
    cycles: Option<f64>,
}

/// `granvdf analyze`: measurements on a trajectory, written by LAMMPS or kept by a granvdf run.
#[derive(Args)]
#[command(allow_negative_numbers = true)]
pub struct AnalyzeArgs {
    /// What to analyse: a granvdf run folder that kept its dump (`output.dump_interval`),
    /// re-analysed from its dump.lammpstrj and scene.toml (e.g. with another --window), or a
    /// LAMMPS text dump file of the mobile spheres (`dump custom ... id x y z vx vy vz`, any
    /// column order).
    input: Option<PathBuf>,
    /// The LAMMPS dump, as a flag (same as giving the file as INPUT).
    #[arg(long, conflicts_with = "input", required_unless_present = "input")]
    lammps_dump: Option<PathBuf>,
    /// The scene it ran (preset or file; e.g. the scene.toml that `export lammps` wrote): gives the
    /// time step, the pre-roll, the drive, the window and the masses. Without it: t = 0 at the first
    /// frame, the window from a third of the run, blocks of 2 time units, masses from the dump or 1.
    #[arg(long)]
    scene: Option<String>,
    /// Time step (sqrt(d/g)) when no scene is given.
    #[arg(long, default_value_t = 1e-4)]
    dt: f64,
    /// Statistics window START:END in blocks (drive cycles; 2 time units when the box is still),
    /// instead of the scene's.
    #[arg(long, value_parser = parse_window)]
    window: Option<Window>,
    /// Output folder (summary.json, vdf_h.csv, vdf_z.csv, cycles.csv, msd.csv, series.csv);
    /// default out/analyze-NAME (NAME: the run folder's or the dump's).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Replace an earlier analysis in the output folder.
    #[arg(long)]
    force: bool,
    /// Also the spatial structure in the window: g(r), velocity correlations, density and flow
    /// fields, wall profiles, clusters (structure.json, gr.csv, walls.csv and their figures).
    #[arg(long)]
    structure: bool,
    /// Also the Coulomb-Langevin coefficients in velocity space from consecutive frames:
    /// gamma_eff and D_v of the moving spheres, and the <v_x^2> the model predicts from them
    /// (langevin_fit.json). The dump interval must be well below D_v/gamma^2.
    #[arg(long)]
    velocity_space: bool,
    /// Also the shape of the horizontal VDF: maximum-likelihood fits of one stretched
    /// exponential exp(-A |c|^alpha) and of a Gaussian core joined to an exponential tail, with
    /// Akaike's criterion for which the window's samples prefer, and the Sonine a2 (shape.json).
    #[arg(long)]
    shape: bool,
    /// Also the vertical VDF in N drive-phase bins (vdf_z_phase.csv, vdf_z_phase.png): the
    /// lifting and falling peaks through the cycle.
    #[arg(long, value_name = "N")]
    vz_phases: Option<usize>,
    /// Also the bed seen from the side at N drive phases of the window's last cycle (1-8;
    /// side_view.png: x against the height above the plate, the spheres to scale), e.g. the
    /// caged state of the undulation bed.
    #[arg(long, value_name = "N")]
    side_view: Option<usize>,
    /// Largest distance of g(r) and the velocity correlations (default 20.5 d, the correlation
    /// decay's last shell at 20 d, or half the box).
    #[arg(long)]
    r_max: Option<f64>,
    /// Bin width of g(r), d.
    #[arg(long, default_value_t = 0.1)]
    dr: f64,
    /// Cells per side of the density and flow fields.
    #[arg(long, default_value_t = 8)]
    cells: usize,
}

/// A window START:END (blocks).
#[derive(Clone, Copy, Debug)]
pub struct Window(pub [f64; 2]);

pub fn parse_window(s: &str) -> Result<Window, String> {
    let bad =
        || format!("`{s}` is not a window: give START:END in blocks (drive cycles), e.g. 25:75");
    let (a, b) = s.split_once(':').ok_or_else(bad)?;
    let a: f64 = a.trim().parse().map_err(|_| bad())?;
    let b: f64 = b.trim().parse().map_err(|_| bad())?;
    Ok(Window([a, b]))
}

/// The output folder of a command reading `input`: `out` if given, else out/KIND-STEM.
pub fn out_or_default(
    out: &Option<PathBuf>,
    kind: &str,
    input: Option<&std::path::Path>,
) -> PathBuf {
    out.clone().unwrap_or_else(|| {
        let stem = input
            .and_then(|p| p.file_stem())
            .map(|n| n.to_string_lossy().into_owned());
        PathBuf::from("out").join(format!("{kind}-{}", stem.unwrap_or_default()))
    })
}

/// `granvdf export lammps`.
pub fn export(c: ExportCmd) -> Result {
    let ExportCmd::Lammps(a) = c;
    let out = a.out.clone().unwrap_or_else(|| {
        let name = granvdf::jobs::dem::default_out(&a.scene);
        let stem = name.file_name().map(|n| n.to_string_lossy().into_owned());
        PathBuf::from("out").join(format!("lammps-{}", stem.unwrap_or_default()))
    });
    refuse_existing(&out, export::DECK_NAME, a.force)?;
    let mut scene = granvdf::jobs::dem::load_scene_with(&a.scene, &a.set.set)?;
    granvdf::jobs::dem::apply_overrides(&mut scene, a.particles, a.cycles, None)?;
    let built = scene.build()?;
    let deck = export::deck(&built)?;
    let _lock = claim_dir(&out)?;
    write_atomic(
        &out.join(export::DATA_NAME),
        export::data_file(&built).as_bytes(),
    )?;
    write_atomic(&out.join(export::DECK_NAME), deck.as_bytes())?;
    let mut text = format!("# granvdf scene `{}`, as exported to LAMMPS\n", built.name);
    text.push_str(&scene.to_toml());
    write_atomic(&out.join("scene.toml"), text.as_bytes())?;
    let t = export::timing(&built);
    eprintln!(
        "granvdf: wrote {0}/{{{1}, {2}, scene.toml}}: {3} mobile, {4} fixed spheres, {5} steps after a pre-roll of {6}. Run: (cd {0} && lmp -in {2}); read back: granvdf analyze {0}/{7} --scene {0}/scene.toml",
        out.display(),
        export::DATA_NAME,
        export::DECK_NAME,
        built.spheres.len(),
        built.fixed.len(),
        (built.t_end / built.config.dt).round() as u64,
        t.preroll_steps,
        export::DUMP_NAME
    );
    Ok(())
}

/// `granvdf analyze`.
pub fn analyze(a: AnalyzeArgs) -> Result {
    let input = a.input.clone().or(a.lammps_dump.clone());
    let out = out_or_default(&a.out, "analyze", input.as_deref());
    refuse_existing(&out, "summary.json", a.force)?;
    let settings = settings_of(input.as_ref(), a.scene.as_deref(), a.dt, a.window)?;
    let _held = replace_existing(&out, &["summary.json"], a.force)?;
    // one pass over the dump for the measurements, the structure and the velocity space
    let clock = DumpClock::of(&settings)?;
    clock.require_window(&settings.dump)?;
    // held through every file below (the measurements lock it too, for their own part)
    let _lock = claim_dir(&out)?;
    let mut structure = match a.structure {
        true => Some(StructureSink::new(&settings, &clock, &|c| {
            if let Some(r) = a.r_max {
                c.r_max = r;
            }
            c.dr = a.dr;
            c.cells = a.cells;
        })?),
        false => None,
    };
    let mut lags = a.velocity_space.then(|| VelocitySpaceSink::new(&clock));
    let mut shape = a.shape.then(|| ShapeSink::new(&clock));
    let mut vz_phase = a
        .vz_phases
        .map(|n| VzPhaseSink::new(&clock, n))
        .transpose()?;
    let mut side = a
        .side_view
        .map(|n| SideViewSink::new(&settings, &clock, n))
        .transpose()?;
    let mut extra: Vec<&mut dyn FrameSink> = Vec::new();
    if let Some(v) = side.as_mut() {
        extra.push(v);
    }
    if let Some(s) = structure.as_mut() {
        extra.push(s);
    }
    if let Some(l) = lags.as_mut() {
        extra.push(l);
    }
    if let Some(sh) = shape.as_mut() {
        extra.push(sh);
    }
    if let Some(z) = vz_phase.as_mut() {
        extra.push(z);
    }
    let summary = analyze_dump_with(&settings, &clock, &out, &mut extra)?;
    if let Some(sink) = structure {
        report_structure(sink, &settings, &out)?;
    }
    if let Some(sink) = lags {
        report_velocity_space(sink, &settings, &summary, &out)?;
    }
    if let Some(sink) = shape {
        report_shape(sink, &settings, &out)?;
    }
    if let Some(v) = side {
        v.draw(&out.join("side_view.png"))?;
        eprintln!("granvdf: wrote {}/side_view.png", out.display());
    }
    if let Some(z) = vz_phase {
        granvdf::output::write_atomic(&out.join("vdf_z_phase.csv"), z.csv().as_bytes())?;
        z.draw(&out.join("vdf_z_phase.png"))?;
        eprintln!(
            "granvdf: wrote {}/{{vdf_z_phase.csv, vdf_z_phase.png}}",
            out.display()
        );
    }
    // the marker last: a failed structure or velocity-space step leaves a folder a rerun accepts
    granvdf::interop::analyze::write_summary(&out, &summary)?;
    println!("{}", serde_json::to_string_pretty(&summary)?);
    eprintln!(
        "granvdf: wrote {}/{{summary.json, vdf_h.csv, vdf_z.csv, cycles.csv, msd.csv, series.csv}}",
        out.display()
    );
    Ok(())
}

/// Writes the structure of the window into `out` (structure.json, gr.csv, walls.csv, their
/// series and figures) and prints its headline numbers on stderr.
fn report_structure(sink: StructureSink, settings: &AnalyzeSettings, out: &Path) -> Result {
    let (st, series) = sink.finish(settings)?;
    granvdf::plot::runs::write_structure(&st, out)?;
    granvdf::plot::runs::write_structure_series(&series, out)?;
    eprintln!(
        "granvdf: structure over {} frames: density variance / Poisson {:.3}, mean flow / thermal speed {:.3}, cells' flow / thermal {:.3}, largest cluster {:.3} of the spheres, velocity correlation length {}, wall layer {:.2} d",
        st.frames,
        st.density_variance_ratio,
        st.mean_flow_over_thermal,
        st.cell_flow_rms_over_thermal,
        st.largest_cluster_fraction,
        st.velocity_correlation_length.map_or("beyond r_max".to_string(), |l| format!("{l:.2} d")),
        st.wall_layer_width
    );
    match &st.correlation_decay {
        Some(d) => {
            for (name, c) in [("velocity", &d.velocity), ("density", &d.density)] {
                if let Some(c) = c {
                    eprintln!("granvdf: {name} correlation decay: {}", c.line());
                }
            }
        }
        None => eprintln!(
            "granvdf: no correlation decay: fewer than {} blocks in the window",
            granvdf::analysis::structure::decay::MIN_BLOCKS
        ),
    }
    Ok(())
}

/// Writes the velocity-space coefficients by lag, the kicks and the measured K and T beside
/// them into `out`/langevin_fit.json, and prints them on stderr.
fn report_velocity_space(
    sink: VelocitySpaceSink,
    settings: &AnalyzeSettings,
    summary: &DumpAnalysis,
    out: &Path,
) -> Result {
    let vsd = sink.finish(settings)?;
    let by_lag = &vsd.by_lag;
    let v = &by_lag[0];
    let mut j = serde_json::to_value(v)?;
    j["by_lag"] = serde_json::to_value(by_lag)?;
    j["kicks"] = serde_json::to_value(&vsd.kicks)?;
    j["measured"] = serde_json::json!({
        "flatness": summary.measure.flatness, "flatness_moving": summary.measure.flatness_moving,
        "moving_fraction": summary.measure.moving_fraction, "temperature": summary.measure.temperature,
    });
    granvdf::output::write_json(&out.join("langevin_fit.json"), &j)?;
    eprintln!(
        "granvdf: velocity space over {} increments {:.4} apart: gamma_eff = {:.4} ± {:.4}, D_v = {:.4} ± {:.4}; the 2D model predicts <v_x^2> = {:.4} ± {:.4} against {:.4} measured for the moving spheres (lag / model time {:.3})",
        v.increments, v.lag, v.gamma_eff, v.gamma_eff_err, v.noise_v, v.noise_v_err,
        v.var_predicted, v.var_predicted_err, v.var_measured, v.lag_over_tau_model
    );
    for w in &by_lag[1..] {
        eprintln!(
            "granvdf: at a lag of {:.4}: gamma_eff = {:.4} ± {:.4}, D_v = {:.4} ± {:.4} (the drift with the lag is the estimators' O(lag) bias)",
            w.lag, w.gamma_eff, w.gamma_eff_err, w.noise_v, w.noise_v_err
        );
    }
    eprintln!(
        "granvdf: the bed: K = {:.2}, K_moving = {:.2}, moving fraction {:.3}, T = {:.4}; the kicked Coulomb model at gamma_eff and each threshold's kicks:",
        summary.measure.flatness, summary.measure.flatness_moving, summary.measure.moving_fraction, summary.measure.temperature
    );
    for k in &vsd.kicks {
        let p = k.predicted.as_ref();
        eprintln!(
            "  |dv_h| > {:.2}: rate {:.3} ± {:.3} per sphere, sizes {:.3} / {:.3} / {:.3} (10/50/90 %) -> K = {}, K_moving = {}, moving fraction {}, <v_x^2> = {}",
            k.threshold, k.rate, k.rate_err, k.size_quantiles[0], k.size_quantiles[1], k.size_quantiles[2],
            p.map_or("-".into(), |p| format!("{:.2}", p.flatness)),
            p.map_or("-".into(), |p| format!("{:.2}", p.flatness_moving)),
            p.map_or("-".into(), |p| format!("{:.3}", p.moving_fraction)),
            p.map_or("-".into(), |p| format!("{:.4}", p.var_component)),
        );
    }
    Ok(())
}

/// Writes the fits of the horizontal VDF's shape into `out`/shape.json (errors marked as lower
/// bounds) and prints the exponent, the core-tail joint and the preferred law on stderr.
fn report_shape(sink: ShapeSink, settings: &AnalyzeSettings, out: &Path) -> Result {
    let sh = sink.finish(settings)?;
    let mut j = serde_json::to_value(&sh)?;
    j["errors_from"] = "the observed information, every sample counted as independent: frames of one bed are correlated, so they are lower bounds".into();
    granvdf::output::write_json(&out.join("shape.json"), &j)?;
    let (st, ct) = (&sh.stretched, &sh.core_tail);
    eprintln!(
        "granvdf: VDF shape over {} components: exp(-A |c|^alpha) with alpha = {:.3} ± {:.3}; Gaussian core to exponential tail at |c| = {:.2} (core width {:.3}); {} preferred by {:.1} in AIC; Sonine a2 = {:.3}",
        sh.samples, st.params[1], st.errors[1], ct.params[0] * ct.params[1], ct.params[0], sh.preferred, sh.aic_margin, sh.sonine_a2
    );
    for (name, f) in [("stretched exponential", st), ("core-tail", ct)] {
        if f.at_bound {
            eprintln!("granvdf: warning: the {name} fit sits at an end of its parameter range: that form does not describe this VDF, and its numbers mean nothing (spheres at rest put an atom at c = 0 that neither form holds; look at the moving spheres' K_moving instead)");
        }
    }
    Ok(())
}

/// The analysis settings of an input (see [`AnalyzeSettings::of_input`]).
pub fn settings_of(
    input: Option<&PathBuf>,
    scene: Option<&str>,
    dt: f64,
    window: Option<Window>,
) -> Result<AnalyzeSettings> {
    let input = input.ok_or("give a run folder or a LAMMPS dump file")?;
    AnalyzeSettings::of_input(input, scene, dt, window.map(|w| w.0))
}
