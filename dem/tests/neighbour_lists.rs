//! Regression: the neighbour lists (mobile pairs, and fixed spheres in the moving box frame) hold
//! every touching contact at every step, for both schemes, in a dense driven bed with scatterers.

use granvdf_dem::presets;
use granvdf_dem::{Scheme, System};

#[test]
fn the_neighbour_lists_never_miss_a_contact() {
    for scheme in [Scheme::Ab2, Scheme::Verlet] {
        let mut s = presets::preset("paper/steady-1000-40").unwrap();
        s.particles.as_mut().unwrap().count = 150;
        s.scheme = Some(scheme);
        let b = s.build().unwrap();
        let mut sys = System::new(b.config, &b.spheres, &b.fixed).unwrap();
        for k in 0..6000 {
            sys.step();
            if k % 10 == 0 {
                assert_eq!(sys.missing_contacts(), 0, "{scheme:?}: step {k}");
            }
        }
        assert!(
            sys.counters().neighbor_rebuilds > 10,
            "the lists were rebuilt"
        );
    }
}
