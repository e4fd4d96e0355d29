//! The spatial structure of the bed in the horizontal plane, from frames of positions and
//! velocities (the letter's claims of a uniform, uncorrelated bed without flow, clusters or wall
//! layers): the pair correlation g(r) with the exact edge correction of a rectangle, the velocity
//! correlations against distance, the coarse-grained density against the Poisson value, the mean
//! flow, the profiles of density and temperature against the distance from the side walls, and
//! the largest cluster of near spheres. [`Structure`] takes the frames' means and hands each frame
//! to its parts, each in a file of its own: [`pairs`] (g(r), velocity correlations, clusters),
//! [`fields`] (density map and flow), [`walls`] (the wall profiles) and [`sk`] (S(k)).

use crate::Result;
use granvdf_dem::checkpoint::{Reader, Writer};
use granvdf_dem::run::Observer;
use granvdf_dem::{DemError, System, V3};
use serde::{Deserialize, Serialize};

/// What to measure and at which resolution.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StructureConfig {
    /// Box sides along x and y (the spheres in [0, lx] x [0, ly]), d.
    pub lx: f64,
    pub ly: f64,
    /// Largest distance of g(r) and the velocity correlations (at most half the shorter side), d.
    pub r_max: f64,
    /// Bin width in r, d.
    pub dr: f64,
    /// Cells per side of the coarse-grained density and momentum fields.
    pub cells: usize,
    /// Bin width of the wall profiles (distance to the nearest side wall), d.
    pub wall_bin: f64,
    /// Two spheres closer than this (centre to centre, horizontal) belong to one cluster, d.
    pub cluster_distance: f64,
    /// The centres keep this far from the side walls (a sphere's radius), d: the measurements
    /// are over the region [gap, lx - gap] x [gap, ly - gap] that the centres can reach.
    pub wall_gap: f64,
}

impl StructureConfig {
    /// The defaults for a box: r up to 20.5 d (the correlation decay's last shell, at 20 d; or
    /// half the shorter side), bins of 0.1 d, 8 x 8 cells, wall bins of 0.5 d, clusters of
    /// spheres within 1.1 d.
    pub fn for_box(lx: f64, ly: f64) -> StructureConfig {
        StructureConfig {
            lx,
            ly,
            r_max: (decay::FIT_TO as f64 + 0.5 * decay::SHELL).min(0.5 * (lx.min(ly) - 1.0)),
            dr: 0.1,
            cells: 8,
            wall_bin: 0.5,
            cluster_distance: 1.1,
            wall_gap: 0.5,
        }
    }

    /// The sides of the region the centres can reach.
    fn sides(&self) -> (f64, f64) {
        (self.lx - 2.0 * self.wall_gap, self.ly - 2.0 * self.wall_gap)
    }

    /// Refuses sizes that cannot be measured, by name.
    pub fn validate(&self) -> Result {
        let pos = |name: &str, v: f64| -> Result {
            if !(v > 0.0 && v.is_finite()) {
                return Err(format!("{name} = {v} is out of range: must be > 0").into());
            }
            Ok(())
        };
        pos("lx", self.lx)?;
        pos("ly", self.ly)?;
        pos("--r-max", self.r_max)?;
        pos("--dr", self.dr)?;
        pos("wall_bin", self.wall_bin)?;
        pos("cluster_distance", self.cluster_distance)?;
        let (ax, ay) = self.sides();
        if !(self.wall_gap >= 0.0 && ax > 0.0 && ay > 0.0) {
            return Err(format!(
                "wall_gap = {} is out of range: must be >= 0 and below half the shorter side",
                self.wall_gap
            )
            .into());
        }
        if self.r_max > 0.5 * ax.min(ay) {
            return Err(format!(
                "--r-max = {} is out of range: at most half the shorter side of the region the centres reach ({})",
                self.r_max,
                0.5 * ax.min(ay)
            )
            .into());
        }
        if !(1..=1000).contains(&self.cells) {
            return Err(format!("--cells = {} is out of range: 1 to 1000", self.cells).into());
        }
        Ok(())
    }

    fn bins(&self) -> usize {
        (self.r_max / self.dr).ceil() as usize
    }
}

