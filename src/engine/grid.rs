//! Cell-grid broad phase: all pairs (i < j) whose surfaces are closer than a cutoff.

use crate::math::Vec2;
use rayon::prelude::*;

/// Pairs (i, j), i < j, with `|xi - xj| < ri + rj + cutoff`, sorted by (i, j).
pub fn neighbour_pairs(pos: &[Vec2], radius: &[f64], cutoff: f64) -> Vec<(u32, u32)> {
    let n = pos.len();
    if n < 2 {
        return Vec::new();
    }
    let rmax = radius.iter().cloned().fold(0.0, f64::max);
    let cell = (2.0 * rmax + cutoff).max(1e-12);
    let (mut xmin, mut ymin, mut xmax, mut ymax) = (f64::MAX, f64::MAX, f64::MIN, f64::MIN);
    for p in pos {
        xmin = xmin.min(p.x);
        ymin = ymin.min(p.y);
        xmax = xmax.max(p.x);
        ymax = ymax.max(p.y);
    }
    let nx = (((xmax - xmin) / cell) as usize + 1).min(1 << 14);
    let ny = (((ymax - ymin) / cell) as usize + 1).min(1 << 14);
    let cell_of = |p: Vec2| -> (usize, usize) {
        let cx = (((p.x - xmin) / cell) as usize).min(nx - 1);
        let cy = (((p.y - ymin) / cell) as usize).min(ny - 1);
        (cx, cy)
    };
    // counting sort of particles into cells
    let mut start = vec![0u32; nx * ny + 1];
    let cells: Vec<(usize, usize)> = pos.iter().map(|&p| cell_of(p)).collect();
    for &(cx, cy) in &cells {
        start[cy * nx + cx + 1] += 1;
    }
    for k in 0..nx * ny {
        start[k + 1] += start[k];
    }
    let mut fill = start.clone();
    let mut items = vec![0u32; n];
    for (i, &(cx, cy)) in cells.iter().enumerate() {
        let c = cy * nx + cx;
        items[fill[c] as usize] = i as u32;
        fill[c] += 1;
    }
    // particles in ranges, each range's pairs in one vector (i ascending, each i's partners
    // sorted), joined in range order: the pairs sorted by (i, j) with no allocation per
    // particle
    const RANGE: usize = 256;
    let per: Vec<Vec<(u32, u32)>> = (0..n.div_ceil(RANGE))
        .into_par_iter()
        .map(|r| {
            let mut out: Vec<(u32, u32)> = Vec::with_capacity(4 * RANGE);
            for i in r * RANGE..((r + 1) * RANGE).min(n) {
                let (cx, cy) = cells[i];
                let from = out.len();
                let pi = pos[i];
                let ri = radius[i];
                for yy in cy.saturating_sub(1)..=(cy + 1).min(ny - 1) {
                    for xx in cx.saturating_sub(1)..=(cx + 1).min(nx - 1) {
                        let c = yy * nx + xx;
                        for &j in &items[start[c] as usize..start[c + 1] as usize] {
                            if (j as usize) <= i {
                                continue;
                            }
                            let lim = ri + radius[j as usize] + cutoff;
                            if (pos[j as usize] - pi).norm2() < lim * lim {
                                out.push((i as u32, j));
                            }
                        }
                    }
                }
                out[from..].sort_unstable();
            }
            out
        })
        .collect();
    let mut pairs = Vec::with_capacity(per.iter().map(|v| v.len()).sum());
    for v in per {
        pairs.extend_from_slice(&v);
    }
    pairs
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::Rng;
    #[test]
    fn grid_matches_brute_force() {
        let mut rng = Rng::new(3);
        let n = 400;
        let pos: Vec<Vec2> = (0..n)
            .map(|_| Vec2::new(rng.range(0.0, 1.0), rng.range(0.0, 0.5)))
            .collect();
        let radius: Vec<f64> = (0..n).map(|_| rng.range(0.005, 0.03)).collect();
        let got = neighbour_pairs(&pos, &radius, 0.01);
        let mut want = Vec::new();
        for i in 0..n {
            for j in i + 1..n {
                let lim = radius[i] + radius[j] + 0.01;
                if (pos[i] - pos[j]).norm2() < lim * lim {
                    want.push((i as u32, j as u32));
                }
            }
        }
        assert_eq!(got, want);
    }
}
