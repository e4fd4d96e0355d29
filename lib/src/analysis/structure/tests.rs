//! The structure measured on frames of known structure: an ideal gas, lattices, a shear flow.

use super::*;
use rand::{RngExt, SeedableRng};

fn frame(n: usize, l: f64, seed: u64) -> (Vec<V3>, Vec<V3>) {
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(seed);
    let x = (0..n)
        .map(|_| V3::new(rng.random::<f64>() * l, rng.random::<f64>() * l, 0.5))
        .collect();
    let v = (0..n)
        .map(|_| V3::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5, 0.0))
        .collect();
    (x, v)
}

#[test]
fn an_ideal_gas_has_g_one_no_velocity_correlation_and_poisson_density() {
    let l = 40.0;
    // r up to a quarter of the box: farther out, a point's pairs in one shell are correlated
    // through the edges (points near a wall have fewer), and the Poisson error is too small
    let mut s = Structure::new(StructureConfig {
        wall_gap: 0.0,
        r_max: 10.0,
        ..StructureConfig::for_box(l, l)
    })
    .unwrap();
    for seed in 0..40 {
        let (x, v) = frame(800, l, seed);
        s.add(&x, &v);
    }
    let r = s.report();
    // g = 1 within 4 Poisson errors in every bin with enough pairs (the edge correction is
    // exact: no drift with r up to half the box)
    let mut chi2 = 0.0;
    let mut n = 0;
    for b in r.bins.iter().filter(|b| b.pairs > 400) {
        let z = (b.g - 1.0) / b.g_err;
        assert!(z.abs() < 4.5, "g({}) = {} ± {}", b.r, b.g, b.g_err);
        chi2 += z * z;
        n += 1;
    }
    assert!(chi2 / (n as f64) < 1.3, "chi2/dof {}", chi2 / n as f64);
    // <v.v>/<v^2> has standard error ~ 1/sqrt(pairs): zero within 4 of them
    for b in r.bins.iter().filter(|b| b.pairs > 400) {
        assert!(
            b.vv.abs() < 4.0 / (b.pairs as f64).sqrt(),
            "vv({}) = {}",
            b.r,
            b.vv
        );
    }
    // S(k) of independent uniform points is 1 at every mode: each mode's |rho_k|^2 / N is
    // exponential with mean 1 - 1/N, so a bin of m modes over 40 frames has error 1/sqrt(40 m)
    for b in &r.structure_factor {
        let se = 1.0 / (40.0 * b.modes as f64).sqrt();
        assert!(
            (b.s - (1.0 - 1.0 / 800.0)).abs() < 4.0 * se,
            "S({}) = {} over {} modes",
            b.k,
            b.s,
            b.modes
        );
    }
    assert_eq!(r.structure_factor[0].modes, 2);
    assert!((r.structure_factor[0].k - 2.0 * std::f64::consts::PI / l).abs() < 1e-12);
    // cell counts of independent uniform points: variance / mean = 1 - 1/cells^2 (multinomial)
    let expect = 1.0 - 1.0 / 64.0;
    let se = expect * (2.0 / 63.0f64).sqrt() / (40f64).sqrt();
    assert!(
        (r.density_variance_ratio - expect).abs() < 4.0 * se,
        "{}",
        r.density_variance_ratio
    );
    // the wall profile of uniform points is flat, within the Poisson error of each frame
    // of points (800 x 40 samples spread over the shells by their area)
    for (k, w) in r.walls.iter().enumerate() {
        let (lo, hi) = (k as f64 * 0.5, (k + 1) as f64 * 0.5);
        let shell = (l - 2.0 * lo).powi(2) - (l - 2.0 * hi).max(0.0).powi(2);
        let expected = 800.0 * 40.0 * shell / (l * l);
        assert!(
            (w.density_ratio - 1.0).abs() < 4.0 / expected.sqrt(),
            "{w:?}, {expected} expected"
        );
    }
    assert_eq!(r.wall_layer_width, 0.0);
}

