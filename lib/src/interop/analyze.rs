//! granvdf's measurements on a dump: a LAMMPS run of an exported scene, or a granvdf run that
//! kept its dump, re-analysed with another window without re-running.

use super::{dump, export, DumpAnalysis};
use crate::analysis::structure::{SeriesRow, StructureConfig, StructureReport, StructureStream};
use crate::analysis::{Measure, MeasureConfig};
use crate::jobs::dem::measure_config;
use crate::output::claim_dir;
use crate::Result;
use granvdf_dem::scene::Built;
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
fn scan_steps(path: &Path) -> Result<Vec<u64>> {
    let mut steps = Vec::new();
    dump::read_file(path, |fr| {
        steps.push(fr.step);
        Ok(())
    })?;
    if steps.is_empty() {
        return Err(format!("{} holds no frame", path.display()).into());
    }
    Ok(steps)
}

/// Fewer frames than this in the statistics window and a dump is not analysed: one or two frames
/// give a temperature and a flatness with no error and no meaning (the default dump keeps only
/// the first and last frames).
pub const MIN_WINDOW_FRAMES: usize = 10;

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
            let cfg = MeasureConfig::still_box(t_end / 3.0, t_end);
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

/// A dump's clock, from one quick pass over the file: its first and last step and frame count,
/// the time step, the step at granvdf's t = 0 and the measurement settings (window checked).
#[derive(Clone, Debug)]
pub struct DumpClock {
    pub first: u64,
    pub last: u64,
    pub frames: usize,
    /// Frames inside the statistics window.
    pub window_frames: usize,
    pub dt: f64,
    pub step0: u64,
    pub cfg: MeasureConfig,
}

impl AnalyzeSettings {
    /// The settings of an input: a run folder (its dump and its scene.toml; `scene` must then be
    /// None) or a dump file of another engine, with `scene` (a preset or file) for the box and
    /// the drive. `dt` is the dump's time step when no scene says it; `window` the measurement
    /// window (None: the scene's, or from a third of the run).
    pub fn of_input(
        input: &Path,
        scene: Option<&str>,
        dt: f64,
        window: Option<[f64; 2]>,
    ) -> Result<AnalyzeSettings> {
        let load = |s: &str| -> Result<Built> { Ok(crate::jobs::dem::load_scene(s)?.build()?) };
        if input.is_dir() {
            if scene.is_some() {
                return Err(
                    "--scene is for a LAMMPS dump: a run folder brings its own scene.toml".into(),
                );
            }
            let dump = input.join(dump::DUMP_FILE);
            if !dump.exists() {
                return Err(format!("{} holds no {}: the run kept no dump (set output.dump_interval in its scene to keep one)", input.display(), dump::DUMP_FILE).into());
            }
            return Ok(AnalyzeSettings {
                dump,
                engine: Engine::Granvdf,
                scene: Some(load(&input.join("scene.toml").display().to_string())?),
                dt,
                window,
            });
        }
        Ok(AnalyzeSettings {
            dump: input.to_path_buf(),
            engine: Engine::Lammps,
            scene: scene.map(load).transpose()?,
            dt,
            window,
        })
    }

    /// A granvdf run folder with its own scene and window (what `reproduce` and `compare` read).
    pub fn of_run(dir: &Path) -> Result<AnalyzeSettings> {
        Self::of_input(dir, None, 1e-4, None)
    }
}

impl DumpClock {
    /// Reads the clock of `s.dump`.
    pub fn of(s: &AnalyzeSettings) -> Result<DumpClock> {
        let steps = scan_steps(&s.dump)?;
        let (first, last) = (steps[0], steps[steps.len() - 1]);
        let (dt, step0, cfg) = timing(s, first, last)?;
        let mut clock = DumpClock {
            first,
            last,
            frames: steps.len(),
            window_frames: 0,
            dt,
            step0,
            cfg,
        };
        clock.window_frames = steps
            .iter()
            .filter(|&&st| clock.in_window(clock.time(st)))
            .count();
        Ok(clock)
    }

