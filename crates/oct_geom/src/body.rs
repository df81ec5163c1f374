//! Which bright body is the tool: candidate echoes joined over the A-scan grid, and the body
//! that looks like a tool picked among them.
//!
//! Neighbouring A-scans (8-connected) join when candidates lie within a depth jump of each
//! other. A tool is a compact, elongated bright body whose shaft leaves the field; a
//! structure that spans the whole lateral field (a DC line the row thresholds missed, a tissue
//! surface) is a *sheet* and never a tool, nor is a body of which less than [`MIN_SHADOW`]
//! casts a shadow (a tool is opaque, tissue fades gradually). Among the rest, a body scores by
//! how many of its echoes cast a shadow and whether exactly one of its ends leaves the field
//! (a tool's shaft does, its tip does not; a mirror image of a shaft leaves at both ends).

use crate::apex::{ends_leaving, split_at_apex};
use crate::segment::{Candidates, MAX_CANDIDATES};

/// Fewest A-scans a body needs to be considered.
pub const MIN_BODY: usize = 12;
/// A body spanning at least this fraction of both lateral extents is a sheet when it covers
/// [`SHEET_COVERAGE`] of the field or is not elongated ([`SHEET_ANISOTROPY`]).
const SHEET_SPAN: f64 = 0.8;
const SHEET_COVERAGE: f64 = 0.15;
const SHEET_ANISOTROPY: f64 = 6.0;
/// Bodies scored in full (the largest ones).
const SCORED: usize = 6;
/// A tool is opaque: at least this share of its echoes cast a shadow (tissue fades instead).
pub const MIN_SHADOW: f64 = 0.5;

/// Which body every candidate belongs to (union-find over `a * MAX_CANDIDATES + slot`).
#[derive(Debug, Clone)]
pub struct Labels {
    parent: Vec<u32>,
}

impl Labels {
    /// The body (its root) of candidate `slot` of A-scan `a`.
    pub fn root(&mut self, a: usize, slot: usize) -> usize {
        find(&mut self.parent, a * MAX_CANDIDATES + slot)
    }
}

/// The tool's body: one candidate per A-scan (the shallowest of the body's in it).
#[derive(Debug, Clone)]
pub struct Body {
    /// (A-scan index `i * ny + j`, candidate slot) of every member.
    pub members: Vec<(usize, usize)>,
    /// Number of bodies found (1 for a clean scan).
    pub n_bodies: usize,
    /// Fraction of all candidate echoes in this body.
    pub fraction: f64,
    /// Fraction of the members with a shadow beneath.
    pub shadow_fraction: f64,
    /// The body's root label.
    pub root: usize,
}

/// The grid and its edges, for telling where a body leaves the field.
#[derive(Debug, Clone, Copy)]
pub struct Grid {
    /// A-scans along x and y.
    pub nx: usize,
    /// A-scans along y.
    pub ny: usize,
    /// Lateral voxel sizes (µm).
    pub dxy: [f64; 2],
    /// Depths (µm) at or beyond which an echo touches the top or bottom of the usable field.
    pub depth_um: [f64; 2],
    /// Largest depth difference (µm) between joined neighbours.
    pub jump_um: f64,
}

#[derive(Debug, Clone, Default)]
struct Stats {
    n: usize,
    shadows: usize,
    lo: [usize; 2],
    hi: [usize; 2],
    m: [f64; 5], // sums of x, y, xx, xy, yy (µm)
}

impl Stats {
    /// Counts the A-scan at lateral position (x, y) µm into the moments.
    fn add_moments(&mut self, x: f64, y: f64) {
        self.n += 1;
        self.m = [
            self.m[0] + x,
            self.m[1] + y,
            self.m[2] + x * x,
            self.m[3] + x * y,
            self.m[4] + y * y,
        ];
    }
}

