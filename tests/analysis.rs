//! The measurement pipeline gets known distributions right: Gaussian, Laplace, and spheres at rest.

mod common;
use common::tmp;

use granvdf::analysis::{Measure, MeasureConfig, MeasureReport};
use granvdf_dem::V3;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Exp, Normal};

/// The measurement of 100 time units of a still box in blocks of 2, all in the window.
fn still_box() -> MeasureConfig {
    MeasureConfig::still_box(0.0, 100.0)
}

fn feed(draw: &mut dyn FnMut() -> f64, dir: &std::path::Path) -> MeasureReport {
    let cfg = still_box();
    let mut m = Measure::new(cfg, 1, dir).unwrap();
    let n = 500;
    let mut x = vec![V3::ZERO; n];
    for k in 0..=200 {
        let t = k as f64 * 0.5;
        let v: Vec<V3> = (0..n).map(|_| V3::new(draw(), draw(), draw())).collect();
        for (p, q) in x.iter_mut().zip(&v) {
            *p += *q * 0.5;
        }
        m.sample(t, &x, &v, &vec![1.0; n]).unwrap();
    }
    m.finish_outputs().unwrap()
}

#[test]
fn gaussian_velocities_give_flatness_three_and_a_normalised_scaled_vdf() {
    let d = tmp("gauss");
    let mut r = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(3);
    let g = Normal::new(0.0, 0.8).unwrap();
    let rep = feed(&mut || g.sample(&mut r), &d);
    let (k, e) = (rep.flatness, rep.flatness_err);
    // SE of K for a Gaussian: sqrt(24 / n) with n = 2 * 500 * 201 components
    let se = (24.0f64 / (2.0 * 500.0 * 201.0)).sqrt();
    assert!((k - 3.0).abs() < 4.0 * se, "K = {k}");
    assert!((e / se - 1.0).abs() < 0.4, "jackknife error {e} vs {se}");
    assert!((rep.temperature - 0.64).abs() < 4.0 * 0.64 * (2.0f64 / 201_000.0).sqrt());
    assert!((rep.speed_flatness - 2.0).abs() < 0.03);
    // v_x alone: half the components, SE sqrt(24 / (n/2))
    assert!(
        (rep.flatness_x - 3.0).abs() < 4.0 * se * 2f64.sqrt(),
        "K_x = {}",
        rep.flatness_x
    );
    let csv = std::fs::read_to_string(d.join("vdf_h.csv")).unwrap();
    let rows: Vec<Vec<f64>> = csv
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let mass: f64 = rows.iter().map(|r| r[3] * (r[1] - r[0])).sum();
    assert!((mass - 1.0).abs() < 1e-3, "scaled VDF integrates to {mass}");
    // density near c = 1 against the unit Gaussian, within counting error of the pooled bins
    let (mut c, mut w) = (0.0, 0.0);
    for r in rows.iter().filter(|r| r[2] > 0.9 && r[2] < 1.1) {
        c += r[4];
        w += r[1] - r[0];
    }
    let dens = c / (201_000.0 * w);
    let exact = (-0.5f64).exp() / (2.0 * std::f64::consts::PI).sqrt();
    assert!(
        (dens / exact - 1.0).abs() < 4.0 / c.sqrt(),
        "f(1) = {dens} vs {exact}"
    );
    // random walk with step 0.5 v: D = <v_x^2> dt / 2 ... only checks it exists and is positive
    assert!(rep.diffusion > 0.0 && rep.steady);
}

#[test]
fn laplace_velocities_give_flatness_six() {
    let d = tmp("laplace");
    let mut r = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(4);
    let e = Exp::new(1.3).unwrap();
    let rep = feed(
        &mut || if r.random::<bool>() { 1.0 } else { -1.0 } * e.sample(&mut r),
        &d,
    );
    let k = rep.flatness;
    // delta method, Var K = [(m8 - m4^2)/m2^4 - 4 m4 (m6 - m2 m4)/m2^5 + 4 m4^2 (m4 - m2^2)/m2^6] / n,
    // with the Laplace moments m2 = 2, m4 = 24, m6 = 720, m8 = 40320 (scale 1): 1188 / n
    let se = (1188.0f64 / 201_000.0).sqrt();
    assert!((k - 6.0).abs() < 4.0 * se, "K = {k} +- {se}");
    let ke = rep.flatness_err;
    // an error estimate from ~50 blocks, dominated by the eighth moment, scatters by tens of %
    assert!((ke / se - 1.0).abs() < 0.5, "jackknife error {ke} vs {se}");
}