    /// Refuses a window with fewer than [`MIN_WINDOW_FRAMES`] frames of `dump`, naming the cause.
    pub fn require_window(&self, dump: &Path) -> Result<()> {
        if self.window_frames >= MIN_WINDOW_FRAMES {
            return Ok(());
        }
        Err(format!(
            "{}: {} frame(s) in the statistics window [{}, {}] of the {} the dump holds; the measurements need at least {MIN_WINDOW_FRAMES} (nothing was written): run the scene with a finer dump (`dump_interval = 0.05` under [output]), or give a --window that holds more frames",
            dump.display(),
            self.window_frames,
            self.cfg.t_measure,
            self.cfg.t_end,
            self.frames
        )
        .into())
    }

    /// granvdf's time of a frame's step (sqrt(d/g)).
    pub fn time(&self, step: u64) -> f64 {
        step.saturating_sub(self.step0) as f64 * self.dt
    }

    /// The statistics window [t_measure, t_end + half a step] (the slack takes the last frame,
    /// whose time is t_end in floating point only up to rounding).
    pub fn window(&self) -> (f64, f64) {
        (self.cfg.t_measure, self.cfg.t_end + 0.5 * self.dt)
    }

    /// Whether time `t` is in the statistics window (half a step of slack at its end).
    pub fn in_window(&self, t: f64) -> bool {
        crate::analysis::within(self.window(), t)
    }
}

/// What takes a dump's frames, in time order, in the one pass that reads them: the
/// measurements, the structure, the velocity-space lags.
pub trait FrameSink {
    /// One frame at granvdf's time `t`.
    fn frame(&mut self, t: f64, fr: &dump::Frame) -> Result<()>;
}

/// Reads the dump once and hands every frame to each sink in turn; the first error stops it,
/// named with the dump.
pub(crate) fn pass(
    s: &AnalyzeSettings,
    clock: &DumpClock,
    sinks: &mut [&mut dyn FrameSink],
) -> Result<()> {
    let mut fail = None;
    dump::read_file(&s.dump, |fr| {
        if fail.is_none() {
            let t = clock.time(fr.step);
            for sink in sinks.iter_mut() {
                if let Err(e) = sink.frame(t, &fr) {
                    fail = Some(e);
                    break;
                }
            }
        }
        Ok(())
    })?;
    match fail {
        Some(e) => Err(format!("{}: {e}", s.dump.display()).into()),
        None => Ok(()),
    }
}

/// The measurements of a granvdf run, fed frame by frame.
struct MeasureSink {
    m: Measure,
    /// The scene's masses (d^3) when the dump has none.
    masses: Option<Vec<f64>>,
    natoms: Option<usize>,
    /// Frames after this time are left out (an asked window's end).
    t_cut: f64,
}

impl FrameSink for MeasureSink {
    fn frame(&mut self, t: f64, fr: &dump::Frame) -> Result<()> {
        let n = *self.natoms.get_or_insert(fr.ids.len());
        if fr.ids.len() != n {
            return Err(format!(
                "frame at step {} has {} atoms, the first had {n}",
                fr.step,
                fr.ids.len()
            )
            .into());
        }
        let ones;
        let mass: &[f64] = match (&fr.m, &self.masses) {
            (Some(mm), _) => mm,
            (None, Some(ms)) if ms.len() == n => ms,
            (None, Some(ms)) => {
                return Err(format!(
                    "the dump has {n} atoms, the scene {} mobile spheres",
                    ms.len()
                )
                .into());
            }
            (None, None) => {
                ones = vec![1.0; n];
                &ones
            }
        };
        if t > self.t_cut {
            return Ok(());
        }
        self.m.sample(t, &fr.x, &fr.v, mass)?;
        Ok(())
    }
}