fn find(p: &mut [u32], mut a: usize) -> usize {
    while p[a] as usize != a {
        p[a] = p[p[a] as usize];
        a = p[a] as usize;
    }
    a
}

/// Joins candidates of neighbouring A-scans within `jump_um` in depth.
fn label(c: &[Candidates], g: &Grid) -> Vec<u32> {
    let mut parent: Vec<u32> = (0..(c.len() * MAX_CANDIDATES) as u32).collect();
    let (nx, ny) = (g.nx, g.ny);
    for i in 0..nx {
        for j in 0..ny {
            let a = i * ny + j;
            if c[a][0].is_none() {
                continue;
            }
            let mut nb = [usize::MAX; 4];
            if i > 0 {
                if j > 0 {
                    nb[0] = a - ny - 1;
                }
                nb[1] = a - ny;
                if j + 1 < ny {
                    nb[2] = a - ny + 1;
                }
            }
            if j > 0 {
                nb[3] = a - 1;
            }
            for (s, ea) in c[a].iter().enumerate() {
                let Some(ea) = ea else { break };
                for &b in nb.iter().filter(|&&b| b != usize::MAX) {
                    for (t, eb) in c[b].iter().enumerate() {
                        let Some(eb) = eb else { break };
                        if (ea.z_um - eb.z_um).abs() <= g.jump_um {
                            let ra = find(&mut parent, a * MAX_CANDIDATES + s);
                            let rb = find(&mut parent, b * MAX_CANDIDATES + t);
                            if ra != rb {
                                parent[ra.max(rb)] = ra.min(rb) as u32;
                            }
                        }
                    }
                }
            }
        }
    }
    parent
}

/// Statistics per body, indexed compactly (a volume has bodies for a few of its candidates).
struct BodyStats {
    /// Compact index of each root (`u32::MAX`: not a root of a candidate).
    index: Vec<u32>,
    stats: Vec<Stats>,
    /// The root of each compact index.
    root_of: Vec<usize>,
    /// Strong echoes in all.
    total: usize,
}

/// Counts, extents, shadows and lateral moments of every body of `parent`.
fn body_stats(c: &[Candidates], g: &Grid, parent: &mut [u32]) -> BodyStats {
    let mut index = vec![u32::MAX; parent.len()];
    let mut stats: Vec<Stats> = Vec::new();
    let mut root_of: Vec<usize> = Vec::new();
    let mut total = 0usize;
    for (a, cands) in c.iter().enumerate() {
        let (i, j) = (a / g.ny, a % g.ny);
        let (x, y) = (i as f64 * g.dxy[0], j as f64 * g.dxy[1]);
        for (s, e) in cands.iter().enumerate() {
            let Some(e) = e else { break };
            total += 1;
            let r = find(parent, a * MAX_CANDIDATES + s);
            if index[r] == u32::MAX {
                index[r] = stats.len() as u32;
                stats.push(Stats {
                    lo: [i, j],
                    hi: [i, j],
                    ..Stats::default()
                });
                root_of.push(r);
            }
            let st = &mut stats[index[r] as usize];
            st.add_moments(x, y);
            st.shadows += usize::from(e.shadow);
            st.lo = [st.lo[0].min(i), st.lo[1].min(j)];
            st.hi = [st.hi[0].max(i), st.hi[1].max(j)];
        }
    }
    BodyStats {
        index,
        stats,
        root_of,
        total,
    }
}

