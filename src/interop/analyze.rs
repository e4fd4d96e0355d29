//! granvdf's measurements on a dump: a LAMMPS run of an exported scene, or a granvdf run that
//! kept its dump, re-analysed with another window without re-running.

use super::{dump, export, DumpAnalysis};
use crate::analysis::{Measure, MeasureConfig};
use crate::dem::measure_config;
use crate::output::{ensure_dir, write_json};
use crate::Result;
use granvdf_dem::scene::Built;
use std::io::BufReader;
use std::path::{Path, PathBuf};

/// Which engine wrote the dump: it fixes the step at granvdf's t = 0.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Engine {
    /// A deck of `granvdf export lammps`: t = 0 after its pre-roll (none without a scene: the
    /// first frame).
    Lammps,
    /// A granvdf run: t = 0 at step 0.
    Granvdf,
}

/// What to analyse and how.
#[derive(Clone, Debug)]
pub struct AnalyzeSettings {
    pub dump: PathBuf,
    pub engine: Engine,
    /// The scene that ran: time step, drive, window and masses.
    pub scene: Option<Built>,
    /// Time step (sqrt(d/g)) when no scene is given.
    pub dt: f64,
    /// Statistics window [start, end] in blocks (drive cycles; 2 time units when the box is
    /// still), instead of the scene's (or, without a scene, from a third of the run).
    pub window: Option<[f64; 2]>,
}

/// First and last timestep and the frame count, from a quick pass over the file.
fn scan_steps(path: &Path) -> Result<(u64, u64, usize)> {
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

/// The time step, the step at t = 0 and the measurement settings of a dump whose frames run
/// from step `first` to `last`, the asked window checked against them.
pub(crate) fn timing(
    s: &AnalyzeSettings,
    first: u64,
    last: u64,
) -> Result<(f64, u64, MeasureConfig)> {
    let (dt, step0, mut cfg) = match &s.scene {
        Some(b) => {
            let step0 = match s.engine {
                Engine::Lammps => export::timing(b).preroll_steps,
                Engine::Granvdf => 0,
            };
            (b.config.dt, step0, measure_config(b))
        }
        None => {
            if !(s.dt > 0.0 && s.dt.is_finite()) {
                return Err(format!("--dt = {} is out of range: must be > 0", s.dt).into());
            }
            let step0 = match s.engine {
                Engine::Lammps => first,
                Engine::Granvdf => 0,
            };
            let t_end = (last - step0) as f64 * s.dt;
            let cfg = MeasureConfig {
                t_measure: t_end / 3.0,
                t_end,
                block: 2.0,
                frequency: 0.0,
                phase: 0.0,
                phase_bins: 0,
                stop_time: f64::INFINITY,
                vz_range: 10.0,
            };
            (s.dt, step0, cfg)
        }
    };
    if first < step0 {
        return Err(format!("the dump starts at step {first}, before granvdf's t = 0 at step {step0} of this scene: is it the scene that ran?").into());
    }
    if let Some([a, b]) = s.window {
        let t_last = (last - step0) as f64 * dt;
        let blocks = t_last / cfg.block;
        if !(a >= 0.0 && b > a && a.is_finite() && b.is_finite()) {
            return Err(format!("--window {a}:{b} is out of range: need 0 <= start < end (in blocks of {} time units)", cfg.block).into());
        }
        if b > blocks * (1.0 + 1e-9) {
            return Err(format!("--window {a}:{b} ends after the dump: its last frame is at {blocks:.3} blocks of {} time units", cfg.block).into());
        }
        cfg.t_measure = a * cfg.block;
        cfg.t_end = b * cfg.block;
    }
    Ok((dt, step0, cfg))
}

/// Runs the measurements of a granvdf run on the dump's frames and writes their files and
/// summary.json (last) into `out`.
pub fn analyze_dump(s: &AnalyzeSettings, out: &Path) -> Result<DumpAnalysis> {
    let (first, last, nframes) = scan_steps(&s.dump)?;
    let (dt, step0, cfg) = timing(s, first, last)?;
    ensure_dir(out)?;
    // frames after an asked window's end are left out (half a step of slack for the rounding)
    let t_cut = match s.window {
        Some(_) => cfg.t_end + 0.5 * dt,
        None => f64::INFINITY,
    };
    let mut m = Measure::new(cfg, 1, out)?;
    let masses: Option<Vec<f64>> = s
        .scene
        .as_ref()
        .map(|b| b.spheres.iter().map(|s| s.d.powi(3)).collect());
    let f = std::fs::File::open(&s.dump)?;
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
        if t > t_cut {
            return Ok(());
        }
        m.sample(t, &fr.x, &fr.v, mass)
            .map_err(|e| dump::DumpError::Format {
                line: 0,
                what: e.to_string(),
            })
    })?;
    let summary = DumpAnalysis {
        source: match s.engine {
            Engine::Lammps => "lammps",
            Engine::Granvdf => "granvdf",
        }
        .into(),
        dump: s.dump.display().to_string(),
        scene: s.scene.as_ref().map(|b| b.name.clone()),
        frames: nframes,
        first_step: first,
        last_step: last,
        dt,
        time_zero_step: step0,
        particles: natoms,
        simulated_time: (last - step0) as f64 * dt,
        measure: m.finish_outputs()?,
    };
    write_json(&out.join("summary.json"), &serde_json::to_value(&summary)?)?;
    Ok(summary)
}

