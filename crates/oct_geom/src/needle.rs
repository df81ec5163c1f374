//! The tool's geometry: a fine cannula on a wider shaft, with a flat or bevelled tip, meshed
//! for parry.
//!
//! The paper's tool is a 25 G steel shaft (0.51 mm OD) carrying a polyimide cannula of ~100 µm
//! OD whose free length (1-5 mm) sticks out of it. Near the tip the scanner sees only the
//! cannula; the shaft enters a scan field only when the free length is short. A plain needle
//! is the special case `shaft_radius_um <= radius_um`.
//!
//! **The true tip** `tip_um` is the point of the cannula's centre line at the tool's farthest
//! extent along its axis. For a square cut this is the centre of the end face. For a bevel it
//! is the centre line at the axial position of the bevel's sharp point, so the tip face ends
//! on the rim at most `2 r cot(bevel)` behind it. This is the point the robot's kinematics calls
//! the tool tip. Tip extraction reports where the visible top of the cannula ends, projected
//! onto the centre line: for a bevel that is not on top, that lies behind the true tip, and as
//! the tool rolls the gap changes. That is a roll-dependent bias the scanner cannot see.
//!
//! Bevel: the tip face is a plane through the sharp point, making `bevel_deg` with the axis
//! (90° is a flat, square-cut tip). The sharp point sits on the rim at `bevel_roll_deg` about
//! the axis, measured from the side facing the objective (0°: the point is on top, in view of
//! the beam; 180°: "bevel down", the point hidden beneath the cannula).

use crate::error::{OctError, Result};
use parry3d_f64::math::Vector;
use parry3d_f64::query::{Ray, RayCast};
use parry3d_f64::shape::TriMesh;

/// Facets around a tube: the inscribed polygon's radius error is r (1 - cos(pi / n)),
/// 7.5e-5 r for n = 256 (0.02 µm at r = 250 µm).
const SEGMENTS: usize = 256;

/// A tool pose and shape in the scan frame (µm, geometric).
#[derive(Debug, Clone, PartialEq)]
pub struct Needle {
    /// The true tip: the centre-line point at the tool's farthest axial extent (µm).
    pub tip_um: [f64; 3],
    /// Unit axis, pointing from the shaft to the tip.
    pub axis: [f64; 3],
    /// Radius of the cannula (the part that carries the tip), µm.
    pub radius_um: f64,
    /// Angle between the tip face and the axis (degrees, in (0, 90]; 90 = flat).
    pub bevel_deg: f64,
    /// Position of the bevel's sharp point about the axis (degrees; 0 = facing the objective).
    pub bevel_roll_deg: f64,
    /// Length of the meshed tool behind the tip (µm); make it reach past the volume.
    pub shaft_length_um: f64,
    /// Radius of the shaft behind the cannula's free length (µm); at most `radius_um`: none.
    pub shaft_radius_um: f64,
    /// Length of cannula out of the shaft, from the tip (µm).
    pub free_length_um: f64,
}

/// Which part of the tool a ray met.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Part {
    /// The cannula (tip side), including its tip face.
    Cannula,
    /// The shaft, its shoulder and its back cap.
    Shaft,
}

/// The tool meshed for ray casting, in the scan frame.
pub struct NeedleMesh {
    mesh: TriMesh,
    cannula_triangles: u32,
}

/// Where a ray first meets the tool: distance along the ray, incidence, and the part.
#[derive(Debug, Clone, Copy)]
pub struct Hit {
    /// Distance (µm) along the (unit) ray from its origin to the first surface met.
    pub t_um: f64,
    /// |cos| of the angle between the ray and the surface normal.
    pub cos_incidence: f64,
    /// The part of the tool that was hit.
    pub part: Part,
}

impl Needle {
    /// A plain needle (one tube of `radius_um`, square cut) at `tip_um` along `axis`.
    pub fn cylinder(tip_um: [f64; 3], axis: [f64; 3], radius_um: f64, length_um: f64) -> Self {
        Self {
            tip_um,
            axis,
            radius_um,
            bevel_deg: 90.0,
            bevel_roll_deg: 0.0,
            shaft_length_um: length_um,
            shaft_radius_um: 0.0,
            free_length_um: length_um,
        }
    }