/// The isotropised set covariance of the rectangle: the mean area of the box that a copy shifted
/// by r in a random direction shares with it, A(r) = lx ly - (2 r / pi)(lx + ly) + r^2 / pi
/// (r at most the shorter side). Uniform points give pairs at r with density proportional to
/// 2 pi r A(r): the edge correction of g(r).
pub fn set_covariance(lx: f64, ly: f64, r: f64) -> f64 {
    lx * ly - 2.0 * r * (lx + ly) / std::f64::consts::PI + r * r / std::f64::consts::PI
}

pub mod decay;
pub mod fields;
pub mod pairs;
pub mod profile;
pub mod sk;
pub mod walls;

pub use decay::{CorrelationDecay, Decay, Quantity};
pub use fields::{FieldReport, Fields};
pub use pairs::{CorrBin, PairReport, Pairs};
pub use sk::{SkBin, StructureFactor, SK_MODES};
pub use walls::{WallBin, WallReport, Walls};

/// The mean of `v` (0 for none).
fn mean(v: &[f64]) -> f64 {
    v.iter().sum::<f64>() / v.len().max(1) as f64
}

/// Sums over frames: the frames' means here, the rest by what it measures (the pairs, the
/// coarse fields, the wall profiles, the structure factor).
#[derive(Clone, Debug)]
pub struct Structure {
    cfg: StructureConfig,
    frames: u64,
    spheres: usize,
    /// Sum over frames of the horizontal <|v|^2> and of the mean velocity.
    v2: f64,
    mean_v: [f64; 2],
    pairs: Pairs,
    fields: Fields,
    walls: Walls,
    sk: StructureFactor,
}

impl Structure {
    pub fn new(cfg: StructureConfig) -> Result<Structure> {
        cfg.validate()?;
        Ok(Structure {
            frames: 0,
            spheres: 0,
            v2: 0.0,
            mean_v: [0.0; 2],
            pairs: Pairs::new(&cfg),
            fields: Fields::new(&cfg),
            walls: Walls::new(&cfg),
            sk: StructureFactor::new(),
            cfg,
        })
    }

    /// Adds a frame (horizontal components used; positions inside the box).
    pub fn add(&mut self, x: &[V3], v: &[V3]) {
        let n = x.len();
        let c = &self.cfg;
        let (lx, ly) = c.sides();
        let g0 = c.wall_gap;
        let x: Vec<V3> = x.iter().map(|p| V3::new(p.x - g0, p.y - g0, p.z)).collect();
        self.frames += 1;
        self.spheres = n;
        self.sk.add(&x, lx, ly);
        // frame means: the flow, and <|v|^2>
        let (mut mx, mut my, mut v2) = (0.0, 0.0, 0.0);
        for p in v {
            mx += p.x;
            my += p.y;
            v2 += p.x * p.x + p.y * p.y;
        }
        let nf = n.max(1) as f64;
        self.mean_v[0] += mx / nf;
        self.mean_v[1] += my / nf;
        self.v2 += v2 / nf;
        self.pairs.add(c, &x, v);
        self.fields.add(c, &x, v, (mx / nf, my / nf));
        self.walls.add(c, &x, v);
    }

    /// Frames added.
    pub fn frames(&self) -> u64 {
        self.frames
    }

    /// The report over the frames added.
    pub fn report(&self) -> StructureReport {
        let c = &self.cfg;
        let (lx, ly) = c.sides();
        let f = self.frames.max(1) as f64;
        let v2 = self.v2 / f;
        let pairs = self.pairs.report(c, v2);
        let fields = self.fields.report(f);
        let walls = self.walls.report(c, v2);
        let sk = self.sk.report(lx, ly, f);
        StructureReport {
            density_map: fields.density_map,
            s_k_min: sk.first().map_or(f64::NAN, |b| b.s),
            structure_factor: sk,
            frames: self.frames,
            spheres: self.spheres,
            mean_flow: [self.mean_v[0] / f, self.mean_v[1] / f],
            mean_flow_over_thermal: (self.mean_v[0].powi(2) + self.mean_v[1].powi(2)).sqrt()
                / f
                / v2.sqrt(),
            cell_flow_rms_over_thermal: fields.cell_flow_rms / v2.sqrt(),
            density_variance_ratio: fields.density_variance_ratio,
            largest_cluster_fraction: pairs.largest_cluster_fraction,
            velocity_correlation_length: pairs.velocity_correlation_length,
            wall_layer_width: walls.wall_layer_width,
            correlation_decay: None,
            bins: pairs.bins,
            walls: walls.walls,
            config: self.cfg.clone(),
        }
    }
}

