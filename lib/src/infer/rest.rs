//! The spheres at rest: a bed whose spheres stop (speed at or below a threshold, in the frames
//! of the dump) and are launched again by collisions or the lid has an atom at u = 0 that no
//! speed-only diffusion holds. Measured per sphere series: the fraction of sphere-frames at rest,
//! the launches (rest -> moving between frames) per unit resting time, the mean length of the
//! rest episodes that start and end inside the window, the speeds launches reach in one frame,
//! and the rate at which moving spheres stop, by their speed in the frame before.
//!
//! ```
//! use granvdf::infer::rest::rest;
//! // one sphere in 1D: rest, move, rest, rest, move (frames every 0.1)
//! let v = [0.0, 0.5, 0.0, 0.01, 0.7];
//! let r = rest(&v, 5, 1, 1, 0.1, 0.05, &[0.0, 1.0])?;
//! assert_eq!(r.launches, 2);
//! // stops: from 0.5 and from 0.7 (the last frame has no next): one in two moving frames
//! assert_eq!((r.stops[0].frames, r.stops[0].stops), (1, 1));
//! assert!((r.fraction - 0.6).abs() < 1e-12);
//! assert!((r.episode_mean - 0.2).abs() < 1e-12); // the one episode inside: two frames
//! # Ok::<(), granvdf::Error>(())
//! ```

use crate::Result;
use serde::Serialize;

/// What the rest episodes show.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Rest {
    /// Speed at or below which a sphere is at rest, \[u\].
    pub threshold: f64,
    /// Share of sphere-frames at rest.
    pub fraction: f64,
    /// Launches seen, and launches per unit time at rest (1/\[t\]; NaN without rest).
    pub launches: u64,
    pub launch_rate: f64,
    /// Mean duration of the rest episodes wholly inside the window (\[t\]; NaN if none), and how
    /// many there were.
    pub episode_mean: f64,
    pub episodes: u64,
    /// Quartiles and mean of the speed one frame after a launch, \[u\] (NaN without launches).
    pub launch_speed: [f64; 3],
    pub launch_speed_mean: f64,
    /// The stopping rate by speed: moving frames followed by a frame at rest.
    pub stops: Vec<StopBin>,
    /// Every launch speed, sorted (the launch law of a resting model; not written out).
    #[serde(skip)]
    pub launch_speeds: Vec<f64>,
}

/// Stops of the moving frames whose speed lies in [s_lo, s_hi).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct StopBin {
    pub s_lo: f64,
    pub s_hi: f64,
    /// Moving sphere-frames in the bin with a next frame, and how many of those stop in it.
    pub frames: u64,
    pub stops: u64,
    /// Stops per unit moving time at this speed, 1/\[t\] (NaN without frames).
    pub rate: f64,
}

/// The rest episodes of velocities `v` (frames x particles x dim) sampled every `dt`, and the
/// stops by speed in the bins of `edges` (increasing).
pub fn rest(
    v: &[f64],
    frames: usize,
    particles: usize,
    dim: usize,
    dt: f64,
    threshold: f64,
    edges: &[f64],
) -> Result<Rest> {
    if v.len() != frames * particles * dim || dim == 0 || frames == 0 {
        return Err(format!(
            "velocities: {} numbers for {frames} frames x {particles} particles x {dim} components",
            v.len()
        )
        .into());
    }
    if !(threshold >= 0.0 && threshold.is_finite()) {
        return Err(format!("rest threshold = {threshold} is out of range: must be >= 0").into());
    }
    let speed = |f: usize, p: usize| -> f64 {
        let o = (f * particles + p) * dim;
        v[o..o + dim].iter().map(|x| x * x).sum::<f64>().sqrt()
    };
    let (mut at_rest, mut launches, mut episodes, mut episode_frames) = (0u64, 0u64, 0u64, 0u64);
    if edges.len() < 2 || edges.windows(2).any(|w| !(w[1] > w[0])) {
        return Err("rest: the stop bins' edges must increase, two or more".into());
    }
    let nb = edges.len() - 1;
    let (mut moving, mut stopped) = (vec![0u64; nb], vec![0u64; nb]);
    let mut sizes = Vec::new();
    for p in 0..particles {
        for f in 0..frames.saturating_sub(1) {
            let s = speed(f, p);
            let b = edges.partition_point(|&e| e <= s);
            if s <= threshold || b == 0 || b > nb {
                continue;
            }
            moving[b - 1] += 1;
            if speed(f + 1, p) <= threshold {
                stopped[b - 1] += 1;
            }
        }
        // the frame where the current episode began, if it began inside the window
        let mut start: Option<usize> = None;
        let mut resting = false;
        for f in 0..frames {
            let s = speed(f, p);
            let now = s <= threshold;
            if now {
                at_rest += 1;
                if !resting {
                    start = (f > 0).then_some(f);
                }
            } else if resting {
                launches += 1;
                sizes.push(s);
                if let Some(b) = start {
                    episodes += 1;
                    episode_frames += (f - b) as u64;
                }
            }
            resting = now;
        }
    }
    let total = (frames * particles) as f64;
    let rest_time = at_rest as f64 * dt;
    sizes.sort_by(f64::total_cmp);
    let q = |x: f64| {
        if sizes.is_empty() {
            f64::NAN
        } else {
            sizes[((sizes.len() - 1) as f64 * x).round() as usize]
        }
    };
    Ok(Rest {
        threshold,
        fraction: at_rest as f64 / total,
        launches,
        launch_rate: if at_rest > 0 {
            launches as f64 / rest_time
        } else {
            f64::NAN
        },
        episode_mean: if episodes > 0 {
            episode_frames as f64 * dt / episodes as f64
        } else {
            f64::NAN
        },
        episodes,
        launch_speed: [q(0.25), q(0.5), q(0.75)],
        launch_speed_mean: if sizes.is_empty() {
            f64::NAN
        } else {
            sizes.iter().sum::<f64>() / sizes.len() as f64
        },
        stops: (0..nb)
            .map(|b| StopBin {
                s_lo: edges[b],
                s_hi: edges[b + 1],
                frames: moving[b],
                stops: stopped[b],
                rate: if moving[b] > 0 {
                    stopped[b] as f64 / (moving[b] as f64 * dt)
                } else {
                    f64::NAN
                },
            })
            .collect(),
        launch_speeds: sizes,
    })
}