    /// Checks the parameters and returns the unit axis.
    fn checked_axis(&self) -> Result<Vector> {
        let bad = |name: &'static str, reason: String| Err(OctError::Value { name, reason });
        let a = Vector::new(self.axis[0], self.axis[1], self.axis[2]);
        let n = a.length();
        if !n.is_finite() || n < 1e-12 {
            return bad(
                "axis",
                format!("expected a finite non-zero 3-vector, got {:?}", self.axis),
            );
        }
        if self.tip_um.iter().any(|v| !v.is_finite()) {
            return bad(
                "tip_um",
                format!("expected finite coordinates, got {:?}", self.tip_um),
            );
        }
        if !(self.radius_um.is_finite() && self.radius_um > 0.0) {
            return bad(
                "radius_um",
                format!("expected a finite positive radius, got {}", self.radius_um),
            );
        }
        if !(self.bevel_deg > 0.0 && self.bevel_deg <= 90.0) {
            return bad(
                "bevel_deg",
                format!(
                    "expected an angle in (0, 90] degrees, got {}",
                    self.bevel_deg
                ),
            );
        }
        if !(self.shaft_length_um.is_finite()
            && self.shaft_length_um > 0.0
            && self.bevel_roll_deg.is_finite())
        {
            return bad(
                "shaft_length_um",
                "expected a finite positive shaft length and a finite bevel roll".into(),
            );
        }
        if !(self.shaft_radius_um.is_finite()
            && self.shaft_radius_um >= 0.0
            && self.free_length_um.is_finite()
            && self.free_length_um > 0.0)
        {
            return bad(
                "shaft_radius_um",
                format!(
                    "expected a finite shaft radius >= 0 and free length > 0, got {} and {}",
                    self.shaft_radius_um, self.free_length_um
                ),
            );
        }
        // The bevel's face must end before the shaft starts.
        let face = 2.0 * self.radius_um / self.bevel_deg.to_radians().tan();
        if self.has_shaft() && self.free_length_um <= face {
            return bad(
                "free_length_um",
                format!(
                    "expected a free length beyond the bevel's face ({face:.1} um), got {}",
                    self.free_length_um
                ),
            );
        }
        Ok(a / n)
    }

    fn has_shaft(&self) -> bool {
        self.shaft_radius_um > self.radius_um && self.free_length_um < self.shaft_length_um
    }

    /// Meshes the tool: cannula facets, the (bevelled) tip face, the shoulder up to the shaft,
    /// the shaft facets and the back cap.
    pub fn mesh(&self) -> Result<NeedleMesh> {
        let a = self.checked_axis()?;
        let tip = Vector::new(self.tip_um[0], self.tip_um[1], self.tip_um[2]);
        // "up": the direction normal to the axis that faces the objective (-z).
        let toward_beam = Vector::new(0.0, 0.0, -1.0);
        let mut up = toward_beam - a * a.dot(toward_beam);
        if up.length() < 1e-9 {
            up = Vector::new(1.0, 0.0, 0.0) - a * a.x;
        }
        let up = up.normalize();
        let side = a.cross(up);
        let (sr, cr) = self.bevel_roll_deg.to_radians().sin_cos();
        let (e1, e2) = (up * cr + side * sr, side * cr - up * sr);
        let cot = 1.0 / self.bevel_deg.to_radians().tan();
        let r = self.radius_um;
        let ring = |radius: f64, k: usize| {
            let phi = std::f64::consts::TAU * k as f64 / SEGMENTS as f64;
            let (s, c) = phi.sin_cos();
            (e1 * (radius * c) + e2 * (radius * s), c)
        };
        let cannula_end = if self.has_shaft() {
            self.free_length_um
        } else {
            self.shaft_length_um
        };
        // Vertices: [tip ring, cannula back ring] interleaved, then the centres, then the
        // shaft's two rings interleaved.
        let mut vertices = Vec::with_capacity(4 * SEGMENTS + 3);
        for k in 0..SEGMENTS {
            let (radial, c) = ring(r, k);
            vertices.push(tip + a * (-r * (1.0 - c) * cot) + radial);
            vertices.push(tip - a * cannula_end + radial);
        }
        let tip_centre = vertices.len() as u32;
        vertices.push(tip - a * (r * cot));
        let back_centre = vertices.len() as u32;
        vertices.push(tip - a * self.shaft_length_um);
        let mut indices = Vec::with_capacity(8 * SEGMENTS);
        for k in 0..SEGMENTS {
            let (t0, b0) = (2 * k as u32, 2 * k as u32 + 1);
            let kn = (k + 1) % SEGMENTS;
            let (t1, b1) = (2 * kn as u32, 2 * kn as u32 + 1);
            indices.push([t0, b0, b1]);
            indices.push([t0, b1, t1]);
            indices.push([tip_centre, t0, t1]);
        }
        let cannula_triangles = indices.len() as u32;
        if self.has_shaft() {
            let first = vertices.len() as u32;
            for k in 0..SEGMENTS {
                let (radial, _) = ring(self.shaft_radius_um, k);
                vertices.push(tip - a * self.free_length_um + radial);
                vertices.push(tip - a * self.shaft_length_um + radial);
            }
            for k in 0..SEGMENTS {
                let kn = (k + 1) % SEGMENTS;
                let (s0, s1) = (first + 2 * k as u32, first + 2 * kn as u32);
                let (c0, c1) = (2 * k as u32 + 1, 2 * kn as u32 + 1);
                indices.push([s0, s0 + 1, s1 + 1]);
                indices.push([s0, s1 + 1, s1]);
                indices.push([c0, s0, s1]); // the shoulder, cannula ring to shaft ring
                indices.push([c0, s1, c1]);
                indices.push([back_centre, s1 + 1, s0 + 1]);
            }
        } else {
            for k in 0..SEGMENTS {
                let kn = (k + 1) % SEGMENTS;
                indices.push([back_centre, 2 * kn as u32 + 1, 2 * k as u32 + 1]);
            }
        }
        let mesh = TriMesh::new(vertices, indices).map_err(|e| OctError::Value {
            name: "needle",
            reason: format!("could not mesh the needle ({e:?}); check radius and shaft length"),
        })?;
        Ok(NeedleMesh {
            mesh,
            cannula_triangles,
        })
    }
}

