//! The pore network's geometry: domains as the faces of the planar contact graph.
//!
//! Vertices are the particles that have a contact, one node per particle-wall contact (the
//! particle's centre projected on the wall) and the four box corners. Edges are the network
//! contacts (see [`select_edges`]), the particle-wall contacts and the wall pieces between
//! consecutive wall nodes. Faces are traced with the usual half-edge rule (at each vertex the
//! next edge is the one clockwise after the reverse of the arriving edge), so every bounded
//! face is walked counter-clockwise with the face on its left; the walk around the outside of
//! the box is dropped, and the walk around a cluster that touches nothing else is attached to
//! the face that encloses it.
//!
//! A domain's volume is the area of its polygon of vertex positions, minus the sector of each
//! particle inside it (interior angle times r^2/2), plus half the lens of each pair of
//! consecutive overlapping particles (subtracted twice otherwise), plus half the cap of a
//! particle cut by a wall; then floored (SPEC section 2). The pressure force on a particle is
//! p times the chord between its two contact points on the loop, directed into the particle
//! (the integral of p*n over the arc facing the domain); wall pieces carry p times their
//! length onto the wall.

use crate::engine::team::{for_ranges, map_parts, ranges, SharedSlice};
use crate::engine::World;
use crate::math::{atan2, Vec2};
use crate::model::{Axis, Model};
use rayon::prelude::*;

const WALL_TAG: u64 = 1 << 40;
const CORNER_TAG: u64 = 2 << 40;
/// Marker for "no domain".
pub const NONE: u32 = u32::MAX;

/// A vertex of the network, encoded so that the same vertex has the same key across rebuilds.
#[derive(
    Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
pub enum Vert {
    Particle(u32),
    /// The node where particle `1` touches wall `0`.
    Wall(u8, u32),
    /// The corner of an x-wall and a y-wall.
    Corner(u8, u8),
}

impl Vert {
    pub fn key(self) -> u64 {
        match self {
            Vert::Particle(i) => i as u64,
            Vert::Wall(k, i) => WALL_TAG | ((k as u64) << 32) | i as u64,
            Vert::Corner(a, b) => CORNER_TAG | ((a as u64) << 8) | b as u64,
        }
    }
    pub fn pos(self, w: &World) -> Vec2 {
        match self {
            Vert::Particle(i) => w.p.pos[i as usize],
            Vert::Wall(k, i) => {
                let wall = &w.walls[k as usize];
                let c = w.p.pos[i as usize];
                match wall.axis {
                    Axis::X => Vec2::new(wall.pos, c.y),
                    Axis::Y => Vec2::new(c.x, wall.pos),
                }
            }
            Vert::Corner(a, b) => Vec2::new(w.walls[a as usize].pos, w.walls[b as usize].pos),
        }
    }
}

/// The contacts that bound domains.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct EdgeSet {
    /// Particle pairs (i < j), sorted.
    pub pp: Vec<(u32, u32)>,
    /// (wall, particle) contacts, sorted.
    pub pw: Vec<(u8, u32)>,
}

/// Which contacts bound domains now. A bonded pair always does; an unbonded pair joins when
/// its particles overlap and leaves when its surface gap exceeds `gap_off` (hysteresis against
/// contacts flickering at zero overlap); particle-wall contacts likewise. `prev` is the
/// previous candidate set (before [`planarize`]).
pub fn select_edges(w: &World, prev: &EdgeSet, gap_off: f64) -> EdgeSet {
    // in contact order, which is (i, j) order
    let pp: Vec<(u32, u32)> = w
        .contacts
        .par_iter()
        .with_min_len(1024)
        .filter_map(|c| pair_selected(w, c, prev, gap_off).then_some((c.i, c.j)))
        .collect();
    EdgeSet {
        pp,
        pw: wall_edges(w, prev, gap_off),
    }
}

/// Whether [`select_edges`] would give a set other than `prev`, found without building it:
/// the pairs it would select are compared with `prev`'s in order as they come, so a cycle
/// whose set has not changed (nearly every cycle) allocates nothing. On the world's team
/// the contacts are cut into one stretch a thread: the contacts and `prev`'s pairs are both
/// in (i, j) order, so a stretch's selected pairs must be exactly `prev`'s pairs from its
/// first contact's key to the next stretch's (from the first pair, and to the last, at the
/// ends), and the set is unchanged if and only if every stretch finds its own.
pub fn edges_changed(w: &World, prev: &EdgeSet, gap_off: f64) -> bool {
    let cs = &w.contacts;
    let n = cs.len();
    let cuts = ranges(w.team(), n, 1, EDGE_CHUNK);
    // the position in prev's pairs of the first pair at or after contact k's key (past the
    // last contact: the end)
    let from = |k: usize| {
        if k >= n {
            prev.pp.len()
        } else {
            prev.pp.partition_point(|&p| p < (cs[k].i, cs[k].j))
        }
    };
    let changed = map_parts(w.team(), cuts.len(), |s| {
        let r = cuts[s].clone();
        let mut k = if s == 0 { 0 } else { from(r.start) };
        let end = if s + 1 == cuts.len() {
            prev.pp.len()
        } else {
            from(r.end)
        };
        for c in &cs[r] {
            if pair_selected(w, c, prev, gap_off) {
                if k >= end || prev.pp[k] != (c.i, c.j) {
                    return true;
                }
                k += 1;
            }
        }
        k != end
    });
    cuts.is_empty() && !prev.pp.is_empty()
        || changed.contains(&true)
        || wall_edges(w, prev, gap_off) != prev.pw
}

/// Contacts a part of [`edges_changed`] without a team (through rayon).
const EDGE_CHUNK: usize = 4096;

/// Whether pair contact `c` bounds domains (see [`select_edges`]). Whether the pair was in
/// the last set is looked up only for the few unbonded pairs inside the hysteresis band.
#[inline(always)]
fn pair_selected(w: &World, c: &crate::model::Contact, prev: &EdgeSet, gap_off: f64) -> bool {
    if c.model != Model::Rolling {
        return true;
    }
    let (i, j) = (c.i as usize, c.j as usize);
    let d = (w.p.pos[j] - w.p.pos[i]).norm();
    let gap = d - w.p.radius[i] - w.p.radius[j];
    gap < 0.0 || (gap < gap_off && prev.pp.binary_search(&(c.i, c.j)).is_ok())
}