/// The structure of one block of frames (a row of structure_series.csv).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SeriesRow {
    pub block: usize,
    /// Start of the block, sqrt(d/g).
    pub t_start: f64,
    pub frames: u64,
    pub density_variance_ratio: f64,
    pub mean_flow_over_thermal: f64,
    pub cell_flow_rms_over_thermal: f64,
    pub largest_cluster_fraction: f64,
    /// NaN: not within r_max.
    pub velocity_correlation_length: f64,
    /// The block's decay lengths of the velocity and density correlations (shells weighted by
    /// their pairs; the density's against uniform spheres, as a block's few frames hold no mean
    /// profile of their own), and the velocity correlation at 5 d (NaN: not fitted or beyond
    /// r_max).
    pub velocity_decay_length: f64,
    pub density_decay_length: f64,
    pub velocity_at_5: f64,
    /// The largest g(r) over the bins of at least 100 pairs (the contact peak of a dense bed).
    pub g_peak: f64,
    /// S(k) at the smallest k (above 1: density fluctuations on the scale of the box).
    pub s_k_min: f64,
    /// The block's density map (see [`StructureReport::density_map`]) and its cells per side:
    /// drawn, not tabulated (structure_series.csv has the scalars).
    #[serde(skip)]
    pub density_map: Vec<f64>,
    #[serde(skip)]
    pub cells: usize,
}

impl SeriesRow {
    /// The row of block `b` (index `block`, starting at `t_start`).
    pub fn of(block: usize, t_start: f64, b: &Structure) -> SeriesRow {
        let r = b.report();
        let [(velocity_decay_length, velocity_at_5), (density_decay_length, _)] =
            decay::of_block(b);
        SeriesRow {
            velocity_decay_length,
            density_decay_length,
            velocity_at_5,
            block,
            t_start,
            frames: r.frames,
            density_variance_ratio: r.density_variance_ratio,
            mean_flow_over_thermal: r.mean_flow_over_thermal,
            cell_flow_rms_over_thermal: r.cell_flow_rms_over_thermal,
            largest_cluster_fraction: r.largest_cluster_fraction,
            velocity_correlation_length: r.velocity_correlation_length.unwrap_or(f64::NAN),
            g_peak: r
                .bins
                .iter()
                .filter(|b| b.pairs >= 100)
                .map(|b| b.g)
                .fold(f64::NAN, f64::max),
            s_k_min: r.s_k_min,
            density_map: r.density_map.clone(),
            cells: r.config.cells,
        }
    }
}

/// What `granvdf structure` reports.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StructureReport {
    pub frames: u64,
    pub spheres: usize,
    /// Mean horizontal velocity, sqrt(g d), and its size against the thermal speed sqrt(<|v|^2>).
    pub mean_flow: [f64; 2],
    pub mean_flow_over_thermal: f64,
    /// rms of the cells' mean velocity (about the mean flow) against the thermal speed.
    pub cell_flow_rms_over_thermal: f64,
    /// Variance of the cell counts / their mean (1 for independent uniform positions).
    pub density_variance_ratio: f64,
    /// The largest cluster of spheres within cluster_distance, as a fraction of all.
    pub largest_cluster_fraction: f64,
    /// Where <v.v>(r)/<v^2> first falls below 1/e, d (None: not within r_max).
    pub velocity_correlation_length: Option<f64>,
    /// Width of the layer next to the side walls whose density or T is off by more than 20 %, d.
    pub wall_layer_width: f64,
    /// The decay of the velocity and density correlations over 1-20 d with errors over the
    /// window's blocks (None: fewer than three blocks, or a report of frames without blocks).
    pub correlation_decay: Option<CorrelationDecay>,
    pub bins: Vec<CorrBin>,
    pub walls: Vec<WallBin>,
    /// S(k) = <|rho_k|^2> / N at the smallest wavenumbers of the region (1 for independent
    /// positions; above 1 where the spheres cluster on the scale 2 pi / k).
    pub structure_factor: Vec<SkBin>,
    /// S at the smallest k (2 pi over the longer side).
    pub s_k_min: f64,
    /// Each cell's mean count over the mean count (cells x cells, x fastest, from the low corner).
    pub density_map: Vec<f64>,
    pub config: StructureConfig,
}

/// Writes a vector of f64 for a checkpoint (its length first).
fn save_vec(w: &mut Writer, v: &[f64]) {
    w.u64(v.len() as u64);
    v.iter().for_each(|&x| w.f64(x));
}