/// Runs the measurements of a granvdf run on the dump's frames and writes their files and
/// summary.json (last) into `out`.
pub fn analyze_dump(s: &AnalyzeSettings, out: &Path) -> Result<DumpAnalysis> {
    let a = analyze_dump_with(s, &DumpClock::of(s)?, out, &mut [])?;
    write_summary(out, &a)?;
    Ok(a)
}

/// Writes summary.json, the file that marks a folder as holding an analysis: written last, so
/// that an analysis that fails part-way leaves no marker and can be rerun into the folder.
pub fn write_summary(out: &Path, a: &DumpAnalysis) -> Result<()> {
    crate::output::write_summary_json(&out.join("summary.json"), serde_json::to_value(a)?, None)?;
    Ok(())
}

/// [`analyze_dump`] with the clock already read, and `extra` sinks fed in the same pass (the
/// structure, the velocity-space lags): the dump is read once more, not once per analysis. It
/// writes the measurement files but not summary.json: the caller writes it with
/// [`write_summary`] once every analysis it asked for has succeeded.
pub fn analyze_dump_with(
    s: &AnalyzeSettings,
    clock: &DumpClock,
    out: &Path,
    extra: &mut [&mut dyn FrameSink],
) -> Result<DumpAnalysis> {
    clock.require_window(&s.dump)?;
    let _lock = claim_dir(out)?;
    let mut ms = MeasureSink {
        m: Measure::new(clock.cfg.clone(), 1, out)?,
        masses: s
            .scene
            .as_ref()
            .map(|b| b.spheres.iter().map(|s| s.d.powi(3)).collect()),
        natoms: None,
        // frames after an asked window's end are left out (half a step of slack)
        t_cut: match s.window {
            Some(_) => clock.window().1,
            None => f64::INFINITY,
        },
    };
    {
        let mut sinks: Vec<&mut dyn FrameSink> = vec![&mut ms];
        sinks.extend(extra.iter_mut().map(|e| &mut **e as &mut dyn FrameSink));
        pass(s, clock, &mut sinks)?;
    }
    let summary = DumpAnalysis {
        source: match s.engine {
            Engine::Lammps => "lammps",
            Engine::Granvdf => "granvdf",
        }
        .into(),
        dump: s.dump.display().to_string(),
        scene: s.scene.as_ref().map(|b| b.name.clone()),
        frames: clock.frames,
        first_step: clock.first,
        last_step: clock.last,
        dt: clock.dt,
        time_zero_step: clock.step0,
        particles: ms.natoms,
        simulated_time: (clock.last - clock.step0) as f64 * clock.dt,
        measure: ms.m.finish_outputs()?,
    };
    Ok(summary)
}

/// The spatial structure ([`crate::analysis::structure`]) of a dump's frames: over the statistics
/// window, and block by block over the whole dump ([`StructureStream`]).
pub struct StructureSink {
    stream: StructureStream,
}

impl StructureSink {
    /// The structure of `s`'s box (it needs the scene), its settings changed by `adjust`.
    pub fn new(
        s: &AnalyzeSettings,
        clock: &DumpClock,
        adjust: &dyn Fn(&mut StructureConfig),
    ) -> Result<StructureSink> {
        let b = s.scene.as_ref().ok_or(
            "the structure needs the box: give the run folder, or --scene with a LAMMPS dump",
        )?;
        let mut cfg = crate::jobs::dem::structure_config(b);
        adjust(&mut cfg);
        let (lo, hi) = clock.window();
        Ok(StructureSink {
            stream: StructureStream::new(cfg, lo, hi, clock.cfg.block)?,
        })
    }

    /// The window's report and the series of the blocks that hold frames.
    pub fn finish(self, s: &AnalyzeSettings) -> Result<(StructureReport, Vec<SeriesRow>)> {
        match self.stream.finish() {
            (Some(rep), series) => Ok((rep, series)),
            (None, _) => {
                Err(format!("{}: no frame in the statistics window", s.dump.display()).into())
            }
        }
    }
}

