//! T and the letter's flatness definitions over the statistics window, with jackknife errors over
//! its blocks, the horizontal and vertical VDFs, and the per-cycle series (cycles.csv): the part of
//! [`super::Measure`] that every other reading of a run starts from.

use super::histogram::{LinHist, SignedLogHist};
use super::moments::{jackknife, Sums};
use super::{folded, restore_blocks, save_blocks, Frame, FrameObserver, MOVING_SPEED};
use crate::output::run_folder::{write_table, CycleRow, VdfHRow, VdfZRow};
use granvdf_dem::checkpoint::{Reader, Writer};
use granvdf_dem::{DemError, Real, V3};
use std::path::Path;

/// The letter's definitions of the flatness K that a run reports (each a field of
/// [`super::MeasureReport`] with its jackknife error), for a caller that picks one by name, as a
/// calibration compares one of them with the letter's Table 1.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FlatnessDefinition {
    /// The pooled component flatness <v_x^4>/<v_x^2>^2 over the window (x and y pooled).
    Flatness,
    /// Each snapshot's own K, averaged over the snapshots.
    FlatnessScaled,
    /// The radial-profile flatness `<c^3><c^-1>/<c>^2` of the speed `c = |v_h|/sqrt(<v_x^2>)`.
    FlatnessRadial,
    /// The stroboscopic K: the mean over the drive-phase bins of each bin's pooled K.
    FlatnessStrobeMean,
    /// K of the moving spheres alone (|v_h| above the moving speed).
    FlatnessMoving,
    /// K over the last five cycles of the window.
    FlatnessLast5,
}

impl FlatnessDefinition {
    /// Every definition, in the order the messages list them.
    pub const ALL: [FlatnessDefinition; 6] = [
        FlatnessDefinition::Flatness,
        FlatnessDefinition::FlatnessScaled,
        FlatnessDefinition::FlatnessRadial,
        FlatnessDefinition::FlatnessStrobeMean,
        FlatnessDefinition::FlatnessMoving,
        FlatnessDefinition::FlatnessLast5,
    ];

    /// The summary.json field (and sweep column) that holds it.
    pub fn name(self) -> &'static str {
        match self {
            FlatnessDefinition::Flatness => "flatness",
            FlatnessDefinition::FlatnessScaled => "flatness_scaled",
            FlatnessDefinition::FlatnessRadial => "flatness_radial",
            FlatnessDefinition::FlatnessStrobeMean => "flatness_strobe_mean",
            FlatnessDefinition::FlatnessMoving => "flatness_moving",
            FlatnessDefinition::FlatnessLast5 => "flatness_last5",
        }
    }

    /// This definition's K and its error in a run's measurements.
    pub fn of(self, m: &super::MeasureReport) -> (Real, Real) {
        match self {
            FlatnessDefinition::Flatness => (m.flatness, m.flatness_err),
            FlatnessDefinition::FlatnessScaled => (m.flatness_scaled, m.flatness_scaled_err),
            FlatnessDefinition::FlatnessRadial => (m.flatness_radial, m.flatness_radial_err),
            FlatnessDefinition::FlatnessStrobeMean => {
                (m.flatness_strobe_mean, m.flatness_strobe_mean_err)
            }
            FlatnessDefinition::FlatnessMoving => (m.flatness_moving, m.flatness_moving_err),
            FlatnessDefinition::FlatnessLast5 => (m.flatness_last5, m.flatness_last5_err),
        }
    }
}