/// The spatial structure ([`crate::analysis::structure`]) of the dump's frames in the statistics
/// window (the scene's, or `s.window`), and its series block by block (a drive cycle; 2 time
/// units when the box is still) over the whole dump, free cooling included; needs the scene for
/// the box.
pub fn structure_of_dump(
    s: &AnalyzeSettings,
    adjust: &dyn Fn(&mut crate::analysis::structure::StructureConfig),
) -> Result<(
    crate::analysis::structure::StructureReport,
    Vec<crate::analysis::structure::SeriesRow>,
)> {
    use crate::analysis::structure::{SeriesRow, Structure, StructureConfig};
    let b = s
        .scene
        .as_ref()
        .ok_or("the structure needs the box: give the run folder, or --scene with a LAMMPS dump")?;
    let (first, last, _) = scan_steps(&s.dump)?;
    let (dt, step0, mc) = timing(s, first, last)?;
    let c = &b.config.container;
    let mut cfg = StructureConfig::for_box(c.lx, c.ly);
    let dmean = b.spheres.iter().map(|p| p.d).sum::<f64>() / b.spheres.len().max(1) as f64;
    cfg.wall_gap = 0.5 * dmean;
    adjust(&mut cfg);
    let mut st = Structure::new(cfg.clone())?;
    let mut blocks: Vec<Structure> = Vec::new();
    let f = std::fs::File::open(&s.dump)?;
    let (t0, t1) = (mc.t_measure, mc.t_end + 0.5 * dt);
    let block = mc.block;
    let mut fail = None;
    dump::read_frames(BufReader::new(f), |fr| {
        let t = (fr.step.saturating_sub(step0)) as f64 * dt;
        if t + 1e-9 >= t0 && t <= t1 {
            st.add(&fr.x, &fr.v);
        }
        let k = (t / block + 1e-9).floor().max(0.0) as usize;
        while blocks.len() <= k {
            match Structure::new(cfg.clone()) {
                Ok(b) => blocks.push(b),
                Err(e) => {
                    fail = Some(e);
                    return Ok(());
                }
            }
        }
        blocks[k].add(&fr.x, &fr.v);
        Ok(())
    })?;
    if let Some(e) = fail {
        return Err(e);
    }
    let series: Vec<SeriesRow> = blocks
        .iter()
        .enumerate()
        .filter(|(_, b)| b.frames() > 0)
        .map(|(k, b)| SeriesRow::of(k, k as f64 * block, &b.report()))
        .collect();
    let rep = st.report();
    if rep.frames == 0 {
        return Err(format!(
            "{}: no frame in the window t = {t0:.3} to {:.3}",
            s.dump.display(),
            mc.t_end
        )
        .into());
    }
    Ok((rep, series))
}

/// Multiples of the dump interval at which the velocity-space estimators are evaluated: their
/// drift with the lag shows how far the frames resolve the model's relaxation.
pub const LAG_MULTIPLES: [usize; 3] = [1, 2, 4];

