use granvdf_langevin::{ensemble::*, scheme::SchemeKind, observe::ObserveConfig, study::*};
fn main() {
    let d: usize = std::env::args().nth(1).unwrap().parse().unwrap();
    let cfg = StudyConfig { base: EnsembleConfig { dim: d, particles: 16384, observe: ObserveConfig { sample_every: 1, ..Default::default() }, ..Default::default() },
        dts: vec![0.8, 0.4, 0.2, 0.1, 0.05], schemes: SchemeKind::ALL.to_vec(), duration: 1000.0, burn_in_time: 20.0, target_rel_error: 1e-3 };
    for p in run_study(&cfg, &|_, _| {}).unwrap() {
        println!("{:6} dt {:5} var {:.5}±{:.5} relerr {:+.5} F {:.4}±{:.4} Ferr {:+.4} wall {:.2}", p.scheme.name(), p.dt, p.var.value, p.var.se, p.var_rel_error, p.flatness.value, p.flatness.se, p.flatness_error, p.wall);
    }
}
