//! Blow-up detection: a sphere shot through a wall, a non-finite state and energy from nowhere
//! stop the run with an error naming the step, the sphere and the likely cause, and no bad state
//! reaches a checkpoint. A healthy driven bed passes every check.

mod common;
use common::*;
use granvdf_dem::health::Health;
use granvdf_dem::run::{CheckpointPlan, Runner};
use granvdf_dem::*;

fn boxed(v: V3) -> System {
    let cfg = SystemConfig {
        container: Container {
            lx: 10.0,
            ly: 10.0,
            height: Some(1.8),
            drive: Drive::none(),
        },
        ..config(1.0, ContactParams::default(), Scheme::Ab2, 1e-4)
    };
    System::new(
        cfg,
        &[
            sphere(V3::new(5.0, 5.0, 0.5), v),
            sphere(V3::new(2.0, 2.0, 0.5), V3::ZERO),
        ],
        &[],
    )
    .unwrap()
}

#[test]
fn a_sphere_shot_through_a_wall_stops_the_run_before_a_bad_checkpoint() {
    // 2000 d per time unit: 0.2 d per step, far beyond what the wall spring can stop
    let mut sys = boxed(V3::new(2000.0, 0.0, 0.0));
    let dir = std::env::temp_dir().join(format!("granvdf-health-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("checkpoint.bin");
    let mut runner = Runner::new(
        Vec::new(),
        Some(CheckpointPlan {
            every: 2000,
            path: path.clone(),
        }),
    );
    let err = runner
        .run(&mut sys, 10_000, 1000, &mut |_, _| {})
        .unwrap_err();
    let msg = err.to_string();
    assert!(
        matches!(
            err,
            DemError::Blowup {
                sphere: Some(0),
                ..
            }
        ),
        "{msg}"
    );
    assert!(
        msg.contains("at step 500") && msg.contains("sphere 0") && msg.contains("x = lx side wall"),
        "{msg}"
    );
    assert!(
        msg.contains("Likely cause") && msg.contains("d per step") && msg.contains("raise k_n"),
        "{msg}"
    );
    // the only checkpoint is the good one of step 0
    let mut fresh = boxed(V3::new(2000.0, 0.0, 0.0));
    fresh.read_checkpoint(&path).unwrap();
    assert_eq!(fresh.steps(), 0);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_non_finite_state_is_named_with_its_sphere() {
    let mut sys = boxed(V3::ZERO);
    sys.set_velocity(1, V3::new(f64::NAN, 0.0, 0.0));
    let msg = Health::default().check(&sys).unwrap_err().to_string();
    assert!(
        msg.contains("sphere 1") && msg.contains("non-finite"),
        "{msg}"
    );
}

#[test]
fn energy_appearing_without_a_drive_is_a_blow_up_and_dissipation_is_not() {
    let mut sys = boxed(V3::new(1.0, 0.5, 0.0));
    let mut h = Health::default();
    h.check(&sys).unwrap();
    // the bed cools: energy falls, every check passes
    for _ in 0..20 {
        sys.run(500);
        h.check(&sys).unwrap();
    }
    // energy from nowhere: 100 m g d added to a two-sphere box (the allowance is 1 m g d)
    let v = sys.velocity(1);
    sys.set_velocity(1, V3::new(v.x, v.y + 14.2, v.z));
    let msg = h.check(&sys).unwrap_err().to_string();
    assert!(
        msg.contains("total energy grew") && msg.contains("without a drive"),
        "{msg}"
    );
}

#[test]
fn a_driven_bed_passes_every_check() {
    let cfg = SystemConfig {
        container: Container {
            lx: 10.0,
            ly: 10.0,
            height: Some(1.8),
            drive: Drive {
                amplitude: 1.2,
                frequency: 0.5,
                ..Drive::none()
            },
        },
        ..config(1.0, ContactParams::default(), Scheme::Ab2, 1e-4)
    };
    let spheres: Vec<Sphere> = (0..30)
        .map(|k| {
            sphere(
                V3::new(1.0 + 1.5 * (k % 6) as f64, 1.0 + 1.5 * (k / 6) as f64, 0.5),
                V3::ZERO,
            )
        })
        .collect();
    let mut sys = System::new(cfg, &spheres, &[]).unwrap();
    let mut runner = Runner::new(Vec::new(), None);
    runner.run(&mut sys, 40_000, 1000, &mut |_, _| {}).unwrap();
}
