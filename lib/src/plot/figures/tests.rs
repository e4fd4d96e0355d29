//! Tests of the figure functions (`plot::figures`): every figure function writes a valid PNG of the stated size from
//! synthetic data (embedded font only), and the reference densities have the stated moments.
//! The PNGs are left in $TMPDIR/granvdf-figures-test for a look.

use super::*;
use crate::fit::Point;
use granvdf_langevin::exact::Stationary;
use rand::rngs::Xoshiro256PlusPlus;
use rand::{RngExt, SeedableRng};
use rand_distr::{Distribution, Gamma, Normal};
use std::path::PathBuf;

fn out(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join("granvdf-figures-test");
    std::fs::create_dir_all(&d).unwrap();
    d.join(name)
}

/// Width and height from the IHDR chunk, after checking the PNG signature.
fn png_size(p: &Path) -> (u32, u32) {
    let b = std::fs::read(p).unwrap();
    assert_eq!(&b[..8], b"\x89PNG\r\n\x1a\n", "{}: not a PNG", p.display());
    assert_eq!(&b[12..16], b"IHDR");
    let be = |i: usize| u32::from_be_bytes([b[i], b[i + 1], b[i + 2], b[i + 3]]);
    assert!(
        b.len() > 5000,
        "{}: suspiciously small ({} bytes)",
        p.display(),
        b.len()
    );
    (be(16), be(20))
}

/// [`histogram`] with each bin's counting error, density / sqrt(count).
fn barred(x: &[f64], w: f64, bins: usize) -> Vec<(f64, f64, f64)> {
    let h = 2.0 * w / bins as f64;
    let n = x.len() as f64 * h;
    histogram(x, w, bins)
        .into_iter()
        .map(|(c, y)| (c, y, y / (y * n).sqrt()))
        .collect()
}

/// Histogram density of `x` on `bins` bins over [-w, w] (empty bins left out).
fn histogram(x: &[f64], w: f64, bins: usize) -> Vec<(f64, f64)> {
    let h = 2.0 * w / bins as f64;
    let mut c = vec![0usize; bins];
    for &v in x {
        let k = ((v + w) / h).floor();
        if k >= 0.0 && (k as usize) < bins {
            c[k as usize] += 1;
        }
    }
    c.iter()
        .enumerate()
        .filter(|(_, &n)| n > 0)
        .map(|(i, &n)| (-w + (i as f64 + 0.5) * h, n as f64 / (x.len() as f64 * h)))
        .collect()
}

/// Scaled x-components of the 2D stationary law: speed ~ Gamma(2, a), uniform direction.
fn langevin_components(seed: u64, n: usize) -> Vec<f64> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let a = 3f64.sqrt();
    let g = Gamma::new(2.0, 1.0 / a).unwrap();
    (0..n)
        .map(|_| g.sample(&mut rng) * (2.0 * std::f64::consts::PI * rng.random::<f64>()).cos())
        .collect()
}

fn integrate(f: impl Fn(f64) -> f64, w: f64) -> f64 {
    let n = 200_000;
    let h = 2.0 * w / n as f64;
    (0..n).map(|i| f(-w + (i as f64 + 0.5) * h)).sum::<f64>() * h
}

#[test]
fn the_scaled_k1_marginal_has_unit_variance_and_flatness_five() {
    for (f, k) in [
        (crate::fit::k1_marginal_scaled as fn(f64) -> f64, 5.0),
        (gaussian_scaled, 3.0),
        (laplace_scaled, 6.0),
    ] {
        let m0 = integrate(f, 40.0);
        let m2 = integrate(|c| c * c * f(c), 40.0);
        let m4 = integrate(|c| c.powi(4) * f(c), 40.0);
        assert!(
            (m0 - 1.0).abs() < 1e-5 && (m2 - 1.0).abs() < 1e-5,
            "m0 {m0}, m2 {m2}"
        );
        assert!(
            (m4 / (m2 * m2) - k).abs() < 1e-3,
            "flatness {} vs {k}",
            m4 / (m2 * m2)
        );
    }
}