impl FrameSink for StructureSink {
    fn frame(&mut self, t: f64, fr: &dump::Frame) -> Result<()> {
        self.stream.add(t, &fr.x, &fr.v)
    }
}

/// The spatial structure of the dump's frames in the statistics window (the scene's, or
/// `s.window`), and its series block by block over the whole dump, free cooling included; needs
/// the scene for the box. One pass of its own: see [`StructureSink`] to share a pass.
pub fn structure_of_dump(
    s: &AnalyzeSettings,
    adjust: &dyn Fn(&mut StructureConfig),
) -> Result<(StructureReport, Vec<SeriesRow>)> {
    let clock = DumpClock::of(s)?;
    let mut sink = StructureSink::new(s, &clock, adjust)?;
    pass(s, &clock, &mut [&mut sink])?;
    sink.finish(s)
}

/// At most this many velocity components enter the shape fits (the window's samples thinned
/// evenly beyond it): the likelihood is summed over every sample at each of some 2000 trial
/// parameters.
pub const SHAPE_MAX_SAMPLES: usize = 200_000;

/// The vertical VDF resolved by drive phase: v_z of every sphere in every frame of the window,
/// histogrammed per phase bin (bins of 0.1 sqrt(g d) over the measurement's +-vz_range), to see
/// the lifting and falling peaks move through the cycle.
pub struct VzPhaseSink {
    cfg: MeasureConfig,
    window: (f64, f64),
    phases: usize,
    /// counts[phase][bin], frames per phase
    counts: Vec<Vec<u64>>,
    frames: Vec<u64>,
}

/// Width of a bin of the phase-resolved vertical VDF, sqrt(g d).
pub const VZ_PHASE_BIN: f64 = 0.1;

impl VzPhaseSink {
    /// The sink of `clock`'s window with `phases` phase bins (refused without a drive, or for
    /// 0 or more than 100 bins).
    pub fn new(clock: &DumpClock, phases: usize) -> Result<VzPhaseSink> {
        if !(1..=100).contains(&phases) {
            return Err(format!("--vz-phases {phases} is out of range: 1 to 100").into());
        }
        if clock.cfg.frequency <= 0.0 {
            return Err(
                "--vz-phases: the scene has no drive (frequency 0): no phase to bin".into(),
            );
        }
        let bins = (2.0 * clock.cfg.vz_range / VZ_PHASE_BIN).round() as usize;
        Ok(VzPhaseSink {
            cfg: clock.cfg.clone(),
            window: clock.window(),
            phases,
            counts: vec![vec![0; bins]; phases],
            frames: vec![0; phases],
        })
    }

    /// vdf_z_phase.csv: per phase bin and v_z bin the density (each phase's normalised to 1
    /// over the range), with the frames behind it.
    pub fn csv(&self) -> String {
        let cols: [(&str, &str); 5] = [
            ("phase_lo", "drive-phase bin's lower edge, cycles"),
            ("phase_hi", "its upper edge"),
            ("vz", "bin centre, sqrt(g d) (lab frame)"),
            ("density", "density of v_z in the phase bin, 1/sqrt(g d)"),
            ("frames", "frames in the phase bin"),
        ];
        let mut out = crate::output::csv_head(
            "granvdf vdf_z_phase.csv: the vertical VDF by drive phase (analyze --vz-phases)",
            &cols,
        );
        for (p, f) in self.frames.iter().enumerate() {
            let [p_lo, p_hi] = self.phase_edges(p);
            for (vz, _, density) in self.density(p) {
                out.push_str(&format!("{p_lo},{p_hi},{vz},{density},{f}\n"));
            }
        }
        out
    }

    /// Phase bin `p`'s edges, in cycles.
    fn phase_edges(&self, p: usize) -> [f64; 2] {
        let n = self.phases as f64;
        [p as f64 / n, (p + 1) as f64 / n]
    }

