//! The pressure update of a network of domains joined by Poiseuille pipes.
//!
//! Each domain d stores its fluid content `M_d` (volume at the reference pressure p0) and its
//! current volume `V_d`; its pressure follows from both, `p_d = p0 + Kf*(M_d/V_d - 1)`. The
//! content is kept as a fixed reference `R_d` (the volume when the domain was made) plus an
//! excess `e_d`, `M_d = R_d + e_d`, so that the small flows of a step are added to a small
//! number and the balance closes to round-off of the flows, not of the volumes. A pipe
//! of conductance C carries `q = C*(p_a - p_b)` from a to b. Over a step the contents change
//! only by the pipe flows (antisymmetric: what leaves a arrives at b) and the sources, so the
//! total content is conserved to round-off by either method:
//! - `explicit`: forward Euler, sub-cycled at a fraction of the stability limit
//!   `dt_f <= min_d V_d/(Kf*sum_d C)`;
//! - `implicit`: backward Euler, `(V_d/Kf)*x_d + dt*sum C*(x_d - x_j) = M_d + S_d*dt - V_d`
//!   with `x = p - p0`, solved by conjugate gradients preconditioned with the D-ILU factor
//!   `(K + L) K^-1 (K + L^T)` of the matrix (a symmetric M-matrix) in Eisenstat's form (two
//!   triangular sweeps an iteration, no separate product with the matrix). The flows are then
//!   computed from the solved pressures and applied to the contents, so the solver tolerance
//!   changes accuracy, never the fluid balance.
//!
//! Drained domains are held at p0: what flows into them is counted as drained.
//! All loops are sequential and in a fixed order: the same bits at any thread count.

#![allow(clippy::needless_range_loop)]

use crate::error::{Error, Result};

/// One pipe between domains a and b with conductance c (m^3/(Pa s) per metre).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Pipe {
    pub a: u32,
    pub b: u32,
    pub c: f64,
}

/// Statistics of one update.
#[derive(Clone, Copy, Debug, Default)]
pub struct SolveStats {
    /// CG iterations (implicit) or sub-steps (explicit).
    pub iterations: u32,
    /// The explicit stability limit of this network at this step (s).
    pub dt_stable: f64,
}

/// The state the update works on. Vectors are indexed by domain.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Domains {
    pub volume: Vec<f64>,
    /// Reference part R_d of the content (fixed while the domain exists).
    pub reference: Vec<f64>,
    /// Excess part e_d of the content; M_d = R_d + e_d.
    pub excess: Vec<f64>,
    pub pressure: Vec<f64>,
    pub drained: Vec<bool>,
    /// Source rate into the domain (m^3/s per metre).
    pub source: Vec<f64>,
}

impl Domains {
    pub fn len(&self) -> usize {
        self.volume.len()
    }
    pub fn is_empty(&self) -> bool {
        self.volume.is_empty()
    }
    /// Recompute every pressure from content and volume.
    pub fn update_pressures(&mut self, p0: f64, kf: f64) {
        for d in 0..self.len() {
            self.pressure[d] = if self.drained[d] {
                p0
            } else {
                p0 + kf * ((self.reference[d] - self.volume[d]) + self.excess[d]) / self.volume[d]
            };
        }
    }
}

/// A sparse matrix (or triangle) by rows in a padded layout: every row has `W` slots (padded
/// with zero values whose column is a harmless index) and the entries past `W` go to a
/// per-row overflow list. The products of a row are then a fixed-length loop without the
/// branch mispredictions of short variable rows (rows here have 3 to 6 entries; the hole's
/// row has dozens). The slots keep the CSR order of each row; `src` maps slots and overflow
/// entries to the CSR value array they are filled from.
#[derive(Clone, Debug, Default)]
struct Padded<const W: usize> {
    col: Vec<[u32; W]>,
    val: Vec<[f64; W]>,
    src: Vec<[u32; W]>,
    /// Overflow entries of row i: `ocol/oval/osrc[ostart[i]..ostart[i + 1]]`.
    ostart: Vec<u32>,
    ocol: Vec<u32>,
    oval: Vec<f64>,
    osrc: Vec<u32>,
}

impl<const W: usize> Padded<W> {
    /// From CSR rows (`rowptr`, `col`, `src`: each entry's position in the value array the
    /// layout is filled from); `pad(i)` is the column of row i's padding slots. `descending`
    /// fills each row's slots from its last CSR entry backwards.
    fn build(
        rowptr: &[u32],
        col: &[u32],
        src: &[u32],
        descending: bool,
        pad: impl Fn(usize) -> u32,
    ) -> Self {
        let n = rowptr.len() - 1;
        let mut m = Padded::<W> {
            col: Vec::with_capacity(n),
            val: vec![[0.0; W]; n],
            src: Vec::with_capacity(n),
            ostart: Vec::with_capacity(n + 1),
            ..Default::default()
        };
        m.ostart.push(0);
        for i in 0..n {
            let (s, e) = (rowptr[i] as usize, rowptr[i + 1] as usize);
            let mut c = [pad(i); W];
            let mut k = [u32::MAX; W];
            for slot in 0..e - s {
                let pos = if descending { e - 1 - slot } else { s + slot };
                if slot < W {
                    c[slot] = col[pos];
                    k[slot] = src[pos];
                } else {
                    m.ocol.push(col[pos]);
                    m.osrc.push(src[pos]);
                }
            }
            m.col.push(c);
            m.src.push(k);
            m.ostart.push(m.ocol.len() as u32);
        }
        m.oval.resize(m.ocol.len(), 0.0);
        m
    }

    fn is_for(&self, n: usize) -> bool {
        self.col.len() == n && self.val.len() == n && self.ostart.len() == n + 1
    }

    /// Take row i's values from the value array, times `scale`.
    #[inline(always)]
    fn fill_row(&mut self, i: usize, vals: &[f64], scale: f64) {
        let (v, k) = (&mut self.val[i], &self.src[i]);
        for l in 0..W {
            v[l] = if k[l] == u32::MAX {
                0.0
            } else {
                vals[k[l] as usize] * scale
            };
        }
        let (a, b) = (self.ostart[i] as usize, self.ostart[i + 1] as usize);
        for m in a..b {
            self.oval[m] = vals[self.osrc[m] as usize] * scale;
        }
    }

    /// `a - row i . x` for a triangle's row, the product of slot 0 (the entry solved last:
    /// the build's order puts it there) subtracted last, so that only it waits on the row
    /// before.
    #[inline(always)]
    fn tri_row(&self, i: usize, a: f64, x: &[f64]) -> f64 {
        // SAFETY: `i < n` and every column is `< n` (asserted by `check`, which the sweeps
        // call first), `x.len() >= n`
        unsafe {
            let c = self.col.get_unchecked(i);
            let v = self.val.get_unchecked(i);
            let mut early = 0.0;
            for l in 1..W {
                early += v[l] * *x.get_unchecked(c[l] as usize);
            }
            let s = *self.ostart.get_unchecked(i) as usize;
            let e = *self.ostart.get_unchecked(i + 1) as usize;
            for m in s..e {
                early += self.oval.get_unchecked(m)
                    * *x.get_unchecked(*self.ocol.get_unchecked(m) as usize);
            }
            (a - early) - v[0] * *x.get_unchecked(c[0] as usize)
        }
    }

    /// The invariants `tri_row` relies on, for vectors of length `n`.
    fn check(&self, n: usize) {
        assert!(self.is_for(n) && self.oval.len() == self.ocol.len());
        assert!(self.ostart[n] as usize <= self.ocol.len());
        assert!(self.ostart.windows(2).all(|w| w[0] <= w[1]));
        assert!(self.col.iter().all(|c| c.iter().all(|&j| (j as usize) < n)));
        assert!(self.ocol.iter().all(|&j| (j as usize) < n));
    }

    /// Row i's sum of `val*x[col]`, the slots in order and the overflow after them. The
    /// caller has made sure that `i < n` and `x.len() >= n` for the `n` this layout was
    /// checked for ([`Self::check`]).
    #[inline(always)]
    fn row_dot(&self, i: usize, x: &[f64]) -> f64 {
        debug_assert!(i < self.col.len() && x.len() >= self.col.len());
        // SAFETY: `i < n` and `x.len() >= n` (the callers' asserts), and every column is
        // `< n` (asserted by `check`, run when the layout is built)
        unsafe {
            let (c, v) = (self.col.get_unchecked(i), self.val.get_unchecked(i));
            let mut p = [0.0f64; W];
            for l in 0..W {
                p[l] = v[l] * *x.get_unchecked(c[l] as usize);
            }
            let mut s: f64 = p.iter().sum();
            let a = *self.ostart.get_unchecked(i) as usize;
            let b = *self.ostart.get_unchecked(i + 1) as usize;
            for m in a..b {
                s += self.oval.get_unchecked(m)
                    * *x.get_unchecked(*self.ocol.get_unchecked(m) as usize);
            }
            s
        }
    }
}

/// Slots per row of the padded triangles.
const L_SLOTS: usize = 3;

/// Largest diagonal block of the preconditioner.
const BLOCK_MAX: usize = 8;

/// Steps of one network structure that share the D-ILU pivots: the pivots (the single
/// rows' `k_i` and the blocks' `K_B` and their inverses, the sequential part of the factor)
/// are computed afresh every PIVOT_STEPS-th step, while the triangles and
/// `E = 2K - (A's diagonal blocks)` are taken from the current matrix at every step. The
/// Eisenstat form holds for any positive definite K, and the solve stops on the true
/// residual, so the kept pivots change only the iterations, not the accuracy: on the main
/// job's first 2 ms, 2.985 iterations a solve with fresh pivots at every step, 2.982 at 8,
/// 3.013 at 32, 4.40 with them never recomputed (docs/performance.md). A solve that does
/// not converge with kept pivots is solved again with fresh ones.
const PIVOT_STEPS: u32 = 8;