#[test]
fn the_vdf_figure_is_a_png_of_the_stated_size() {
    let lang = langevin_components(1, 200_000);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(2);
    let z = Normal::new(0.0, 1.0).unwrap();
    let gauss: Vec<f64> = (0..200_000).map(|_| z.sample(&mut rng)).collect();
    let series = vec![
        ("Langevin 2D samples".to_string(), barred(&lang, 8.0, 80)),
        ("Gaussian samples".to_string(), barred(&gauss, 8.0, 80)),
    ];
    let p = out("vdf.png");
    let ov = VdfOverlays {
        laplace: true,
        ..VdfOverlays::letter()
    };
    fig_vdf(
        &p,
        "Scaled horizontal VDF (synthetic)",
        &series,
        &ov,
        VDF_SIZE,
    )
    .unwrap();
    assert_eq!(png_size(&p), VDF_SIZE);
    assert!(!p.with_file_name(".vdf.tmp.png").exists());
}

fn diffusion_points() -> Vec<Point> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    let z = Normal::new(0.0, 1.0).unwrap();
    (0..16)
        .map(|i| {
            let t = 0.15 + 0.18 * i as f64;
            let d = 0.0735 * f64::powf(t, 0.452) - 0.0078 + 0.003 * z.sample(&mut rng);
            Point {
                t,
                t_err: 0.03 * t,
                d,
                d_err: 0.003,
                group: if i % 2 == 0 { "N=1000" } else { "N=3000" }.into(),
            }
        })
        .collect()
}

#[test]
fn the_diffusion_figure_is_a_png_of_the_stated_size() {
    let pts = diffusion_points();
    let f = crate::fit::fit_sqrt(&pts, &Default::default()).unwrap();
    let pw = crate::fit::fit_power(&pts, &Default::default(), None).unwrap();
    let g = crate::fit::gamma_from_sqrt_coefficient(f.params[0], f.stderr[0], 1.0).gamma;
    let curves = DiffusionCurves {
        sqrt_fit: Some([f.params[0], f.params[1]]),
        power_fit: Some([pw.params[0], pw.params[1], pw.params[2]]),
        letter: true,
        langevin_gamma: Some(g),
        mass: 1.0,
        ..Default::default()
    };
    let p = out("fig4.png");
    fig_diffusion(&p, &pts, &curves, DIFFUSION_SIZE).unwrap();
    assert_eq!(png_size(&p), DIFFUSION_SIZE);
}

#[test]
fn the_timeseries_figure_is_a_png_of_the_stated_size() {
    let k: Vec<(f64, f64, f64)> = (0..50)
        .map(|c| (25.0 + c as f64, 7.5 + 0.4 * (c as f64 * 0.7).sin(), 0.3))
        .collect();
    let cool: Vec<(f64, f64, f64)> = (0..50)
        .map(|c| (25.0 + c as f64, 3.0 + 1.2 * (-(c as f64) / 10.0).exp(), 0.2))
        .collect();
    let series = vec![
        ("steady, N=1000".to_string(), k),
        ("free cooling".to_string(), cool),
    ];
    let h = vec![
        ("Gaussian K = 3".to_string(), 3.0),
        ("Laplace K = 6".to_string(), 6.0),
    ];
    let p = out("timeseries.png");
    fig_timeseries(
        &p,
        "Flatness per cycle (synthetic)",
        "t  (cycles)",
        "K = <v_x^4>/<v_x^2>^2",
        &series,
        &h,
        false,
        TIMESERIES_SIZE,
    )
    .unwrap();
    assert_eq!(png_size(&p), TIMESERIES_SIZE);
}

#[test]
fn the_density_figure_is_a_png_of_the_stated_size_on_both_axis_kinds() {
    let st = Stationary::new(2, 1.0, 1.0).unwrap();
    let lang = langevin_components(4, 100_000);
    let hist = histogram(
        &lang
            .iter()
            .map(|c| c * st.component_variance().sqrt() / 1.0)
            .collect::<Vec<_>>(),
        10.0,
        100,
    );
    let exact = vec![(
        "P_st x-marginal, d = 2".to_string(),
        exact_curve(|u| st.component_pdf(u), -10.0, 10.0, 400, false),
    )];
    let p = out("density.png");
    fig_density_vs_exact(
        &p,
        "Langevin histogram vs P_st",
        "u_x  (D/γ)",
        "density",
        &[("ensemble".into(), hist)],
        &exact,
        false,
        DENSITY_SIZE,
    )
    .unwrap();
    assert_eq!(png_size(&p), DENSITY_SIZE);
    let speed: Vec<(f64, f64)> = exact_curve(|s| st.speed_pdf(s) * 1.02, 0.05, 20.0, 40, true);
    let exact = vec![(
        "speed pdf a² s e^(-a s)".to_string(),
        exact_curve(|s| st.speed_pdf(s), 0.01, 30.0, 300, true),
    )];
    let p = out("density_loglog.png");
    fig_density_vs_exact(
        &p,
        "Fokker-Planck speed density",
        "|u|  (D/γ)",
        "density",
        &[("FP".into(), speed)],
        &exact,
        true,
        (700, 500),
    )
    .unwrap();
    assert_eq!(png_size(&p), (700, 500));
}