/// Reads what [`save_vec`] wrote.
fn restore_vec(r: &mut Reader) -> std::result::Result<Vec<f64>, DemError> {
    r.f64_vec()
}

/// [`restore_vec`] of a vector whose length the settings fix (bins of r, k or the cell grid).
fn restore_vec_of(
    r: &mut Reader,
    len: usize,
    what: &str,
) -> std::result::Result<Vec<f64>, DemError> {
    let v = r.f64_vec()?;
    if v.len() != len {
        return Err(DemError::Checkpoint(format!(
            "{} {what} where the settings give {len}: the file is damaged, or was written with other structure settings (r_max, dr, cells; before 2026-12-24 the default r_max was 10 d, now 20.5 d)",
            v.len()
        )));
    }
    Ok(v)
}

impl Structure {
    /// Appends the sums to a checkpoint (the settings are the scene's, not saved), in the order
    /// of the parts' fields that the checkpoint format fixes.
    pub fn save(&self, w: &mut Writer) {
        let (p, f, wl) = (&self.pairs, &self.fields, &self.walls);
        w.u64(self.frames);
        w.f64(p.pair_norm);
        for v in [&p.pairs, &p.vv, &p.vl, &p.vt] {
            save_vec(w, v);
        }
        w.f64(self.v2);
        w.f64(self.mean_v[0]);
        w.f64(self.mean_v[1]);
        for v in [
            &f.density_ratio,
            &f.flow_rms,
            &wl.wall_n,
            &wl.wall_v2,
            &p.largest_cluster,
        ] {
            save_vec(w, v);
        }
        w.u64(self.spheres as u64);
        save_vec(w, &self.sk.sk);
        save_vec(w, &f.cell_density);
    }

    /// Restores what [`Structure::save`] wrote.
    pub fn restore(&mut self, r: &mut Reader) -> std::result::Result<(), DemError> {
        let (p, f, wl) = (&mut self.pairs, &mut self.fields, &mut self.walls);
        self.frames = r.u64()?;
        p.pair_norm = r.f64()?;
        p.pairs = restore_vec_of(r, p.pairs.len(), "pair distance bins")?;
        p.vv = restore_vec_of(r, p.vv.len(), "correlation bins")?;
        p.vl = restore_vec_of(r, p.vl.len(), "correlation bins")?;
        p.vt = restore_vec_of(r, p.vt.len(), "correlation bins")?;
        self.v2 = r.f64()?;
        self.mean_v = [r.f64()?, r.f64()?];
        f.density_ratio = restore_vec(r)?;
        f.flow_rms = restore_vec(r)?;
        wl.wall_n = restore_vec_of(r, wl.wall_n.len(), "wall profile bins")?;
        wl.wall_v2 = restore_vec_of(r, wl.wall_v2.len(), "wall profile bins")?;
        p.largest_cluster = restore_vec(r)?;
        self.spheres = r.u64()? as usize;
        self.sk.sk = restore_vec_of(r, self.sk.sk.len(), "S(k) bins")?;
        f.cell_density = restore_vec_of(r, f.cell_density.len(), "density cells")?;
        Ok(())
    }
}

/// The structure of a run's frames, fed in time order: over the statistics window, and block by
/// block (a drive cycle; 2 time units when the box is still) over the whole run, free cooling
/// included. A dump's frames feed it after the run, a run's samples during it.
#[derive(Clone, Debug)]
pub struct StructureStream {
    cfg: StructureConfig,
    window: Structure,
    /// Cross-frame pairs of the window, the reference of its density correlation.
    cross: profile::CrossFrames,
    blocks: Vec<Structure>,
    /// The window [t0, t1] and the block length (time units).
    t0: f64,
    t1: f64,
    block: f64,
}

impl StructureStream {
    pub fn new(cfg: StructureConfig, t0: f64, t1: f64, block: f64) -> Result<StructureStream> {
        Ok(StructureStream {
            window: Structure::new(cfg.clone())?,
            // frames a quarter of the window apart (5 blocks when it has no end)
            cross: profile::CrossFrames::new(
                &cfg,
                if (t1 - t0).is_finite() {
                    0.25 * (t1 - t0)
                } else {
                    5.0 * block
                },
            ),
            cfg,
            blocks: Vec::new(),
            t0,
            t1,
            block,
        })
    }

