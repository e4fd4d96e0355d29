//! The reference of g(r) beyond the mean profile: pairs of two different spheres in two frames
//! far apart in time. Independent spheres that follow the window's mean density put pairs at r
//! in that proportion, so the layers at the side walls and the pockets of a lid that hold
//! resting spheres, which shift g(r) - 1 against uniform spheres by a few per cent at every
//! distance, are not taken for a correlation. A sphere is never paired with itself: its own
//! positions at two times are close (a resting sphere's the same), and the mean map's product,
//! which holds them, puts a spurious dip of 3-6 % at 2-5 d into a dilute bed with resting
//! spheres. Each frame is paired with the first frame at least `lag` older (a quarter of the
//! window), kept in a queue, so that every frame is a reference once and the reference's own
//! noise averages out as the frames' does. What is left within a sphere's displacement over the
//! lag (a few d in a dense bed): the spheres that were next to a sphere's earlier position and
//! are not there at the later one, a memory that no one window can separate from h(r).

use super::StructureConfig;
use granvdf_dem::V3;

/// Cross-frame pairs by distance bin.
#[derive(Clone, Debug)]
pub struct CrossFrames {
    /// Least time between the frames paired (time units).
    lag: f64,
    /// The frames not yet paired, oldest first: time and positions in the centres' box.
    queue: std::collections::VecDeque<(f64, Vec<[f64; 2]>)>,
    /// Pairs (i in a frame, j != i in the reference) per distance bin of the structure, and
    /// the sum over frames of N (N - 1), the pairs there are.
    pub(super) cross: Vec<f64>,
    pub(super) norm: f64,
}

impl CrossFrames {
    /// Empty sums in the distance bins of `cfg`, each frame paired with the first at least
    /// `lag` older.
    pub fn new(cfg: &StructureConfig, lag: f64) -> CrossFrames {
        CrossFrames {
            lag,
            queue: std::collections::VecDeque::new(),
            cross: vec![0.0; cfg.bins()],
            norm: 0.0,
        }
    }

    /// Adds the frame of time `t` (positions in the box, as [`super::Structure::add`] takes
    /// them): its pairs with the oldest queued frame if that is at least `lag` older (which then
    /// leaves the queue), and it joins the queue.
    pub fn add(&mut self, c: &StructureConfig, t: f64, x: &[V3]) {
        let g = c.wall_gap;
        let p: Vec<[f64; 2]> = x.iter().map(|q| [q.x - g, q.y - g]).collect();
        let slack = 1e-9 * self.lag.max(1.0);
        if self
            .queue
            .front()
            .is_some_and(|(t0, _)| t - t0 >= self.lag - slack)
        {
            if let Some((_, old)) = self.queue.pop_front() {
                if old.len() == p.len() {
                    self.pairs(c, &p, &old);
                }
            }
        }
        self.queue.push_back((t, p));
    }

    /// The pairs of `p` with the frame `reference` within r_max (never a sphere with itself),
    /// by cells of r_max.
    fn pairs(&mut self, c: &StructureConfig, p: &[[f64; 2]], reference: &[[f64; 2]]) {
        let n = p.len();
        self.norm += n as f64 * (n as f64 - 1.0);
        let (lx, ly) = c.sides();
        let h = c.r_max;
        let (nx, ny) = (
            ((lx / h).ceil() as usize).max(1),
            ((ly / h).ceil() as usize).max(1),
        );
        let cell = |q: &[f64; 2]| {
            (
                ((q[0] / h).max(0.0) as usize).min(nx - 1),
                ((q[1] / h).max(0.0) as usize).min(ny - 1),
            )
        };
        // the reference's spheres by cell
        let mut start = vec![0usize; nx * ny + 1];
        for q in reference {
            let (i, j) = cell(q);
            start[j * nx + i + 1] += 1;
        }
        for k in 0..nx * ny {
            start[k + 1] += start[k];
        }
        let mut fill = start.clone();
        let mut members = vec![0usize; reference.len()];
        for (b, q) in reference.iter().enumerate() {
            let (i, j) = cell(q);
            members[fill[j * nx + i]] = b;
            fill[j * nx + i] += 1;
        }
        let r2max = c.r_max * c.r_max;
        let bins = self.cross.len();
        for (a, q) in p.iter().enumerate() {
            let (i, j) = cell(q);
            for cj in j.saturating_sub(1)..=(j + 1).min(ny - 1) {
                for ci in i.saturating_sub(1)..=(i + 1).min(nx - 1) {
                    let k = cj * nx + ci;
                    for &b in &members[start[k]..start[k + 1]] {
                        if b == a {
                            continue;
                        }
                        let o = &reference[b];
                        let d2 = (o[0] - q[0]).powi(2) + (o[1] - q[1]).powi(2);
                        if d2 < r2max {
                            let bin = ((d2.sqrt() / c.dr) as usize).min(bins - 1);
                            self.cross[bin] += 1.0;
                        }
                    }
                }
            }
        }
    }

    /// Per shell of [`super::decay::SHELL`] (centres 1..=`shells`, a fine bin in the shell of
    /// its centre), the share of cross-frame pairs in it over the share uniform spheres put there
    /// (2 pi r dr A(r) / area^2, as g(r) takes it); None before any frame was paired.
    pub fn factors(&self, c: &StructureConfig, shells: usize) -> Option<Vec<f64>> {
        if self.norm <= 0.0 {
            return None;
        }
        let (mut got, mut uniform) = (vec![0.0; shells], vec![0.0; shells]);
        for k in 0..self.cross.len() {
            let (lo, hi) = super::pairs::Pairs::bin_bounds(c, k);
            let shell = (0.5 * (lo + hi) / super::decay::SHELL + 0.5).floor() as usize;
            if shell == 0 || shell > shells {
                continue;
            }
            got[shell - 1] += self.cross[k] / self.norm;
            uniform[shell - 1] += super::pairs::Pairs::uniform_share(c, k);
        }
        Some(
            got.iter()
                .zip(&uniform)
                .map(|(&a, &b)| if a > 0.0 && b > 0.0 { a / b } else { 1.0 })
                .collect(),
        )
    }

    /// Appends the state to a checkpoint.
    pub(super) fn save(&self, w: &mut granvdf_dem::checkpoint::Writer) {
        w.f64(self.norm);
        super::save_vec(w, &self.cross);
        w.u64(self.queue.len() as u64);
        for (t, p) in &self.queue {
            w.f64(*t);
            let flat: Vec<f64> = p.iter().flatten().copied().collect();
            super::save_vec(w, &flat);
        }
    }

    /// Restores what [`CrossFrames::save`] wrote.
    pub(super) fn restore(
        &mut self,
        r: &mut granvdf_dem::checkpoint::Reader,
    ) -> Result<(), granvdf_dem::DemError> {
        self.norm = r.f64()?;
        self.cross = super::restore_vec_of(r, self.cross.len(), "cross-frame distance bins")?;
        let n = r.count(16)?;
        self.queue.clear();
        for _ in 0..n {
            let t = r.f64()?;
            let flat = super::restore_vec(r)?;
            self.queue
                .push_back((t, flat.chunks_exact(2).map(|q| [q[0], q[1]]).collect()));
        }
        Ok(())
    }
}
