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
            st.n += 1;
            st.shadows += usize::from(e.shadow);
            st.lo = [st.lo[0].min(i), st.lo[1].min(j)];
            st.hi = [st.hi[0].max(i), st.hi[1].max(j)];
            st.m = [
                st.m[0] + x,
                st.m[1] + y,
                st.m[2] + x * x,
                st.m[3] + x * y,
                st.m[4] + y * y,
            ];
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