/// The particle-wall contacts that bound domains (see [`select_edges`]), sorted.
fn wall_edges(w: &World, prev: &EdgeSet, gap_off: f64) -> Vec<(u8, u32)> {
    let mut pw = Vec::new();
    for (kw, wall) in w.walls.iter().enumerate() {
        for &i in w.wall_candidates(kw) {
            let ov = wall.overlap_at(w.p.pos[i as usize], w.p.radius[i as usize]);
            let key = (kw as u8, i);
            if ov > 0.0 || (ov > -gap_off && prev.pw.binary_search(&key).is_ok()) {
                pw.push(key);
            }
        }
    }
    pw.sort_unstable();
    pw
}

/// Make the candidate set planar: where two pair segments cross (possible under large
/// overlaps), the weaker is dropped: unbonded before bonded, then the one with the smaller
/// overlap relative to its radii.
pub fn planarize(w: &World, edges: &EdgeSet) -> EdgeSet {
    let mut pp = edges.pp.clone();
    let strength: Vec<f64> = pp
        .iter()
        .map(|&(i, j)| {
            let bonded = w
                .contacts
                .binary_search_by(|c| (c.i, c.j).cmp(&(i, j)))
                .map(|k| w.contacts[k].model != Model::Rolling)
                .unwrap_or(false);
            let (i, j) = (i as usize, j as usize);
            let gap = (w.p.pos[j] - w.p.pos[i]).norm() - w.p.radius[i] - w.p.radius[j];
            (if bonded { 1.0 } else { 0.0 }) - gap / (w.p.radius[i] + w.p.radius[j])
        })
        .collect();
    remove_crossings(w, &mut pp, &strength);
    EdgeSet {
        pp,
        pw: edges.pw.clone(),
    }
}

fn orient(a: Vec2, b: Vec2, c: Vec2) -> f64 {
    (b - a).cross(c - a)
}

fn segments_cross(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> bool {
    let o1 = orient(a, b, c);
    let o2 = orient(a, b, d);
    let o3 = orient(c, d, a);
    let o4 = orient(c, d, b);
    o1 * o2 < 0.0 && o3 * o4 < 0.0
}

fn remove_crossings(w: &World, pp: &mut Vec<(u32, u32)>, strength: &[f64]) {
    if pp.is_empty() {
        return;
    }
    let seg = |e: (u32, u32)| (w.p.pos[e.0 as usize], w.p.pos[e.1 as usize]);
    let mut lmax: f64 = 0.0;
    let (mut lo, mut hi) = (Vec2::new(f64::MAX, f64::MAX), Vec2::new(f64::MIN, f64::MIN));
    for &e in pp.iter() {
        let (a, b) = seg(e);
        lmax = lmax.max((b - a).norm());
        let m = (a + b) * 0.5;
        lo = Vec2::new(lo.x.min(m.x), lo.y.min(m.y));
        hi = Vec2::new(hi.x.max(m.x), hi.y.max(m.y));
    }
    let cell = lmax.max(1e-12);
    let nx = (((hi.x - lo.x) / cell) as usize + 1).min(1 << 15);
    let ny = (((hi.y - lo.y) / cell) as usize + 1).min(1 << 15);
    let cell_of = |m: Vec2| -> (usize, usize) {
        (
            (((m.x - lo.x) / cell) as usize).min(nx - 1),
            (((m.y - lo.y) / cell) as usize).min(ny - 1),
        )
    };
    let mut order: Vec<(usize, u32)> = pp
        .iter()
        .enumerate()
        .map(|(k, &e)| {
            let (a, b) = seg(e);
            let (cx, cy) = cell_of((a + b) * 0.5);
            (cy * nx + cx, k as u32)
        })
        .collect();
    order.sort_unstable();
    let mut start = vec![0u32; nx * ny + 1];
    for &(c, _) in &order {
        start[c + 1] += 1;
    }
    for c in 0..nx * ny {
        start[c + 1] += start[c];
    }
    let mut removed = vec![false; pp.len()];
    for k in 0..pp.len() {
        if removed[k] {
            continue;
        }
        let e = pp[k];
        let (a, b) = seg(e);
        let (cx, cy) = cell_of((a + b) * 0.5);
        'outer: for gy in cy.saturating_sub(1)..(cy + 2).min(ny) {
            for gx in cx.saturating_sub(1)..(cx + 2).min(nx) {
                let c = gy * nx + gx;
                for &(_, m) in &order[start[c] as usize..start[c + 1] as usize] {
                    let m = m as usize;
                    if m <= k || removed[m] {
                        continue;
                    }
                    let f = pp[m];
                    if f.0 == e.0 || f.0 == e.1 || f.1 == e.0 || f.1 == e.1 {
                        continue;
                    }
                    let (c1, d1) = seg(f);
                    if segments_cross(a, b, c1, d1) {
                        if strength[m] < strength[k] {
                            removed[m] = true;
                        } else {
                            removed[k] = true;
                            break 'outer;
                        }
                    }
                }
            }
        }
    }
    let mut k = 0;
    pp.retain(|_| {
        k += 1;
        !removed[k - 1]
    });
}

/// One corner of a domain's loop: the loop arrives at `v` from `prev` and leaves to `next`.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct Entry {
    pub prev: Vert,
    pub v: Vert,
    pub next: Vert,
}

/// A pipe of the network: a particle pair or a particle-wall contact between two domains.
#[derive(Clone, Copy, Debug, serde::Serialize, serde::Deserialize)]
pub struct NetPipe {
    pub a: u32,
    pub b: u32,
    pub i: u32,
    /// The other particle, or `u32::MAX` for a wall contact (then `wall` names the wall).
    pub j: u32,
    pub wall: u8,
}

/// The traced network: domains as loops of entries, pipes, and how to find them again.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Topology {
    /// Entries of domain d: `entries[start[d]..start[d + 1]]` (its loops one after another).
    pub start: Vec<u32>,
    pub entries: Vec<Entry>,
    /// Whether the domain touches a wall.
    pub at_wall: Vec<bool>,
    pub pipes: Vec<NetPipe>,
    /// (from key, to key) -> domain on its left, sorted, for mapping contents across rebuilds.
    pub half_edges: Vec<(u64, u64, u32)>,
    /// The domain containing the hole centre, if any.
    pub hole: Option<u32>,
    /// Per particle, the entries where it is the vertex (CSR), for the force gather.
    pub part_start: Vec<u32>,
    pub part_entries: Vec<u32>,
    /// Loops around isolated clusters that no domain encloses (dropped).
    pub orphan_loops: u32,
    /// Area of the particles with no network contact floating inside each domain (they
    /// displace fluid but bound nothing).
    pub floating_area: Vec<f64>,
    pub floating: u32,
    /// The particle pairs (i < j) consecutive on some loop: each bounds two loops, so its
    /// contact points and lens are computed once per step for both.
    pub pairs: Vec<(u32, u32)>,
    /// Per entry of a particle vertex: its halves toward `prev` and `next`, `2*pair + s` with
    /// `s = 1` when the vertex is the pair's second particle ([`NONE`] toward a wall node or
    /// a corner); then, where both halves are pairs' and `next` is a particle (the common
    /// entry between three particles, which the geometry takes by a short path without
    /// reading the entry), the vertex and that next particle, else [`NONE`] twice.
    pub halves: Vec<[u32; 4]>,
    /// For the short path's unchecked reads: one past the largest particle index and one
    /// past the largest half index among the short entries of [`Self::halves`] (set when
    /// they are built, and by [`Self::set_bounds`] after a deserialisation).
    #[serde(skip)]
    pub short_bounds: Option<(u32, u32)>,
    /// One past the largest entry in [`Self::part_entries`], for the unchecked reads of the
    /// particles' pressure forces (set with [`Self::short_bounds`]).
    #[serde(skip)]
    pub part_bound: Option<u32>,
}