#[test]
fn a_square_lattice_puts_its_peaks_at_the_lattice_distances() {
    let (a, m) = (2.0, 20);
    let l = a * m as f64;
    let x: Vec<V3> = (0..m * m)
        .map(|k| V3::new((k % m) as f64 * a + 1.0, (k / m) as f64 * a + 1.0, 0.5))
        .collect();
    let v = vec![V3::new(1.0, 0.0, 0.0); x.len()];
    let mut s = Structure::new(StructureConfig {
        wall_gap: 0.0,
        ..StructureConfig::for_box(l, l)
    })
    .unwrap();
    s.add(&x, &v);
    let r = s.report();
    let occupied: Vec<f64> = r.bins.iter().filter(|b| b.pairs > 0).map(|b| b.r).collect();
    // the first shells: a, a sqrt 2, 2a, a sqrt 5 (each within its bin)
    for d in [a, a * 2f64.sqrt(), 2.0 * a, a * 5f64.sqrt()] {
        assert!(
            occupied.iter().any(|r| (r - d).abs() <= 0.05 + 1e-9),
            "no peak at {d}"
        );
    }
    assert!(
        occupied.iter().all(|r| *r >= a - 0.05),
        "a pair closer than the spacing"
    );
    // a rigid translation: every pair correlated, the flow is all the velocity, one cluster
    // of nothing (spacing 2 > 1.1)
    assert!(r
        .bins
        .iter()
        .filter(|b| b.pairs > 0)
        .all(|b| (b.vv - 1.0).abs() < 1e-12));
    assert!((r.mean_flow_over_thermal - 1.0).abs() < 1e-12);
    assert!((r.largest_cluster_fraction - 1.0 / 400.0).abs() < 1e-12);
}

#[test]
fn a_shear_flow_shows_its_mean_profile_and_its_cells() {
    // v_x = u (y / L - 1/2): no mean flow, cells' mean velocities spread as the profile
    let l = 40.0;
    let (x, _) = frame(4000, l, 9);
    let u = 2.0;
    let v: Vec<V3> = x
        .iter()
        .map(|p| V3::new(u * (p.y / l - 0.5), 0.0, 0.0))
        .collect();
    let mut s = Structure::new(StructureConfig {
        wall_gap: 0.0,
        ..StructureConfig::for_box(l, l)
    })
    .unwrap();
    s.add(&x, &v);
    let r = s.report();
    assert!(
        r.mean_flow[0].abs() < 0.02 && r.mean_flow[1] == 0.0,
        "{:?}",
        r.mean_flow
    );
    // the cells' means follow the profile: their rms is the profile's rms over 8 rows,
    // u sqrt((1 - 1/64)/12), against a thermal speed of u / sqrt(12)
    let expect = (1.0f64 - 1.0 / 64.0).sqrt();
    assert!(
        (r.cell_flow_rms_over_thermal - expect).abs() < 0.05,
        "{}",
        r.cell_flow_rms_over_thermal
    );
    // near pairs move alike: the velocity correlation starts near 1
    assert!(r.bins[5].vv > 0.9, "{}", r.bins[5].vv);
}

#[test]
fn the_set_covariance_is_the_shared_area_of_shifted_rectangles() {
    // Monte-Carlo of the shared area of the box and its copy shifted by r at a random angle
    let (lx, ly, r) = (30.0, 20.0, 7.0);
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(3);
    let n = 200_000;
    let mut acc = 0.0;
    for _ in 0..n {
        let t = rng.random::<f64>() * std::f64::consts::TAU;
        acc += (lx - (r * t.cos()).abs()) * (ly - (r * t.sin()).abs());
    }
    assert!((acc / n as f64 - set_covariance(lx, ly, r)).abs() < 0.5);
    assert!(Structure::new(StructureConfig {
        r_max: 30.0,
        ..StructureConfig::for_box(lx, ly)
    })
    .is_err());
}

/// A square lattice of spacing l/6 has its Bragg peak S = N at the mode (6, 0) and nothing at
/// the modes between (S = 0 up to rounding).
#[test]
fn a_lattice_has_its_bragg_peak_in_the_structure_factor() {
    let l = 12.0;
    let mut s = Structure::new(StructureConfig {
        wall_gap: 0.0,
        ..StructureConfig::for_box(l, l)
    })
    .unwrap();
    let x: Vec<V3> = (0..36)
        .map(|k| V3::new((k % 6) as f64 * 2.0 + 1.0, (k / 6) as f64 * 2.0 + 1.0, 0.5))
        .collect();
    s.add(&x, &vec![V3::ZERO; 36]);
    let r = s.report();
    let peak = 2.0 * std::f64::consts::PI * 6.0 / l;
    for b in &r.structure_factor {
        if (b.k - peak).abs() < 1e-9 {
            // (6, 0) and (0, 6): both Bragg peaks
            assert!((b.s - 36.0).abs() < 1e-9, "{b:?}");
        } else if b.k < peak {
            assert!(b.s < 1e-9, "{b:?}");
        }
    }
}