/// The Coulomb-Langevin coefficients in velocity space ([`crate::analysis::velocity_space`])
/// from frames of the dump in the window one, two and four dump intervals apart
/// ([`LAG_MULTIPLES`], the first returned), blocks of a drive cycle; spheres moving above
/// [`crate::analysis::MOVING_SPEED`].
pub fn velocity_space_of_dump(s: &AnalyzeSettings) -> Result<VelocitySpaceOfDump> {
    use crate::analysis::kicks::{predict, KickCounter};
    use crate::analysis::velocity_space::VelocitySpace;
    let mut kicks = KickCounter::new();
    let (first, last, _) = scan_steps(&s.dump)?;
    let (dt, step0, mc) = timing(s, first, last)?;
    let mut vs: Vec<VelocitySpace> = LAG_MULTIPLES
        .iter()
        .map(|_| VelocitySpace::new(crate::analysis::MOVING_SPEED))
        .collect();
    let (t0, t1) = (mc.t_measure, mc.t_end + 0.5 * dt);
    // the last frames, newest last
    let mut prev: std::collections::VecDeque<(f64, Vec<granvdf_dem::V3>)> =
        std::collections::VecDeque::new();
    let mut fail = None;
    let f = std::fs::File::open(&s.dump)?;
    dump::read_frames(BufReader::new(f), |fr| {
        let t = (fr.step.saturating_sub(step0)) as f64 * dt;
        if !(t + 1e-9 >= t0 && t <= t1) || fail.is_some() {
            return Ok(());
        }
        for (q, &m) in LAG_MULTIPLES.iter().enumerate() {
            if prev.len() >= m {
                let (tp, vp) = &prev[prev.len() - m];
                let k = (tp / mc.block + 1e-9).floor().max(0.0) as usize;
                if let Err(e) = vs[q].add(k, vp, &fr.v, t - tp) {
                    fail = Some(e);
                }
                if m == 1 {
                    if let Err(e) = kicks.add(k, vp, &fr.v, t - tp) {
                        fail = Some(e);
                    }
                }
            }
        }
        prev.push_back((t, fr.v.clone()));
        if prev.len() > LAG_MULTIPLES[LAG_MULTIPLES.len() - 1] {
            prev.pop_front();
        }
        Ok(())
    })?;
    if let Some(e) = fail {
        return Err(format!("{}: {e}", s.dump.display()).into());
    }
    let reps: Vec<_> = vs.iter().filter_map(|v| v.report()).collect();
    if reps.is_empty() {
        return Err(format!(
            "{}: no moving sphere in two consecutive frames of the window",
            s.dump.display()
        )
        .into());
    }
    // the kicked Coulomb model at each threshold's rate and sizes, with the measured friction
    let gamma = reps[0].gamma_eff;
    let mut kick_reports = kicks.reports();
    for (q, r) in kick_reports.iter_mut().enumerate() {
        let th = crate::analysis::kicks::KICK_THRESHOLDS
            .iter()
            .position(|&t| t == r.threshold)
            .unwrap_or(q);
        if gamma > 0.0 && r.rate > 0.0 {
            r.predicted = Some(predict(
                gamma,
                r.rate,
                kicks.sizes(th),
                crate::analysis::MOVING_SPEED,
                1,
            )?);
        }
    }
    Ok(VelocitySpaceOfDump {
        by_lag: reps,
        kicks: kick_reports,
        kick_sizes: (0..crate::analysis::kicks::KICK_THRESHOLDS.len())
            .map(|q| kicks.sizes(q).to_vec())
            .collect(),
    })
}

/// The velocity-space estimators of a dump at each lag, and its kicks at each threshold with
/// the kicked model's predictions.
#[derive(Clone, Debug)]
pub struct VelocitySpaceOfDump {
    pub by_lag: Vec<crate::analysis::velocity_space::VelocitySpaceReport>,
    pub kicks: Vec<crate::analysis::kicks::KickReport>,
    /// The kick sizes kept at each of [`crate::analysis::kicks::KICK_THRESHOLDS`].
    pub kick_sizes: Vec<Vec<f64>>,
}