#[test]
fn spheres_at_rest_raise_the_flatness_as_one_over_the_moving_fraction() {
    // a fraction q of Gaussian movers and 1 - q spheres at rest: K = 3 / q, while the flatness of
    // the moving spheres alone stays 3 (the mixture effect behind large K in a dying bed)
    let d = tmp("mixture");
    let mut r = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(9);
    let g = Normal::new(0.0, 1.0).unwrap();
    let q = 0.4;
    let mut k = 0usize;
    let rep = feed(
        &mut || {
            k += 1;
            // three draws per sphere: x, y, z; a sphere moves when its index mod 5 < 2
            if (k / 3) % 5 < 2 {
                g.sample(&mut r)
            } else {
                0.0
            }
        },
        &d,
    );
    let (kf, kf_err) = (rep.flatness, rep.flatness_err);
    assert!(
        (kf - 3.0 / q).abs() < 4.0 * kf_err,
        "K = {kf} +- {kf_err} vs {}",
        3.0 / q
    );
    let (km, km_err) = (rep.flatness_moving, rep.flatness_moving_err);
    assert!(
        (km - 3.0).abs() < 4.0 * km_err,
        "moving K = {km} +- {km_err}"
    );
    assert!((rep.moving_fraction - q).abs() < 0.01);
    // the spheres at rest fall below the first bin of vdf_h.csv, which then integrates to q
    assert!(
        (rep.vdf_h_below_first_bin - (1.0 - q)).abs() < 0.01,
        "{}",
        rep.vdf_h_below_first_bin
    );
    let csv = std::fs::read_to_string(d.join("vdf_h.csv")).unwrap();
    let mass: f64 = csv
        .lines()
        .filter(|l| !l.starts_with('#'))
        .skip(1)
        .map(|l| {
            let r: Vec<f64> = l.split(',').map(|x| x.parse().unwrap()).collect();
            r[3] * (r[1] - r[0])
        })
        .sum();
    assert!(
        (mass - (1.0 - rep.vdf_h_below_first_bin)).abs() < 1e-6,
        "vdf_h.csv integrates to {mass}"
    );
}

/// Feeds 201 snapshots of `n` spheres whose horizontal velocities `draw(k)` gives at snapshot k.
fn feed_snapshots(
    n: usize,
    draw: &mut dyn FnMut(usize) -> V3,
    dir: &std::path::Path,
) -> MeasureReport {
    let cfg = still_box();
    let mut m = Measure::new(cfg, 1, dir).unwrap();
    let x = vec![V3::ZERO; n];
    for k in 0..=200 {
        let v: Vec<V3> = (0..n).map(|_| draw(k)).collect();
        m.sample(k as f64 * 0.5, &x, &v, &vec![1.0; n]).unwrap();
    }
    m.finish_outputs().unwrap()
}

/// |got - exact| within 4 jackknife errors (over the 50 blocks of 4 snapshots).
fn near(name: &str, got: f64, err: f64, exact: f64) {
    assert!(err > 0.0 && err.is_finite(), "{name}: error {err}");
    assert!(
        (got - exact).abs() < 4.0 * err,
        "{name} = {got} ± {err}, exact {exact}"
    );
}

#[test]
fn the_letters_flatness_readings_meet_the_spec_table() {
    let d = tmp("readings");
    let mut r = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(21);
    let g = Normal::new(0.0, 0.7).unwrap();
    // a 2D Gaussian: 3 in the pooled, snapshot-scaled and radial readings
    let rep = feed_snapshots(
        2000,
        &mut |_| V3::new(g.sample(&mut r), g.sample(&mut r), 0.0),
        &d,
    );
    near("Gaussian K", rep.flatness, rep.flatness_err, 3.0);
    near(
        "Gaussian K_scaled",
        rep.flatness_scaled,
        rep.flatness_scaled_err,
        3.0,
    );
    near(
        "Gaussian K_r",
        rep.flatness_radial,
        rep.flatness_radial_err,
        3.0,
    );
    assert_eq!(rep.flatness_radial_bin, 0.1);
    // the 2D exponential exp(-a |v|) (the Coulomb-Langevin P_st): 5, 5 and 6
    let e = Exp::new(1.0).unwrap();
    let mut exp2 = |_: usize| {
        let s = (e.sample(&mut r) + e.sample(&mut r)) * 0.4;
        let t = r.random::<f64>() * std::f64::consts::TAU;
        V3::new(s * t.cos(), s * t.sin(), 0.0)
    };
    let rep = feed_snapshots(2000, &mut exp2, &tmp("readings-exp"));
    near("exponential K", rep.flatness, rep.flatness_err, 5.0);
    near(
        "exponential K_scaled",
        rep.flatness_scaled,
        rep.flatness_scaled_err,
        5.0,
    );
    near(
        "exponential K_r",
        rep.flatness_radial,
        rep.flatness_radial_err,
        6.0,
    );
    // the bins bias <c^-1> low by O(w) (1/c is convex within each bin): the estimate rises
    // towards 6 as the width halves
    near(
        "exponential K_r at 0.05",
        rep.flatness_radial_half_bin,
        rep.flatness_radial_err,
        6.0,
    );
    assert!(
        rep.flatness_radial_double_bin < rep.flatness_radial
            && rep.flatness_radial < rep.flatness_radial_half_bin,
        "K_r {} at 0.2, {} at 0.1, {} at 0.05",
        rep.flatness_radial_double_bin,
        rep.flatness_radial,
        rep.flatness_radial_half_bin
    );
    // independent Laplace components: 6 and 6
    let mut lap = |_: usize| {
        let mut l = || e.sample(&mut r) * if r.random::<bool>() { 1.0 } else { -1.0 };
        V3::new(l(), l(), 0.0)
    };
    let rep = feed_snapshots(2000, &mut lap, &tmp("readings-lap"));
    near("Laplace K", rep.flatness, rep.flatness_err, 6.0);
    near(
        "Laplace K_scaled",
        rep.flatness_scaled,
        rep.flatness_scaled_err,
        6.0,
    );
}