    /// Adds the frame of time `t`.
    pub fn add(&mut self, t: f64, x: &[V3], v: &[V3]) -> Result {
        if crate::analysis::within((self.t0, self.t1), t) {
            self.window.add(x, v);
            self.cross.add(&self.cfg, t, x);
        }
        let k = crate::analysis::block_index(t, self.block);
        while self.blocks.len() <= k {
            self.blocks.push(Structure::new(self.cfg.clone())?);
        }
        self.blocks[k].add(x, v);
        Ok(())
    }

    /// The window's report (None when no frame fell in it) and the series of the blocks that
    /// hold frames.
    pub fn finish(&self) -> (Option<StructureReport>, Vec<SeriesRow>) {
        let series = self
            .blocks
            .iter()
            .enumerate()
            .filter(|(_, b)| b.frames() > 0)
            .map(|(k, b)| SeriesRow::of(k, k as f64 * self.block, b))
            .collect();
        // the window's blocks: those starting within [t0, t1]
        let in_window: Vec<&Structure> = self
            .blocks
            .iter()
            .enumerate()
            .filter(|(k, _)| crate::analysis::within((self.t0, self.t1), *k as f64 * self.block))
            .map(|(_, b)| b)
            .collect();
        let rep = (self.window.frames() > 0).then(|| StructureReport {
            correlation_decay: decay::of_blocks(
                &in_window,
                self.cross
                    .factors(&self.cfg, decay::shells_within(&self.cfg))
                    .as_deref(),
            ),
            ..self.window.report()
        });
        (rep, series)
    }

    fn save(&self, w: &mut Writer) {
        self.window.save(w);
        w.u64(self.blocks.len() as u64);
        self.blocks.iter().for_each(|b| b.save(w));
        self.cross.save(w);
    }

    fn restore(&mut self, r: &mut Reader) -> std::result::Result<(), DemError> {
        self.window.restore(r)?;
        let n = r.count(8 * 16)?;
        self.blocks = (0..n)
            .map(|_| {
                let mut b = Structure::new(self.cfg.clone())
                    .map_err(|e| DemError::Checkpoint(e.to_string()))?;
                b.restore(r).map(|_| b)
            })
            .collect::<std::result::Result<_, _>>()?;
        self.cross.restore(r)?;
        Ok(())
    }
}

/// The structure streamed during a run (`output.structure_interval`): no dump needed, kept in
/// the checkpoints, so a resumed run gives the same bytes as an uninterrupted one.
pub struct StructureObserver {
    stream: StructureStream,
    interval: u64,
    result: Option<(Option<StructureReport>, Vec<SeriesRow>)>,
}

impl StructureObserver {
    /// Every `interval` steps, with the window and block of the run's measurements.
    pub fn new(
        cfg: StructureConfig,
        m: &crate::analysis::MeasureConfig,
        interval: u64,
    ) -> Result<StructureObserver> {
        Ok(StructureObserver {
            stream: StructureStream::new(cfg, m.t_measure, f64::INFINITY, m.block)?,
            interval: interval.max(1),
            result: None,
        })
    }

    /// The window's report and the block series, once the run has finished.
    pub fn result(&self) -> Option<&(Option<StructureReport>, Vec<SeriesRow>)> {
        self.result.as_ref()
    }
}

impl Observer for StructureObserver {
    fn name(&self) -> &'static str {
        "structure"
    }
    fn interval(&self) -> u64 {
        self.interval
    }
    fn observe(&mut self, sys: &System) -> std::result::Result<(), DemError> {
        let (mut x, mut v) = (Vec::with_capacity(sys.len()), Vec::with_capacity(sys.len()));
        sys.for_each_sphere(|_, xi, vi, _, _| {
            x.push(xi);
            v.push(vi);
        });
        self.stream
            .add(sys.time(), &x, &v)
            .map_err(|e| DemError::Invalid(format!("structure: {e}")))
    }
    fn save(&mut self, w: &mut Writer) -> std::result::Result<(), DemError> {
        self.stream.save(w);
        Ok(())
    }
    fn restore(&mut self, r: &mut Reader) -> std::result::Result<(), DemError> {
        self.stream.restore(r)
    }
    fn finish(&mut self, _sys: &System) -> std::result::Result<(), DemError> {
        self.result = Some(self.stream.finish());
        Ok(())
    }
}

#[cfg(test)]
mod tests;
