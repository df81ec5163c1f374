//! The state of one insertion as it runs sample by sample: contact, stop rule, entry damage.

use crate::simulate::{Mode, Outcome, Path, Procedure};
use crate::step::{advance, Contact, Geometry, Motion, Puncture, Rules};
use crate::tissue::{index, Eye};

/// The stop rule's state (see [`crate::simulate`]).
struct Stop {
    planned_um: f64,
    limit_um: f64,
    latency: usize,
    crossed_at: Option<usize>,
    planned_at: Option<usize>,
    at: Option<usize>,
}

impl Stop {
    fn update(&mut self, k: usize, commanded_um: f64, crossed: bool) {
        if self.at.is_some() {
            return;
        }
        if crossed && self.crossed_at.is_none() {
            self.crossed_at = Some(k);
        }
        if commanded_um >= self.planned_um && self.planned_at.is_none() {
            self.planned_at = Some(k);
        }
        if commanded_um >= self.limit_um {
            self.at = Some(k + 1);
        } else if let (Some(kc), Some(kp)) = (self.crossed_at, self.planned_at) {
            self.at = Some(if kc <= kp {
                kp + 1
            } else {
                kc + 1 + self.latency
            });
        }
    }
}

/// The entry's lateral excursion and the winding ring's twist after the ILM's puncture.
struct Entry {
    at: Option<[f64; 2]>,
    sweep_um: f64,
    twist_rad: f64,
    max_twist_rad: f64,
    slip_rad: f64,
}

impl Entry {
    fn update(&mut self, lateral: [f64; 2], roll_rad: f64, inside: bool) {
        let Some(p) = self.at else { return };
        self.sweep_um = self
            .sweep_um
            .max(((lateral[0] - p[0]).powi(2) + (lateral[1] - p[1]).powi(2)).sqrt());
        if inside {
            self.twist_rad = (self.twist_rad + roll_rad).clamp(-self.slip_rad, self.slip_rad);
            self.max_twist_rad = self.max_twist_rad.max(self.twist_rad.abs());
        }
    }
}

/// One insertion in progress.
pub(crate) struct Run<'a> {
    eye: &'a Eye,
    path: &'a Path<'a>,
    g: Geometry,
    rules: Rules,
    tip_radius_um: f64,
    stop: Stop,
    entry: Entry,
    c: Contact,
    punctured: Vec<Puncture>,
    out: Outcome,
    held: (f64, [f64; 2]),
}

impl<'a> Run<'a> {
    /// The needle at the path's first sample, outside the eye (inputs already validated).
    pub(crate) fn new(eye: &'a Eye, procedure: &Procedure, path: &'a Path<'a>) -> Self {
        let g = Geometry::of(eye);
        let planned_um = g.bottoms[index::RETINA] + 0.5 * eye.subretinal_um;
        let r = procedure.tip_radius_um;
        // f [mN/mm = N/m] / (4π G [Pa] r [m]), G = E/3: the twist at which the ring slips
        let shear_pa = eye.retina_modulus_kpa * 1e3 / 3.0;
        let slip_rad =
            eye.retina.friction_mn_per_mm / (4.0 * std::f64::consts::PI * shear_pa * r * 1e-6);
        let c = Contact::new(path.axial_um[0] - eye.standoff_um);
        Self {
            eye,
            path,
            g,
            rules: Rules {
                wall_mn_per_um: eye.wall.stiffness_mn_per_mm() * 1e-3,
                slicing_share: procedure.slicing_share,
                band_um_s: procedure.karnopp_band_um_s,
            },
            tip_radius_um: r,
            stop: Stop {
                planned_um,
                limit_um: planned_um + procedure.overtravel_um,
                latency: (procedure.stop_latency_s / path.dt_s).round() as usize,
                crossed_at: None,
                planned_at: None,
                at: None,
            },
            entry: Entry {
                at: None,
                sweep_um: 0.0,
                twist_rad: 0.0,
                max_twist_rad: 0.0,
                slip_rad,
            },
            punctured: Vec::with_capacity(4),
            out: Outcome {
                mode: Mode::NoEntry,
                puncture_time_s: f64::NAN,
                puncture_force_mn: f64::NAN,
                indentation_at_puncture_um: f64::NAN,
                max_force_mn: 0.0,
                max_deformation_um: 0.0,
                lateral_sweep_um: 0.0,
                entry_tear_um: 0.0,
                winding_strain: 0.0,
                final_depth_um: c.zeta_um,
                stop_time_s: f64::NAN,
            },
            held: (c.zeta_um, [path.lateral_um[0], path.lateral_um[1]]),
            c,
        }
    }

    /// The tip's travel, roll rate and lateral position at sample `k`: the path's, or held
    /// still after the stop.
    fn motion(&mut self, k: usize) -> (f64, f64, [f64; 2]) {
        if self.stop.at.is_some_and(|a| k >= a) {
            return (self.held.0, 0.0, self.held.1);
        }
        let p = self.path;
        let m = (
            p.axial_um[k] - self.eye.standoff_um,
            p.roll_rate_rad_s[k],
            [p.lateral_um[2 * k], p.lateral_um[2 * k + 1]],
        );
        self.held = (m.0, m.2);
        m
    }