/// A pipe puts its two domains into one diagonal block of the preconditioner when its
/// `dt*C` exceeds this times the smaller of their storages `V/Kf` (largest first, while the
/// block stays within [`BLOCK_MAX`]).
const STRONG: f64 = 10.0;

/// Scratch space of the implicit solve, kept between steps: the sparsity pattern of the
/// matrix and its diagonal blocks (rebuilt when the network's structure changes) and the
/// vectors of the iteration.
///
/// The unknowns are solved in an order of their own (`perm`): the diagonal blocks, groups of
/// up to [`BLOCK_MAX`] domains joined by strong pipes, are contiguous, the single domains
/// first and then the blocks by size (each group in the order of its smallest domain). A
/// group of domains joined by pipes far more conductive than their storage (the pores
/// between grains that do not touch, and which the tight matrix around them barely drains)
/// is a nearly singular Laplacian that a scalar incomplete factor approximates badly; with
/// the groups inverted exactly CG takes about 3 iterations a solve where it took 10-90 (the more
/// the longer the step), and about as many at any step length (docs/fluid.md, "Pressure update").
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Workspace {
    /// Structure epoch the pattern was built for.
    epoch: Option<u64>,
    /// The solve's order: `perm[i]` is the domain solved i-th, `iperm` its inverse.
    perm: Vec<u32>,
    iperm: Vec<u32>,
    /// The rows of the blocks, `bstart[k]..bstart[k + 1]`; the rows before `bstart[0]` are
    /// single (see [`Self::nsingle`]), and the last entry is the number of rows.
    bstart: Vec<u32>,
    /// For each block, row by row, the positions in `val` of its dense entries
    /// (`u32::MAX` where the pattern has none), and the offset of each block's entries.
    bpos: Vec<u32>,
    boff: Vec<u32>,
    /// Full symmetric pattern in the solve's order (CSR; drained rows are identity rows).
    row: Vec<u32>,
    col: Vec<u32>,
    /// Position of the diagonal in each row.
    dpos: Vec<u32>,
    /// For each pipe, the positions of its (a, b) and (b, a) entries (u32::MAX when one end
    /// is drained).
    ppos: Vec<(u32, u32)>,
    val: Vec<f64>,
    /// The preconditioner's triangles: A's strictly lower part outside the diagonal blocks
    /// (columns < i) and the pivots K of the single rows (one entry a row; the block rows'
    /// pivots are in `kmat`).
    lrow: Vec<u32>,
    lcol: Vec<u32>,
    ldiag: Vec<f64>,
    /// `2*k_i - a_ii` of the single rows (the diagonal of the Eisenstat form, from the
    /// current matrix at every step), and for every row the diagonal of K^-1 (for the
    /// single rows 1/k_i, which the sweeps multiply by instead of dividing: kept with the
    /// pivots).
    #[serde(skip)]
    ediag: Vec<f64>,
    dinv: Vec<f64>,
    /// The blocks' pivots K_B and their inverses (kept with the pivots), and
    /// `E_B = 2 K_B - A_BB` (from the current matrix at every step); dense, by `boff`.
    kmat: Vec<f64>,
    kinv: Vec<f64>,
    #[serde(skip)]
    emat: Vec<f64>,
    /// Steps solved with the present pivots (0: none yet); see [`PIVOT_STEPS`].
    pivot_age: u32,
    /// For each strictly-lower entry of L, its position in `val`.
    lsrc: Vec<u32>,
    /// The strictly upper part of L^T by rows (CSR; `usrc` its positions in `val`), so that
    /// the backward sweep gathers from the finished rows instead of scattering into the
    /// unfinished ones.
    urow: Vec<u32>,
    ucol: Vec<u32>,
    usrc: Vec<u32>,
    /// The padded layouts of L (strictly lower) and L^T (strictly upper), rebuilt from the
    /// CSR pattern whenever they do not match it (also after a restore, as they are not
    /// serialised). The single rows are stored divided by their pivot, the block rows as
    /// they are.
    #[serde(skip)]
    lpad: Padded<L_SLOTS>,
    #[serde(skip)]
    upad: Padded<L_SLOTS>,
    r: Vec<f64>,
    z: Vec<f64>,
    pv: Vec<f64>,
    ap: Vec<f64>,
    x: Vec<f64>,
    b: Vec<f64>,
    /// The Eisenstat operator's two scratch vectors and the blocks' right-hand sides (set up
    /// at every step).
    #[serde(skip)]
    t: Vec<f64>,
    #[serde(skip)]
    w: Vec<f64>,
    #[serde(skip)]
    y: Vec<f64>,
    /// Each domain's sum of conductances (recomputed at every step).
    #[serde(skip)]
    sumc: Vec<f64>,
    /// Pressures before the last implicit step (same structure), for the warm start.
    prev: Vec<f64>,
}

/// `out = M x` for a dense s x s block stored by rows, M symmetric (the blocks' K, K^-1 and
/// E all are, exactly: see [`spd_inverse_n`] and `factor_blocks`).
/// The blocks come sorted by size, so the dispatch on it is predicted, and each size has
/// its loops unrolled. The products are summed column by column, `out += M[.., q] x_q` for
/// q in order, into all rows at once (the rows are the vector lanes); since `M[p][q] =
/// M[q][p]`, column q is row q, read contiguously, and each row's sum has the terms of
/// the row-by-row product in the same order: the same bits with a quarter to half of its
/// instructions.
#[inline(always)]
fn block_mv(m: &[f64], s: usize, x: &[f64], out: &mut [f64]) {
    #[inline(always)]
    fn mv<const S: usize>(m: &[f64], x: &[f64], out: &mut [f64]) {
        let (m, x, out) = (&m[..S * S], &x[..S], &mut out[..S]);
        let mut acc = [0.0f64; S];
        for q in 0..S {
            let (col, xq) = (&m[q * S..q * S + S], x[q]);
            for p in 0..S {
                acc[p] += col[p] * xq;
            }
        }
        out.copy_from_slice(&acc);
    }
    match s {
        2 => mv::<2>(m, x, out),
        3 => mv::<3>(m, x, out),
        4 => mv::<4>(m, x, out),
        5 => mv::<5>(m, x, out),
        6 => mv::<6>(m, x, out),
        7 => mv::<7>(m, x, out),
        8 => mv::<8>(m, x, out),
        _ => panic!("a block of {s} rows (at least 2, at most {BLOCK_MAX})"),
    }
}

/// The inverse of a symmetric positive definite S x S block (by rows): its Cholesky factor
/// L, then L^-1, then `L^-T L^-1`; `None` when a pivot is not positive.
#[inline(always)]
fn spd_inverse_n<const S: usize>(k: &[f64], inv: &mut [f64]) -> Option<()> {
    let (k, inv) = (&k[..S * S], &mut inv[..S * S]);
    let mut l = [[0.0f64; S]; S];
    for j in 0..S {
        let mut d = k[j * S + j];
        for m in 0..j {
            d -= l[j][m] * l[j][m];
        }
        if d <= 0.0 || !d.is_finite() {
            return None;
        }
        let d = d.sqrt();
        let dinv = 1.0 / d;
        l[j][j] = d;
        for i in j + 1..S {
            let mut v = k[i * S + j];
            for m in 0..j {
                v -= l[i][m] * l[j][m];
            }
            l[i][j] = v * dinv;
        }
    }
    // g = L^-1 (lower triangular)
    let mut g = [[0.0f64; S]; S];
    for i in 0..S {
        g[i][i] = 1.0 / l[i][i];
        for j in 0..i {
            let mut v = 0.0;
            for m in j..i {
                v += l[i][m] * g[m][j];
            }
            g[i][j] = -v * g[i][i];
        }
    }
    // K^-1 = g^T g, symmetric
    for i in 0..S {
        for j in i..S {
            let mut v = 0.0;
            for m in j..S {
                v += g[m][i] * g[m][j];
            }
            inv[i * S + j] = v;
            inv[j * S + i] = v;
        }
    }
    Some(())
}

/// The D-ILU correction of row i's pivot: `sum_j a_ij^2 (K^-1)_jj` over the row's entries of
/// L (those outside its block, in the rows solved before it).
#[inline(always)]
fn correction(
    val: &[f64],
    lrow: &[u32],
    lsrc: &[u32],
    lcol: &[u32],
    dinv: &[f64],
    i: usize,
) -> f64 {
    let (s, e) = (lrow[i] as usize, lrow[i + 1] as usize);
    let mut sq = 0.0;
    for (&k, &j) in lsrc[s..e].iter().zip(&lcol[s..e]) {
        let a = val[k as usize];
        sq += a * a * dinv[j as usize];
    }
    sq
}

impl Workspace {
    /// The solve's order and blocks: pipes stronger than [`STRONG`], strongest first, join
    /// their domains' groups while the group stays within [`BLOCK_MAX`].
    fn build_blocks(&mut self, d: &Domains, pipes: &[Pipe], dt: f64, kf: f64) {
        let n = d.len();
        let mut strong: Vec<(f64, u32)> = Vec::new();
        for (k, p) in pipes.iter().enumerate() {
            let (a, b) = (p.a as usize, p.b as usize);
            if a == b || d.drained[a] || d.drained[b] {
                continue;
            }
            let m = d.volume[a].min(d.volume[b]) / kf;
            let s = dt * p.c / m;
            if s > STRONG {
                strong.push((s, k as u32));
            }
        }
        strong.sort_by(|x, y| y.0.total_cmp(&x.0).then(x.1.cmp(&y.1)));
        let mut parent: Vec<u32> = (0..n as u32).collect();
        let mut size = vec![1u32; n];
        fn root(parent: &mut [u32], mut i: u32) -> u32 {
            while parent[i as usize] != i {
                let g = parent[parent[i as usize] as usize];
                parent[i as usize] = g;
                i = g;
            }
            i
        }
        for &(_, k) in &strong {
            let p = pipes[k as usize];
            let (ra, rb) = (root(&mut parent, p.a), root(&mut parent, p.b));
            if ra != rb && (size[ra as usize] + size[rb as usize]) as usize <= BLOCK_MAX {
                // the smaller index is the root, so a group is named by its smallest domain
                let (lo, hi) = if ra < rb { (ra, rb) } else { (rb, ra) };
                parent[hi as usize] = lo;
                size[lo as usize] += size[hi as usize];
            }
        }
        let groups: Vec<u32> = (0..n as u32).map(|i| root(&mut parent, i)).collect();
        let mut order: Vec<u32> = (0..n as u32).collect();
        order.sort_by_key(|&i| (size[groups[i as usize] as usize], groups[i as usize], i));
        self.perm = order;
        self.iperm = vec![0; n];
        for (i, &dm) in self.perm.iter().enumerate() {
            self.iperm[dm as usize] = i as u32;
        }
        let nsingle = self
            .perm
            .iter()
            .take_while(|&&dm| size[groups[dm as usize] as usize] == 1)
            .count();
        self.bstart.clear();
        let mut i = nsingle;
        while i < n {
            self.bstart.push(i as u32);
            i += size[groups[self.perm[i] as usize] as usize] as usize;
        }
        self.bstart.push(n as u32);
    }