#[test]
fn the_loglog_panels_figure_is_a_png_of_three_panel_widths() {
    let dts: [f64; 6] = [0.025, 0.05, 0.1, 0.2, 0.4, 0.8];
    let panel = |title: &str, slope: f64| LogLogPanel {
        title: title.into(),
        x_label: "dt".into(),
        y_label: "error".into(),
        curves: vec![
            (
                "order 1".into(),
                dts.iter().map(|&h| (h, 0.4 * h.powf(slope))).collect(),
            ),
            ("zero".into(), vec![(0.1, 0.0)]),
        ],
        references: vec![("1 SE".into(), dts.iter().map(|&h| (h, 2e-3)).collect())],
    };
    let p = out("loglog.png");
    fig_loglog_panels(
        &p,
        &[panel("a", 1.0), panel("b", 1.5), panel("c", 2.0)],
        (500, 400),
    )
    .unwrap();
    assert_eq!(png_size(&p), (1500, 400));
    let none = || LogLogPanel {
        title: "x".into(),
        x_label: "x".into(),
        y_label: "y".into(),
        curves: vec![("inf".into(), vec![(0.1, f64::INFINITY), (-1.0, 1.0)])],
        references: vec![],
    };
    // One empty panel among others is drawn empty; all empty is an error.
    let p2 = out("loglog_one_empty.png");
    fig_loglog_panels(&p2, &[panel("a", 1.0), none()], (500, 400)).unwrap();
    assert_eq!(png_size(&p2), (1000, 400));
    assert!(matches!(
        fig_loglog_panels(&out("none.png"), &[none()], (500, 400)),
        Err(FigureError::Empty(_))
    ));
}

#[test]
fn ticks_within_rounding_of_zero_read_zero_on_linear_axes_only() {
    use super::panel::snap;
    assert_eq!(snap(-2.8e-17, (-0.16, 0.16), false), 0.0);
    assert_eq!(snap(0.05, (-0.16, 0.16), false), 0.05);
    assert_eq!(snap(1e-13, (0.0, 1e-12), false), 1e-13);
    assert_eq!(snap(1e-17, (1e-18, 1e-16), true), 1e-17);
}

#[test]
fn empty_or_tiny_figures_are_refused_with_a_clear_error() {
    let p = out("empty.png");
    let e = fig_vdf(
        &p,
        "t",
        &[("x".into(), vec![(0.0, f64::NAN, 0.0)])],
        &VdfOverlays::letter(),
        VDF_SIZE,
    )
    .unwrap_err();
    assert!(
        matches!(e, FigureError::Empty(_)) && e.to_string().contains("nothing to draw"),
        "{e}"
    );
    let e = fig_timeseries(
        &p,
        "t",
        "x",
        "y",
        &[("x".into(), vec![(1.0, 1.0, 0.0)])],
        &[],
        false,
        (100, 100),
    )
    .unwrap_err();
    assert!(matches!(e, FigureError::TooSmall { w: 100, .. }));
    assert!(!p.exists());
}

#[test]
fn clipping_keeps_the_part_of_a_line_inside_the_box() {
    let p = Panel {
        title: String::new(),
        x_label: String::new(),
        y_label: String::new(),
        log_x: false,
        log_y: true,
        x_range: (0.0, 10.0),
        y_range: (1.0, 100.0),
        legend: SeriesLabelPosition::UpperLeft,
        layers: vec![],
    };
    let pts: Vec<[f64; 4]> = [(0.0, 0.1), (5.0, 10.0), (10.0, 1000.0)]
        .iter()
        .map(|&(x, y)| [x, y, 0.0, 0.0])
        .collect();
    let segs = clip(&pts, &p);
    assert_eq!(segs.len(), 1);
    let s = &segs[0];
    // In log y the line from (0, 0.1) to (5, 10) enters at y = 1 at x = 2.5; leaves y = 100 at 7.5.
    assert!(
        (s[0].0 - 2.5).abs() < 1e-12 && (s[0].1 - 1.0).abs() < 1e-12,
        "{s:?}"
    );
    assert!(
        (s.last().unwrap().0 - 7.5).abs() < 1e-12 && (s.last().unwrap().1 - 100.0).abs() < 1e-9,
        "{s:?}"
    );
}