#[test]
fn the_exponential_fit_recovers_its_amplitude_and_length() {
    // shells of two points each: the form is averaged over a shell as its values are
    let kern: Vec<Vec<(f64, f64)>> = (1..=20)
        .map(|k| vec![(k as f64 - 0.25, 0.4), (k as f64 + 0.25, 0.6)])
        .collect();
    let y: Vec<f64> = kern
        .iter()
        .map(|k| k.iter().map(|(r, q)| q * 0.7 * (-r / 2.5f64).exp()).sum())
        .collect();
    let (a, xi, chi2) = decay::fit_exponential(&kern, &y, &[1.0; 20]).unwrap();
    assert!(
        (a - 0.7).abs() < 1e-6 && (xi - 2.5).abs() < 1e-6,
        "{a} {xi}"
    );
    assert!(chi2 < 1e-12);
    assert!(decay::fit_exponential(&kern[..2], &y[..2], &[1.0; 2]).is_none());
}

/// Frames of `n` uniform points in an l x l box whose velocities are a Gaussian random field with
/// correlation `amp` exp(-r / xi) between two spheres (plus independent noise of variance
/// 1 - amp), from `modes` random plane waves whose wavenumbers follow the 2D Fourier transform of
/// the exponential, xi^2 k / (1 + k^2 xi^2)^(3/2).
fn correlated_frames(
    frames: usize,
    n: usize,
    l: f64,
    (amp, xi): (f64, f64),
    seed: u64,
) -> Vec<(Vec<V3>, Vec<V3>)> {
    use rand_distr::{Distribution, StandardNormal};
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(seed);
    let modes = 1500;
    (0..frames)
        .map(|_| {
            let x: Vec<V3> = (0..n)
                .map(|_| V3::new(rng.random::<f64>() * l, rng.random::<f64>() * l, 0.5))
                .collect();
            let field = |rng: &mut rand::rngs::Xoshiro256PlusPlus| -> Vec<f64> {
                let waves: Vec<(f64, f64, f64)> = (0..modes)
                    .map(|_| {
                        let u: f64 = rng.random();
                        let k = ((1.0 / (1.0 - u)).powi(2) - 1.0).sqrt() / xi;
                        let t = rng.random::<f64>() * std::f64::consts::TAU;
                        (
                            k * t.cos(),
                            k * t.sin(),
                            rng.random::<f64>() * std::f64::consts::TAU,
                        )
                    })
                    .collect();
                let norm = (2.0 / modes as f64).sqrt();
                x.iter()
                    .map(|p| {
                        norm * waves
                            .iter()
                            .map(|&(kx, ky, ph)| (kx * p.x + ky * p.y + ph).cos())
                            .sum::<f64>()
                    })
                    .collect()
            };
            let (fx, fy) = (field(&mut rng), field(&mut rng));
            let v = (0..n)
                .map(|i| {
                    let (nx, ny): (f64, f64) = (
                        StandardNormal.sample(&mut rng),
                        StandardNormal.sample(&mut rng),
                    );
                    let (a, b) = (amp.sqrt(), (1.0 - amp).sqrt());
                    V3::new(a * fx[i] + b * nx, a * fy[i] + b * ny, 0.0)
                })
                .collect();
            (x, v)
        })
        .collect()
}

/// Streams frames a quarter time unit apart in blocks of one time unit, the window being all
/// (None: fewer than three blocks).
fn decay_of(frames: &[(Vec<V3>, Vec<V3>)], l: f64) -> Option<CorrelationDecay> {
    let cfg = StructureConfig {
        wall_gap: 0.0,
        ..StructureConfig::for_box(l, l)
    };
    let mut s = StructureStream::new(cfg, 0.0, f64::INFINITY, 1.0).unwrap();
    for (k, (x, v)) in frames.iter().enumerate() {
        s.add(0.25 * k as f64, x, v).unwrap();
    }
    s.finish().0.unwrap().correlation_decay
}

#[test]
fn a_correlated_velocity_field_gives_back_its_decay_length() {
    let (l, amp, xi) = (45.0, 0.6, 3.0);
    let d = decay_of(&correlated_frames(80, 600, l, (amp, xi), 5), l).unwrap();
    let v = d.velocity.unwrap();
    assert_eq!(v.blocks, 20);
    assert_eq!((v.r_from, v.r_to), (1.0, 20.0));
    // the error is small enough to mean something, and the truth is within 4 of it
    assert!(!v.at_bound && v.length_err < 0.15 * xi, "{v:?}");
    assert!((v.length - xi).abs() < 4.0 * v.length_err, "{v:?}");
    assert!((v.amplitude - amp).abs() < 4.0 * v.amplitude_err, "{v:?}");
    // the tail at 20 d, exp(-20/3) = 0.0013 of it, is zero within its error; at 5 d it is not
    let at = |r: f64| v.tail.iter().find(|t| t.r == r).unwrap().clone();
    assert!(at(5.0).z > 4.0, "{:?}", at(5.0));
    assert!(at(20.0).z.abs() < 4.0, "{:?}", at(20.0));
}

