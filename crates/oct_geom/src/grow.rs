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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::body::find_tool;
    use crate::segment::{Echo, MAX_CANDIDATES};

    const G: Grid = Grid {
        nx: 20,
        ny: 20,
        dxy: [10.0, 10.0],
        depth_um: [6.0, 2500.0],
        jump_um: 40.0,
    };

    fn put(c: &mut [Candidates], i: usize, j: usize, z: f64) {
        let slot = c[i * G.ny + j].iter_mut().find(|e| e.is_none()).unwrap();
        *slot = Some(Echo {
            z_um: z,
            peak: 10.0,
            shadow: true,
        });
    }

    /// A wide cylinder along x whose top, seen from above, lies at depth 100 under y = 100.
    fn cylinder() -> Cylinder {
        Cylinder {
            point: Vector3::new(0.0, 100.0, 1100.0),
            axis: Vector3::x(),
            radius: 1000.0,
            rms: 0.0,
            scale: 0.5,
            inliers: Vec::new(),
            arc_deg: 10.0,
        }
    }

    /// The depth of the cylinder's top under y.
    fn top(j: usize) -> f64 {
        let y = j as f64 * 10.0 - 100.0;
        1100.0 - (1000.0f64 * 1000.0 - y * y).sqrt()
    }

    /// The tool's body (i = 0..=5, j = 9, 10) plus `pieces`, grown along the cylinder.
    fn grow(pieces: &[(usize, usize, f64)]) -> (usize, Vec<(usize, usize)>) {
        let mut c = vec![[None; MAX_CANDIDATES]; G.nx * G.ny];
        for i in 0..=5 {
            for j in [9, 10] {
                put(&mut c, i, j, top(j));
            }
        }
        for &(i, j, z) in pieces {
            put(&mut c, i, j, z);
        }
        let (body, mut labels) = find_tool(&c, &G).unwrap();
        let mut members = body.members.clone();
        let cyl = cylinder();
        let surface = Surface {
            cyl: &cyl,
            up: -Vector3::z(),
            tol_um: 2.0,
        };
        let n = absorb(&c, &mut labels, &mut members, body.root, &surface, &G);
        assert_eq!(members.len(), 12 + n);
        (n, members)
    }

    fn on_top(is: std::ops::RangeInclusive<usize>, js: &[usize]) -> Vec<(usize, usize, f64)> {
        is.flat_map(|i| js.iter().map(move |&j| (i, j, top(j))))
            .collect()
    }

    #[test]
    fn a_piece_on_the_visible_surface_within_ten_pixels_joins() {
        // the tool ends at x = 50; a piece from x = 80 to 90 joins, then one at x = 190 (ten
        // pixels past the grown end) in a second round
        let mut pieces = on_top(8..=9, &[9, 10]);
        pieces.extend(on_top(19..=19, &[9, 10, 11]));
        let (n, members) = grow(&pieces);
        assert_eq!(n, 7);
        assert!(members.contains(&(19 * G.ny + 11, 0)));
        // the far piece alone is beyond reach
        assert_eq!(grow(&on_top(16..=19, &[9, 10])).0, 0);
        assert_eq!(grow(&on_top(15..=19, &[9, 10])).0, 10);
    }

    #[test]
    fn a_piece_off_the_surface_or_on_its_far_side_stays_out() {
        // 2 um off (the tolerance) joins, 2.5 um does not
        let at = |dz: f64| {
            on_top(8..=9, &[9, 10])
                .into_iter()
                .map(|(i, j, z)| (i, j, z + dz))
                .collect::<Vec<_>>()
        };
        assert_eq!(grow(&at(2.0)).0, 4);
        assert_eq!(grow(&at(-2.0)).0, 4);
        assert_eq!(grow(&at(2.5)).0, 0);
        // the underside, 2 R deeper: on the surface, but not the side the beam sees
        assert_eq!(grow(&at(2000.0)).0, 0);
    }

    #[test]
    fn a_piece_needs_three_fitting_echoes_and_70_percent_of_its_own() {
        assert_eq!(grow(&on_top(8..=8, &[9, 10])).0, 0);
        assert_eq!(grow(&on_top(8..=8, &[9, 10, 11])).0, 3);
        // 7 of 10 fit: joins (the misfits, 30 um deeper, stay out); 6 of 9 do not
        let mut p = on_top(8..=8, &[5, 6, 7, 8, 9, 10, 11]);
        p.extend([12, 13, 14].map(|j| (8, j, top(j) + 30.0)));
        assert_eq!(grow(&p).0, 7);
        p.remove(0);
        assert_eq!(grow(&p).0, 0);
    }

    #[test]
    fn a_piece_before_the_tool_joins_within_ten_pixels_too() {
        // the tool at the far end of the field (x = 140..190), the axis point beyond it so
        // that every position along the axis is negative
        let joined = |first: usize| {
            let mut c = vec![[None; MAX_CANDIDATES]; G.nx * G.ny];
            for i in 14..20 {
                for j in [9, 10] {
                    put(&mut c, i, j, top(j));
                }
            }
            for i in first..first + 2 {
                for j in [9, 10] {
                    put(&mut c, i, j, top(j));
                }
            }
            let (body, mut labels) = find_tool(&c, &G).unwrap();
            let mut members = body.members.clone();
            let mut cyl = cylinder();
            cyl.point.x = 1000.0;
            let surface = Surface {
                cyl: &cyl,
                up: -Vector3::z(),
                tol_um: 2.0,
            };
            absorb(&c, &mut labels, &mut members, body.root, &surface, &G)
        };
        // a piece ending at x = 40 (100 um before the tool) joins; one ending at 30 does not
        assert_eq!(joined(3), 4);
        assert_eq!(joined(2), 0);
    }

    #[test]
    fn one_echo_joins_per_ascan_the_shallowest() {
        // two echoes in each A-scan of the piece, both within the tolerance
        let mut p = on_top(8..=9, &[9, 10]);
        p.extend(
            on_top(8..=9, &[9, 10])
                .into_iter()
                .map(|(i, j, z)| (i, j, z - 1.5)),
        );
        let (n, members) = grow(&p);
        assert_eq!(n, 4);
        assert!(members[12..].iter().all(|&(_, s)| s == 1), "{members:?}");
    }
}