/// Picks the tool's body, or says why there is none; with the labels of every body.
pub fn find_tool(c: &[Candidates], g: &Grid) -> std::result::Result<(Body, Labels), String> {
    let mut parent = label(c, g);
    let BodyStats {
        index,
        stats,
        root_of,
        total,
    } = body_stats(c, g, &mut parent);
    let n_bodies = stats.len();
    if n_bodies == 0 {
        return Err("no A-scan shows a strong echo".into());
    }
    // The largest bodies, largest first (only they can be the tool).
    let mut order: Vec<usize> = (0..n_bodies).collect();
    let top = (SCORED + 8).min(n_bodies);
    if top < n_bodies {
        order.select_nth_unstable_by_key(top - 1, |&b| std::cmp::Reverse(stats[b].n));
        order.truncate(top);
    }
    order.sort_by_key(|&b| std::cmp::Reverse(stats[b].n));
    let largest = stats[order[0]].n;
    let wanted: Vec<usize> = order
        .iter()
        .copied()
        .filter(|&b| stats[b].n >= MIN_BODY)
        .collect();
    let mut pts_of = points_of(c, &mut parent, &index, &wanted, g);
    let (mut sheets, mut clear) = (0usize, 0usize);
    let mut best: Option<(f64, usize, Vec<Point>)> = None;
    for (w, &b) in wanted.iter().enumerate() {
        let st = &stats[b];
        let r = root_of[b];
        if is_sheet(st, g) {
            sheets += 1;
            continue;
        }
        if (st.shadows as f64) < MIN_SHADOW * st.n as f64 {
            clear += 1;
            continue;
        }
        let pts = std::mem::take(&mut pts_of[w]);
        for part in split_at_apex(pts, g) {
            let shape = match ends_leaving(&part, g) {
                1 => 1.0,
                0 => 0.35,
                _ => 0.5,
            };
            let score = part.iter().filter(|p| p.shadow).count() as f64 * shape;
            if part.len() >= MIN_BODY && best.as_ref().is_none_or(|b| score > b.0) {
                best = Some((score, r, part));
            }
        }
    }
    let Some((_, root, part)) = best else {
        return Err(if sheets > 0 || clear > 0 {
            format!(
                "the strong echoes form {sheets} layer(s) spanning the field (a DC line, saturated rows or a tissue \
                 surface) and {clear} bodies that cast no shadow (tissue), and no opaque, compact body of at least \
                 {MIN_BODY} A-scans besides"
            )
        } else {
            format!(
                "{total} strong echoes in {n_bodies} bodies, the largest of {largest} A-scans; at least {MIN_BODY} \
                 are needed: check that the tool is in the field of view, or pass a lower threshold"
            )
        });
    };
    let count = stats[index[root] as usize].n;
    Ok((
        body_of(&part, root, n_bodies, count, total),
        Labels { parent },
    ))
}

/// A candidate of a body: where it is and whether it casts a shadow.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Point {
    pub(crate) a: usize,
    pub(crate) slot: usize,
    pub(crate) xy: [f64; 2],
    pub(crate) z: f64,
    pub(crate) edge: bool,
    pub(crate) shadow: bool,
}

/// The candidates of each of the `wanted` bodies (compact indices), in one pass.
fn points_of(
    c: &[Candidates],
    parent: &mut [u32],
    index: &[u32],
    wanted: &[usize],
    g: &Grid,
) -> Vec<Vec<Point>> {
    let mut slot = std::collections::HashMap::with_capacity(wanted.len());
    for (w, &b) in wanted.iter().enumerate() {
        slot.insert(b as u32, w);
    }
    let mut out: Vec<Vec<Point>> = vec![Vec::new(); wanted.len()];
    for (a, cands) in c.iter().enumerate() {
        let (i, j) = (a / g.ny, a % g.ny);
        for (s, e) in cands.iter().enumerate() {
            let Some(e) = e else { break };
            let r = find(parent, a * MAX_CANDIDATES + s);
            if let Some(&w) = slot.get(&index[r]) {
                out[w].push(Point {
                    a,
                    slot: s,
                    xy: [i as f64 * g.dxy[0], j as f64 * g.dxy[1]],
                    z: e.z_um,
                    edge: at_edge(i, j, e.z_um, g),
                    shadow: e.shadow,
                });
            }
        }
    }
    out
}

