//! T and the letter's flatness definitions over the statistics window, with jackknife errors over
//! its blocks, the horizontal and vertical VDFs, and the per-cycle series (cycles.csv): the part of
//! [`super::Measure`] that every other reading of a run starts from.

use super::histogram::{LinHist, SignedLogHist};
use super::moments::{jackknife, Sums};
use super::{folded, restore_blocks, save_blocks, Frame, FrameObserver, MOVING_SPEED};
use granvdf_dem::checkpoint::{write_atomic, Reader, Writer};
use granvdf_dem::{DemError, Real, V3};
use std::path::Path;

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
        let mut s = crate::output::csv_head(
            "granvdf vdf_h.csv: the horizontal VDF in the statistics window (v_x and v_y of every sphere\nat every sample), scaled: c = v / sqrt(<v_x^2>). Logarithmic bins; the density integrates to\nthe share of samples inside the bins (1 minus summary.json's vdf_h_below_first_bin for spheres\nat rest below the smallest |c|).",
            &[
                ("c_lo", "lower edge of the bin in c (dimensionless)"),
                ("c_hi", "upper edge of the bin in c"),
                ("c", "centre of the bin"),
                ("density", "samples in the bin / (all samples x bin width): probability density of c"),
                ("count", "samples in the bin"),
            ],
        );
        for r in self.hist_h.scaled_rows(scale) {
            s.push_str(&format!(
                "{:.6e},{:.6e},{:.6e},{:.6e},{}\n",
                r[0], r[1], r[2], r[3], r[4]
            ));
        }
        write_atomic(&dir.join("vdf_h.csv"), s.as_bytes())?;
        let mut s = crate::output::csv_head(
            "granvdf vdf_z.csv: the vertical VDF in the statistics window, unscaled; the density\nintegrates to the share of samples inside the range.",
            &[
                ("vz_lo", "lower edge of the bin, sqrt(g d)"),
                ("vz_hi", "upper edge of the bin, sqrt(g d)"),
                ("density", "samples in the bin / (all samples x bin width), 1/sqrt(g d)"),
                ("count", "samples in the bin"),
            ],
        );
        for r in self.hist_z.rows() {
            s.push_str(&format!("{:.4},{:.4},{:.6e},{}\n", r[0], r[1], r[2], r[3]));
        }
        write_atomic(&dir.join("vdf_z.csv"), s.as_bytes())?;
        let mut s = crate::output::csv_head(
            "granvdf cycles.csv: statistics per block (a drive cycle; 2 time units when the box is still),\npooled over the samples in the block; the jackknife errors of summary.json are over these blocks.",
            &[
                ("block", "block index from t = 0"),
                ("t_start", "start of the block, sqrt(d/g)"),
                ("temperature", "T = m <v_x^2> (x and y pooled), m g d"),
                ("flatness", "K = <v_x^4>/<v_x^2>^2 (x and y pooled)"),
                ("speed_flatness", "<|v|^4>/<|v|^2>^2 of the horizontal speed"),
                ("moving_fraction", "share of spheres with |v_h| above the rest threshold"),
                ("temperature_z", "m <v_z^2>, m g d"),
                ("in_window", "1 if the block is in the statistics window"),
                ("flatness_moving", "K of the moving spheres only"),
                ("flatness_scaled", "mean over the block's snapshots of their own K"),
                ("flatness_radial", "radial-profile K_r = <c^3><c^-1>/<c>^2, bins of 0.1 in c"),
            ],
        );
        let fb = self.first_window_block.unwrap_or(usize::MAX);
        for (b, x) in self.blocks(fold).iter().enumerate() {
            if x.n > 0.0 {
                s.push_str(&format!(
                    "{b},{:.4},{:.6e},{:.5},{:.5},{:.4},{:.6e},{},{:.5},{:.5},{:.5}\n",
                    b as Real * self.block,
                    x.temperature(),
                    x.flatness(),
                    x.speed_flatness(),
                    x.moving_fraction(),
                    x.temperature_z(),
                    (b >= fb) as u8,
                    x.flatness_moving(),
                    x.flatness_scaled(),
                    x.flatness_radial(1)
                ));
            }
        }
        write_atomic(&dir.join("cycles.csv"), s.as_bytes())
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