#[test]
fn an_ideal_gas_has_no_tail_in_either_correlation() {
    let l = 40.0;
    let frames: Vec<_> = (0..40).map(|s| frame(800, l, 100 + s)).collect();
    let d = decay_of(&frames, l).unwrap();
    for c in [d.velocity.unwrap(), d.density.unwrap()] {
        assert_eq!(
            c.tail.len(),
            2,
            "r_max 19.5 holds the shells at 5 and 10 d only"
        );
        for t in &c.tail {
            assert!(t.z.abs() < 4.0, "{:?}: {t:?}", c.quantity);
        }
        // no amplitude: zero within 4 errors at every shell
        let bad = c
            .shells
            .iter()
            .filter(|s| (s.value / s.err).abs() > 4.0)
            .count();
        assert_eq!(bad, 0, "{:?}: {:?}", c.quantity, c.shells);
    }
}

#[test]
fn fewer_than_three_blocks_give_no_decay() {
    let l = 40.0;
    let frames: Vec<_> = (0..8).map(|s| frame(300, l, s)).collect();
    assert!(decay_of(&frames, l).is_none());
}

/// Independent points whose density is `u(x, y)` times the bulk's (at most `top`), by rejection.
fn profiled_frame(
    n: usize,
    l: f64,
    u: &dyn Fn(f64, f64) -> f64,
    top: f64,
    seed: u64,
) -> (Vec<V3>, Vec<V3>) {
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(seed);
    let mut x = Vec::with_capacity(n);
    while x.len() < n {
        let p = V3::new(rng.random::<f64>() * l, rng.random::<f64>() * l, 0.5);
        if rng.random::<f64>() * top < u(p.x, p.y) {
            x.push(p);
        }
    }
    let v = (0..n)
        .map(|_| V3::new(rng.random::<f64>() - 0.5, rng.random::<f64>() - 0.5, 0.0))
        .collect();
    (x, v)
}

#[test]
fn the_mean_profile_is_no_density_correlation() {
    // independent spheres, denser in a layer 1 d wide at each wall, or in 60 fixed pockets of
    // radius 1 d (a lid's imprint): against uniform points g - 1 is offset at every distance,
    // against the pairs of different spheres in frames far apart it is zero
    let l = 40.0;
    let layer = |x: f64, y: f64| {
        let w = |s: f64| if s.min(l - s) < 1.0 { 1.8 } else { 1.0 };
        w(x) * w(y)
    };
    let mut rng = rand::rngs::Xoshiro256PlusPlus::seed_from_u64(77);
    let pockets: Vec<(f64, f64)> = (0..60)
        .map(|_| (rng.random::<f64>() * l, rng.random::<f64>() * l))
        .collect();
    let pocket = |x: f64, y: f64| {
        if pockets.iter().any(|p| (p.0 - x).hypot(p.1 - y) < 1.0) {
            4.0
        } else {
            1.0
        }
    };
    for (name, u, top) in [
        ("wall layer", &layer as &dyn Fn(f64, f64) -> f64, 1.8 * 1.8),
        ("pockets", &pocket, 4.0),
    ] {
        let frames: Vec<_> = (0..60)
            .map(|s| profiled_frame(800, l, u, top, 300 + s))
            .collect();
        let d = decay_of(&frames, l).unwrap();
        let (prof, unif) = (d.density.unwrap(), d.density_uniform.unwrap());
        assert_eq!(unif.quantity, Quantity::DensityUniform);
        let offset = unif
            .shells
            .iter()
            .skip(2)
            .filter(|s| (s.value / s.err).abs() > 4.0)
            .count();
        assert!(
            offset >= 5,
            "{name}: the uniform reference shows the profile: {:?}",
            unif.shells
        );
        let bad: Vec<_> = prof
            .shells
            .iter()
            .skip(1)
            .filter(|s| (s.value / s.err).abs() > 4.0)
            .collect();
        assert!(
            bad.is_empty(),
            "{name}: the cross-frame pairs leave no offset: {bad:?}"
        );
    }
}
