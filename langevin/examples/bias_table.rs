//! Prints the bias of <u_x^2> and of the flatness per scheme and dt.
//! Usage: cargo run --release -p granvdf-langevin --example bias_table -- DIM SCHEMES DTS PARTICLES DURATION
//! e.g. `-- 2 em,exact,strang 0.8,0.4,0.2,0.1 8192 1000`.
use granvdf_langevin::{ensemble::*, observe::ObserveConfig, scheme::SchemeKind, study::*};
fn main() {
    let d: usize = std::env::args().nth(1).unwrap().parse().unwrap();
    let schemes: Vec<SchemeKind> = std::env::args()
        .nth(2)
        .unwrap()
        .split(',')
        .map(|s| s.parse().unwrap())
        .collect();
    let dts: Vec<f64> = std::env::args()
        .nth(3)
        .unwrap()
        .split(',')
        .map(|s| s.parse().unwrap())
        .collect();
    let n: usize = std::env::args().nth(4).unwrap().parse().unwrap();
    let dur: f64 = std::env::args().nth(5).unwrap().parse().unwrap();
    let cfg = StudyConfig {
        base: EnsembleConfig {
            dim: d,
            particles: n,
            observe: ObserveConfig {
                sample_every: 1,
                ..Default::default()
            },
            ..Default::default()
        },
        dts,
        schemes,
        duration: dur,
        burn_in_time: 20.0,
        target_rel_error: 1e-3,
    };
    for p in run_study(&cfg, &|_, _| {}).unwrap() {
        println!(
            "{:6} dt {:5} var {:.5}±{:.5} relerr {:+.5}±{:.5} F {:.4}±{:.4} Ferr {:+.4} wall {:.2}",
            p.scheme.name(),
            p.dt,
            p.var.value,
            p.var.se,
            p.var_rel_error,
            p.var.se / p.var.value,
            p.flatness.value,
            p.flatness.se,
            p.flatness_error,
            p.wall
        );
    }
}