    fn build_pattern(&mut self, d: &Domains, pipes: &[Pipe], dt: f64, kf: f64) {
        let n = d.len();
        self.build_blocks(d, pipes, dt, kf);
        // the block of each row in the solve's order (the single rows each their own)
        let mut blk = vec![0u32; n];
        for i in 0..self.nsingle() {
            blk[i] = i as u32;
        }
        for (k, w) in self.bstart.windows(2).enumerate() {
            for i in w[0]..w[1] {
                blk[i as usize] = (n + k) as u32;
            }
        }
        let ip = &self.iperm;
        let mut nb: Vec<Vec<u32>> = vec![Vec::new(); n];
        for p in pipes {
            let (a, b) = (p.a as usize, p.b as usize);
            if a != b && !d.drained[a] && !d.drained[b] {
                nb[ip[a] as usize].push(ip[b]);
                nb[ip[b] as usize].push(ip[a]);
            }
        }
        self.row.clear();
        self.col.clear();
        self.dpos.clear();
        self.row.push(0);
        for (k, l) in nb.iter_mut().enumerate() {
            l.push(k as u32);
            l.sort_unstable();
            l.dedup();
            for &c in l.iter() {
                if c as usize == k {
                    self.dpos.push(self.col.len() as u32);
                }
                self.col.push(c);
            }
            self.row.push(self.col.len() as u32);
        }
        let find = |row: &[u32], col: &[u32], i: usize, j: u32| -> u32 {
            let s = &col[row[i] as usize..row[i + 1] as usize];
            row[i] + s.binary_search(&j).expect("pattern entry") as u32
        };
        self.ppos = pipes
            .iter()
            .map(|p| {
                let (a, b) = (p.a as usize, p.b as usize);
                if a != b && !d.drained[a] && !d.drained[b] {
                    let (ia, ib) = (ip[a] as usize, ip[b] as usize);
                    (
                        find(&self.row, &self.col, ia, ib as u32),
                        find(&self.row, &self.col, ib, ia as u32),
                    )
                } else {
                    (u32::MAX, u32::MAX)
                }
            })
            .collect();
        // the blocks' dense entries
        self.bpos.clear();
        self.boff.clear();
        for w in self.bstart.windows(2) {
            let (s0, s1) = (w[0] as usize, w[1] as usize);
            self.boff.push(self.bpos.len() as u32);
            for i in s0..s1 {
                for j in s0..s1 {
                    let (rs, re) = (self.row[i] as usize, self.row[i + 1] as usize);
                    let pos = match self.col[rs..re].binary_search(&(j as u32)) {
                        Ok(k) => (rs + k) as u32,
                        Err(_) => u32::MAX,
                    };
                    self.bpos.push(pos);
                }
            }
        }
        // strictly lower pattern of L, outside the blocks
        self.lrow.clear();
        self.lcol.clear();
        self.lsrc.clear();
        self.lrow.push(0);
        for i in 0..n {
            for k in self.row[i]..self.row[i + 1] {
                let c = self.col[k as usize];
                if (c as usize) < i && blk[c as usize] != blk[i] {
                    self.lcol.push(c);
                    self.lsrc.push(k);
                }
            }
            self.lrow.push(self.lcol.len() as u32);
        }
        // L^T's rows: entry (i, j) of L is entry (j, i) of L^T
        self.urow.clear();
        self.urow.resize(n + 1, 0);
        for &j in &self.lcol {
            self.urow[j as usize + 1] += 1;
        }
        for j in 0..n {
            self.urow[j + 1] += self.urow[j];
        }
        let mut fill: Vec<u32> = self.urow[..n].to_vec();
        self.ucol.clear();
        self.ucol.resize(self.lcol.len(), 0);
        self.usrc.clear();
        self.usrc.resize(self.lcol.len(), 0);
        for i in 0..n {
            for k in self.lrow[i] as usize..self.lrow[i + 1] as usize {
                let j = self.lcol[k] as usize;
                let m = fill[j] as usize;
                self.ucol[m] = i as u32;
                self.usrc[m] = self.lsrc[k];
                fill[j] += 1;
            }
        }
        self.val.resize(self.col.len(), 0.0);
        self.ldiag.resize(n, 0.0);
    }

    /// Assemble A = diag(V/Kf) + dt*L (free rows), identity on drained rows, in the solve's
    /// order.
    /// Also sums each domain's conductances (`sumc`) and returns the network's explicit limit
    /// (as [`explicit_limit`], in the same pass).
    fn assemble(&mut self, d: &Domains, pipes: &[Pipe], dt: f64, kf: f64) -> f64 {
        let n = d.len();
        for v in self.val.iter_mut() {
            *v = 0.0;
        }
        self.sumc.clear();
        self.sumc.resize(n, 0.0);
        for (p, &(ab, ba)) in pipes.iter().zip(&self.ppos) {
            self.sumc[p.a as usize] += p.c;
            self.sumc[p.b as usize] += p.c;
            if ab != u32::MAX {
                self.val[ab as usize] -= dt * p.c;
                self.val[ba as usize] -= dt * p.c;
            }
        }
        let mut lim = f64::INFINITY;
        for k in 0..n {
            let sc = self.sumc[k];
            self.val[self.dpos[self.iperm[k] as usize] as usize] = if d.drained[k] {
                1.0
            } else {
                lim = lim.min(domain_limit(d.volume[k], kf, sc));
                d.volume[k] / kf + dt * sc
            };
        }
        lim
    }

    /// The block D-ILU pivots of the assembled matrix, `M = (K + L) K^-1 (K + L^T)` with L
    /// the strictly lower part of A outside the diagonal blocks: a single row's pivot is
    /// `k_i = a_ii - sum_{j<i} a_ij^2 (K^-1)_jj`, a block's `K_B = A_BB` less the same sums
    /// on its diagonal, inverted exactly. A non-positive pivot is replaced by `a_ii`, and a
    /// block that is not positive definite by `A_BB` (a principal block of a positive
    /// definite matrix), which keeps M positive definite. M has A's diagonal blocks and
    /// A's triangles outside them, which the Eisenstat form of the iteration needs. Each
    /// single row of the padded triangles is filled, divided by its pivot, as soon as the
    /// pivot is known. With `fresh` false the pivots (and their inverses) are those of an
    /// earlier step of the structure ([`PIVOT_STEPS`]), and only E and the triangles are
    /// taken from the current matrix.
    fn factor(&mut self, fresh: bool) {
        let n = self.ldiag.len();
        self.ediag.resize(n, 0.0);
        self.dinv.resize(n, 0.0);
        let dense = self.bpos.len();
        self.kmat.resize(dense, 0.0);
        self.kinv.resize(dense, 0.0);
        self.emat.resize(dense, 0.0);
        assert!(self.lpad.is_for(n) && self.upad.is_for(n));
        let (val, lrow, lsrc, lcol, dpos) = (
            &self.val,
            &self.lrow,
            &self.lsrc,
            &self.lcol,
            &self.dpos[..n],
        );
        let ns = self.nsingle();
        assert!(ns <= n);
        let (ldiag, dinv, ediag) = (
            &mut self.ldiag[..n],
            &mut self.dinv[..n],
            &mut self.ediag[..n],
        );
        for i in 0..ns {
            let aii = val[dpos[i] as usize];
            let (k, kinv) = if fresh {
                let piv = aii - correction(val, lrow, lsrc, lcol, dinv, i);
                let k = if piv > 0.0 { piv } else { aii };
                (k, 1.0 / k)
            } else {
                (ldiag[i], dinv[i])
            };
            ldiag[i] = k;
            dinv[i] = kinv;
            ediag[i] = 2.0 * k - aii;
            self.lpad.fill_row(i, val, kinv);
            self.upad.fill_row(i, val, kinv);
        }
        // the blocks come sorted by size: each run of one size with its loops unrolled
        let nb = self.boff.len();
        let size = |bs: &[u32], b: usize| (bs[b + 1] - bs[b]) as usize;
        let mut b0 = 0;
        while b0 < nb {
            let s = size(&self.bstart, b0);
            let mut b1 = b0 + 1;
            while b1 < nb && size(&self.bstart, b1) == s {
                b1 += 1;
            }
            match s {
                2 => self.factor_blocks::<2>(b0..b1, fresh),
                3 => self.factor_blocks::<3>(b0..b1, fresh),
                4 => self.factor_blocks::<4>(b0..b1, fresh),
                5 => self.factor_blocks::<5>(b0..b1, fresh),
                6 => self.factor_blocks::<6>(b0..b1, fresh),
                7 => self.factor_blocks::<7>(b0..b1, fresh),
                8 => self.factor_blocks::<8>(b0..b1, fresh),
                _ => panic!("a block of {s} rows (at least 2, at most {BLOCK_MAX})"),
            }
            b0 = b1;
        }
    }