    /// Phase bin `p`'s histogram: (v_z at the bin's centre, count, density normalised to 1 over
    /// the range).
    fn density(&self, p: usize) -> impl Iterator<Item = (f64, u64, f64)> + '_ {
        let c = &self.counts[p];
        let norm = c.iter().sum::<u64>().max(1) as f64 * VZ_PHASE_BIN;
        let lo = -self.cfg.vz_range;
        c.iter()
            .enumerate()
            .map(move |(b, &k)| (lo + (b as f64 + 0.5) * VZ_PHASE_BIN, k, k as f64 / norm))
    }

    /// vdf_z_phase.png: one curve per phase bin (bins with 5 samples or more), log density.
    pub fn draw(&self, path: &Path) -> Result {
        let series: Vec<crate::plot::figures::Series> = (0..self.phases)
            .map(|p| {
                let [p_lo, p_hi] = self.phase_edges(p);
                let pts = self
                    .density(p)
                    .filter(|&(_, k, _)| k >= 5)
                    .map(|(vz, _, density)| (vz, density))
                    .collect();
                (format!("phase {p_lo:.2}-{p_hi:.2}"), pts)
            })
            .collect();
        crate::plot::figures::fig_density_vs_exact(
            path,
            "Vertical VDF by drive phase, in cycles from the drive's phase 0 (lab frame)",
            "v_z  (sqrt(g d))",
            "density  (1/sqrt(g d))",
            &series,
            &[],
            false,
            crate::plot::figures::DENSITY_SIZE,
        )?;
        Ok(())
    }
}

impl FrameSink for VzPhaseSink {
    fn frame(&mut self, t: f64, fr: &dump::Frame) -> Result<()> {
        if !crate::analysis::within(self.window, t) {
            return Ok(());
        }
        let Some(ph) = self.cfg.phase_at(t) else {
            return Ok(());
        };
        let p = crate::analysis::phase_bin(ph, self.phases);
        self.frames[p] += 1;
        let bins = self.counts[p].len();
        for v in &fr.v {
            let b = (v.z + self.cfg.vz_range) / VZ_PHASE_BIN;
            if b >= 0.0 && (b as usize) < bins {
                self.counts[p][b as usize] += 1;
            }
        }
        Ok(())
    }
}

/// The bed seen from the side at `phases` drive phases: each phase bin of the cycle keeps the last
/// window frame that falls in it (so, the window's last cycle), its spheres at (x, z above the
/// plate at that time, radius); for the caged state of a deep bed.
pub struct SideViewSink {
    drive: granvdf_dem::container::Drive,
    cfg: MeasureConfig,
    window: (f64, f64),
    /// Per phase bin: (time, [(x, z above the plate, radius)]).
    frames: Vec<Option<(f64, crate::plot::figures::Discs)>>,
    /// The scene's radii in sphere order (the dump's when it has them).
    radii: Vec<f64>,
    lx: f64,
}

impl SideViewSink {
    /// The sink of `clock`'s window with `phases` phase bins (1 to 8; refused without a drive
    /// for more than one).
    pub fn new(s: &AnalyzeSettings, clock: &DumpClock, phases: usize) -> Result<SideViewSink> {
        if !(1..=8).contains(&phases) {
            return Err(format!("--side-view {phases} is out of range: 1 to 8 phases").into());
        }
        if phases > 1 && clock.cfg.frequency <= 0.0 {
            return Err("--side-view: the scene has no drive (frequency 0): give 1 phase".into());
        }
        let b = s.scene.as_ref().ok_or(
            "the side view needs the box: give the run folder, or --scene with a LAMMPS dump",
        )?;
        Ok(SideViewSink {
            drive: b.config.container.drive,
            cfg: clock.cfg.clone(),
            window: clock.window(),
            frames: vec![None; phases],
            radii: b.spheres.iter().map(|p| 0.5 * p.d).collect(),
            lx: b.config.container.lx,
        })
    }