/// The body of `pts`: per A-scan the shallowest point (the tool's top surface).
fn body_of(pts: &[Point], root: usize, n_bodies: usize, count: usize, total: usize) -> Body {
    let mut by_scan: std::collections::BTreeMap<usize, Point> = std::collections::BTreeMap::new();
    for p in pts {
        by_scan
            .entry(p.a)
            .and_modify(|q| {
                if p.z < q.z {
                    *q = *p;
                }
            })
            .or_insert(*p);
    }
    let members: Vec<(usize, usize)> = by_scan.values().map(|p| (p.a, p.slot)).collect();
    let shadows = by_scan.values().filter(|p| p.shadow).count();
    Body {
        shadow_fraction: shadows as f64 / members.len().max(1) as f64,
        fraction: count.min(pts.len()) as f64 / total.max(1) as f64,
        members,
        n_bodies,
        root,
    }
}

fn is_sheet(st: &Stats, g: &Grid) -> bool {
    let span_x = (st.hi[0] - st.lo[0] + 1) as f64 / g.nx as f64;
    let span_y = (st.hi[1] - st.lo[1] + 1) as f64 / g.ny as f64;
    if span_x < SHEET_SPAN || span_y < SHEET_SPAN {
        return false;
    }
    let coverage = st.n as f64 / (g.nx * g.ny) as f64;
    let (l1, l2) = lateral_variances(st);
    coverage >= SHEET_COVERAGE || l1 < SHEET_ANISOTROPY * l2.max(1e-300)
}

/// Variances along the two lateral principal directions (largest first).
fn lateral_variances(st: &Stats) -> (f64, f64) {
    let n = st.n as f64;
    let (mx, my) = (st.m[0] / n, st.m[1] / n);
    let (sxx, sxy, syy) = (
        st.m[2] / n - mx * mx,
        st.m[3] / n - mx * my,
        st.m[4] / n - my * my,
    );
    let tr = 0.5 * (sxx + syy);
    let d = (0.25 * (sxx - syy).powi(2) + sxy * sxy).sqrt();
    (tr + d, (tr - d).max(0.0))
}

