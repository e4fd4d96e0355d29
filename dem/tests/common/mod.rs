//! Shared set-up for the DEM validation tests: an open box without drive and gravity.
#![allow(dead_code)]

use granvdf_dem::*;

/// A 20 x 20 box, open top, no drive, the letter's contact law everywhere, gravity `g`.
pub fn config(g: f64, p: ContactParams, scheme: Scheme, dt: f64) -> SystemConfig {
    SystemConfig {
        dt,
        scheme,
        gravity: g,
        container: Container {
            lx: 20.0,
            ly: 20.0,
            height: None,
            drive: Drive::none(),
        },
        families: Families::uniform(p),
        skin: 0.1,
        spatial_sort: true,
    }
}

pub fn sphere(x: V3, v: V3) -> Sphere {
    Sphere {
        x,
        v,
        w: V3::ZERO,
        d: 1.0,
    }
}

/// Time at which a sampled signal s(t_k) first crosses zero upwards after index `from`, linearly
/// interpolated, and the index just after.
pub fn crossing(t: &[f64], s: &[f64], from: usize, up: bool) -> Option<(f64, usize)> {
    for k in from.max(1)..s.len() {
        let (a, b) = (s[k - 1], s[k]);
        let hit = if up {
            a <= 0.0 && b > 0.0
        } else {
            a > 0.0 && b <= 0.0
        };
        if hit {
            return Some((t[k - 1] + (t[k] - t[k - 1]) * (-a) / (b - a), k));
        }
    }
    None
}

/// Runs until `t_end`, recording the time and a scalar of the system each step.
pub fn record(sys: &mut System, t_end: f64, f: impl Fn(&System) -> f64) -> (Vec<f64>, Vec<f64>) {
    let (mut t, mut s) = (vec![sys.time()], vec![f(sys)]);
    while sys.time() < t_end {
        sys.step();
        t.push(sys.time());
        s.push(f(sys));
    }
    (t, s)
}

/// Closed-form impulse integral of |F_n| over a head-on wall collision with the linear
/// spring-dashpot (beta = eta_n/2, w = sqrt(k_n - beta^2) for m = 1), impact speed v0.
pub fn wall_abs_impulse(p: &ContactParams, v0: f64) -> f64 {
    let beta = 0.5 * p.eta_n;
    let w = (p.kn - beta * beta).sqrt();
    let tc = std::f64::consts::PI / w;
    let n = 200_000;
    let h = tc / n as f64;
    let force = |t: f64| {
        let e = (-beta * t).exp();
        let delta = v0 / w * e * (w * t).sin();
        let ddelta = v0 * e * ((w * t).cos() - beta / w * (w * t).sin());
        p.kn * delta + p.eta_n * ddelta
    };
    // composite Simpson on |F|
    let mut s = force(0.0).abs() + force(tc).abs();
    for k in 1..n {
        s += if k % 2 == 1 { 4.0 } else { 2.0 } * force(k as f64 * h).abs();
    }
    s * h / 3.0
}