#[test]
fn a_temperature_that_changes_between_snapshots_raises_the_pooled_flatness_only() {
    // Gaussian snapshots at sigma 0.5 and 1.5 in turn: each is Gaussian (K_scaled = 3), their pool
    // a mixture: K = 3 <s^4>/<s^2>^2 = 3 (0.5^4 + 1.5^4)/2 / ((0.5^2 + 1.5^2)/2)^2 = 4.92
    let d = tmp("changing");
    let mut r = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(5);
    let g = Normal::new(0.0, 1.0).unwrap();
    let rep = feed_snapshots(
        2000,
        &mut |k| {
            let s = if k % 2 == 0 { 0.5 } else { 1.5 };
            V3::new(s * g.sample(&mut r), s * g.sample(&mut r), 0.0)
        },
        &d,
    );
    near(
        "K_scaled",
        rep.flatness_scaled,
        rep.flatness_scaled_err,
        3.0,
    );
    let mixture = 3.0 * (0.5f64.powi(4) + 1.5f64.powi(4)) / 2.0 / ((0.25 + 2.25) / 2.0f64).powi(2);
    near("pooled K", rep.flatness, rep.flatness_err, mixture);
    assert!(rep.flatness > 4.5);
}

#[test]
fn a_temperature_that_follows_the_drive_phase_leaves_the_stroboscopic_flatness_gaussian() {
    // sigma(t) = 1 + sin(2 pi f t) / 2: Gaussian at every phase, so every phase bin's K is 3
    // (to the small spread of sigma within a bin), while the pool over phases is the mixture
    // 3 <sigma^4>/<sigma^2>^2 = 4.20
    let d = tmp("strobe");
    let f = 0.5;
    let cfg = MeasureConfig {
        block: 1.0 / f,
        frequency: f,
        ..still_box()
    };
    let mut m = Measure::new(cfg, 1, &d).unwrap();
    let mut r = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(8);
    let g = Normal::new(0.0, 1.0).unwrap();
    let n = 200;
    let x = vec![V3::ZERO; n];
    for k in 0..2000 {
        let t = k as f64 * 0.05;
        let s = 1.0 + 0.5 * (std::f64::consts::TAU * f * t).sin();
        let v: Vec<V3> = (0..n)
            .map(|_| V3::new(s * g.sample(&mut r), s * g.sample(&mut r), 0.0))
            .collect();
        m.sample(t, &x, &v, &vec![1.0; n]).unwrap();
    }
    let rep = m.finish_outputs().unwrap();
    near("pooled K", rep.flatness, rep.flatness_err, 4.2);
    near(
        "stroboscopic mean",
        rep.flatness_strobe_mean,
        rep.flatness_strobe_mean_err,
        3.0,
    );
    // the extremes of 20 noisy bins: within 4 errors of 3 plus the spread a bin's K has (sqrt(24/n))
    let bin_se = (24.0f64 / (2.0 * n as f64 * 2000.0 / 20.0)).sqrt();
    assert!(
        rep.flatness_strobe_min > 3.0 - 4.0 * bin_se,
        "{}",
        rep.flatness_strobe_min
    );
    assert!(
        rep.flatness_strobe_max < 3.0 + 4.0 * bin_se,
        "{}",
        rep.flatness_strobe_max
    );
    assert!(rep.flatness_strobe_min_err > 0.0 && rep.flatness_strobe_max_err > 0.0);
}