impl NeedleMesh {
    /// The first surface met by a ray from `origin` along the unit `dir`, within `max_t` µm.
    #[inline]
    pub fn first_hit(&self, origin: [f64; 3], dir: [f64; 3], max_t: f64) -> Option<Hit> {
        let d = Vector::new(dir[0], dir[1], dir[2]);
        let ray = Ray::new(Vector::new(origin[0], origin[1], origin[2]), d);
        self.mesh
            .cast_local_ray_and_get_normal(&ray, max_t, false)
            .map(|h| {
                let part = if h.subshape >= self.cannula_triangles {
                    Part::Shaft
                } else {
                    Part::Cannula
                };
                Hit {
                    t_um: h.time_of_impact,
                    cos_incidence: h.normal.dot(d).abs() / h.normal.length().max(1e-300),
                    part,
                }
            })
    }

    /// The lateral (x, y) bounding box of the mesh (µm): beams outside it cannot hit.
    pub fn lateral_bounds(&self) -> ([f64; 2], [f64; 2]) {
        let aabb = self.mesh.local_aabb();
        ([aabb.mins.x, aabb.mins.y], [aabb.maxs.x, aabb.maxs.y])
    }

    /// The depth (z) range of the mesh (µm).
    pub fn depth_bounds(&self) -> (f64, f64) {
        let aabb = self.mesh.local_aabb();
        (aabb.mins.z, aabb.maxs.z)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The polygon's radius error at 256 facets (7.5e-5 r), with margin.
    const FACETS: f64 = 1e-4;

    fn along_x(radius: f64) -> Needle {
        Needle::cylinder([500.0, 0.0, 300.0], [2.0, 0.0, 0.0], radius, 400.0)
    }

    fn down(m: &NeedleMesh, x: f64, y: f64) -> Option<Hit> {
        m.first_hit([x, y, 0.0], [0.0, 0.0, 1.0], 1e4)
    }

    #[test]
    fn a_plain_needle_is_a_tube_up_to_its_square_tip() {
        let r = 50.0;
        let m = along_x(r).mesh().unwrap();
        for y in [0.0, 20.0, -35.0] {
            let h = down(&m, 300.0, y).unwrap();
            let top = 300.0 - (r * r - y * y).sqrt();
            assert!((h.t_um - top).abs() < FACETS * r * 2.0, "y {y}: {}", h.t_um);
            let cos = (r * r - y * y).sqrt() / r;
            // a facet's normal is off the radius by half a facet at most (0.7 deg)
            assert!(
                (h.cos_incidence - cos).abs() < 0.015,
                "y {y}: {}",
                h.cos_incidence
            );
            assert_eq!(h.part, Part::Cannula);
        }
        // past the tip, past the back, beside it: nothing
        assert!(down(&m, 500.5, 0.0).is_none() && down(&m, 99.5, 0.0).is_none());
        assert!(down(&m, 300.0, 50.5).is_none());
        assert!(down(&m, 499.5, 0.0).is_some() && down(&m, 100.5, 0.0).is_some());
        // out of reach
        assert!(m
            .first_hit([300.0, 0.0, 0.0], [0.0, 0.0, 1.0], 249.0)
            .is_none());
        // along the axis onto the tip face, square on
        let h = m
            .first_hit([900.0, 10.0, 305.0], [-1.0, 0.0, 0.0], 1e4)
            .unwrap();
        assert!((h.t_um - 400.0).abs() < 1e-9 && (h.cos_incidence - 1.0).abs() < 1e-9);
        assert_eq!(h.part, Part::Cannula);
        // the back cap closes the tube (counted with the shaft)
        let h = m
            .first_hit([-900.0, 10.0, 305.0], [1.0, 0.0, 0.0], 1e4)
            .unwrap();
        assert!((h.t_um - 1000.0).abs() < 1e-9 && h.part == Part::Shaft);
    }

    #[test]
    fn the_bounds_hold_the_tube() {
        let m = along_x(50.0).mesh().unwrap();
        let (lo, hi) = m.lateral_bounds();
        let close = |a: f64, b: f64| (a - b).abs() < 1e-9;
        assert!(close(lo[0], 100.0) && close(hi[0], 500.0), "{lo:?} {hi:?}");
        assert!(close(lo[1], -50.0) && close(hi[1], 50.0), "{lo:?} {hi:?}");
        let (z0, z1) = m.depth_bounds();
        assert!(close(z0, 250.0) && close(z1, 350.0), "{z0} {z1}");
        // a needle standing upright, tip down: its lateral extent is its cross-section
        let up = Needle::cylinder([10.0, 20.0, 900.0], [0.0, 0.0, 1.0], 30.0, 500.0);
        let m = up.mesh().unwrap();
        let (lo, hi) = m.lateral_bounds();
        assert!(
            close(lo[0], -20.0) && close(hi[0], 40.0) && close(lo[1], -10.0) && close(hi[1], 50.0),
            "{lo:?} {hi:?}"
        );
        let (z0, z1) = m.depth_bounds();
        assert!(close(z0, 400.0) && close(z1, 900.0));
        // a ray down it meets the back cap first
        let h = down(&m, 12.0, 23.0).unwrap();
        assert!((h.t_um - 400.0).abs() < 1e-9, "{}", h.t_um);
    }

    #[test]
    fn a_bevel_on_top_shows_the_point_and_one_beneath_hides_it() {
        // 45 deg: the face falls back 2 r from rim to rim
        let r = 50.0;
        let bevel = |roll: f64| Needle {
            bevel_deg: 45.0,
            bevel_roll_deg: roll,
            ..along_x(r)
        };
        // half a radius behind the tip, on the centre line
        let x = 500.0 - 0.5 * r;
        let m = bevel(0.0).mesh().unwrap();
        let h = down(&m, x, 0.0).unwrap();
        assert!((h.t_um - (300.0 - r)).abs() < 1e-6, "{}", h.t_um);
        assert_eq!(h.part, Part::Cannula);
        // from beneath the ray enters through the face, half a radius above the axis
        let h = m
            .first_hit([x, 0.0, 1000.0], [0.0, 0.0, -1.0], 1e4)
            .unwrap();
        assert!((h.t_um - (700.0 + 0.5 * r)).abs() < 1e-6, "{}", h.t_um);
        // incidence on the 45 deg face
        assert!(
            (h.cos_incidence - 0.5f64.sqrt()).abs() < 1e-6,
            "{}",
            h.cos_incidence
        );
        // bevel down: from above, the face half a radius below the axis
        let m = bevel(180.0).mesh().unwrap();
        let h = down(&m, x, 0.0).unwrap();
        assert!((h.t_um - (300.0 + 0.5 * r)).abs() < 1e-6, "{}", h.t_um);
        // rolled 90 deg: the point on the +y side (axis x cross up); above the centre line
        // the face is a radius behind the tip, half a radius towards +y it is half as far
        let m = bevel(90.0).mesh().unwrap();
        assert!(down(&m, 500.0 - 0.9 * r, 0.0).is_none());
        let h = down(&m, 500.0 - 1.1 * r, 0.0).unwrap();
        assert!((h.t_um - (300.0 - r)).abs() < 1e-6, "{}", h.t_um);
        assert!(down(&m, 500.0 - 0.4 * r, 0.5 * r).is_none());
        assert!(down(&m, 500.0 - 0.6 * r, 0.5 * r).is_some());
        assert!(down(&m, 500.0 - 0.9 * r, -0.5 * r).is_none());
    }

    #[test]
    fn a_shaft_carries_the_cannula_behind_its_free_length() {
        let n = Needle {
            shaft_radius_um: 250.0,
            free_length_um: 150.0,
            ..along_x(50.0)
        };
        assert!(n.has_shaft());
        let m = n.mesh().unwrap();
        let h = down(&m, 400.0, 0.0).unwrap();
        assert!(
            (h.t_um - 250.0).abs() < 0.01 && h.part == Part::Cannula,
            "{h:?}"
        );
        let h = down(&m, 300.0, 0.0).unwrap();
        assert!(
            (h.t_um - 50.0).abs() < 0.05 && h.part == Part::Shaft,
            "{h:?}"
        );
        // beside the cannula, above the shoulder: the shaft's top
        let h = down(&m, 340.0, 100.0).unwrap();
        assert!(
            (h.t_um - (300.0 - (250.0f64.powi(2) - 1e4).sqrt())).abs() < 0.05,
            "{h:?}"
        );
        assert!(down(&m, 360.0, 100.0).is_none());
        let (lo, hi) = m.lateral_bounds();
        assert!((lo[1] + 250.0).abs() < 1e-9 && (hi[1] - 250.0).abs() < 1e-9);
        // the shoulder, seen along the axis from the tip's side, 150 um behind the tip
        let h = m
            .first_hit([900.0, 150.0, 303.0], [-1.0, 0.0, 0.0], 1e4)
            .unwrap();
        assert!(
            (h.t_um - 550.0).abs() < 1e-6 && h.part == Part::Shaft,
            "{h:?}"
        );
        // no shaft: not wider than the cannula, or not shorter than the tool
        for (sr, free) in [(50.0, 150.0), (250.0, 400.0)] {
            let n = Needle {
                shaft_radius_um: sr,
                free_length_um: free,
                ..along_x(50.0)
            };
            assert!(!n.has_shaft());
            assert_eq!(
                down(&n.mesh().unwrap(), 300.0, 0.0).unwrap().part,
                Part::Cannula
            );
        }
    }

    fn refused(n: Needle, name: &str) {
        match n.mesh() {
            Err(OctError::Value { name: got, .. }) => assert_eq!(got, name),
            Err(e) => panic!("{e}"),
            Ok(_) => panic!("{name}: accepted"),
        }
    }

    #[test]
    fn each_bad_parameter_is_refused_by_name() {
        let n = along_x(50.0);
        for axis in [
            [0.0; 3],
            [f64::NAN, 0.0, 1.0],
            [1e-13, 0.0, 0.0],
            [f64::INFINITY, 0.0, 0.0],
        ] {
            refused(Needle { axis, ..n.clone() }, "axis");
        }
        refused(
            Needle {
                tip_um: [0.0, f64::NAN, 0.0],
                ..n.clone()
            },
            "tip_um",
        );
        for radius_um in [0.0, -1.0, f64::INFINITY, f64::NAN] {
            refused(
                Needle {
                    radius_um,
                    ..n.clone()
                },
                "radius_um",
            );
        }
        for bevel_deg in [0.0, -10.0, 90.001, f64::NAN] {
            refused(
                Needle {
                    bevel_deg,
                    ..n.clone()
                },
                "bevel_deg",
            );
        }
        assert!(Needle {
            bevel_deg: 30.0,
            ..n.clone()
        }
        .mesh()
        .is_ok());
        for shaft_length_um in [0.0, f64::INFINITY] {
            refused(
                Needle {
                    shaft_length_um,
                    ..n.clone()
                },
                "shaft_length_um",
            );
        }
        refused(
            Needle {
                bevel_roll_deg: f64::NAN,
                ..n.clone()
            },
            "shaft_length_um",
        );
        refused(
            Needle {
                shaft_radius_um: -1.0,
                ..n.clone()
            },
            "shaft_radius_um",
        );
        refused(
            Needle {
                shaft_radius_um: f64::NAN,
                ..n.clone()
            },
            "shaft_radius_um",
        );
        refused(
            Needle {
                free_length_um: 0.0,
                ..n.clone()
            },
            "shaft_radius_um",
        );
        refused(
            Needle {
                free_length_um: f64::INFINITY,
                ..n.clone()
            },
            "shaft_radius_um",
        );
        // with a shaft, the free length must pass the bevel's face (2 r cot 45 = 100 um)
        let shafted = |free: f64| Needle {
            bevel_deg: 45.0,
            shaft_radius_um: 250.0,
            free_length_um: free,
            ..n.clone()
        };
        refused(shafted(100.0), "free_length_um");
        assert!(shafted(100.5).mesh().is_ok());
    }
}

#[cfg(test)]
#[path = "unit/needle.rs"]
mod unit;
