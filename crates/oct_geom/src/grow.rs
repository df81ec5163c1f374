//! Growing the tool's body along its fitted cylinder: pieces of the same tool that a line
//! across the field split off are joined back.
//!
//! Where the tool crosses the DC line its echo interferes with the line's and the row's raised
//! threshold hides it for a few A-scans; axial motion between B-scans or a coarse survey
//! sampling can break it too. The body chosen first may then be only one piece (often the
//! shaft's, which leaves the field). Any other body most of whose echoes lie on the fitted
//! cylinder's visible surface, close along the axis to what is already the tool, is the same
//! tool and joins it.

use crate::body::{Grid, Labels};
use crate::cylinder::Cylinder;
use crate::segment::Candidates;
use nalgebra::Vector3;
use std::collections::HashMap;

/// A body joins when at least this share of its echoes fit the cylinder.
const FIT_SHARE: f64 = 0.7;
/// A body joins only if it has at least this many fitting echoes.
const MIN_FIT: usize = 3;
/// Largest axial gap (in lateral pixels) between a joining body and the tool.
const GAP_PIXELS: f64 = 10.0;
/// Rounds of joining (each may bring the tool's end closer to the next piece).
const ROUNDS: usize = 4;

#[derive(Default)]
struct Piece {
    total: usize,
    fit: Vec<(usize, usize, f64)>, // (A-scan, slot, depth)
    lo: f64,
    hi: f64,
}

/// The tool's fitted surface: the cylinder, its visible side and how close an echo must be.
pub struct Surface<'a> {
    /// The fitted cylinder.
    pub cyl: &'a Cylinder,
    /// Unit direction from the axis to the side the beam sees.
    pub up: Vector3<f64>,
    /// Largest distance (µm) of a joining echo from the surface.
    pub tol_um: f64,
}

/// Adds to `members` (one (A-scan, slot) per A-scan) the other bodies that lie on the
/// surface's visible side. Returns how many echoes joined.
pub fn absorb(
    c: &[Candidates],
    labels: &mut Labels,
    members: &mut Vec<(usize, usize)>,
    own_root: usize,
    surface: &Surface<'_>,
    g: &Grid,
) -> usize {
    let (cyl, up, tol_um) = (surface.cyl, &surface.up, surface.tol_um);
    let ny = g.ny;
    let pos =
        |a: usize, z: f64| Vector3::new((a / ny) as f64 * g.dxy[0], (a % ny) as f64 * g.dxy[1], z);
    let along = |p: &Vector3<f64>| (p - cyl.point).dot(&cyl.axis);
    let mut taken = vec![false; c.len()];
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &(a, s) in members.iter() {
        taken[a] = true;
        if let Some(e) = c[a][s] {
            let t = along(&pos(a, e.z_um));
            (lo, hi) = (lo.min(t), hi.max(t));
        }
    }
    // Every other body's echoes, and which of them fit the cylinder's visible surface.
    let mut pieces: HashMap<usize, Piece> = HashMap::new();
    for (a, cands) in c.iter().enumerate() {
        for (s, e) in cands.iter().enumerate() {
            let Some(e) = e else { break };
            let root = labels.root(a, s);
            if root == own_root {
                continue;
            }
            let piece = pieces.entry(root).or_insert_with(|| Piece {
                lo: f64::INFINITY,
                hi: f64::NEG_INFINITY,
                ..Piece::default()
            });
            piece.total += 1;
            let p = pos(a, e.z_um);
            let d = p - cyl.point;
            let t = d.dot(&cyl.axis);
            let perp = d - cyl.axis * t;
            if (perp.norm() - cyl.radius).abs() <= tol_um && perp.dot(up) > 0.0 {
                piece.fit.push((a, s, e.z_um));
                (piece.lo, piece.hi) = (piece.lo.min(t), piece.hi.max(t));
            }
        }
    }
    let gap = GAP_PIXELS * g.dxy[0].max(g.dxy[1]);
    let mut joined = 0;
    for _ in 0..ROUNDS {
        let mut grew = false;
        for piece in pieces.values_mut() {
            let n = piece.fit.len();
            let near = piece.lo <= hi + gap && piece.hi >= lo - gap;
            if n < MIN_FIT || (n as f64) < FIT_SHARE * piece.total as f64 || !near {
                continue;
            }
            // One echo per A-scan: the shallowest (the top surface).
            piece
                .fit
                .sort_by(|x, y| x.0.cmp(&y.0).then(x.2.total_cmp(&y.2)));
            for &(a, s, _) in piece.fit.iter() {
                if !taken[a] {
                    taken[a] = true;
                    members.push((a, s));
                    joined += 1;
                }
            }
            (lo, hi) = (lo.min(piece.lo), hi.max(piece.hi));
            piece.fit.clear();
            grew = true;
        }
        if !grew {
            break;
        }
    }
    joined
}
