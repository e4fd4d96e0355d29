//! `granvdf export lammps` and `granvdf analyze --lammps-dump`: LAMMPS interoperability.
//! The export writes a data file and a deck that build the scene in LAMMPS (see [`export`] for the
//! mapping and what is refused); the analysis runs granvdf's measurements on a LAMMPS dump.

use crate::interop::{dump, export, DumpAnalysis};

use crate::analysis::Measure;
use crate::dem::{load_scene, measure_config};
use crate::output::{ensure_dir, write_atomic, write_json};
use crate::Result;
use clap::{Args, Subcommand};
use granvdf_dem::scene::Built;
use std::io::BufReader;
use std::path::PathBuf;

#[derive(Subcommand)]
pub enum ExportCmd {
    /// Write a LAMMPS data file and input deck (data.granvdf, in.granvdf) that build the scene.
    Lammps(ExportArgs),
}

#[derive(Args)]
pub struct ExportArgs {
    /// Preset name (see `granvdf dem presets`) or scene file.
    scene: String,
    /// Output folder (data.granvdf, in.granvdf, scene.toml).
    #[arg(long)]
    out: PathBuf,
    /// Override the number of mobile spheres (area fraction kept).
    #[arg(long)]
    particles: Option<usize>,
    /// Override the run length in drive cycles (the window starts at a third of it if it would not fit).
    #[arg(long)]
    cycles: Option<f64>,
}

/// `granvdf analyze`: measurements on a trajectory written by another engine.
#[derive(Args)]
pub struct AnalyzeArgs {
    /// A LAMMPS text dump of the mobile spheres (`dump custom ... id x y z vx vy vz`, any column order).
    #[arg(long)]
    lammps_dump: PathBuf,
    /// The scene it ran (preset or file; e.g. the scene.toml that `export lammps` wrote): gives the
    /// time step, the pre-roll, the drive, the window and the masses. Without it: t = 0 at the first
    /// frame, the window from a third of the run, blocks of 2 time units, masses from the dump or 1.
    #[arg(long)]
    scene: Option<String>,
    /// Time step (sqrt(d/g)) when no scene is given.
    #[arg(long, default_value_t = 1e-4)]
    dt: f64,
    /// Output folder (summary.json, vdf_h.csv, vdf_z.csv, cycles.csv, msd.csv, series.csv).
    #[arg(long)]
    out: PathBuf,
}

/// `granvdf export lammps`.
pub fn export(c: ExportCmd) -> Result {
    let ExportCmd::Lammps(a) = c;
    let mut scene = load_scene(&a.scene)?;
    crate::dem::apply_overrides(&mut scene, a.particles, a.cycles, None)?;
    let built = scene.build()?;
    let deck = export::deck(&built)?;
    ensure_dir(&a.out)?;
    write_atomic(
        &a.out.join(export::DATA_NAME),
        export::data_file(&built).as_bytes(),
    )?;
    write_atomic(&a.out.join(export::DECK_NAME), deck.as_bytes())?;
    let mut text = format!("# granvdf scene `{}`, as exported to LAMMPS\n", built.name);
    text.push_str(&scene.to_toml());
    write_atomic(&a.out.join("scene.toml"), text.as_bytes())?;
    let t = export::timing(&built);
    eprintln!(
        "granvdf: wrote {0}/{{{1}, {2}, scene.toml}}: {3} mobile, {4} fixed spheres, {5} steps after a pre-roll of {6}. Run: (cd {0} && lmp -in {2}); read back: granvdf analyze --lammps-dump {0}/{7} --scene {0}/scene.toml --out DIR",
        a.out.display(),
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

/// First and last timestep and the frame count, from a quick pass over the file.
fn scan_steps(path: &std::path::Path) -> Result<(u64, u64, usize)> {
    let f = std::fs::File::open(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let (mut first, mut last, mut n) = (None, 0, 0);
    dump::read_frames(BufReader::new(f), |fr| {
        first.get_or_insert(fr.step);
        last = fr.step;
        n += 1;
        Ok(())
    })?;
    let first = first.ok_or_else(|| format!("{} holds no frame", path.display()))?;
    Ok((first, last, n))
}

/// `granvdf analyze --lammps-dump`.
pub fn analyze(a: AnalyzeArgs) -> Result {
    let (first, last, nframes) = scan_steps(&a.lammps_dump)?;
    let built: Option<Built> = a
        .scene
        .as_deref()
        .map(|s| load_scene(s).and_then(|sc| Ok(sc.build()?)))
        .transpose()?;
    let (dt, step0, cfg) = match &built {
        Some(b) => (
            b.config.dt,
            export::timing(b).preroll_steps,
            measure_config(b),
        ),
        None => {
            if !(a.dt > 0.0) {
                return Err(format!("--dt = {} must be > 0", a.dt).into());
            }
            let t_end = (last - first) as f64 * a.dt;
            let cfg = crate::analysis::MeasureConfig {
                t_measure: t_end / 3.0,
                t_end,
                block: 2.0,
                frequency: 0.0,
                phase: 0.0,
                phase_bins: 0,
                stop_time: f64::INFINITY,
                vz_range: 10.0,
            };
            (a.dt, first, cfg)
        }
    };
    if first < step0 {
        return Err(format!("the dump starts at step {first}, before granvdf's t = 0 at step {step0} of this scene: is it the scene that ran?").into());
    }
    ensure_dir(&a.out)?;
    let mut m = Measure::new(cfg, 1, &a.out)?;
    let masses: Option<Vec<f64>> = built
        .as_ref()
        .map(|b| b.spheres.iter().map(|s| s.d.powi(3)).collect());
    let f = std::fs::File::open(&a.lammps_dump)?;
    let mut natoms = None;
    dump::read_frames(BufReader::new(f), |fr| {
        let n = *natoms.get_or_insert(fr.ids.len());
        if fr.ids.len() != n {
            return Err(dump::DumpError::Format {
                line: 0,
                what: format!(
                    "frame at step {} has {} atoms, the first had {n}",
                    fr.step,
                    fr.ids.len()
                ),
            });
        }
        let ones;
        let mass: &[f64] = match (&fr.m, &masses) {
            (Some(mm), _) => mm,
            (None, Some(ms)) if ms.len() == n => ms,
            (None, Some(ms)) => {
                return Err(dump::DumpError::Format {
                    line: 0,
                    what: format!(
                        "the dump has {n} atoms, the scene {} mobile spheres",
                        ms.len()
                    ),
                });
            }
            (None, None) => {
                ones = vec![1.0; n];
                &ones
            }
        };
        let t = (fr.step - step0) as f64 * dt;
        m.sample(t, &fr.x, &fr.v, mass)
            .map_err(|e| dump::DumpError::Format {
                line: 0,
                what: e.to_string(),
            })
    })?;
    let summary = DumpAnalysis {
        source: "lammps".into(),
        dump: a.lammps_dump.display().to_string(),
        scene: built.as_ref().map(|b| b.name.clone()),
        frames: nframes,
        first_step: first,
        last_step: last,
        dt,
        time_zero_step: step0,
        particles: natoms,
        simulated_time: (last - step0) as f64 * dt,
        measure: m.finish_outputs()?,
    };
    let summary = serde_json::to_value(&summary)?;
    write_json(&a.out.join("summary.json"), &summary)?;
    println!("{}", serde_json::to_string_pretty(&summary)?);
    eprintln!(
        "granvdf: wrote {}/{{summary.json, vdf_h.csv, vdf_z.csv, cycles.csv, msd.csv, series.csv}}",
        a.out.display()
    );
    Ok(())
}