/// Whether a point of the body lies at the field's boundary (lateral, or the usable depth).
pub fn at_edge(i: usize, j: usize, z_um: f64, g: &Grid) -> bool {
    i <= 1
        || j <= 1
        || i + 2 >= g.nx
        || j + 2 >= g.ny
        || z_um <= g.depth_um[0]
        || z_um >= g.depth_um[1]
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::apex::{ends_leaving, split_at_apex};
    use crate::segment::Echo;

    /// 20 x 20 A-scans of 10 um, the usable depth 6..500 um, neighbours joined within 40 um.
    pub(crate) const G: Grid = Grid {
        nx: 20,
        ny: 20,
        dxy: [10.0, 10.0],
        depth_um: [6.0, 500.0],
        jump_um: 40.0,
    };

    fn empty() -> Vec<Candidates> {
        vec![[None; MAX_CANDIDATES]; G.nx * G.ny]
    }

    /// Puts an echo at depth `z` into the first free slot of A-scan (i, j).
    fn put(c: &mut [Candidates], i: usize, j: usize, z: f64, shadow: bool) {
        let slot = c[i * G.ny + j].iter_mut().find(|e| e.is_none()).unwrap();
        *slot = Some(Echo {
            z_um: z,
            peak: 10.0,
            shadow,
        });
    }

    fn scans(b: &Body) -> Vec<usize> {
        b.members.iter().map(|m| m.0).collect()
    }

    #[test]
    fn the_tool_is_the_body_with_one_end_leaving_the_field_not_the_largest() {
        let mut c = empty();
        // the tool: along x at j = 10 from the field's edge to i = 12, 13 A-scans
        for i in 0..=12 {
            put(&mut c, i, 10, 100.0, true);
        }
        // inside the field, two rows thick: 26 A-scans, no end leaving (score 26 x 0.35)
        for i in 5..=17 {
            put(&mut c, i, 3, 200.0, true);
            put(&mut c, i, 4, 200.0, true);
        }
        // across the whole field, both ends leaving (score 20 x 0.5)
        for i in 0..20 {
            put(&mut c, i, 16, 300.0, true);
        }
        let (b, mut labels) = find_tool(&c, &G).unwrap();
        assert_eq!(
            scans(&b),
            (0..=12).map(|i| i * G.ny + 10).collect::<Vec<_>>()
        );
        assert_eq!(b.n_bodies, 3);
        assert_eq!(b.fraction, 13.0 / 59.0);
        assert_eq!(b.shadow_fraction, 1.0);
        assert_eq!(labels.root(10, 0), b.root);
        assert_ne!(labels.root(5 * G.ny + 3, 0), b.root);
    }

    #[test]
    fn a_body_keeps_the_shallowest_echo_of_each_ascan() {
        let mut c = empty();
        for i in 0..=12 {
            // a deeper echo (joined through the neighbours, 30 um apart) first in odd A-scans
            if i % 2 == 1 {
                put(&mut c, i, 10, 130.0, i % 4 == 1);
            }
            put(&mut c, i, 10, 100.0, true);
        }
        let (b, _) = find_tool(&c, &G).unwrap();
        assert_eq!(b.n_bodies, 1);
        assert_eq!(scans(&b).len(), 13);
        for &(a, s) in &b.members {
            assert_eq!(c[a][s].unwrap().z_um, 100.0, "A-scan {a}");
        }
        // every candidate is the body's: the fraction counts them all
        assert_eq!(b.fraction, 1.0);
        assert_eq!(b.shadow_fraction, 1.0);
    }

    #[test]
    fn neighbours_join_across_both_diagonals_within_the_depth_jump() {
        let mut c = empty();
        for k in 2..16 {
            put(&mut c, k, k, 100.0, true);
            put(&mut c, k, 19 - k, 300.0, true);
        }
        let (b, _) = find_tool(&c, &G).unwrap();
        assert_eq!(b.n_bodies, 2);
        assert_eq!(b.members.len(), 14);
        // depth steps of exactly the jump join; a hair more splits
        for (step, bodies) in [(40.0, 1), (40.001, 2)] {
            let mut c = empty();
            for i in 0..16 {
                for j in [8, 9] {
                    put(&mut c, i, j, if i < 8 { 100.0 } else { 100.0 + step }, true);
                }
            }
            let (b, _) = find_tool(&c, &G).unwrap();
            assert_eq!(b.n_bodies, bodies, "step {step}");
        }
    }

    #[test]
    fn a_body_needs_12_ascans() {
        for (n, ok) in [(11, false), (12, true)] {
            let mut c = empty();
            for i in 0..n {
                put(&mut c, i, 8, 100.0, true);
            }
            put(&mut c, 15, 15, 300.0, true);
            match find_tool(&c, &G) {
                Ok((b, _)) => assert!(ok && b.members.len() == n),
                Err(e) => {
                    assert!(!ok, "{n}: {e}");
                    assert_eq!(
                        e,
                        "12 strong echoes in 2 bodies, the largest of 11 A-scans; at least 12 are \
                         needed: check that the tool is in the field of view, or pass a lower threshold"
                    );
                }
            }
        }
        assert_eq!(
            find_tool(&empty(), &G).unwrap_err(),
            "no A-scan shows a strong echo"
        );
    }

    #[test]
    fn a_body_half_of_which_casts_no_shadow_is_tissue() {
        for (shadows, ok) in [(6, false), (7, true)] {
            let mut c = empty();
            for i in 0..14 {
                put(&mut c, i, 8, 100.0, i < shadows);
            }
            match find_tool(&c, &G) {
                Ok((b, _)) => assert!(ok && b.shadow_fraction == 0.5),
                Err(e) => {
                    assert!(!ok, "{e}");
                    assert!(
                        e.contains("0 layer(s)") && e.contains("and 1 bodies that cast no shadow"),
                        "{e}"
                    );
                }
            }
        }
    }

    #[test]
    fn a_body_spanning_the_field_is_a_sheet_unless_thin_and_elongated() {
        // a square 16 A-scans wide (0.8 of the field each way): a sheet
        let mut c = empty();
        for i in 2..18 {
            for j in 2..18 {
                put(&mut c, i, j, 100.0, true);
            }
        }
        let e = find_tool(&c, &G).unwrap_err();
        assert!(
            e.contains("form 1 layer(s)") && e.contains("and 0 bodies"),
            "{e}"
        );
        // 15 wide (0.75): not a sheet
        let mut c = empty();
        for i in 2..17 {
            for j in 2..17 {
                put(&mut c, i, j, 100.0, true);
            }
        }
        assert_eq!(find_tool(&c, &G).unwrap().0.members.len(), 225);
        // a plus sign across the field covers 10 % of it, but is not elongated: a sheet
        let mut c = empty();
        for k in 0..20 {
            put(&mut c, k, 10, 100.0, true);
            if k != 10 {
                put(&mut c, 10, k, 100.0, true);
            }
        }
        assert!(find_tool(&c, &G).unwrap_err().contains("form 1 layer(s)"));
        // bands 3 A-scans wide across the field, either way (15 % of the field): narrow, not
        // sheets
        for along_y in [true, false] {
            let mut c = empty();
            for k in 0..20 {
                for w in 8..11 {
                    let (i, j) = if along_y { (w, k) } else { (k, w) };
                    put(&mut c, i, j, 100.0, true);
                }
            }
            assert_eq!(find_tool(&c, &G).unwrap().0.members.len(), 60);
        }
        // a diagonal line across the field: elongated, a tool
        let mut c = empty();
        for k in 0..20 {
            put(&mut c, k, k, 100.0, true);
        }
        assert_eq!(find_tool(&c, &G).unwrap().0.members.len(), 20);
    }

    fn stats_of(xy: &[(f64, f64)]) -> Stats {
        let mut st = Stats::default();
        for &(x, y) in xy {
            st.add_moments(x, y);
        }
        st
    }

    #[test]
    fn lateral_variances_are_the_principal_variances_of_the_positions() {
        let close =
            |(a, b): (f64, f64), (c, d): (f64, f64)| (a - c).abs() < 1e-9 && (b - d).abs() < 1e-9;
        let line = stats_of(&[(0.0, 0.0), (10.0, 0.0), (20.0, 0.0)]);
        assert!(close(lateral_variances(&line), (200.0 / 3.0, 0.0)));
        let diag = stats_of(&[(0.0, 0.0), (10.0, 10.0), (20.0, 20.0)]);
        assert!(close(lateral_variances(&diag), (400.0 / 3.0, 0.0)));
        let rect = stats_of(&[(0.0, 0.0), (20.0, 0.0), (0.0, 10.0), (20.0, 10.0)]);
        assert!(close(lateral_variances(&rect), (100.0, 25.0)));
        // the same rectangle turned by 30 degrees
        let (c, s) = (30f64.to_radians().cos(), 30f64.to_radians().sin());
        let turned: Vec<(f64, f64)> = [(0.0, 0.0), (20.0, 0.0), (0.0, 10.0), (20.0, 10.0)]
            .iter()
            .map(|&(x, y)| (c * x - s * y + 5.0, s * x + c * y - 3.0))
            .collect();
        assert!(close(lateral_variances(&stats_of(&turned)), (100.0, 25.0)));
    }

    #[test]
    fn the_edge_is_two_ascans_wide_laterally_and_inclusive_in_depth() {
        let mid = |i: usize, j: usize| at_edge(i, j, 100.0, &G);
        for k in [0, 1, 18, 19] {
            assert!(mid(k, 10) && mid(10, k), "{k}");
        }
        for k in [2, 10, 17] {
            assert!(!mid(k, 10) && !mid(10, k), "{k}");
        }
        assert!(at_edge(10, 10, 6.0, &G) && at_edge(10, 10, 500.0, &G));
        assert!(!at_edge(10, 10, 6.001, &G) && !at_edge(10, 10, 499.999, &G));
    }

    pub(crate) fn point(i: usize, j: usize, z: f64, edge: bool) -> Point {
        Point {
            a: i * G.ny + j,
            slot: 0,
            xy: [i as f64 * G.dxy[0], j as f64 * G.dxy[1]],
            z,
            edge,
            shadow: true,
        }
    }

    /// Two rows of A-scans along x, depth `z(i)`.
    pub(crate) fn rows(z: impl Fn(usize) -> f64) -> Vec<Point> {
        (0..20)
            .flat_map(|i| [9, 10].map(|j| (i, j)))
            .map(|(i, j)| point(i, j, z(i), false))
            .collect()
    }

    #[test]
    fn a_v_touching_the_top_splits_at_its_apex() {
        let v = |base: f64| rows(move |i| base + 10.0 * (i as f64 - 10.0).abs());
        let parts = split_at_apex(v(10.0), &G);
        assert_eq!(parts.len(), 2);
        assert_eq!((parts[0].len(), parts[1].len()), (22, 18));
        assert!(parts[0].iter().all(|p| p.xy[0] <= 100.0));
        // the apex lower than the top band (6 + 40 um): whole
        assert_eq!(split_at_apex(v(46.0), &G).len(), 2);
        assert_eq!(split_at_apex(v(46.5), &G).len(), 1);
        // a straight shaft leaving through the top: whole
        assert_eq!(split_at_apex(rows(|i| 10.0 + 10.0 * i as f64), &G).len(), 1);
        // arms rising less than 20 um on average: whole
        let shallow = rows(|i| 10.0 + 3.0 * (i as f64 - 10.0).abs());
        assert_eq!(split_at_apex(shallow, &G).len(), 1);
        assert_eq!(split_at_apex(Vec::new(), &G).len(), 1);
    }

    #[test]
    fn an_arm_of_under_12_points_does_not_split() {
        // the apex at i = 11: 6 A-scans (12 points) beyond its band on the right; at 12, 5
        let z = |i: usize| 10.0 + 10.0 * (i as f64 - 11.0).abs();
        assert_eq!(split_at_apex(rows(z), &G).len(), 2);
        let z = |i: usize| 10.0 + 10.0 * (i as f64 - 12.0).abs();
        assert_eq!(split_at_apex(rows(z), &G).len(), 1);
    }

    #[test]
    fn ends_leaving_counts_each_end_within_two_pixels_that_touches_the_edge() {
        let line = |edges: &[usize]| -> Vec<Point> {
            (2..16)
                .map(|i| point(i, 8, 100.0, edges.contains(&i)))
                .collect()
        };
        assert_eq!(ends_leaving(&line(&[]), &G), 0);
        assert_eq!(ends_leaving(&line(&[2]), &G), 1);
        assert_eq!(ends_leaving(&line(&[15]), &G), 1);
        // two pixels (20 um) from either end still counts; three does not
        assert_eq!(ends_leaving(&line(&[4, 13]), &G), 2);
        assert_eq!(ends_leaving(&line(&[5, 12]), &G), 0);
        // along y, and along a diagonal
        let col: Vec<Point> = (2..16).map(|j| point(8, j, 100.0, j == 15)).collect();
        assert_eq!(ends_leaving(&col, &G), 1);
        let diag: Vec<Point> = (2..16).map(|k| point(k, k, 100.0, k == 2)).collect();
        assert_eq!(ends_leaving(&diag, &G), 1);
    }
}