impl Topology {
    pub fn domains(&self) -> usize {
        self.start.len().saturating_sub(1)
    }
    /// [`Self::short_bounds`] from the halves.
    fn compute_short_bounds(&self) -> (u32, u32) {
        let (mut np, mut nh) = (0u32, 0u32);
        for &[h0, h1, i, j] in &self.halves {
            if i != NONE {
                np = np.max(i + 1).max(j + 1);
                nh = nh.max(h0 + 1).max(h1 + 1);
            }
        }
        (np, nh)
    }
    /// [`Self::part_bound`] from the entries.
    pub fn compute_part_bound(&self) -> u32 {
        self.part_entries.iter().map(|&e| e + 1).max().unwrap_or(0)
    }
    /// Set [`Self::short_bounds`] and [`Self::part_bound`] where they are not (after a
    /// deserialisation, which skips them).
    pub fn set_bounds(&mut self) {
        if self.short_bounds.is_none() {
            self.short_bounds = Some(self.compute_short_bounds());
        }
        if self.part_bound.is_none() {
            self.part_bound = Some(self.compute_part_bound());
        }
    }
    pub fn entries_of(&self, d: usize) -> &[Entry] {
        &self.entries[self.start[d] as usize..self.start[d + 1] as usize]
    }
}

fn polygon_area(pts: &[Vec2]) -> f64 {
    let n = pts.len();
    let mut a = 0.0;
    for k in 0..n {
        a += pts[k].cross(pts[(k + 1) % n]);
    }
    0.5 * a
}

fn point_in_polygon(p: Vec2, pts: &[Vec2]) -> bool {
    let n = pts.len();
    let mut inside = false;
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (pts[i], pts[j]);
        if (a.y > p.y) != (b.y > p.y) && p.x < (b.x - a.x) * (p.y - a.y) / (b.y - a.y) + a.x {
            inside = !inside;
        }
        j = i;
    }
    inside
}