impl std::fmt::Display for FlatnessDefinition {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// Sums of one frame.
pub fn frame_sums(v: &[V3], m: &[Real]) -> Sums {
    let mut s = Sums::default();
    for (v, &m) in v.iter().zip(m) {
        let (x2, y2) = (v.x * v.x, v.y * v.y);
        s.n += 2.0;
        s.mv2 += m * (x2 + y2);
        s.v2 += x2 + y2;
        s.v4 += x2 * x2 + y2 * y2;
        let h2 = x2 + y2;
        s.ns += 1.0;
        s.s2 += h2;
        s.s4 += h2 * h2;
        s.mvz2 += m * v.z * v.z;
        s.x2 += x2;
        s.x4 += x2 * x2;
        if h2 > MOVING_SPEED * MOVING_SPEED {
            s.moving += 1.0;
            s.nm += 2.0;
            s.v2m += x2 + y2;
            s.v4m += x2 * x2 + y2 * y2;
        }
    }
    s.add_snapshot(v);
    s
}

/// The moment sums of every block from t = 0 and of the window's blocks, and the window's VDFs.
pub struct Flatness {
    /// Length of a block (sqrt(d/g)).
    block: Real,
    blocks: Vec<Sums>,
    window: Vec<Sums>,
    first_window_block: Option<usize>,
    hist_h: SignedLogHist,
    hist_z: LinHist,
}

/// T and K by each definition over the window, with jackknife errors over its blocks.
#[derive(Clone, Debug, PartialEq)]
pub struct FlatnessReport {
    /// Sphere-samples in the window.
    pub sphere_samples: u64,
    /// T = m <v_x^2> (m g d), m <v_z^2> over the whole window.
    pub temperature: (Real, Real),
    pub temperature_z: Real,
    /// The pooled component flatness, over the last five blocks, of v_x alone, of the moving
    /// spheres, snapshot-scaled and radial (bins of [`super::moments::RADIAL_BINS`]\[1\]), with their errors.
    pub flatness: (Real, Real),
    pub flatness_last5: (Real, Real),
    pub flatness_x: (Real, Real),
    pub flatness_moving: (Real, Real),
    pub flatness_scaled: (Real, Real),
    pub flatness_radial: (Real, Real),
    /// The radial flatness of the whole window at half and twice the bin.
    pub flatness_radial_half_bin: Real,
    pub flatness_radial_double_bin: Real,
    /// <|v_h|^4>/<|v_h|^2>^2 and the share of sphere-samples with |v_h| > [`MOVING_SPEED`].
    pub speed_flatness: (Real, Real),
    pub moving_fraction: Real,
    /// Share of the horizontal components below the first bin of vdf_h.csv.
    pub vdf_h_below_first_bin: Real,
}

impl Flatness {
    /// Blocks of `block` time units; the vertical VDF over +-`vz_range`.
    pub fn new(block: Real, vz_range: Real) -> Flatness {
        Flatness {
            block,
            blocks: Vec::new(),
            window: Vec::new(),
            first_window_block: None,
            hist_h: SignedLogHist::default(),
            hist_z: LinHist::new(-vz_range, vz_range, 400),
        }
    }

    /// The window block of a frame in the window in block `b` (the first such frame's block
    /// starts the window).
    pub fn window_block(&mut self, b: usize) -> usize {
        b - *self.first_window_block.get_or_insert(b)
    }

    /// The sums of every block from t = 0, folded at the end by `fold` ([`super::Measure`]'s rule).
    pub fn blocks(&self, fold: bool) -> Vec<Sums> {
        folded(&self.blocks, fold, |a, b| a.add(b))
    }

    /// The sums of the window's blocks, folded likewise.
    pub fn window(&self, fold: bool) -> Vec<Sums> {
        folded(&self.window, fold, |a, b| a.add(b))
    }

    /// Window blocks so far (the last may hold only the window's end sample).
    pub fn window_len(&self) -> usize {
        self.window.len()
    }

