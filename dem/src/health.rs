//! Blow-up detection: a run that goes wrong stops with an error naming the step, the sphere and
//! the likely cause, before a bad state reaches a checkpoint. Checked every few hundred steps and
//! before every checkpoint; costs one pass over the spheres (no forces).

use crate::container::WALL_NAMES;
use crate::error::DemError;
use crate::math::Real;
use crate::system::System;

/// A wall overlap deeper than this fraction of the sphere's diameter is a blow-up (the letter's
/// stiffest impacts at |v| = 10 overlap about 0.05 d).
pub const MAX_WALL_OVERLAP: Real = 0.25;

/// Energy allowed to appear without a drive, per sphere, in units of m g d: a dissipative bed
/// never gains energy, so more than half a diameter's lift of every sphere is a blow-up.
pub const MAX_UNDRIVEN_GAIN: Real = 0.5;

/// State of the check: the smallest total energy seen since the drive stopped (none while driven).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Health {
    pub undriven_min_energy: Option<Real>,
}

impl Health {
    /// Checks the spheres and the energy budget at the current step.
    pub fn check(&mut self, sys: &System) -> Result<(), DemError> {
        let cfg = sys.config();
        let c = &cfg.container;
        let (zc, _) = sys.container_at_now();
        let mut vmax: Real = 0.0;
        let mut bad = None;
        sys.for_each_sphere(|id, x, v, w, r| {
            if bad.is_some() {
                return;
            }
            if !(x.x.is_finite() && x.y.is_finite() && x.z.is_finite() && v.norm2().is_finite() && w.norm2().is_finite()) {
                bad = Some((id, "has a non-finite position, velocity or spin".to_string()));
                return;
            }

            let overlaps = c.wall_overlaps(x.x, x.y, x.z - zc, r);
            for (k, &overlap) in overlaps.iter().enumerate() {
                if overlap > MAX_WALL_OVERLAP * 2.0 * r {
                    bad = Some((
                        id,
                        format!(
                            "overlaps the {} by {overlap:.3} (more than {MAX_WALL_OVERLAP} of its diameter; at ({:.3}, {:.3}, {:.3}), speed {:.3e})",
                            WALL_NAMES[k],
                            x.x,
                            x.y,
                            x.z,
                            v.norm2().sqrt()
                        ),
                    ));
                    return;
                }
            }
        });
        // the fastest sphere over all of them (the scan above stops at the first bad one)
        sys.for_each_sphere(|_, _, v, _, _| vmax = vmax.max(v.norm2().sqrt()));
        if let Some((sphere, what)) = bad {
            return Err(self.blowup(sys, Some(sphere), what, vmax));
        }
        let driven =
            c.drive.amplitude > 0.0 && c.drive.frequency > 0.0 && sys.time() < c.drive.stop_time;
        if driven {
            self.undriven_min_energy = None;
            return Ok(());
        }
        let total = sys.energies().total();
        let scale: Real = (0..sys.len())
            .map(|id| sys.mass(id) * cfg.gravity.max(1.0) * 2.0 * sys.radius(id))
            .sum();
        let min = self.undriven_min_energy.get_or_insert(total);
        if total > *min + MAX_UNDRIVEN_GAIN * scale {
            let what = format!("total energy grew from {:.6e} to {:.6e} without a drive (more than {MAX_UNDRIVEN_GAIN} m g d per sphere)", *min, total);
            return Err(self.blowup(sys, None, what, vmax));
        }
        *min = min.min(total);
        Ok(())
    }

    fn blowup(&self, sys: &System, sphere: Option<usize>, what: String, vmax: Real) -> DemError {
        let cfg = sys.config();
        let limit = sys.time_step_limit();
        let dmin = (0..sys.len())
            .map(|id| 2.0 * sys.radius(id))
            .fold(Real::INFINITY, Real::min);
        let mut hint = format!("dt = {:e} against the limit t_c/10 = {:.3e}", cfg.dt, limit);
        if vmax.is_finite() && vmax > 0.0 {
            hint.push_str(&format!(
                "; the fastest sphere moves {:.3e} d per step",
                vmax * cfg.dt
            ));
            if vmax * cfg.dt > 0.05 * dmin {
                hint.push_str(" (more than 5 % of the smallest diameter: lower dt or the drive)");
            }
        }
        let f = &cfg.families;
        let kn = [f.pair.kn, f.fixed.kn, f.bottom.kn, f.top.kn, f.side.kn]
            .into_iter()
            .fold(Real::INFINITY, Real::min);
        let m_max = (0..sys.len()).map(|id| sys.mass(id)).fold(0.0, Real::max);
        let depth = vmax * (m_max / kn).sqrt();
        if depth.is_finite() && depth > MAX_WALL_OVERLAP * dmin {
            hint.push_str(&format!(
                "; a sphere at the top speed {vmax:.3e} enters a contact by about v sqrt(m/k_n) = {depth:.3} d: lower the speeds (initial velocities, drive) or raise k_n"
            ));
        }
        let gamma = cfg
            .container
            .drive
            .gamma(cfg.gravity.max(f64::MIN_POSITIVE));
        hint.push_str(&format!("; drive Gamma = {gamma:.3}"));
        if cfg.dt > 0.5 * limit {
            hint.push_str(
                "; the step is near the stability limit: lower dt or the contact stiffness k_n",
            );
        }
        DemError::Blowup {
            step: sys.steps(),
            sphere,
            what,
            hint,
        }
    }
}