    /// The pivots of the blocks `blocks`, each of S rows: `K_B = A_BB` less the corrections
    /// of the rows before it on its diagonal, its inverse (or that of `A_BB` if `K_B` is not
    /// positive definite), `E_B = 2 K_B - A_BB`, and the block's rows of the triangles as
    /// they are; with `fresh` false, K_B and its inverse as they were.
    #[inline(always)]
    fn factor_blocks<const S: usize>(&mut self, blocks: std::ops::Range<usize>, fresh: bool) {
        let Workspace {
            val,
            lrow,
            lsrc,
            lcol,
            bstart,
            boff,
            bpos,
            dinv,
            kmat,
            kinv,
            emat,
            lpad,
            upad,
            ..
        } = self;
        // a missing entry reads some entry and takes 0 instead (no branch on the pattern)
        let last = val.len().saturating_sub(1);
        for b in blocks {
            let (s0, o) = (bstart[b] as usize, boff[b] as usize);
            let mut a = [[0.0f64; S]; S];
            let pos = &bpos[o..o + S * S];
            for p in 0..S {
                for q in 0..S {
                    let k = pos[p * S + q];
                    let v = val[(k as usize).min(last)];
                    a[p][q] = if k == u32::MAX { 0.0 } else { v };
                }
            }
            let kb = &mut kmat[o..o + S * S];
            let kib = &mut kinv[o..o + S * S];
            if fresh {
                for p in 0..S {
                    for q in 0..S {
                        kb[p * S + q] = a[p][q];
                    }
                }
                for p in 0..S {
                    kb[p * S + p] -= correction(val, lrow, lsrc, lcol, dinv, s0 + p);
                }
                if spd_inverse_n::<S>(kb, kib).is_none() {
                    for p in 0..S {
                        for q in 0..S {
                            kb[p * S + q] = a[p][q];
                        }
                    }
                    spd_inverse_n::<S>(kb, kib).expect("a principal block of an SPD matrix");
                }
            }
            let eb = &mut emat[o..o + S * S];
            for p in 0..S {
                for q in 0..S {
                    eb[p * S + q] = 2.0 * kb[p * S + q] - a[p][q];
                }
            }
            for p in 0..S {
                dinv[s0 + p] = kib[p * S + p];
                lpad.fill_row(s0 + p, val, 1.0);
                upad.fill_row(s0 + p, val, 1.0);
            }
        }
    }

    /// The padded layouts of the pattern (after `build_pattern`, or after a restore).
    fn build_padded(&mut self) {
        let n = self.ldiag.len();
        // slot 0 is the entry solved last before the row (the largest column of L's row, the
        // smallest of L^T's); padding reads an entry solved long before (the vectors are
        // finite: zeroed at every step)
        self.lpad = Padded::build(&self.lrow, &self.lcol, &self.lsrc, true, |_| 0);
        self.upad = Padded::build(&self.urow, &self.ucol, &self.usrc, false, |_| {
            n.saturating_sub(1) as u32
        });
        self.lpad.check(n);
        self.upad.check(n);
    }

    /// The number of single rows (those before the first block).
    fn nsingle(&self) -> usize {
        self.bstart.first().map_or(0, |&s| s as usize)
    }

    fn check_blocks(&self, n: usize) {
        assert!(self.nsingle() <= n && self.ldiag.len() == n);
        assert!(self.bstart.last() == Some(&(n as u32)));
        assert!(self.bstart.len() == self.boff.len() + 1);
        assert!(self
            .bstart
            .windows(2)
            .all(|w| (2..=BLOCK_MAX as u32).contains(&(w[1].saturating_sub(w[0])))));
    }

    /// The diagonal blocks, each as (its first row, its size, the offset of its dense
    /// entries).
    fn blocks(&self) -> impl DoubleEndedIterator<Item = (usize, usize, usize)> + '_ {
        self.bstart
            .windows(2)
            .zip(&self.boff)
            .map(|(w, &o)| (w[0] as usize, (w[1] - w[0]) as usize, o as usize))
    }

    /// `u = (K + L)^-1 w`. The single rows are stored divided by their pivot, so that
    /// `u_i = w_i/k_i - sum_j (a_ij/k_i)*u_j` has no division after the sum; a block's rows
    /// gather the solved rows before it, then K_B^-1 solves the block.
    #[inline(always)]
    fn forward(&self, w: &[f64], u: &mut [f64], y: &mut [f64]) {
        let n = self.ldiag.len();
        assert!(self.lpad.is_for(n) && w.len() >= n && u.len() >= n && y.len() >= n);
        let (w, u, y, dinv) = (&w[..n], &mut u[..n], &mut y[..n], &self.dinv[..n]);
        let ns = self.nsingle();
        assert!(ns <= n);
        for i in 0..ns {
            u[i] = self.lpad.tri_row(i, w[i] * dinv[i], u);
        }
        for (s0, s, o) in self.blocks() {
            let s1 = s0 + s;
            assert!(s1 <= n);
            for i in s0..s1 {
                y[i] = self.lpad.tri_row(i, w[i], u);
            }
            block_mv(&self.kinv[o..o + s * s], s, &y[s0..s1], &mut u[s0..s1]);
        }
    }

    /// The operator of the Eisenstat form on p: `t = (K + L^T)^-1 p`, `w = p - E t` (in the
    /// backward sweep), then `q = t + (K + L)^-1 w` with the forward sweep in place on w, and
    /// `p . q` summed as [`dot`]. With `beta`, p is first updated to `z + beta*p` (CG's new
    /// direction), row by row in the backward sweep, which reads p only at its own row (or
    /// block). The row-to-row chains of the sweeps are latency-bound, so the elementwise
    /// work rides along in them.
    #[inline(always)]
    fn operator(
        &self,
        p: &mut [f64],
        update: Option<(&[f64], f64)>,
        t: &mut [f64],
        w: &mut [f64],
        q: &mut [f64],
        y: &mut [f64],
    ) -> f64 {
        let n = self.ldiag.len();
        assert!(self.lpad.is_for(n) && self.upad.is_for(n));
        assert!(p.len() >= n && t.len() >= n && w.len() >= n && q.len() >= n && y.len() >= n);
        // every vector cut to n, and the rows' ranges checked against it once, so that the
        // sweeps' indexing needs no check of its own
        let (p, t, w, q, y) = (
            &mut p[..n],
            &mut t[..n],
            &mut w[..n],
            &mut q[..n],
            &mut y[..n],
        );
        let (dinv, ediag) = (&self.dinv[..n], &self.ediag[..n]);
        let update = update.map(|(z, b)| (&z[..n], b));
        let ns = self.nsingle();
        assert!(ns <= n);
        for (s0, s, o) in self.blocks().rev() {
            let s1 = s0 + s;
            assert!(s1 <= n);
            for i in s0..s1 {
                if let Some((z, beta)) = update {
                    p[i] = z[i] + beta * p[i];
                }
                y[i] = self.upad.tri_row(i, p[i], t);
            }
            block_mv(&self.kinv[o..o + s * s], s, &y[s0..s1], &mut t[s0..s1]);
            block_mv(&self.emat[o..o + s * s], s, &t[s0..s1], &mut y[s0..s1]);
            for i in s0..s1 {
                w[i] = p[i] - y[i];
            }
        }
        if let Some((z, beta)) = update {
            for i in (0..ns).rev() {
                p[i] = z[i] + beta * p[i];
                t[i] = self.upad.tri_row(i, p[i] * dinv[i], t);
                w[i] = p[i] - ediag[i] * t[i];
            }
        } else {
            for i in (0..ns).rev() {
                t[i] = self.upad.tri_row(i, p[i] * dinv[i], t);
                w[i] = p[i] - ediag[i] * t[i];
            }
        }
        let mut acc = [0.0f64; 4];
        for i in 0..ns {
            w[i] = self.lpad.tri_row(i, w[i] * dinv[i], w);
            q[i] = w[i] + t[i];
            acc[i % 4] += p[i] * q[i];
        }
        for (s0, s, o) in self.blocks() {
            let s1 = s0 + s;
            assert!(s1 <= n);
            for i in s0..s1 {
                y[i] = self.lpad.tri_row(i, w[i], w);
            }
            block_mv(&self.kinv[o..o + s * s], s, &y[s0..s1], &mut w[s0..s1]);
            for i in s0..s1 {
                q[i] = w[i] + t[i];
                acc[i % 4] += p[i] * q[i];
            }
        }
        (acc[0] + acc[1]) + (acc[2] + acc[3])
    }

    /// `out = K v` (the pivots: the single rows' and the blocks'), and `v . out` summed as
    /// [`dot`].
    #[inline(always)]
    fn apply_k(&self, v: &[f64], out: &mut [f64]) -> f64 {
        self.apply_diagonal(&self.ldiag, &self.kmat, v, out);
        let n = self.ldiag.len();
        dot(&v[..n], &out[..n])
    }

    /// `out = E v` with `E = 2K - (A's diagonal blocks)`.
    #[inline(always)]
    fn apply_e(&self, v: &[f64], out: &mut [f64]) {
        self.apply_diagonal(&self.ediag, &self.emat, v, out);
    }

    /// `out = D v` for a block-diagonal D given by the single rows' `diag` and the blocks'
    /// dense `mats`.
    #[inline(always)]
    fn apply_diagonal(&self, diag: &[f64], mats: &[f64], v: &[f64], out: &mut [f64]) {
        let n = self.ldiag.len();
        assert!(v.len() >= n && out.len() >= n);
        let ns = self.nsingle();
        let (diag, v, out) = (&diag[..ns], &v[..n], &mut out[..n]);
        for i in 0..ns {
            out[i] = diag[i] * v[i];
        }
        for (s0, s, o) in self.blocks() {
            let s1 = s0 + s;
            assert!(s1 <= n);
            block_mv(&mats[o..o + s * s], s, &v[s0..s1], &mut out[s0..s1]);
        }
    }
}