/// Trace the faces of the planar graph given by `edges` on the four box walls of `w` (left,
/// right, bottom, top) and build the domains.
pub fn trace(w: &World, edges: &EdgeSet, hole_centre: Option<Vec2>) -> Topology {
    let n = w.p.len();
    // local vertex table
    let mut verts: Vec<Vert> = Vec::new();
    let mut local = vec![u32::MAX; n];
    let mut add_particle = |i: u32, verts: &mut Vec<Vert>| -> u32 {
        if local[i as usize] == u32::MAX {
            local[i as usize] = verts.len() as u32;
            verts.push(Vert::Particle(i));
        }
        local[i as usize]
    };
    let mut und: Vec<(u32, u32)> = Vec::with_capacity(edges.pp.len() + 3 * edges.pw.len() + 4);
    for &(i, j) in &edges.pp {
        let a = add_particle(i, &mut verts);
        let b = add_particle(j, &mut verts);
        und.push((a, b));
    }
    let has_box = w.walls.len() == 4;
    let mut wall_nodes: Vec<Vec<(f64, u32)>> = vec![Vec::new(); w.walls.len()];
    let mut pw_local: Vec<u32> = Vec::with_capacity(edges.pw.len());
    for &(k, i) in &edges.pw {
        let a = add_particle(i, &mut verts);
        let b = verts.len() as u32;
        pw_local.push(b);
        verts.push(Vert::Wall(k, i));
        und.push((a, b));
        let c = w.p.pos[i as usize];
        let along = match w.walls[k as usize].axis {
            Axis::X => c.y,
            Axis::Y => c.x,
        };
        wall_nodes[k as usize].push((along, b));
    }
    if has_box {
        // corners: (left|right) x (bottom|top)
        let mut corner = [[0u32; 2]; 2];
        for (a, row) in corner.iter_mut().enumerate() {
            for (b, slot) in row.iter_mut().enumerate() {
                *slot = verts.len() as u32;
                verts.push(Vert::Corner(a as u8, 2 + b as u8));
            }
        }
        for (k, nodes) in wall_nodes.iter_mut().enumerate() {
            let (c0, c1) = match k {
                0 => (corner[0][0], corner[0][1]),
                1 => (corner[1][0], corner[1][1]),
                2 => (corner[0][0], corner[1][0]),
                _ => (corner[0][1], corner[1][1]),
            };
            nodes.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
            let mut last = c0;
            for &(_, v) in nodes.iter() {
                und.push((last, v));
                last = v;
            }
            und.push((last, c1));
        }
    }
    let nv = verts.len();
    let pos: Vec<Vec2> = verts.iter().map(|v| v.pos(w)).collect();
    // outgoing half-edges sorted by angle (CSR)
    let mut start = vec![0u32; nv + 1];
    for &(a, b) in &und {
        start[a as usize + 1] += 1;
        start[b as usize + 1] += 1;
    }
    for k in 0..nv {
        start[k + 1] += start[k];
    }
    let mut fill = start.clone();
    let mut to = vec![0u32; start[nv] as usize];
    for &(a, b) in &und {
        to[fill[a as usize] as usize] = b;
        fill[a as usize] += 1;
        to[fill[b as usize] as usize] = a;
        fill[b as usize] += 1;
    }
    for v in 0..nv {
        let s = &mut to[start[v] as usize..start[v + 1] as usize];
        let pv = pos[v];
        s.sort_by(|&a, &b| {
            let da = pos[a as usize] - pv;
            let db = pos[b as usize] - pv;
            libm::atan2(da.y, da.x)
                .total_cmp(&libm::atan2(db.y, db.x))
                .then(a.cmp(&b))
        });
    }
    let nh = to.len();
    let mut from = vec![0u32; nh];
    for v in 0..nv {
        for h in start[v]..start[v + 1] {
            from[h as usize] = v as u32;
        }
    }
    let find = |v: u32, target: u32| -> u32 {
        for h in start[v as usize]..start[v as usize + 1] {
            if to[h as usize] == target {
                return h;
            }
        }
        unreachable!("half-edge without twin")
    };
    // next(h: u->v) = at v, the edge clockwise before the twin v->u
    let next = |h: u32| -> u32 {
        let v = to[h as usize];
        let u = from[h as usize];
        let t = find(v, u);
        let (s, e) = (start[v as usize], start[v as usize + 1]);
        if t == s {
            e - 1
        } else {
            t - 1
        }
    };
    let mut face_of = vec![u32::MAX; nh];
    let mut loops: Vec<Vec<u32>> = Vec::new();
    for h0 in 0..nh as u32 {
        if face_of[h0 as usize] != u32::MAX {
            continue;
        }
        let id = loops.len() as u32;
        let mut lp = Vec::new();
        let mut h = h0;
        loop {
            face_of[h as usize] = id;
            lp.push(h);
            h = next(h);
            if h == h0 {
                break;
            }
        }
        loops.push(lp);
    }
    // classify loops
    let loop_pts =
        |lp: &[u32]| -> Vec<Vec2> { lp.iter().map(|&h| pos[from[h as usize] as usize]).collect() };
    let areas: Vec<f64> = loops.iter().map(|lp| polygon_area(&loop_pts(lp))).collect();
    let has_corner = |lp: &[u32]| {
        lp.iter()
            .any(|&h| matches!(verts[from[h as usize] as usize], Vert::Corner(..)))
    };
    let mut domain_of_loop = vec![NONE; loops.len()];
    let mut outer: Vec<usize> = Vec::new();
    let mut nd = 0u32;
    for (k, lp) in loops.iter().enumerate() {
        if areas[k] > 0.0 {
            domain_of_loop[k] = nd;
            nd += 1;
        } else if !(has_box && has_corner(lp)) {
            outer.push(k);
        }
    }
    // attach cluster loops to the smallest enclosing domain loop
    let mut bbox: Vec<(Vec2, Vec2)> = Vec::with_capacity(loops.len());
    for lp in &loops {
        let pts = loop_pts(lp);
        let mut lo = Vec2::new(f64::MAX, f64::MAX);
        let mut hi = Vec2::new(f64::MIN, f64::MIN);
        for p in pts {
            lo = Vec2::new(lo.x.min(p.x), lo.y.min(p.y));
            hi = Vec2::new(hi.x.max(p.x), hi.y.max(p.y));
        }
        bbox.push((lo, hi));
    }
    let mut orphan_loops = 0;
    let mut extra: Vec<Vec<usize>> = vec![Vec::new(); nd as usize];
    for &k in &outer {
        let p = pos[from[loops[k][0] as usize] as usize];
        let mut best: Option<(f64, usize)> = None;
        for (m, lp) in loops.iter().enumerate() {
            if domain_of_loop[m] == NONE {
                continue;
            }
            let (lo, hi) = bbox[m];
            if p.x < lo.x || p.x > hi.x || p.y < lo.y || p.y > hi.y {
                continue;
            }
            if best.is_some_and(|(a, _)| a <= areas[m]) {
                continue;
            }
            if point_in_polygon(p, &loop_pts(lp)) {
                best = Some((areas[m], m));
            }
        }
        match best {
            Some((_, m)) => {
                domain_of_loop[k] = domain_of_loop[m];
                extra[domain_of_loop[m] as usize].push(k);
            }
            None => orphan_loops += 1,
        }
    }
    // entries per domain
    let mut t = Topology {
        orphan_loops,
        ..Default::default()
    };
    t.start.push(0);
    let mut dom_loops: Vec<Vec<usize>> = vec![Vec::new(); nd as usize];
    for (k, &d) in domain_of_loop.iter().enumerate() {
        if d != NONE && areas[k] > 0.0 {
            dom_loops[d as usize].push(k);
        }
    }
    for d in 0..nd as usize {
        let mut at_wall = false;
        for &k in dom_loops[d].iter().chain(extra[d].iter()) {
            for &h in &loops[k] {
                let hn = next(h);
                let e = Entry {
                    prev: verts[from[h as usize] as usize],
                    v: verts[to[h as usize] as usize],
                    next: verts[to[hn as usize] as usize],
                };
                at_wall |= !matches!(e.v, Vert::Particle(_));
                t.entries.push(e);
            }
        }
        t.start.push(t.entries.len() as u32);
        t.at_wall.push(at_wall);
    }
    // pipes
    let dom = |h: u32| domain_of_loop[face_of[h as usize] as usize];
    for &(i, j) in &edges.pp {
        let (a, b) = (local[i as usize], local[j as usize]);
        let h = find(a, b);
        let (da, db) = (dom(h), dom(find(b, a)));
        if da != NONE && db != NONE && da != db {
            t.pipes.push(NetPipe {
                a: da,
                b: db,
                i,
                j,
                wall: 0,
            });
        }
    }
    for (k, &(kw, i)) in edges.pw.iter().enumerate() {
        let a = local[i as usize];
        let b = pw_local[k];
        let (da, db) = (dom(find(a, b)), dom(find(b, a)));
        if da != NONE && db != NONE && da != db {
            t.pipes.push(NetPipe {
                a: da,
                b: db,
                i,
                j: u32::MAX,
                wall: kw,
            });
        }
    }
    // half-edge map
    for h in 0..nh as u32 {
        let d = dom(h);
        if d != NONE {
            t.half_edges.push((
                verts[from[h as usize] as usize].key(),
                verts[to[h as usize] as usize].key(),
                d,
            ));
        }
    }
    t.half_edges.sort_unstable();
    // hole
    if let Some(c) = hole_centre {
        let mut best: Option<(f64, u32)> = None;
        for (k, lp) in loops.iter().enumerate() {
            let d = domain_of_loop[k];
            if d == NONE || areas[k] <= 0.0 {
                continue;
            }
            if best.is_some_and(|(a, _)| a <= areas[k]) {
                continue;
            }
            if point_in_polygon(c, &loop_pts(lp)) {
                best = Some((areas[k], d));
            }
        }
        t.hole = best.map(|b| b.1);
    }
    // floating particles: locate the domain loop that contains each centre (grid of loop
    // bounding boxes)
    t.floating_area = vec![0.0; nd as usize];
    let floating: Vec<usize> = (0..n).filter(|&i| local[i] == u32::MAX).collect();
    if !floating.is_empty() && nd > 0 {
        let (mut lo, mut hi) = (Vec2::new(f64::MAX, f64::MAX), Vec2::new(f64::MIN, f64::MIN));
        let mut size = 0.0f64;
        for (k, b) in bbox.iter().enumerate() {
            if domain_of_loop[k] == NONE || areas[k] <= 0.0 {
                continue;
            }
            lo = Vec2::new(lo.x.min(b.0.x), lo.y.min(b.0.y));
            hi = Vec2::new(hi.x.max(b.1.x), hi.y.max(b.1.y));
            size = size.max((b.1.x - b.0.x).max(b.1.y - b.0.y));
        }
        let cell = (size * 0.5).max(1e-12);
        let gx = (((hi.x - lo.x) / cell) as usize + 1).min(4096);
        let gy = (((hi.y - lo.y) / cell) as usize + 1).min(4096);
        let ci = |x: f64, lo: f64, g: usize| (((x - lo) / cell).max(0.0) as usize).min(g - 1);
        let mut grid: Vec<Vec<u32>> = vec![Vec::new(); gx * gy];
        for (k, b) in bbox.iter().enumerate() {
            if domain_of_loop[k] == NONE || areas[k] <= 0.0 {
                continue;
            }
            for y in ci(b.0.y, lo.y, gy)..=ci(b.1.y, lo.y, gy) {
                for x in ci(b.0.x, lo.x, gx)..=ci(b.1.x, lo.x, gx) {
                    grid[y * gx + x].push(k as u32);
                }
            }
        }
        for &i in &floating {
            let p = w.p.pos[i];
            if p.x < lo.x || p.x > hi.x || p.y < lo.y || p.y > hi.y {
                continue;
            }
            let mut best: Option<(f64, usize)> = None;
            for &k in &grid[ci(p.y, lo.y, gy) * gx + ci(p.x, lo.x, gx)] {
                let k = k as usize;
                let (blo, bhi) = bbox[k];
                if p.x < blo.x || p.x > bhi.x || p.y < blo.y || p.y > bhi.y {
                    continue;
                }
                if best.is_some_and(|(a, _)| a <= areas[k]) {
                    continue;
                }
                if point_in_polygon(p, &loop_pts(&loops[k])) {
                    best = Some((areas[k], k));
                }
            }
            if let Some((_, k)) = best {
                let r = w.p.radius[i];
                t.floating_area[domain_of_loop[k] as usize] += std::f64::consts::PI * r * r;
                t.floating += 1;
            }
        }
    }
    // particle -> entries
    let mut ps = vec![0u32; n + 1];
    for e in &t.entries {
        if let Vert::Particle(i) = e.v {
            ps[i as usize + 1] += 1;
        }
    }
    for k in 0..n {
        ps[k + 1] += ps[k];
    }
    let mut fill = ps.clone();
    let mut pe = vec![0u32; ps[n] as usize];
    for (k, e) in t.entries.iter().enumerate() {
        if let Vert::Particle(i) = e.v {
            pe[fill[i as usize] as usize] = k as u32;
            fill[i as usize] += 1;
        }
    }
    t.part_start = ps;
    t.part_entries = pe;
    index_pairs(&mut t);
    t
}

