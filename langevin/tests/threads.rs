//! Thread-count independence: a 1-thread and a 2-thread rayon pool give bit-identical sums,
//! histograms and paths.

mod common;
use common::config;
use granvdf_langevin::ensemble::{run_free, Outcome};
use granvdf_langevin::normal::NoiseLaw;
use granvdf_langevin::scheme::SchemeKind;

fn bits(o: &Outcome) -> Vec<u64> {
    let mut v: Vec<u64> = o
        .chunks
        .iter()
        .flat_map(|c| c.sums.iter().map(|x| x.to_bits()))
        .collect();
    v.extend(o.total.hist_component.iter().chain(&o.total.hist_speed));
    v.extend(o.paths.iter().flat_map(|p| {
        p.u.iter()
            .flatten()
            .chain(p.x.iter().flatten())
            .map(|x| x.to_bits())
    }));
    v
}

#[test]
fn one_and_two_threads_give_bit_identical_results_for_every_scheme_and_noise_law() {
    let p1 = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let p2 = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    for kind in SchemeKind::ALL {
        for law in [NoiseLaw::Gaussian, NoiseLaw::ThreePoint] {
            let mut cfg = config(2, 0.05, 1003, 20.0, 51);
            cfg.noise_law = law;
            cfg.observe.corr_lags = 16;
            cfg.observe.corr_every = 5;
            cfg.observe.paths = 3;
            cfg.observe.path_every = 7;
            let a = p1.install(|| run_free(&cfg, kind, &|_| {})).unwrap();
            let b = p2.install(|| run_free(&cfg, kind, &|_| {})).unwrap();
            assert!(a.chunks.len() > 2);
            assert_eq!(a.paths.len(), 3);
            assert_eq!(bits(&a), bits(&b), "{kind:?} {law:?}");
        }
    }
}