/// `a . b` summed in four interleaved partial sums (element k into sum k mod 4), joined as
/// `(s0 + s1) + (s2 + s3)`: a fixed order, so the same bits on every run and thread count, and
/// four independent add chains instead of one.
#[inline(always)]
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len().min(b.len());
    let (a, b) = (&a[..n], &b[..n]);
    let mut acc = [0.0f64; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let (ra, rb) = (ca.remainder(), cb.remainder());
    for (x, y) in ca.zip(cb) {
        for l in 0..4 {
            acc[l] += x[l] * y[l];
        }
    }
    for (l, (x, y)) in ra.iter().zip(rb).enumerate() {
        acc[l] += x * y;
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// The CG update `x += alpha*p`, `r -= alpha*q`; returns `r . r` summed as [`dot`] sums
/// (element k into partial sum k mod 4).
#[inline(always)]
fn cg_update(x: &mut [f64], r: &mut [f64], p: &[f64], q: &[f64], alpha: f64) -> f64 {
    let n = x.len();
    let (r, p, q) = (&mut r[..n], &p[..n], &q[..n]);
    let mut acc = [0.0f64; 4];
    for k in 0..n {
        x[k] += alpha * p[k];
        r[k] -= alpha * q[k];
        acc[k % 4] += r[k] * r[k];
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3])
}

/// Stability limit of forward Euler on this network: min over non-drained domains of
/// V/(Kf*sum C).
pub fn explicit_limit(d: &Domains, pipes: &[Pipe], kf: f64, sumc: &mut Vec<f64>) -> f64 {
    sumc.clear();
    sumc.resize(d.len(), 0.0);
    for p in pipes {
        sumc[p.a as usize] += p.c;
        sumc[p.b as usize] += p.c;
    }
    let mut lim = f64::INFINITY;
    for k in 0..d.len() {
        if !d.drained[k] {
            lim = lim.min(domain_limit(d.volume[k], kf, sumc[k]));
        }
    }
    lim
}

/// A free domain's forward-Euler limit `V/(Kf*sum C)` (infinite without a conductance).
#[inline(always)]
fn domain_limit(volume: f64, kf: f64, sumc: f64) -> f64 {
    if sumc > 0.0 {
        volume / (kf * sumc)
    } else {
        f64::INFINITY
    }
}

/// Apply the flows of `pipes` at pressures `p` over `dt` to the contents; returns the
/// volume that flowed into drained domains.
fn apply_flows(d: &mut Domains, pipes: &[Pipe], p: &[f64], dt: f64) -> f64 {
    let mut drained = 0.0;
    for pp in pipes {
        let (a, b) = (pp.a as usize, pp.b as usize);
        let dv = pp.c * (p[a] - p[b]) * dt;
        if d.drained[a] {
            drained -= dv;
        } else {
            d.excess[a] -= dv;
        }
        if d.drained[b] {
            drained += dv;
        } else {
            d.excess[b] += dv;
        }
    }
    for k in 0..d.len() {
        let s = d.source[k] * dt;
        if s != 0.0 {
            if d.drained[k] {
                drained += s;
            } else {
                d.excess[k] += s;
            }
        }
    }
    drained
}

/// Forward Euler, sub-cycled: `n = ceil(dt / (safety*limit))` equal sub-steps.
pub fn step_explicit(
    d: &mut Domains,
    pipes: &[Pipe],
    dt: f64,
    p0: f64,
    kf: f64,
    safety: f64,
    ws: &mut Workspace,
) -> (f64, SolveStats) {
    let lim = explicit_limit(d, pipes, kf, &mut ws.sumc);
    let n = if lim.is_finite() {
        (dt / (safety * lim)).ceil().max(1.0) as u64
    } else {
        1
    };
    let h = dt / n as f64;
    let mut drained = 0.0;
    let mut p = std::mem::take(&mut ws.x);
    for _ in 0..n {
        d.update_pressures(p0, kf);
        p.clone_from(&d.pressure);
        drained += apply_flows(d, pipes, &p, h);
    }
    ws.x = p;
    d.update_pressures(p0, kf);
    (
        drained,
        SolveStats {
            iterations: n.min(u32::MAX as u64) as u32,
            dt_stable: lim,
        },
    )
}

/// Backward Euler by conjugate gradients preconditioned with the block D-ILU factor in
/// Eisenstat's form, warm-started from the pressures extrapolated from the last two steps.
/// `epoch` identifies the network's structure: the sparsity pattern and the blocks are
/// rebuilt when it changes (the blocks from the conductances and volumes of that step), and
/// the D-ILU pivots are kept for [`PIVOT_STEPS`] steps of it.
/// Errors when the solve does not reach `tol` (residual relative to the right-hand side) in
/// `max_iter` iterations.
///
/// Where the processor has AVX2 (checked at run time) the solve is compiled for it: the
/// same operations in the same order on wider registers (no fused multiply-add, which Rust
/// never forms by itself), so the same bits as on any x86-64 (test
/// `the_avx2_solve_gives_the_bits_of_the_portable_one`).
#[allow(clippy::too_many_arguments)]
pub fn step_implicit(
    d: &mut Domains,
    pipes: &[Pipe],
    dt: f64,
    p0: f64,
    kf: f64,
    tol: f64,
    max_iter: u32,
    epoch: u64,
    ws: &mut Workspace,
) -> Result<(f64, SolveStats)> {
    #[cfg(target_arch = "x86_64")]
    {
        if std::is_x86_feature_detected!("avx2") {
            // SAFETY: the processor has AVX2 (checked just above)
            return unsafe { step_implicit_avx2(d, pipes, dt, p0, kf, tol, max_iter, epoch, ws) };
        }
    }
    step_implicit_any(d, pipes, dt, p0, kf, tol, max_iter, epoch, ws)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[allow(clippy::too_many_arguments)]
unsafe fn step_implicit_avx2(
    d: &mut Domains,
    pipes: &[Pipe],
    dt: f64,
    p0: f64,
    kf: f64,
    tol: f64,
    max_iter: u32,
    epoch: u64,
    ws: &mut Workspace,
) -> Result<(f64, SolveStats)> {
    step_implicit_any(d, pipes, dt, p0, kf, tol, max_iter, epoch, ws)
}

/// [`step_implicit`] for whichever instruction set the caller is compiled for.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn step_implicit_any(
    d: &mut Domains,
    pipes: &[Pipe],
    dt: f64,
    p0: f64,
    kf: f64,
    tol: f64,
    max_iter: u32,
    epoch: u64,
    ws: &mut Workspace,
) -> Result<(f64, SolveStats)> {
    let n = d.len();
    let new_pattern = ws.epoch != Some(epoch) || ws.dpos.len() != n || ws.perm.len() != n;
    if new_pattern {
        ws.build_pattern(d, pipes, dt, kf);
        ws.epoch = Some(epoch);
        ws.prev.clear();
    }
    // the padded layouts follow the pattern (and are rebuilt after a restore: not serialised),
    // and the blocks are checked with them (they change only with the pattern or a restore)
    if new_pattern || !ws.lpad.is_for(n) || !ws.upad.is_for(n) {
        ws.build_padded();
        ws.check_blocks(n);
    }
    let lim = ws.assemble(d, pipes, dt, kf);
    let mut r = std::mem::take(&mut ws.r);
    let mut z = std::mem::take(&mut ws.z);
    let mut pv = std::mem::take(&mut ws.pv);
    let mut ap = std::mem::take(&mut ws.ap);
    let mut x = std::mem::take(&mut ws.x);
    let mut b = std::mem::take(&mut ws.b);
    let mut t = std::mem::take(&mut ws.t);
    let mut w = std::mem::take(&mut ws.w);
    let mut y = std::mem::take(&mut ws.y);
    let extrapolate = ws.prev.len() == n;
    // the pivots are kept for up to PIVOT_STEPS steps of one structure, and computed afresh
    // at once if a solve with kept pivots does not converge
    let kept =
        ws.dinv.len() == n && ws.kmat.len() == ws.bpos.len() && ws.kinv.len() == ws.bpos.len();
    let mut fresh = new_pattern || !kept || ws.pivot_age == 0 || ws.pivot_age >= PIVOT_STEPS;
    // iterations of a solve with kept pivots that did not converge
    let mut spent = 0;
    // Conjugate gradients on the split-preconditioned system (K+L)^-1 A (K+L^T)^-1 y =
    // (K+L)^-1 b with x = (K+L^T)^-1 y, preconditioned by K (Eisenstat 1981): since
    // A = (K+L) + (K+L^T) - E with E = 2K - (A's diagonal blocks), the operator on p is
    // t + (K+L)^-1 (p - E t) with t = (K+L^T)^-1 p: two triangular sweeps an iteration and
    // no product with A. x is carried directly (x += alpha*t). r holds the split residual
    // (K+L)^-1 (b - A x); the residual the tolerance is on, b - A x = (K+L) r, is formed
    // when the split one says it may be near. `kr` is `K r` (which CG's step needs as well).
    // (a function, not a closure, so that it is inlined into the AVX2 copy of the step)
    #[inline(always)]
    fn true_rr(ws: &Workspace, n: usize, r: &[f64], kr: &[f64]) -> f64 {
        let ns = ws.nsingle();
        let (r, kr, ldiag) = (&r[..n], &kr[..n], &ws.ldiag[..n]);
        assert!(ns <= n && ws.lpad.is_for(n));
        let mut acc = [0.0f64; 4];
        // the single rows are stored divided by their pivot
        for i in 0..ns {
            let v = ldiag[i] * (r[i] + ws.lpad.row_dot(i, r));
            acc[i % 4] += v * v;
        }
        for i in ns..n {
            let v = kr[i] + ws.lpad.row_dot(i, r);
            acc[i % 4] += v * v;
        }
        (acc[0] + acc[1]) + (acc[2] + acc[3])
    }
    // the true residual is formed once the split one, scaled by the ratio of the two at the
    // last check, is within `CHECK_BAND` of the target (in the squared norms): the ratio drifts as CG runs (the
    // split residual falls more slowly than the true one), and a check only when the scaled
    // split residual met the target ran on for up to twice the iterations needed
    const CHECK_BAND: f64 = 100.0;
    let (iters, failure) = loop {
        ws.factor(fresh);
        for v in [
            &mut r, &mut z, &mut pv, &mut ap, &mut x, &mut b, &mut t, &mut w, &mut y,
        ] {
            v.clear();
            v.resize(n, 0.0);
        }
        // warm start: the pressures extrapolated linearly from the last two steps (the vectors
        // of the iteration are in the solve's order)
        for (i, &k) in ws.perm.iter().enumerate() {
            let k = k as usize;
            if !d.drained[k] {
                b[i] = d.excess[k] + d.source[k] * dt + (d.reference[k] - d.volume[k]);
                x[i] = d.pressure[k] - p0;
                if extrapolate {
                    x[i] += d.pressure[k] - ws.prev[k];
                }
            }
        }
        // r = (K+L)^-1 (b - (K+L^T) x + E x) - x
        ws.apply_k(&x, &mut t);
        ws.apply_e(&x, &mut ap);
        let ns = ws.nsingle();
        {
            let (x, t, b, ap, w, ldiag) = (
                &x[..n],
                &t[..n],
                &b[..n],
                &ap[..n],
                &mut w[..n],
                &ws.ldiag[..n],
            );
            assert!(ns <= n && ws.upad.is_for(n));
            for i in 0..ns {
                let kx = ldiag[i] * (x[i] + ws.upad.row_dot(i, x));
                w[i] = b[i] - kx + ap[i];
            }
            for i in ns..n {
                let kx = t[i] + ws.upad.row_dot(i, x);
                w[i] = b[i] - kx + ap[i];
            }
        }
        ws.forward(&w, &mut r, &mut y);
        for i in 0..n {
            r[i] -= x[i];
        }
        let bnorm2 = dot(&b, &b);
        let target = tol * tol * bnorm2;
        let mut rs = dot(&r, &r);
        let mut rz = ws.apply_k(&r, &mut z);
        let mut rr = true_rr(ws, n, &r, &z);
        // the ratio of the true to the split residual at the last check
        let mut ratio = if rs > 0.0 { rr / rs } else { 1.0 };
        let mut iters = 0u32;
        let mut failure = None;
        if rr > target && bnorm2 > 0.0 {
            pv.copy_from_slice(&z);
            // CG's next direction `z + beta*pv`, formed in the next operator's sweep
            let mut beta = None;
            loop {
                iters += 1;
                let pap = ws.operator(
                    &mut pv,
                    beta.map(|b| (&z[..], b)),
                    &mut t,
                    &mut w,
                    &mut ap,
                    &mut y,
                );
                if pap <= 0.0 || !pap.is_finite() {
                    failure = Some(format!(
                        "the matrix lost positive definiteness (p^T A p = {pap:e})"
                    ));
                    break;
                }
                let alpha = rz / pap;
                rs = cg_update(&mut x, &mut r, &t, &ap, alpha);
                let rz_new = ws.apply_k(&r, &mut z);
                if rs * ratio <= CHECK_BAND * target {
                    rr = true_rr(ws, n, &r, &z);
                    ratio = if rs > 0.0 { rr / rs } else { 1.0 };
                    if rr <= target {
                        break;
                    }
                }
                if iters >= max_iter {
                    failure = Some(format!(
                        "relative residual {:e} after {iters} iterations (tolerance {tol:e})",
                        (rs * ratio / bnorm2).sqrt()
                    ));
                    break;
                }
                beta = Some(rz_new / rz);
                rz = rz_new;
            }
        }
        if failure.is_some() && !fresh {
            fresh = true;
            spent += iters;
            continue;
        }
        break (iters + spent, failure);
    };
    ws.pivot_age = if fresh { 1 } else { ws.pivot_age + 1 };
    ws.prev.clone_from(&d.pressure);
    // the pressures back in the domains' order
    for (i, &k) in ws.perm.iter().enumerate() {
        let k = k as usize;
        t[k] = if d.drained[k] { p0 } else { x[i] + p0 };
    }
    let drained = if failure.is_none() {
        apply_flows(d, pipes, &t, dt)
    } else {
        0.0
    };
    ws.r = r;
    ws.z = z;
    ws.pv = pv;
    ws.ap = ap;
    ws.x = x;
    ws.b = b;
    ws.t = t;
    ws.w = w;
    ws.y = y;
    if let Some(what) = failure {
        return Err(Error::NotConverged {
            stage: "implicit pressure solve".into(),
            what,
        });
    }
    d.update_pressures(p0, kf);
    Ok((
        drained,
        SolveStats {
            iterations: iters,
            dt_stable: lim,
        },
    ))
}

/// Steady state of the network (no storage, no sources) with the drained domains at the
/// given fixed pressures: solves sum C*(p_d - p_j) = 0 on the free domains. Returns the
/// pressures. Used to measure permeability.
pub fn steady_state(
    n: usize,
    pipes: &[Pipe],
    fixed: &[Option<f64>],
    tol: f64,
    max_iter: u32,
) -> Result<Vec<f64>> {
    let mut diag = vec![0.0; n];
    for p in pipes {
        diag[p.a as usize] += p.c;
        diag[p.b as usize] += p.c;
    }
    let free: Vec<bool> = (0..n)
        .map(|k| fixed[k].is_none() && diag[k] > 0.0)
        .collect();
    let mut b = vec![0.0; n];
    for p in pipes {
        let (a, bb) = (p.a as usize, p.b as usize);
        if free[a] && !free[bb] {
            b[a] += p.c * fixed[bb].unwrap_or(0.0);
        }
        if free[bb] && !free[a] {
            b[bb] += p.c * fixed[a].unwrap_or(0.0);
        }
    }
    let matvec = |v: &[f64], out: &mut [f64]| {
        for k in 0..n {
            out[k] = if free[k] { diag[k] * v[k] } else { 0.0 };
        }
        for p in pipes {
            let (a, bb) = (p.a as usize, p.b as usize);
            if free[a] && free[bb] {
                out[a] -= p.c * v[bb];
                out[bb] -= p.c * v[a];
            }
        }
    };
    let mut x = vec![0.0; n];
    let mut r = b.clone();
    let bnorm2: f64 = b.iter().map(|v| v * v).sum();
    let mut z: Vec<f64> = (0..n)
        .map(|k| if free[k] { r[k] / diag[k] } else { 0.0 })
        .collect();
    let mut pv = z.clone();
    let mut ap = vec![0.0; n];
    let mut rz: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
    let mut it = 0;
    loop {
        if bnorm2 <= 0.0 {
            break;
        }
        let rr: f64 = r.iter().map(|v| v * v).sum();
        if rr <= tol * tol * bnorm2 {
            break;
        }
        if it >= max_iter {
            return Err(Error::NotConverged {
                stage: "steady-state pressure solve".into(),
                what: format!(
                    "relative residual {:e} after {it} iterations",
                    (rr / bnorm2).sqrt()
                ),
            });
        }
        it += 1;
        matvec(&pv, &mut ap);
        let pap: f64 = pv.iter().zip(&ap).map(|(a, b)| a * b).sum();
        let alpha = rz / pap;
        for k in 0..n {
            x[k] += alpha * pv[k];
            r[k] -= alpha * ap[k];
        }
        for k in 0..n {
            z[k] = if free[k] { r[k] / diag[k] } else { 0.0 };
        }
        let rz_new: f64 = r.iter().zip(&z).map(|(a, b)| a * b).sum();
        let beta = rz_new / rz;
        rz = rz_new;
        for k in 0..n {
            pv[k] = z[k] + beta * pv[k];
        }
    }
    Ok((0..n)
        .map(|k| match fixed[k] {
            Some(v) => v,
            None => x[k],
        })
        .collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn two(v1: f64, v2: f64, p1: f64, p2: f64, kf: f64) -> Domains {
        Domains {
            volume: vec![v1, v2],
            reference: vec![v1, v2],
            excess: vec![v1 * p1 / kf, v2 * p2 / kf],
            pressure: vec![p1, p2],
            drained: vec![false, false],
            source: vec![0.0, 0.0],
        }
    }

    #[test]
    fn two_domains_relax_by_the_schemes_own_factors() {
        let (kf, c, v1, v2) = (2.2e9, 2e-18, 3e-9, 5e-9);
        let lam = kf * c * (1.0 / v1 + 1.0 / v2);
        let dt = 0.3 / lam;
        let mut ws = Workspace::default();
        // explicit, one sub-step per step (safety large enough): factor 1 - lam*dt
        let mut d = two(v1, v2, 1e6, 0.0, kf);
        let pipes = [Pipe { a: 0, b: 1, c }];
        let m0 = d.excess[0] + d.excess[1];
        for n in 1..=20 {
            let (dr, st) = step_explicit(&mut d, &pipes, dt, 0.0, kf, 1.0, &mut ws);
            assert_eq!(dr, 0.0);
            assert_eq!(st.iterations, 1);
            let want = 1e6 * (1.0 - lam * dt).powi(n);
            let got = d.pressure[0] - d.pressure[1];
            assert!((got - want).abs() < 1e-7 * 1e6, "{n}: {got} vs {want}");
        }
        assert!(((d.excess[0] + d.excess[1]) - m0).abs() < 1e-15 * m0);
        // implicit: factor 1/(1 + lam*dt)
        let mut d = two(v1, v2, 1e6, 0.0, kf);
        for n in 1..=20 {
            step_implicit(&mut d, &pipes, dt, 0.0, kf, 1e-14, 100, 0, &mut ws).unwrap();
            let want = 1e6 / (1.0 + lam * dt).powi(n);
            let got = d.pressure[0] - d.pressure[1];
            assert!((got - want).abs() < 1e-7 * 1e6, "{n}: {got} vs {want}");
        }
        // both approach exp(-lam t) as the step shrinks
        let t = 2.0 / lam;
        for method in 0..2 {
            let mut d = two(v1, v2, 1e6, 0.0, kf);
            let steps = 2000;
            for _ in 0..steps {
                if method == 0 {
                    step_explicit(&mut d, &pipes, t / steps as f64, 0.0, kf, 1.0, &mut ws);
                } else {
                    let h = t / steps as f64;
                    step_implicit(&mut d, &pipes, h, 0.0, kf, 1e-14, 100, 0, &mut ws).unwrap();
                }
            }
            let got = (d.pressure[0] - d.pressure[1]) / 1e6;
            let want = (-2.0f64).exp();
            assert!(
                (got - want).abs() < 2e-3 * want,
                "{method}: {got} vs {want}"
            );
        }
    }

    /// The implicit step on an irregular network (rows of 1 to 40 entries: the padded rows,
    /// their overflow and a hub like the injection hole; drained domains; a source) against
    /// the same backward-Euler system solved densely by Gaussian elimination.
    #[test]
    fn implicit_step_matches_a_dense_solve_on_an_irregular_network() {
        let n = 60;
        let kf = 2.2e8;
        let mut rng = crate::math::Rng::new(5);
        let mut pipes = Vec::new();
        for a in 0..n as u32 {
            // a ring, random chords, and domain 7 a hub joined to 40 others
            pipes.push(Pipe {
                a,
                b: (a + 1) % n as u32,
                c: rng.range(0.5, 2.0) * 1e-11,
            });
            if rng.uniform() < 0.5 {
                let b = rng.below(n) as u32;
                if b != a {
                    pipes.push(Pipe {
                        a,
                        b,
                        c: rng.range(0.5, 2.0) * 1e-11,
                    });
                }
            }
        }
        for b in 10..50u32 {
            pipes.push(Pipe { a: 7, b, c: 3e-11 });
        }
        let mut d = Domains::default();
        for k in 0..n {
            let v = rng.range(1.0, 4.0) * 1e-9 * if k == 7 { 100.0 } else { 1.0 };
            let p = rng.range(0.0, 1e6);
            d.volume.push(v);
            d.reference.push(v);
            d.excess.push(v * p / kf);
            d.pressure.push(p);
            d.drained.push(k % 17 == 3);
            d.source.push(if k == 7 { 1e-4 } else { 0.0 });
        }
        d.update_pressures(0.0, kf);
        let dt = 3e-7;
        let mut ws = Workspace::default();
        let st = step_matches_dense(&mut d, &pipes, dt, kf, 1e-4 * dt, &mut ws);
        assert!(st.iterations > 1);
        // the steps after it keep the pivots for PIVOT_STEPS steps of the structure, renewed
        // then, while the volumes and conductances move (the hub's pipes tenfold at step 5):
        // each step is still the dense solution
        let mut ages = Vec::new();
        for step in 1..=2 * PIVOT_STEPS as usize + 3 {
            for (k, v) in d.volume.iter_mut().enumerate() {
                *v *= 1.0 + 0.05 * ((k + step) as f64).sin();
            }
            for p in pipes.iter_mut() {
                p.c *= if step == 5 && p.a == 7 {
                    10.0
                } else {
                    1.0 + 0.1 * rng.range(-1.0, 1.0)
                };
            }
            step_matches_dense(&mut d, &pipes, dt, kf, 1e-4 * dt, &mut ws);
            ages.push(ws.pivot_age);
        }
        let want: Vec<u32> = (1..=2 * PIVOT_STEPS + 3)
            .map(|s| s % PIVOT_STEPS + 1)
            .collect();
        assert_eq!(ages, want);
        // kept pivots that no longer fit (here scaled by 1e4 and 1e-4 in turn, row by row and
        // block by block: still positive definite) do not stop the solve: it fails within the
        // iteration limit that fresh pivots meet, then converges with fresh ones
        let mut fresh = ws.clone();
        fresh.pivot_age = 0;
        let (_, nf) = step_implicit(
            &mut d.clone(),
            &pipes,
            dt,
            0.0,
            kf,
            1e-13,
            500,
            0,
            &mut fresh,
        )
        .unwrap();
        let limit = nf.iterations + 2;
        let ns = ws.nsingle();
        let scale_of = |k: usize| if k.is_multiple_of(2) { 1e4 } else { 1e-4 };
        for i in 0..ns {
            ws.ldiag[i] *= scale_of(i);
            ws.dinv[i] /= scale_of(i);
        }
        let blocks: Vec<_> = ws.blocks().collect();
        for (b, &(s0, sz, o)) in blocks.iter().enumerate() {
            for e in o..o + sz * sz {
                ws.kmat[e] *= scale_of(b);
                ws.kinv[e] /= scale_of(b);
            }
            for i in s0..s0 + sz {
                ws.dinv[i] /= scale_of(b);
            }
        }
        let x = dense_step(&d, &pipes, dt, kf);
        let (_, st) = step_implicit(&mut d, &pipes, dt, 0.0, kf, 1e-13, limit, 0, &mut ws).unwrap();
        assert!(
            st.iterations > limit,
            "{} iterations, limit {limit}",
            st.iterations
        );
        assert_eq!(ws.pivot_age, 1);
        let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for k in 0..d.len() {
            assert!((d.pressure[k] - x[k]).abs() <= 1e-9 * scale);
        }
    }

    /// One implicit step to 1e-13 gives the dense solution (1e-9 of its largest pressure)
    /// and closes the fluid balance with `added` from the sources.
    fn step_matches_dense(
        d: &mut Domains,
        pipes: &[Pipe],
        dt: f64,
        kf: f64,
        added: f64,
        ws: &mut Workspace,
    ) -> SolveStats {
        let x = dense_step(d, pipes, dt, kf);
        let before: f64 = d.excess.iter().sum();
        let (drained, st) = step_implicit(d, pipes, dt, 0.0, kf, 1e-13, 500, 0, ws).unwrap();
        let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        for k in 0..d.len() {
            // the pressure after the step is the solved one (the flows it implies change each
            // content so that p = Kf*(M/V - 1) gives it back), drained domains at p0
            assert!(
                (d.pressure[k] - x[k]).abs() <= 1e-9 * scale,
                "domain {k}: {} against {}",
                d.pressure[k],
                x[k]
            );
        }
        // fluid balance: what the sources added is stored or drained
        let after: f64 = d.excess.iter().sum();
        assert!(((after - before) + drained - added).abs() <= 1e-12 * added.max(before.abs()));
        st
    }

    /// The backward Euler step solved densely (partial pivoting): `(V/Kf) x + dt sum C (x -
    /// x_j) = M - V + S dt` on the free rows, x = 0 on the drained ones.
    fn dense_step(d: &Domains, pipes: &[Pipe], dt: f64, kf: f64) -> Vec<f64> {
        let n = d.len();
        let mut a = vec![vec![0.0f64; n]; n];
        let mut rhs = vec![0.0f64; n];
        for k in 0..n {
            if d.drained[k] {
                a[k][k] = 1.0;
            } else {
                a[k][k] = d.volume[k] / kf;
                rhs[k] = d.excess[k] + d.source[k] * dt + (d.reference[k] - d.volume[k]);
            }
        }
        for p in pipes {
            let (i, j) = (p.a as usize, p.b as usize);
            for (r, o) in [(i, j), (j, i)] {
                if !d.drained[r] {
                    a[r][r] += dt * p.c;
                    if !d.drained[o] {
                        a[r][o] -= dt * p.c;
                    }
                }
            }
        }
        for col in 0..n {
            let piv = (col..n)
                .max_by(|&x, &y| a[x][col].abs().total_cmp(&a[y][col].abs()))
                .unwrap();
            a.swap(col, piv);
            rhs.swap(col, piv);
            for r in col + 1..n {
                let f = a[r][col] / a[col][col];
                for c in col..n {
                    a[r][c] -= f * a[col][c];
                }
                rhs[r] -= f * rhs[col];
            }
        }
        let mut x = vec![0.0f64; n];
        for r in (0..n).rev() {
            let s: f64 = (r + 1..n).map(|c| a[r][c] * x[c]).sum();
            x[r] = (rhs[r] - s) / a[r][r];
        }
        x
    }

    /// A chain of 90 domains with rings of strongly joined ones (sizes 3 to 7, and one of 13,
    /// larger than a block) and its random pressures: the network of the blocks' tests.
    fn blocky_network(rng: &mut crate::math::Rng) -> (Domains, Vec<Pipe>) {
        let n = 90;
        let kf = 2.2e8;
        let mut d = Domains::default();
        for k in 0..n {
            let v = rng.range(1.0, 4.0) * 1e-9;
            let p = rng.range(0.0, 1e6);
            d.volume.push(v);
            // contents and volumes apart, as after the grains moved
            d.reference.push(v * rng.range(0.999, 1.001));
            d.excess.push(v * p / kf);
            d.pressure.push(0.0);
            d.drained.push(k == 0 || k == n - 1);
            d.source.push(if k == 45 { 5e-7 } else { 0.0 });
        }
        d.update_pressures(0.0, kf);
        // storage V/Kf is about 1e-17; weak pipes dt*C about 1e-19, strong ones 1e-14
        let mut pipes = Vec::new();
        for a in 0..n as u32 - 1 {
            pipes.push(Pipe {
                a,
                b: a + 1,
                c: rng.range(0.5, 2.0) * 3e-14,
            });
        }
        // rings of strongly joined domains: sizes 3 to 7, and one of 13 (larger than a block)
        let mut start = 2u32;
        for size in [3u32, 4, 5, 6, 7, 13, 4, 3] {
            for i in 0..size {
                let (a, b) = (start + i, start + (i + 1) % size);
                pipes.push(Pipe {
                    a,
                    b,
                    c: rng.range(0.5, 2.0) * 3e-9,
                });
            }
            start += size + 2;
        }
        assert!(start < n as u32 - 1);
        (d, pipes)
    }

    /// Groups of domains joined by pipes far more conductive than their storage (the pores
    /// between grains that do not touch, in a tight matrix): the solve puts them into
    /// diagonal blocks of at most BLOCK_MAX domains, strongest pipes first, gives the dense
    /// solution, and needs only a few iterations where the scalar factor needed dozens.
    #[test]
    fn strongly_joined_groups_are_solved_as_blocks() {
        let n = 90;
        let kf = 2.2e8;
        let dt = 3e-6;
        let mut rng = crate::math::Rng::new(11);
        let (d, pipes) = blocky_network(&mut rng);
        let x = dense_step(&d, &pipes, dt, kf);
        let scale = x.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let mut ws = Workspace::default();
        let st = step_matches_dense(&mut d.clone(), &pipes, dt, kf, 5e-7 * dt, &mut ws);
        // the blocks: every ring is in blocks of at most BLOCK_MAX, the 13 split in two
        let sizes: Vec<u32> = ws.bstart.windows(2).map(|w| w[1] - w[0]).collect();
        assert!(
            sizes.iter().all(|&s| (2..=BLOCK_MAX as u32).contains(&s)),
            "{sizes:?}"
        );
        assert_eq!(
            sizes.iter().sum::<u32>(),
            3 + 4 + 5 + 6 + 7 + 13 + 4 + 3,
            "{sizes:?}"
        );
        assert!(sizes.windows(2).all(|w| w[0] <= w[1]), "by size: {sizes:?}");
        let mut seen = ws.perm.clone();
        seen.sort_unstable();
        assert!(seen.iter().enumerate().all(|(i, &k)| k as usize == i));
        // the blocks' K, K^-1 and E are symmetric to the bit, which `block_mv` relies on
        for (_, s, o) in ws.blocks() {
            for m in [&ws.kmat, &ws.kinv, &ws.emat] {
                let b = &m[o..o + s * s];
                for p in 0..s {
                    for q in 0..s {
                        assert_eq!(b[p * s + q].to_bits(), b[q * s + p].to_bits());
                    }
                }
            }
        }
        // the column-by-column product gives the row-by-row one's bits
        for (_, s, o) in ws.blocks() {
            let b = &ws.kinv[o..o + s * s];
            let x: Vec<f64> = (0..s).map(|_| rng.range(-1.0, 1.0)).collect();
            let mut out = vec![0.0; s];
            block_mv(b, s, &x, &mut out);
            for p in 0..s {
                let mut acc = 0.0;
                for q in 0..s {
                    acc += b[p * s + q] * x[q];
                }
                assert_eq!(out[p].to_bits(), acc.to_bits());
            }
        }
        // even to 1e-13 a handful of iterations (the scalar D-ILU needs 26)
        assert!(st.iterations <= 6, "{} iterations to 1e-13", st.iterations);
        let mut e = d.clone();
        let mut ws = Workspace::default();
        let (_, st) = step_implicit(&mut e, &pipes, dt, 0.0, kf, 1e-6, 500, 0, &mut ws).unwrap();
        // the tolerance of the presets in a few, from a cold start
        assert!(st.iterations <= 4, "{} iterations to 1e-6", st.iterations);
        let err = (0..n).fold(0.0f64, |m, k| m.max((e.pressure[k] - x[k]).abs()));
        assert!(err <= 1e-4 * scale, "{err:e} against {scale:e}");
    }

    /// The solve compiled for AVX2 (taken by `step_implicit` where the processor has it) and
    /// the portable one give the same bits, over steps with fresh and kept pivots.
    #[test]
    fn the_avx2_solve_gives_the_bits_of_the_portable_one() {
        let kf = 2.2e8;
        let mut rng = crate::math::Rng::new(5);
        let (d0, pipes) = blocky_network(&mut rng);
        let (mut a, mut b) = (d0.clone(), d0);
        let (mut wa, mut wb) = (Workspace::default(), Workspace::default());
        for step in 0..2 * PIVOT_STEPS {
            let dt = 3e-6 * (1.0 + 0.1 * step as f64);
            let ra = step_implicit(&mut a, &pipes, dt, 0.0, kf, 1e-10, 500, 0, &mut wa).unwrap();
            let rb =
                step_implicit_any(&mut b, &pipes, dt, 0.0, kf, 1e-10, 500, 0, &mut wb).unwrap();
            assert_eq!(ra.0.to_bits(), rb.0.to_bits());
            assert_eq!(ra.1.iterations, rb.1.iterations);
            for (x, y) in a.pressure.iter().zip(&b.pressure) {
                assert_eq!(x.to_bits(), y.to_bits(), "step {step}");
            }
        }
    }

    /// A new network structure with the same number of domains (a merge and a split in one
    /// rebuild) gets a new pattern: the step equals one from a fresh workspace.
    #[test]
    fn a_new_structure_of_the_same_size_is_solved_on_its_own_pattern() {
        let n = 30;
        let kf = 2.2e8;
        let net = |seed: u64| {
            let mut rng = crate::math::Rng::new(seed);
            let mut pipes = Vec::new();
            for a in 0..n as u32 {
                for _ in 0..2 {
                    let b = rng.below(n) as u32;
                    if b != a {
                        pipes.push(Pipe {
                            a,
                            b,
                            c: rng.range(0.5, 2.0) * 1e-11,
                        });
                    }
                }
            }
            pipes
        };
        let doms = || {
            let mut rng = crate::math::Rng::new(9);
            let mut d = Domains::default();
            for k in 0..n {
                let v = rng.range(1.0, 4.0) * 1e-9;
                let p = rng.range(0.0, 1e6);
                d.volume.push(v);
                d.reference.push(v);
                d.excess.push(v * p / kf);
                d.pressure.push(p);
                d.drained.push(k == 0);
                d.source.push(0.0);
            }
            d
        };
        let (pa, pb) = (net(1), net(2));
        let mut ws = Workspace::default();
        let mut d = doms();
        step_implicit(&mut d, &pa, 1e-7, 0.0, kf, 1e-13, 500, 0, &mut ws).unwrap();
        let mut d = doms();
        step_implicit(&mut d, &pb, 1e-7, 0.0, kf, 1e-13, 500, 1, &mut ws).unwrap();
        let mut fresh = doms();
        step_implicit(
            &mut fresh,
            &pb,
            1e-7,
            0.0,
            kf,
            1e-13,
            500,
            1,
            &mut Workspace::default(),
        )
        .unwrap();
        assert_eq!(d.pressure, fresh.pressure);
    }

    #[test]
    fn poiseuille_pipe_between_fixed_pressures() {
        // domain 1 between two drained... use steady state: a chain of identical pipes gives
        // a linear pressure profile and the Poiseuille flux a^3/(12 mu) * dp/L
        let (a, mu, lp) = (2.5e-6, 1e-3, 1.5e-4);
        let c = crate::fluid::conductance(a, mu, lp);
        // one pipe between two fixed pressures: the Poiseuille flux, to round-off
        let p = steady_state(
            2,
            &[Pipe { a: 0, b: 1, c }],
            &[Some(3e5), Some(1e5)],
            1e-14,
            10,
        )
        .unwrap();
        let q = c * (p[0] - p[1]);
        let want = a * a * a / (12.0 * mu) * 2e5 / lp;
        assert!((q - want).abs() <= 1e-15 * want, "{q:e} vs {want:e}");
        let n = 11;
        let pipes: Vec<Pipe> = (0..n - 1)
            .map(|k| Pipe {
                a: k as u32,
                b: k as u32 + 1,
                c,
            })
            .collect();
        let mut fixed = vec![None; n];
        fixed[0] = Some(1e6);
        fixed[n - 1] = Some(0.0);
        let p = steady_state(n, &pipes, &fixed, 1e-14, 100).unwrap();
        for (k, pk) in p.iter().enumerate() {
            let want = 1e6 * (1.0 - k as f64 / (n - 1) as f64);
            assert!((pk - want).abs() < 1e-8 * 1e6, "{k}: {pk} vs {want}");
        }
        let q = c * (p[0] - p[1]);
        let want = a.powi(3) / (12.0 * mu) * 1e6 / (lp * (n - 1) as f64);
        assert!((q - want).abs() < 1e-10 * want, "{q} vs {want}");
    }

    /// A chain of equal domains fed from a large reservoir at p1 follows the diffusion
    /// solution p = p1*erfc(x/(2*sqrt(D t))), D = Kf*C/V (in domain spacings squared).
    #[test]
    fn chain_of_domains_follows_erfc() {
        let (kf, c, v, p1) = (2.2e9, 1e-18, 3e-9, 1e6);
        let n = 200;
        let mut d = Domains {
            volume: vec![v; n],
            reference: vec![v; n],
            excess: vec![0.0; n],
            pressure: vec![0.0; n],
            drained: vec![false; n],
            source: vec![0.0; n],
        };
        // the reservoir: domain 0, a million times larger
        d.volume[0] = 1e6 * v;
        d.reference[0] = 1e6 * v;
        d.excess[0] = 1e6 * v * p1 / kf;
        d.update_pressures(0.0, kf);
        let pipes: Vec<Pipe> = (0..n - 1)
            .map(|k| Pipe {
                a: k as u32,
                b: k as u32 + 1,
                c,
            })
            .collect();
        let dcoef = kf * c / v;
        let t = 400.0 / dcoef; // sqrt(D t) = 20 spacings
        let steps = 4000;
        let mut ws = Workspace::default();
        for _ in 0..steps {
            step_implicit(
                &mut d,
                &pipes,
                t / steps as f64,
                0.0,
                kf,
                1e-13,
                1000,
                0,
                &mut ws,
            )
            .unwrap();
        }
        let p_res = d.pressure[0];
        let mut worst: f64 = 0.0;
        for k in 1..120 {
            let want = p_res * libm::erfc(k as f64 / (2.0 * (dcoef * t).sqrt()));
            worst = worst.max((d.pressure[k] - want).abs() / p1);
        }
        assert!(worst < 0.01, "largest deviation from erfc: {worst:e} of p1");
        assert!((p_res - p1).abs() < 1e-3 * p1);
    }
}