    /// side_view.png: a panel per phase bin that holds a frame, the spheres as discs to scale.
    pub fn draw(&self, path: &Path) -> Result {
        let n = self.frames.len() as f64;
        let panels: Vec<(String, crate::plot::figures::Discs)> = self
            .frames
            .iter()
            .enumerate()
            .filter_map(|(p, f)| {
                f.as_ref().map(|(t, xz)| {
                    let label = if self.frames.len() > 1 {
                        format!(
                            "phase {:.2}-{:.2} of the cycle (t = {t:.2}, plate at z = 0)",
                            p as f64 / n,
                            (p + 1) as f64 / n
                        )
                    } else {
                        format!("t = {t:.2} (plate at z = 0)")
                    };
                    (label, xz.clone())
                })
            })
            .collect();
        if panels.is_empty() {
            return Err("--side-view: no frame in the statistics window".into());
        }
        crate::plot::figures::fig_side_view(
            path,
            "The bed from the side: x against the height above the plate, spheres to scale",
            &panels,
            self.lx,
        )?;
        Ok(())
    }
}

impl FrameSink for SideViewSink {
    fn frame(&mut self, t: f64, fr: &dump::Frame) -> Result<()> {
        if !crate::analysis::within(self.window, t) {
            return Ok(());
        }
        let p = match self.frames.len() {
            1 => 0,
            k => self
                .cfg
                .phase_at(t)
                .map_or(0, |ph| crate::analysis::phase_bin(ph, k)),
        };
        let plate = self.drive.at(t).0;
        let r = |i: usize| match &fr.m {
            Some(m) => 0.5 * m[i].cbrt(),
            None => self.radii.get(i).copied().unwrap_or(0.5),
        };
        let xz =
            fr.x.iter()
                .enumerate()
                .map(|(i, x)| (x.x, x.z - plate, r(i)))
                .collect();
        self.frames[p] = Some((t, xz));
        Ok(())
    }
}

/// The horizontal velocity components (v_x and v_y pooled) of every frame in the statistics
/// window, for the maximum-likelihood shape fits of [`crate::analysis::vdf_shape`].
pub struct ShapeSink {
    window: (f64, f64),
    c: Vec<f64>,
}

impl ShapeSink {
    /// The sink of `clock`'s statistics window.
    pub fn new(clock: &DumpClock) -> ShapeSink {
        ShapeSink {
            window: clock.window(),
            c: Vec::new(),
        }
    }

    /// Both fits and the preferred form over the window's components (thinned evenly to
    /// [`SHAPE_MAX_SAMPLES`]). Frames of one bed are correlated, so the errors, which count
    /// every sample as independent, are lower bounds.
    pub fn finish(self, s: &AnalyzeSettings) -> Result<crate::analysis::vdf_shape::VdfShape> {
        let step = self.c.len().div_ceil(SHAPE_MAX_SAMPLES).max(1);
        let c: Vec<f64> = self.c.iter().step_by(step).copied().collect();
        crate::analysis::vdf_shape::vdf_shape(&c).ok_or_else(|| {
            format!(
                "{}: {} velocity components in the statistics window, too few for the shape fits (20 at least)",
                s.dump.display(),
                c.len()
            )
            .into()
        })
    }
}

impl FrameSink for ShapeSink {
    fn frame(&mut self, t: f64, fr: &dump::Frame) -> Result<()> {
        if crate::analysis::within(self.window, t) {
            for v in &fr.v {
                self.c.push(v.x);
                self.c.push(v.y);
            }
        }
        Ok(())
    }
}

/// Multiples of the dump interval at which the velocity-space estimators are evaluated: their
/// drift with the lag shows how far the frames resolve the model's relaxation.
pub const LAG_MULTIPLES: [usize; 3] = [1, 2, 4];