#[test]
fn runs_by_group_draw_a_png_of_the_stated_size_and_refuse_no_data() {
    // two groups of three runs each, K rising from 5 to a death: a PNG of the stated size
    let run = |k0: f64, s: f64| -> Vec<(f64, f64)> {
        (0..30)
            .map(|c| (c as f64, k0 * (s * c as f64).exp()))
            .collect()
    };
    let groups = vec![
        (
            "square".to_string(),
            vec![run(5.0, 0.10), run(5.2, 0.11), run(4.9, 0.09)],
        ),
        (
            "poisson".to_string(),
            vec![run(6.0, 0.2), run(6.1, 0.21), run(5.8, 0.19)],
        ),
    ];
    let p = out("runs_by_group.png");
    fig_runs_by_group(
        &p,
        "K per cycle",
        "cycle",
        "K",
        &groups,
        &[],
        true,
        TIMESERIES_SIZE,
    )
    .unwrap();
    assert_eq!(png_size(&p), TIMESERIES_SIZE);
    // NaN K everywhere (a bed at rest) or only non-positive values on a log axis: nothing to draw
    let nan = vec![("rest".to_string(), vec![vec![(0.0, f64::NAN), (1.0, 0.0)]])];
    let e = fig_runs_by_group(&p, "t", "x", "y", &nan, &[], true, TIMESERIES_SIZE).unwrap_err();
    assert!(matches!(e, FigureError::Empty(_)), "{e}");
}

#[test]
fn a_sweep_figure_with_ratios_stacks_a_lower_panel_and_keeps_the_size() {
    let model = |n: f64| -> Vec<(f64, f64, f64)> {
        [0.065, 0.1, 0.2, 0.3, 0.4, 0.5]
            .iter()
            .map(|&x| (x, 5.0 + n / (x * 100.0), 0.05))
            .collect()
    };
    let series = vec![
        ("literal, N = 1000".to_string(), model(20.0)),
        ("best, N = 1000".to_string(), model(10.0)),
    ];
    let letter = vec![(
        "letter, N = 1000".to_string(),
        vec![
            (0.065, 8.0, 0.0),
            (0.1, 7.63, 0.0),
            (0.2, 6.9, 0.0),
            (0.3, 6.26, 0.0),
            (0.4, 5.67, 0.0),
            (0.5, 5.36, 0.0),
        ],
    )];
    let ratio: Vec<Vec<(f64, f64, f64)>> = series
        .iter()
        .map(|s| {
            s.1.iter()
                .zip(&letter[0].1)
                .map(|(p, l)| (p.0, p.1 / l.1, p.2 / l.1))
                .collect()
        })
        .collect();
    let p = out("sweep_ratio.png");
    let f = SweepFigure {
        labels: ["K against Psi (synthetic)", "area fraction", "K"],
        series: &series,
        references: &letter,
        hlines: &[],
        log_y: true,
        ratio: &ratio,
        ratio_label: "K / K_letter",
    };
    fig_sweep(&p, &f, (900, 800)).unwrap();
    assert_eq!(png_size(&p), (900, 800));
    // without ratios it is one panel, and no finite point is an error
    let p = out("sweep_single.png");
    let f = SweepFigure { ratio: &[], ..f };
    fig_sweep(&p, &f, (900, 600)).unwrap();
    assert_eq!(png_size(&p), (900, 600));
    let nan = vec![("x".to_string(), vec![(f64::NAN, 1.0, 0.0)])];
    let f = SweepFigure {
        series: &nan,
        references: &[],
        ..f
    };
    assert!(matches!(
        fig_sweep(&p, &f, (900, 600)),
        Err(FigureError::Empty(_))
    ));
}

#[test]
fn one_far_ratio_does_not_stretch_the_ratio_panel_past_its_limits() {
    // a dead bed's K at 700 times the letter's beside rows within a few per cent
    let (lo, hi) =
        super::ratio_range([(1.03, 0.01), (0.97, 0.02), (700.0, 500.0)].into_iter()).unwrap();
    assert_eq!((lo, hi), super::RATIO_LIMITS);
    // near 1 the range follows the ratios and their errors, and holds 0.9-1.1
    let (lo, hi) = super::ratio_range([(1.2, 0.05), (0.95, 0.01)].into_iter()).unwrap();
    assert!(lo < 0.9 && lo > 0.8 && hi > 1.25 && hi < 1.3, "{lo} {hi}");
}