    /// Advances to sample `k` and returns its trace row (columns [`crate::TRACE`]).
    pub(crate) fn sample(&mut self, k: usize) -> [f64; 7] {
        let dt = self.path.dt_s;
        let (z, roll_rate, lateral) = self.motion(k);
        let before = self.c.intact[index::RETINA];
        if k > 0 {
            let m = Motion {
                z_um: z,
                slide_um_s: roll_rate.abs() * self.tip_radius_um,
                dt_s: dt,
            };
            self.punctured.clear();
            advance(&mut self.c, &self.g, &m, &self.rules, &mut self.punctured);
            for p in self.punctured.iter().filter(|p| p.layer == index::RETINA) {
                self.out.puncture_time_s = k as f64 * dt;
                self.out.puncture_force_mn = p.force_mn;
                self.out.indentation_at_puncture_um = p.deformation_um;
            }
        }
        if before && !self.c.intact[index::RETINA] {
            self.entry.at = Some(lateral);
            self.entry.twist_rad = 0.0;
        }
        self.entry
            .update(lateral, roll_rate * dt, self.c.zeta_um > 0.0);
        let c = &self.c;
        let deformation = c.deformation_um(z);
        self.out.max_force_mn = self.out.max_force_mn.max(c.tip_mn);
        self.out.max_deformation_um = self.out.max_deformation_um.max(deformation);
        let crossed = !c.intact[index::RETINA] && c.front_um >= self.g.bottoms[index::RETINA];
        self.stop
            .update(k, self.path.commanded_um[k] - self.eye.standoff_um, crossed);
        [
            k as f64 * dt,
            z,
            c.zeta_um,
            c.tip_mn,
            c.friction_mn,
            deformation,
            z - c.zeta_um,
        ]
    }

    /// True once two held samples have passed after the stop: nothing changes any more
    /// (Karnopp's stick holds the tissue while the needle is still).
    pub(crate) fn settled(&self, k: usize) -> bool {
        self.stop.at.is_some_and(|a| k > a)
    }

    /// The outcome (module docs of [`crate::simulate`]).
    pub(crate) fn finish(mut self) -> Outcome {
        let (eye, c, n) = (self.eye, &self.c, self.path.len());
        let out = &mut self.out;
        out.stop_time_s = self
            .stop
            .at
            .filter(|&a| a < n)
            .map_or(f64::NAN, |a| a as f64 * self.path.dt_s);
        out.lateral_sweep_um = self.entry.sweep_um;
        out.entry_tear_um = (self.entry.sweep_um - eye.tear_strain * self.tip_radius_um).max(0.0);
        out.winding_strain = 2.0 * self.entry.max_twist_rad;
        out.final_depth_um = c.zeta_um;
        out.mode = if !c.intact[index::RPE] {
            Mode::Overshoot
        } else if c.intact[index::RETINA] || c.zeta_um < self.g.bottoms[index::RETINA] {
            Mode::NoEntry
        } else if out.entry_tear_um > eye.seal_gap_um || out.winding_strain > eye.tear_strain {
            Mode::Leak
        } else {
            Mode::Success
        };
        self.out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stop() -> Stop {
        Stop {
            planned_um: 100.0,
            limit_um: 1000.0,
            latency: 3,
            crossed_at: None,
            planned_at: None,
            at: None,
        }
    }

    #[test]
    fn the_stop_waits_for_a_crossing_that_comes_after_the_planned_depth() {
        let mut s = stop();
        s.update(0, 50.0, false);
        s.update(1, 120.0, false); // planned depth reached, nothing crossed yet
        s.update(2, 130.0, false);
        assert_eq!(s.at, None);
        s.update(5, 140.0, true); // the crossing: stop one sample and the latency later
        assert_eq!(s.at, Some(5 + 1 + 3));
        s.update(6, 2000.0, true); // once set, the stop stays
        assert_eq!(s.at, Some(9));
    }

    #[test]
    fn a_crossing_before_the_planned_depth_stops_at_the_planned_depth() {
        let mut s = stop();
        s.update(0, 50.0, true);
        assert_eq!(s.at, None);
        s.update(4, 100.0, false);
        assert_eq!(s.at, Some(5));
        let mut t = stop();
        t.update(7, 1000.0, false); // the limit alone stops
        assert_eq!(t.at, Some(8));
    }

    #[test]
    fn the_ring_twist_sums_the_roll_inside_and_slips_at_its_limit() {
        let mut e = Entry {
            at: Some([0.0, 0.0]),
            sweep_um: 0.0,
            twist_rad: 0.0,
            max_twist_rad: 0.0,
            slip_rad: 0.5,
        };
        e.update([3.0, 4.0], 0.1, true);
        e.update([0.0, 0.0], 0.2, true);
        assert!((e.twist_rad - 0.3).abs() < 1e-12, "{}", e.twist_rad);
        assert_eq!(e.sweep_um, 5.0);
        e.update([0.0, 0.0], 1.0, true);
        assert_eq!(e.twist_rad, 0.5); // slipped at the limit
        e.update([0.0, 0.0], -0.2, false); // outside the tissue: no twist
        assert_eq!(e.twist_rad, 0.5);
        assert_eq!(e.max_twist_rad, 0.5);
        let mut before = Entry { at: None, ..e };
        before.update([9.0, 9.0], 0.1, true); // before the puncture nothing is tracked
        assert_eq!((before.sweep_um, before.twist_rad), (5.0, 0.5));
    }

    #[test]
    fn a_path_knows_its_length() {
        let a = [0.0, 1.0];
        let p = Path {
            dt_s: 1e-3,
            axial_um: &a,
            commanded_um: &a,
            lateral_um: &[0.0; 4],
            roll_rate_rad_s: &a,
        };
        assert_eq!(p.len(), 2);
        assert!(!p.is_empty());
        assert!(Path { axial_um: &[], ..p }.is_empty());
    }
}
