use granvdf_langevin::{ensemble::*, scheme::SchemeKind, observe::ObserveConfig, exact};
use std::time::Instant;
fn main() {
    for d in 1..=3 {
        for k in SchemeKind::ALL {
            let cfg = EnsembleConfig { dim: d, particles: 4096, steps: 20000, burn_in: 1000, dt: 0.02,
               observe: ObserveConfig { corr_lags: 64, corr_every: 25, sample_every: 5, ..Default::default() }, ..Default::default() };
            let t = Instant::now();
            let o = run_free(&cfg, k, &|_| {}).unwrap();
            let el = t.elapsed().as_secs_f64();
            println!("d={d} {:6} var {:.4}±{:.4} F {:.4}±{:.4} Dx {:.3}±{:.3} gk {:.3} exact Dx {} zero {:.4} rate {:.3e}",
              k.name(), o.var_component().value, o.var_component().se, o.flatness().value, o.flatness().se,
              o.diffusion_x().value, o.diffusion_x().se, o.diffusion_x_green_kubo().value, exact::diffusion_x(d,1.0,1.0), o.zero_fraction().value, cfg.particle_steps() as f64/el);
        }
    }
}
