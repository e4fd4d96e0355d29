//! Error bars from blocks in time (`time_blocks`) for ensembles with few trajectories: finite,
//! centred on the exact values, and as large as the chunk-of-trajectories error bars of a run
//! with the same number of particle-time units (independent particles: the variance of a mean is
//! sigma^2 tau_int / (N T) either way).

mod common;
use common::{assert_within, config};
use granvdf_langevin::ensemble::run_free;
use granvdf_langevin::exact::Stationary;
use granvdf_langevin::scheme::SchemeKind;

#[test]
fn eight_trajectories_with_time_blocks_get_error_bars_as_large_as_chunks_of_many() {
    let st = Stationary::new(2, 1.0, 1.0).unwrap();
    let mut few = config(2, 0.05, 8, 20_000.0, 91);
    few.time_blocks = 40; // blocks of 500 relaxation times
    let a = run_free(&few, SchemeKind::Strang, &|_| {}).unwrap();
    assert_eq!(a.chunks.len(), 40);
    let chunked = run_free(&config(2, 0.05, 8, 200.0, 92), SchemeKind::Strang, &|_| {}).unwrap();
    assert!(
        chunked.var_component().se.is_nan(),
        "one chunk of 8: no error bar without time blocks"
    );
    let many = run_free(
        &config(2, 0.05, 1024, 156.25, 93),
        SchemeKind::Strang,
        &|_| {},
    )
    .unwrap();
    assert_within(
        "<u_x^2> (8 particles, time blocks)",
        a.var_component(),
        st.component_variance(),
        4.0,
    );
    assert_within(
        "flatness (8 particles, time blocks)",
        a.flatness(),
        st.flatness(),
        4.0,
    );
    for (what, x, y) in [
        ("<u_x^2>", a.var_component().se, many.var_component().se),
        ("flatness", a.flatness().se, many.flatness().se),
    ] {
        let ratio = x / y;
        eprintln!(
            "{what}: SE from 40 time blocks {x:.4e}, from 64 chunks {y:.4e}, ratio {ratio:.2}"
        );
        assert!((0.6..1.6).contains(&ratio), "{what}: SE ratio {ratio}");
    }
}
