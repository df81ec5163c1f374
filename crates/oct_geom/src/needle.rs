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
