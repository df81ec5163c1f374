//! The needle's geometry: a cylindrical shaft with a flat or bevelled tip, meshed for parry.
//!
//! The tip point `tip_um` is the point of the centre line at the needle's farthest extent
//! along its axis, which is exactly what tip extraction reports (the farthest point of the
//! tool projected onto the centre line). `axis` points from the shaft to the tip.
//!
//! Bevel: the tip face is a plane through the sharp point, making `bevel_deg` with the axis
//! (90° is a flat, square-cut tip). The sharp point sits on the rim at `bevel_roll_deg` about
//! the axis, measured from the side facing the objective (0°: the point is on top, in view of
//! the beam; 180°: "bevel down", the point hidden beneath the shaft).

use crate::error::{OctError, Result};
use parry3d_f64::math::Vector;
use parry3d_f64::query::{Ray, RayCast};
use parry3d_f64::shape::TriMesh;

/// Facets around the shaft: the inscribed polygon's radius error is r (1 - cos(pi / n)),
/// 7.5e-5 r for n = 256 (0.02 µm at r = 250 µm).
const SEGMENTS: usize = 256;

/// A needle pose and shape in the scan frame (µm).
#[derive(Debug, Clone, PartialEq)]
pub struct Needle {
    /// Tip: the centre-line point at the needle's farthest axial extent (µm).
    pub tip_um: [f64; 3],
    /// Unit axis, pointing from the shaft to the tip.
    pub axis: [f64; 3],
    /// Shaft radius (µm).
    pub radius_um: f64,
    /// Angle between the tip face and the axis (degrees, in (0, 90]; 90 = flat).
    pub bevel_deg: f64,
    /// Position of the bevel's sharp point about the axis (degrees; 0 = facing the objective).
    pub bevel_roll_deg: f64,
    /// Length of the meshed shaft behind the tip (µm); make it reach past the volume.
    pub shaft_length_um: f64,
}

/// The needle meshed for ray casting, in the scan frame.
pub struct NeedleMesh {
    mesh: TriMesh,
}

/// Where a ray first meets the needle: depth along the beam and the cosine of incidence.
#[derive(Debug, Clone, Copy)]
pub struct Hit {
    /// Depth z (µm) of the first surface met by a beam travelling along +z.
    pub z_um: f64,
    /// |cos| of the angle between the beam and the surface normal.
    pub cos_incidence: f64,
}

impl Needle {
    /// Checks the parameters and returns the unit axis.
    fn checked_axis(&self) -> Result<Vector> {
        let a = Vector::new(self.axis[0], self.axis[1], self.axis[2]);
        let n = a.length();
        if !n.is_finite() || n < 1e-12 {
            return Err(OctError::Value {
                name: "axis",
                reason: format!("expected a finite non-zero 3-vector, got {:?}", self.axis),
            });
        }
        if self.tip_um.iter().any(|v| !v.is_finite()) {
            return Err(OctError::Value {
                name: "tip_um",
                reason: format!("expected finite coordinates, got {:?}", self.tip_um),
            });
        }
        if !(self.radius_um.is_finite() && self.radius_um > 0.0) {
            return Err(OctError::Value {
                name: "radius_um",
                reason: format!("expected a finite positive radius, got {}", self.radius_um),
            });
        }
        if !(self.bevel_deg > 0.0 && self.bevel_deg <= 90.0) {
            return Err(OctError::Value {
                name: "bevel_deg",
                reason: format!(
                    "expected an angle in (0, 90] degrees, got {}",
                    self.bevel_deg
                ),
            });
        }
        if !(self.shaft_length_um.is_finite()
            && self.shaft_length_um > 0.0
            && self.bevel_roll_deg.is_finite())
        {
            return Err(OctError::Value {
                name: "shaft_length_um",
                reason: "expected a finite positive shaft length and a finite bevel roll".into(),
            });
        }
        Ok(a / n)
    }

    /// Meshes the needle: shaft facets, the (bevelled) tip face and the back cap.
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
        let mut vertices = Vec::with_capacity(2 * SEGMENTS + 2);
        for k in 0..SEGMENTS {
            let phi = std::f64::consts::TAU * k as f64 / SEGMENTS as f64;
            let (s, c) = phi.sin_cos();
            let radial = e1 * (r * c) + e2 * (r * s);
            let back_of_tip = -r * (1.0 - c) * cot;
            vertices.push(tip + a * back_of_tip + radial);
            vertices.push(tip - a * self.shaft_length_um + radial);
        }
        let tip_centre = vertices.len() as u32;
        vertices.push(tip - a * (r * cot));
        let back_centre = vertices.len() as u32;
        vertices.push(tip - a * self.shaft_length_um);
        let mut indices = Vec::with_capacity(4 * SEGMENTS);
        for k in 0..SEGMENTS {
            let (t0, b0) = (2 * k as u32, 2 * k as u32 + 1);
            let kn = (k + 1) % SEGMENTS;
            let (t1, b1) = (2 * kn as u32, 2 * kn as u32 + 1);
            indices.push([t0, b0, b1]);
            indices.push([t0, b1, t1]);
            indices.push([tip_centre, t0, t1]);
            indices.push([back_centre, b1, b0]);
        }
        let mesh = TriMesh::new(vertices, indices).map_err(|e| OctError::Value {
            name: "needle",
            reason: format!("could not mesh the needle ({e:?}); check radius and shaft length"),
        })?;
        Ok(NeedleMesh { mesh })
    }
}

impl NeedleMesh {
    /// The first surface met by the beam entering at lateral position (x, y) from z = `z0`.
    #[inline]
    pub fn first_hit(&self, x: f64, y: f64, z0: f64, max_depth: f64) -> Option<Hit> {
        let ray = Ray::new(Vector::new(x, y, z0), Vector::new(0.0, 0.0, 1.0));
        self.mesh
            .cast_local_ray_and_get_normal(&ray, max_depth - z0, false)
            .map(|h| Hit {
                z_um: z0 + h.time_of_impact,
                cos_incidence: h.normal.z.abs() / h.normal.length().max(1e-300),
            })
    }

    /// The lateral (x, y) bounding box of the mesh (µm): beams outside it cannot hit.
    pub fn lateral_bounds(&self) -> ([f64; 2], [f64; 2]) {
        let aabb = self.mesh.local_aabb();
        ([aabb.mins.x, aabb.mins.y], [aabb.maxs.x, aabb.maxs.y])
    }
}