    /// The report over the window, its blocks folded by `fold`.
    pub fn report(&self, fold: bool) -> FlatnessReport {
        let window = self.window(fold);
        let mut total = Sums::default();
        window.iter().for_each(|b| total.add(b));
        let last = &window[window.len().saturating_sub(5)..];
        FlatnessReport {
            sphere_samples: total.ns as u64,
            temperature: jackknife(&window, |s| s.temperature()),
            temperature_z: total.temperature_z(),
            flatness: jackknife(&window, |s| s.flatness()),
            flatness_last5: jackknife(last, |s| s.flatness()),
            flatness_x: jackknife(&window, |s| s.flatness_x()),
            flatness_moving: jackknife(&window, |s| s.flatness_moving()),
            flatness_scaled: jackknife(&window, |s| s.flatness_scaled()),
            flatness_radial: jackknife(&window, |s| s.flatness_radial(1)),
            flatness_radial_half_bin: total.flatness_radial(0),
            flatness_radial_double_bin: total.flatness_radial(2),
            speed_flatness: jackknife(&window, |s| s.speed_flatness()),
            moving_fraction: total.moving_fraction(),
            vdf_h_below_first_bin: self.hist_h.tiny as Real / self.hist_h.total.max(1) as Real,
        }
    }

    /// Writes vdf_h.csv (scaled by `scale` = sqrt(T/m)), vdf_z.csv and cycles.csv into `dir`.
    pub fn write_csvs(&self, dir: &Path, fold: bool, scale: Real) -> Result<(), DemError> {
        let vdf_h: Vec<VdfHRow> = self
            .hist_h
            .scaled_rows(scale)
            .into_iter()
            .map(|[c_lo, c_hi, c, density, count]| VdfHRow {
                c_lo,
                c_hi,
                c,
                density,
                count,
            })
            .collect();
        write_table(dir, &vdf_h)?;
        let vdf_z: Vec<VdfZRow> = self
            .hist_z
            .rows()
            .into_iter()
            .map(|[vz_lo, vz_hi, density, count]| VdfZRow {
                vz_lo,
                vz_hi,
                density,
                count,
            })
            .collect();
        write_table(dir, &vdf_z)?;
        let fb = self.first_window_block.unwrap_or(usize::MAX);
        let cycles: Vec<CycleRow> = self
            .blocks(fold)
            .iter()
            .enumerate()
            .filter(|(_, x)| x.n > 0.0)
            .map(|(b, x)| CycleRow {
                block: b,
                t_start: b as Real * self.block,
                temperature: x.temperature(),
                flatness: x.flatness(),
                speed_flatness: x.speed_flatness(),
                moving_fraction: x.moving_fraction(),
                temperature_z: x.temperature_z(),
                in_window: (b >= fb) as u8,
                flatness_moving: x.flatness_moving(),
                flatness_scaled: x.flatness_scaled(),
                flatness_radial: x.flatness_radial(1),
            })
            .collect();
        write_table(dir, &cycles)
    }
}

impl FrameObserver for Flatness {
    fn frame(&mut self, f: &Frame) -> Result<(), DemError> {
        if self.blocks.len() <= f.block {
            self.blocks.resize(f.block + 1, Sums::default());
        }
        self.blocks[f.block].add(f.sums);
        let Some(wb) = f.window_block else {
            return Ok(());
        };
        if self.window.len() <= wb {
            self.window.resize(wb + 1, Sums::default());
        }
        self.window[wb].add(f.sums);
        for p in f.v {
            self.hist_h.add(p.x);
            self.hist_h.add(p.y);
            self.hist_z.add(p.z);
        }
        Ok(())
    }
    fn save(&mut self, w: &mut Writer) -> Result<(), DemError> {
        save_blocks(w, &self.blocks);
        save_blocks(w, &self.window);
        w.u64(self.first_window_block.map_or(u64::MAX, |b| b as u64));
        self.hist_h.save(w);
        self.hist_z.save(w);
        Ok(())
    }
    fn restore(&mut self, r: &mut Reader) -> Result<(), DemError> {
        self.blocks = restore_blocks(r)?;
        self.window = restore_blocks(r)?;
        let fb = r.u64()?;
        // the window's first block is one of the blocks seen
        if fb != u64::MAX && fb >= self.blocks.len() as u64 {
            return Err(DemError::Checkpoint(format!(
                "the window starts at block {fb} of {}: the file is damaged",
                self.blocks.len()
            )));
        }
        self.first_window_block = (fb != u64::MAX).then_some(fb as usize);
        self.hist_h.restore(r)?;
        self.hist_z.restore(r)
    }
}