/// Fill [`Topology::pairs`] and [`Topology::halves`].
fn index_pairs(t: &mut Topology) {
    let mut pairs: Vec<(u32, u32)> = t
        .entries
        .iter()
        .filter_map(|e| match (e.v, e.next) {
            (Vert::Particle(a), Vert::Particle(b)) => Some((a.min(b), a.max(b))),
            _ => None,
        })
        .collect();
    pairs.sort_unstable();
    pairs.dedup();
    let half = |a: u32, x: Vert| match x {
        Vert::Particle(b) => pairs
            .binary_search(&(a.min(b), a.max(b)))
            .map(|k| 2 * k as u32 + u32::from(a > b))
            .unwrap_or(NONE),
        _ => NONE,
    };
    t.halves = t
        .entries
        .iter()
        .map(|e| match e.v {
            Vert::Particle(a) => {
                let (h0, h1) = (half(a, e.prev), half(a, e.next));
                match e.next {
                    Vert::Particle(b) if h0 != NONE && h1 != NONE => [h0, h1, a, b],
                    _ => [h0, h1, NONE, NONE],
                }
            }
            _ => [NONE; 4],
        })
        .collect();
    t.pairs = pairs;
    t.short_bounds = Some(t.compute_short_bounds());
    t.part_bound = Some(t.compute_part_bound());
}

/// Per-step geometry of the domains.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Geometry {
    /// Raw volumes before the floor (the floored ones are the domains' volumes; diagnostic:
    /// how often the floor acts).
    pub raw_volume: Vec<f64>,
    /// Per entry: the chord vector c_out - c_in of a particle vertex (zero otherwise).
    pub chord: Vec<Vec2>,
    /// Per domain: total length of its wall pieces on each of the four walls.
    pub wall_len: Vec<[f64; 4]>,
    /// Scratch of each step, per pair of [`Topology::pairs`]: the two contact points (the
    /// first particle's, then the second's) and the lens area.
    #[serde(skip)]
    half_point: Vec<Vec2>,
    #[serde(skip)]
    pair_lens: Vec<f64>,
    /// ... and the direction angle (atan2, in (-pi, pi]) of each half: from the pair's first
    /// particle toward the second, then back.
    #[serde(skip)]
    half_dir: Vec<f64>,
}

/// Contact point of particle vertex `v` toward vertex `x` on its loop.
#[inline]
fn contact_point(w: &World, v: u32, x: Vert) -> Vec2 {
    let pv = w.p.pos[v as usize];
    let rv = w.p.radius[v as usize];
    match x {
        Vert::Particle(j) => {
            let d = w.p.pos[j as usize] - pv;
            pair_point(pv, rv, d, d.norm(), w.p.radius[j as usize])
        }
        other => other.pos(w),
    }
}

/// Contact point of the disk at `pv` (radius `rv`) toward a disk of radius `rj` at `pv + d`,
/// `dist = |d|` away: the middle of their overlap on the line of centres.
#[inline]
fn pair_point(pv: Vec2, rv: f64, d: Vec2, dist: f64, rj: f64) -> Vec2 {
    let overlap = rv + rj - dist;
    pv + d * ((rv - 0.5 * overlap) / dist)
}

/// Pairs per block of [`pair_block`].
const PAIR_BLOCK: usize = 8;

/// The pair geometry of up to [`PAIR_BLOCK`] pairs: each pair's two contact points, its
/// direction angle (first particle toward the second, then back) and its lens area. The
/// positions and radii are gathered first, so that the arithmetic runs on fixed-size lanes
/// with no branch (AVX-512 or AVX2 where the processor has it: the same IEEE operations in
/// the same order on every lane, so the same bits as the scalar path, and no FMA).
fn pair_block(a: PairArgs) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx512f")
            && std::is_x86_feature_detected!("avx512dq")
            && std::is_x86_feature_detected!("avx512vl")
        {
            // SAFETY: the processor has these AVX-512 subsets (checked just above), and with
            // them AVX2
            unsafe { pair_block_avx512(a) };
            return;
        }
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has AVX2 (checked just above)
            unsafe { pair_block_avx2(a) };
            return;
        }
    }
    pair_block_lanes(a);
}