/// The Coulomb-Langevin coefficients in velocity space ([`crate::analysis::velocity_space`])
/// from frames in the window one, two and four dump intervals apart ([`LAG_MULTIPLES`]), blocks
/// of a drive cycle, spheres moving above [`crate::analysis::MOVING_SPEED`]; and the kicks of
/// consecutive frames.
pub struct VelocitySpaceSink {
    vs: Vec<crate::analysis::velocity_space::VelocitySpace>,
    kicks: crate::analysis::kicks::KickCounter,
    /// The last frames' times and velocities, newest last.
    prev: std::collections::VecDeque<(f64, Vec<granvdf_dem::V3>)>,
    clock: DumpClock,
}

impl VelocitySpaceSink {
    pub fn new(clock: &DumpClock) -> VelocitySpaceSink {
        VelocitySpaceSink {
            vs: LAG_MULTIPLES
                .iter()
                .map(|_| {
                    crate::analysis::velocity_space::VelocitySpace::new(
                        crate::analysis::MOVING_SPEED,
                    )
                })
                .collect(),
            kicks: crate::analysis::kicks::KickCounter::new(),
            prev: std::collections::VecDeque::new(),
            clock: clock.clone(),
        }
    }

    /// The estimators at each lag (the first at one interval) and the kicked Coulomb model at
    /// each threshold's rate and sizes with the measured friction.
    pub fn finish(self, s: &AnalyzeSettings) -> Result<VelocitySpaceOfDump> {
        use crate::analysis::kicks::{predict, KICK_THRESHOLDS};
        let reps: Vec<_> = self.vs.iter().filter_map(|v| v.report()).collect();
        if reps.is_empty() {
            return Err(format!(
                "{}: no moving sphere in two consecutive frames of the window",
                s.dump.display()
            )
            .into());
        }
        let gamma = reps[0].gamma_eff;
        let mut kick_reports = self.kicks.reports();
        for (q, r) in kick_reports.iter_mut().enumerate() {
            let th = KICK_THRESHOLDS
                .iter()
                .position(|&t| t == r.threshold)
                .unwrap_or(q);
            if gamma > 0.0 && r.rate > 0.0 {
                r.predicted = Some(predict(
                    gamma,
                    r.rate,
                    self.kicks.sizes(th),
                    crate::analysis::MOVING_SPEED,
                    1,
                )?);
            }
        }
        Ok(VelocitySpaceOfDump {
            by_lag: reps,
            kicks: kick_reports,
            kick_sizes: (0..KICK_THRESHOLDS.len())
                .map(|q| self.kicks.sizes(q).to_vec())
                .collect(),
        })
    }
}

impl FrameSink for VelocitySpaceSink {
    fn frame(&mut self, t: f64, fr: &dump::Frame) -> Result<()> {
        if !self.clock.in_window(t) {
            return Ok(());
        }
        let block = self.clock.cfg.block;
        for (q, &m) in LAG_MULTIPLES.iter().enumerate() {
            if self.prev.len() >= m {
                let (tp, vp) = &self.prev[self.prev.len() - m];
                let k = crate::analysis::block_index(*tp, block);
                self.vs[q].add(k, vp, &fr.v, t - tp)?;
                if m == 1 {
                    self.kicks.add(k, vp, &fr.v, t - tp)?;
                }
            }
        }
        self.prev.push_back((t, fr.v.clone()));
        if self.prev.len() > LAG_MULTIPLES[LAG_MULTIPLES.len() - 1] {
            self.prev.pop_front();
        }
        Ok(())
    }
}

/// The velocity-space estimators and kicks of a dump ([`VelocitySpaceSink`]) in a pass of its
/// own.
pub fn velocity_space_of_dump(s: &AnalyzeSettings) -> Result<VelocitySpaceOfDump> {
    let clock = DumpClock::of(s)?;
    let mut sink = VelocitySpaceSink::new(&clock);
    pass(s, &clock, &mut [&mut sink])?;
    sink.finish(s)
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