/// The inputs and outputs of one [`pair_block`]: the block's pairs, the particles' positions
/// and radii, and the block's slices of contact points, direction angles and lens areas.
struct PairArgs<'a> {
    pairs: &'a [(u32, u32)],
    pos: &'a [Vec2],
    rad: &'a [f64],
    hp: &'a mut [Vec2],
    hd: &'a mut [f64],
    lens: &'a mut [f64],
}

/// The eight lanes in one 512-bit register. Measured on an AMD Zen 5 (2026-12-25, side by
/// side, `hbsfrac run --t-max 1e-3 --threads 1`): the pore-network stage 10-14 % shorter than
/// with AVX2, the same bits. (The contact laws' blocks gained nothing from AVX-512 there, and
/// the Hooke block lost 9-12 % on an Intel machine, so they stay on AVX2.)
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq,avx512vl,avx2")]
unsafe fn pair_block_avx512(a: PairArgs) {
    pair_block_lanes(a);
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn pair_block_avx2(a: PairArgs) {
    pair_block_lanes(a);
}

#[inline(always)]
fn pair_block_lanes(a: PairArgs) {
    let PairArgs {
        pairs,
        pos,
        rad,
        hp,
        hd,
        lens,
    } = a;
    const B: usize = PAIR_BLOCK;
    let m = pairs.len().min(B);
    let (mut xi, mut yi, mut xj, mut yj) = ([0.0f64; B], [0.0f64; B], [0.0f64; B], [0.0f64; B]);
    // the unused lanes hold a harmless pair (unit radii, 1 apart)
    let (mut ri, mut rj) = ([1.0f64; B], [1.0f64; B]);
    xj.fill(1.0);
    for (k, &(i, j)) in pairs[..m].iter().enumerate() {
        let (a, b) = (pos[i as usize], pos[j as usize]);
        (xi[k], yi[k], xj[k], yj[k]) = (a.x, a.y, b.x, b.y);
        (ri[k], rj[k]) = (rad[i as usize], rad[j as usize]);
    }
    let mut out = [[0.0f64; 7]; B];
    for k in 0..B {
        let (pi, pj) = (Vec2::new(xi[k], yi[k]), Vec2::new(xj[k], yj[k]));
        let d = pj - pi;
        let dist = d.norm();
        let a = pair_point(pi, ri[k], d, dist, rj[k]);
        let b = pair_point(pj, rj[k], -d, dist, ri[k]);
        let phi = atan2(d.y, d.x);
        let back = if phi > 0.0 {
            phi - std::f64::consts::PI
        } else {
            phi + std::f64::consts::PI
        };
        out[k] = [a.x, a.y, b.x, b.y, phi, back, lens_area(ri[k], rj[k], dist)];
    }
    for (k, o) in out[..m].iter().enumerate() {
        hp[2 * k] = Vec2::new(o[0], o[1]);
        hp[2 * k + 1] = Vec2::new(o[2], o[3]);
        hd[2 * k] = o[4];
        hd[2 * k + 1] = o[5];
        lens[k] = o[6];
    }
}

/// Area of the overlap of two disks `d` apart. The half-angles come from `atan2` of the
/// triangle (d, r1, r2): with `k` = 16 times its squared area (Heron), the half-chord is
/// `sqrt(k)/(2d)`, so `a1 = atan2(sqrt(k), d^2 + r1^2 - r2^2)` (the `acos` of the cosine
/// loses digits for the shallow lenses of slightly overlapping grains; this does not). No
/// branch: the general formula is evaluated always and the two limits (apart, one disk inside
/// the other) are selected after it, so that [`pair_block`] computes it on lanes.
#[inline(always)]
fn lens_area(r1: f64, r2: f64, d: f64) -> f64 {
    let (rs, rl) = if r1 < r2 { (r1, r2) } else { (r2, r1) };
    let k = (-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2);
    let sk = k.max(0.0).sqrt();
    let a1 = atan2(sk, d * d + r1 * r1 - r2 * r2);
    let a2 = atan2(sk, d * d + r2 * r2 - r1 * r1);
    let general = r1 * r1 * a1 + r2 * r2 * a2 - 0.5 * sk;
    if d >= r1 + r2 {
        0.0
    } else if d <= rl - rs {
        std::f64::consts::PI * rs * rs
    } else {
        general
    }
}

/// Area of the cap of a disk of radius r cut off `depth` deep by a line (a wall).
fn cap_area(r: f64, depth: f64) -> f64 {
    if depth <= 0.0 {
        return 0.0;
    }
    let h = (r - depth).max(-r);
    let w = (r * r - h * h).max(0.0).sqrt();
    r * r * atan2(w, h) - h * w
}

/// Compute volumes (floored, into `volume`), chords and wall lengths at the current
/// positions. `floor` is the volume floor as a fraction of the domain's polygon area.
pub fn geometry(w: &World, t: &Topology, floor: f64, g: &mut Geometry, volume: &mut Vec<f64>) {
    // each pair bounds two loops: its contact points and lens once, for both
    let np = t.pairs.len();
    g.half_point.resize(2 * np, Vec2::ZERO);
    g.pair_lens.resize(np, 0.0);
    g.half_dir.resize(2 * np, 0.0);
    let (pos, rad) = (&w.p.pos[..], &w.p.radius[..]);
    {
        let (hp, hd, lens) = (
            SharedSlice::new(&mut g.half_point),
            SharedSlice::new(&mut g.half_dir),
            SharedSlice::new(&mut g.pair_lens),
        );
        for_ranges(w.team(), np, PAIR_BLOCK, 512, |r| {
            // SAFETY: the ranges are disjoint, one a thread
            let (hp, hd, lens) = unsafe {
                (
                    hp.range(2 * r.start..2 * r.end),
                    hd.range(2 * r.start..2 * r.end),
                    lens.range(r.clone()),
                )
            };
            let pairs = &t.pairs[r];
            for lo in (0..pairs.len()).step_by(PAIR_BLOCK) {
                let hi = (lo + PAIR_BLOCK).min(pairs.len());
                pair_block(PairArgs {
                    pairs: &pairs[lo..hi],
                    pos,
                    rad,
                    hp: &mut hp[2 * lo..2 * hi],
                    hd: &mut hd[2 * lo..2 * hi],
                    lens: &mut lens[lo..hi],
                })
            }
        });
    }
    let (hpt, plens, hdir) = (&g.half_point, &g.pair_lens, &g.half_dir);
    let nd = t.domains();
    volume.resize(nd, 0.0);
    g.raw_volume.resize(nd, 0.0);
    g.wall_len.resize(nd, [0.0; 4]);
    g.chord.resize(t.entries.len(), Vec2::ZERO);
    // ranges of whole blocks of DB domains, each with its run of entries (a domain's
    // entries are contiguous, in domain order), so that the chords are written in the same
    // pass as the volumes
    const DB: usize = 64;
    let point = |i: u32, x: Vert, h: u32| {
        if h != NONE {
            hpt[h as usize]
        } else {
            contact_point(w, i, x)
        }
    };
    let (vols, raws, wlens, chs) = (
        SharedSlice::new(&mut volume[..]),
        SharedSlice::new(&mut g.raw_volume[..]),
        SharedSlice::new(&mut g.wall_len[..]),
        SharedSlice::new(&mut g.chord[..]),
    );
    // the short path reads its particles and halves without checks: every index it reads
    // is checked here once against the arrays (a topology out of step with the particles
    // would be a bug: it stops here rather than read past them)
    let (np_short, nh_short) = t.short_bounds.unwrap_or_else(|| t.compute_short_bounds());
    assert!(
        np_short as usize <= pos.len().min(rad.len())
            && nh_short as usize <= hpt.len().min(hdir.len())
            && (nh_short as usize).div_ceil(2) <= plens.len(),
        "the network's topology does not match the particles and pairs"
    );
    for_ranges(w.team(), nd, DB, DB, |r| {
        let base = t.start[r.start] as usize;
        // SAFETY: the ranges of domains, and so their runs of entries, are disjoint, one a
        // thread
        let (vol, rawv, wls, chords) = unsafe {
            (
                vols.range(r.clone()),
                raws.range(r.clone()),
                wlens.range(r.clone()),
                chs.range(base..t.start[r.end] as usize),
            )
        };
        {
            for (k, d) in r.enumerate() {
                let (s0, s1) = (t.start[d] as usize, t.start[d + 1] as usize);
                let mut area2 = 0.0;
                let mut sectors = 0.0;
                let mut wl = [0.0; 4];
                let chords = &mut chords[s0 - base..s1 - base];
                for (m, (&[h0, h1, i, j], chord)) in
                    t.halves[s0..s1].iter().zip(chords.iter_mut()).enumerate()
                {
                    if i != NONE {
                        // between two particles (most entries): the general case below
                        // with its particle branches taken, operation for operation (the
                        // general case with its wall-only vectors made lazy instead, and
                        // no short path, measured 7 % slower over the network stage)
                        let (i, j, h0, h1) = (i as usize, j as usize, h0 as usize, h1 as usize);
                        // SAFETY: i, j < np_short and h0, h1 < nh_short, checked against the
                        // arrays above
                        let (pi, pj, hp1, hp0, r, hd0, hd1, pl) = unsafe {
                            (
                                *pos.get_unchecked(i),
                                *pos.get_unchecked(j),
                                *hpt.get_unchecked(h1),
                                *hpt.get_unchecked(h0),
                                *rad.get_unchecked(i),
                                *hdir.get_unchecked(h0),
                                *hdir.get_unchecked(h1),
                                *plens.get_unchecked(h1 / 2),
                            )
                        };
                        area2 += pi.cross(pj);
                        *chord = hp1 - hp0;
                        let mut th = hd0 - hd1;
                        if th <= 0.0 {
                            th += 2.0 * std::f64::consts::PI;
                        }
                        sectors += 0.5 * th * r * r;
                        sectors -= 0.5 * pl;
                        continue;
                    }
                    let (e, h) = (&t.entries[s0 + m], [h0, h1]);
                    let pv = e.v.pos(w);
                    let pn = e.next.pos(w);
                    area2 += pv.cross(pn);
                    if let Vert::Particle(i) = e.v {
                        *chord = point(i, e.next, h[1]) - point(i, e.prev, h[0]);
                        let r = w.p.radius[i as usize];
                        let pp = e.prev.pos(w);
                        let a = pn - pv;
                        let b = pp - pv;
                        // the angle from the direction to next to the one to prev, counter-
                        // clockwise in (0, 2 pi]: from the pairs' direction angles where both
                        // neighbours are particles (each pair's angle is computed once for the
                        // two loops on either side), else from the vectors
                        let mut th = if h[0] != NONE && h[1] != NONE {
                            hdir[h[0] as usize] - hdir[h[1] as usize]
                        } else {
                            atan2(a.cross(b), a.dot(b))
                        };
                        if th <= 0.0 {
                            th += 2.0 * std::f64::consts::PI;
                        }
                        sectors += 0.5 * th * r * r;
                        match e.next {
                            Vert::Particle(j) => {
                                sectors -= 0.5
                                    * if h[1] != NONE {
                                        plens[(h[1] / 2) as usize]
                                    } else {
                                        lens_area(r, w.p.radius[j as usize], a.norm())
                                    };
                            }
                            Vert::Wall(..) => sectors -= 0.5 * cap_area(r, r - a.norm()),
                            Vert::Corner(..) => {}
                        }
                        if let Vert::Wall(..) = e.prev {
                            sectors -= 0.5 * cap_area(r, r - b.norm());
                        }
                    } else {
                        *chord = Vec2::ZERO;
                        if !matches!(e.next, Vert::Particle(_)) {
                            // a wall piece: both ends on the same wall
                            let k = match (e.v, e.next) {
                                (Vert::Wall(k, _), _) | (Vert::Corner(..), Vert::Wall(k, _)) => k,
                                (Vert::Corner(a, b), Vert::Corner(c, _)) => {
                                    if a == c {
                                        a
                                    } else {
                                        b
                                    }
                                }
                                _ => 0,
                            };
                            wl[k as usize & 3] += (pn - pv).norm();
                        }
                    }
                }
                let raw = 0.5 * area2 - sectors - t.floating_area[d];
                rawv[k] = raw;
                vol[k] = raw.max(floor * (0.5 * area2).abs());
                wls[k] = wl;
            }
        }
    });
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The blocked pair geometry (AVX2 lanes where the processor has them) gives the bits of
    /// the scalar per-pair formulas, also for separated, touching and contained pairs and for
    /// a short last block.
    #[test]
    fn pair_blocks_give_the_bits_of_the_scalar_formulas() {
        let mut rng = crate::math::Rng::new(7);
        let n = 203;
        let mut pos = Vec::with_capacity(n);
        let mut rad = Vec::with_capacity(n);
        for _ in 0..n {
            pos.push(Vec2::new(rng.uniform() * 1e-3, rng.uniform() * 1e-3));
            rad.push(4e-5 + rng.uniform() * 1.6e-4);
        }
        let mut pairs = Vec::new();
        for i in 0..n as u32 {
            for j in i + 1..n as u32 {
                let d = (pos[j as usize] - pos[i as usize]).norm();
                if d < 1.2 * (rad[i as usize] + rad[j as usize]) {
                    pairs.push((i, j));
                }
            }
        }
        // a contained pair and a pair exactly touching
        pos.push(pos[0] + Vec2::new(1e-5, 0.0));
        rad.push(rad[0] * 0.2);
        pairs.push((0, n as u32));
        pos.push(pos[1] + Vec2::new(rad[1] + 5e-5, 0.0));
        rad.push(5e-5);
        pairs.push((1, n as u32 + 1));
        assert!(pairs.len() % PAIR_BLOCK != 0 && pairs.len() > 3 * PAIR_BLOCK);
        let np = pairs.len();
        let (mut hp, mut hd, mut lens) =
            (vec![Vec2::ZERO; 2 * np], vec![0.0; 2 * np], vec![0.0; np]);
        let (mut hp2, mut hd2, mut lens2) = (hp.clone(), hd.clone(), lens.clone());
        let (mut hp3, mut hd3, mut lens3) = (hp.clone(), hd.clone(), lens.clone());
        // the dispatched blocks (AVX-512 or AVX2 where the processor has it), the plain lanes
        // and, where the processor has AVX2, the AVX2 blocks (which the dispatch passes over
        // where it has AVX-512 too)
        #[allow(unused_mut)]
        let mut third: fn(PairArgs) = |a| pair_block_lanes(a);
        #[cfg(target_arch = "x86_64")]
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has AVX2 (checked just above)
            third = |a| unsafe { pair_block_avx2(a) };
        }
        let kernels: [(fn(PairArgs), _, _, _); 3] = [
            (pair_block, &mut hp, &mut hd, &mut lens),
            (|a| pair_block_lanes(a), &mut hp2, &mut hd2, &mut lens2),
            (third, &mut hp3, &mut hd3, &mut lens3),
        ];
        for (kernel, hp, hd, lens) in kernels {
            for (k, c) in pairs.chunks(PAIR_BLOCK).enumerate() {
                let (a, b) = (k * PAIR_BLOCK, k * PAIR_BLOCK + c.len());
                kernel(PairArgs {
                    pairs: c,
                    pos: &pos,
                    rad: &rad,
                    hp: &mut hp[2 * a..2 * b],
                    hd: &mut hd[2 * a..2 * b],
                    lens: &mut lens[a..b],
                });
            }
        }
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        let pbits = |v: &[Vec2]| {
            v.iter()
                .flat_map(|p| [p.x.to_bits(), p.y.to_bits()])
                .collect::<Vec<_>>()
        };
        for (hp2, hd2, lens2) in [(&hp2, &hd2, &lens2), (&hp3, &hd3, &lens3)] {
            assert_eq!(pbits(&hp), pbits(hp2));
            assert_eq!(bits(&hd), bits(hd2));
            assert_eq!(bits(&lens), bits(lens2));
        }
        for (k, &(i, j)) in pairs.iter().enumerate() {
            let (i, j) = (i as usize, j as usize);
            let d = pos[j] - pos[i];
            let dist = d.norm();
            assert_eq!(
                pbits(&[pair_point(pos[i], rad[i], d, dist, rad[j])]),
                pbits(&hp[2 * k..2 * k + 1])
            );
            assert_eq!(
                pbits(&[pair_point(pos[j], rad[j], -d, dist, rad[i])]),
                pbits(&hp[2 * k + 1..2 * k + 2])
            );
            assert_eq!(atan2(d.y, d.x).to_bits(), hd[2 * k].to_bits());
            assert_eq!(
                lens_area(rad[i], rad[j], dist).to_bits(),
                lens[k].to_bits(),
                "pair {k}"
            );
        }
        assert_eq!(lens[np - 2], std::f64::consts::PI * rad[n] * rad[n]);
        assert!(lens.contains(&0.0) && lens.iter().any(|&l| l > 0.0));
    }

    #[test]
    fn lens_and_cap_areas_match_their_closed_forms() {
        // two equal disks: 2 r^2 acos(d/2r) - (d/2) sqrt(4 r^2 - d^2), from touching to deep
        let r = 1.3e-4;
        for k in 1..200 {
            let d = 2.0 * r * (1.0 - k as f64 / 200.0);
            let want =
                2.0 * r * r * (d / (2.0 * r)).acos() - 0.5 * d * (4.0 * r * r - d * d).sqrt();
            let got = lens_area(r, r, d);
            assert!((got - want).abs() <= 1e-12 * r * r, "d {d}: {got} {want}");
        }
        // unequal disks against the acos form, and the limits
        let (r1, r2) = (1.0e-4, 0.4e-4);
        for k in 1..100 {
            let d = (r1 - r2) + (2.0 * r2) * k as f64 / 100.0;
            let a1 = ((d * d + r1 * r1 - r2 * r2) / (2.0 * d * r1)).acos();
            let a2 = ((d * d + r2 * r2 - r1 * r1) / (2.0 * d * r2)).acos();
            let kk = (-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2);
            let want = r1 * r1 * a1 + r2 * r2 * a2 - 0.5 * kk.sqrt();
            assert!(
                (lens_area(r1, r2, d) - want).abs() <= 1e-12 * r2 * r2,
                "d {d}"
            );
            let asym = (lens_area(r1, r2, d) - lens_area(r2, r1, d)).abs();
            assert!(asym <= 1e-14 * r2 * r2, "d {d}: {asym:e}");
        }
        assert_eq!(lens_area(r1, r2, r1 + r2), 0.0);
        assert_eq!(lens_area(r1, r2, r1 - r2), std::f64::consts::PI * r2 * r2);
        // a cap: r^2 acos(h/r) - h sqrt(r^2 - h^2); half the disk at depth r, all at 2r
        for k in 1..100 {
            let depth = 2.0 * r * k as f64 / 100.0;
            let h = r - depth;
            let want = r * r * (h / r).acos() - h * (r * r - h * h).sqrt();
            assert!(
                (cap_area(r, depth) - want).abs() <= 1e-12 * r * r,
                "depth {depth}"
            );
        }
        let half = 0.5 * std::f64::consts::PI * r * r;
        assert!((cap_area(r, r) - half).abs() <= 1e-15 * half);
        assert!((cap_area(r, 2.0 * r) - 2.0 * half).abs() <= 1e-15 * half);
        assert_eq!(cap_area(r, 0.0), 0.0);
    }
}
