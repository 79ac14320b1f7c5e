//! The pore network on real samples: geometry, pressure forces, topology changes, balance.
#![allow(clippy::field_reassign_with_default)]

use hbsfrac::engine::World;
use hbsfrac::fluid::network::Vert;
use hbsfrac::fluid::Fluid;
use hbsfrac::math::Vec2;
use hbsfrac::params::Params;

fn sample(sh: f64, size: f64, seed: u64) -> (Params, World, f64) {
    let mut p = Params::default();
    p.sample.hydrate_saturation = sh;
    p.seed = seed;
    let s = hbsfrac::sample::prepare_bonded(&p, size, size).unwrap();
    (p, s.world, s.hydrate_saturation)
}

fn lens(r1: f64, r2: f64, d: f64) -> f64 {
    if d >= r1 + r2 {
        return 0.0;
    }
    let a1 = ((d * d + r1 * r1 - r2 * r2) / (2.0 * d * r1)).acos();
    let a2 = ((d * d + r2 * r2 - r1 * r1) / (2.0 * d * r2)).acos();
    let k = (-d + r1 + r2) * (d + r1 - r2) * (d - r1 + r2) * (d + r1 + r2);
    r1 * r1 * a1 + r2 * r2 * a2 - 0.5 * k.sqrt()
}

/// (void + solid, box area) for the network of `f` on `w`: the domains' raw volumes plus the
/// solid area of the particles in the network (disks minus the overlap lenses and the caps
/// cut off by the walls).
fn tiling(f: &Fluid, w: &World) -> (f64, f64) {
    let void: f64 = f.geom.raw_volume.iter().sum();
    let mut solid = 0.0;
    for &(i, j) in &f.edges.pp {
        let (ri, rj) = (w.p.radius[i as usize], w.p.radius[j as usize]);
        solid -= lens(ri, rj, (w.p.pos[j as usize] - w.p.pos[i as usize]).norm());
    }
    for &(k, i) in &f.edges.pw {
        let r = w.p.radius[i as usize];
        let x = Vert::Wall(k, i).pos(w);
        let h = (x - w.p.pos[i as usize]).norm();
        solid -= r * r * (h / r).acos() - h * (r * r - h * h).sqrt();
    }
    // every particle: those with no network contact float in a domain and displace fluid
    for i in 0..w.p.len() {
        solid += std::f64::consts::PI * w.p.radius[i].powi(2);
    }
    (void + solid, hbsfrac::sample::box_area(w))
}

/// The domains tile the box to round-off: this checks the face tracing, the sectors, lenses
/// and caps at once.
#[test]
fn domains_tile_the_box() {
    let (p, w, sh) = sample(0.4, 2.5e-3, 5);
    let f = Fluid::new(&w, &p.fluid, sh, None, 0.0).unwrap();
    let (sum, area) = tiling(&f, &w);
    assert_eq!(f.topo.orphan_loops, 0);
    assert!(f.topo.domains() > 50);
    assert!(
        (sum - area).abs() < 1e-9 * area,
        "void + solid = {sum:e} vs box {area:e}"
    );
}

/// The same pressure in every domain gives zero net force on each particle, not only on the
/// whole, and pushes each wall with p times its length.
#[test]
fn uniform_pressure_gives_zero_net_force_on_each_particle() {
    let (mut p, mut w, sh) = sample(0.3, 2.5e-3, 7);
    p.fluid.boundary = hbsfrac::params::FarBoundary::NoFlow;
    let mut f = Fluid::new(&w, &p.fluid, sh, None, 0.0).unwrap();
    let pr = 2.0e6;
    f.set_uniform_pressure(pr);
    f.load(&mut w);
    let mut worst: f64 = 0.0;
    let mut loaded = 0;
    for i in 0..w.p.len() {
        let r = w.p.radius[i];
        let fi = w.p.ext_force[i].norm();
        worst = worst.max(fi / (pr * r));
        if i + 1 < f.topo.part_start.len() && f.topo.part_start[i + 1] > f.topo.part_start[i] {
            loaded += 1;
        }
    }
    assert!(loaded > 100);
    assert!(worst < 1e-9, "largest net force / (p r) = {worst:e}");
    // each wall: p times the wall's length
    for k in 0..4 {
        let len = w.wall_length(k);
        let fw = w.walls[k].ext_force;
        assert!(
            (fw - pr * len).abs() < 1e-9 * pr * len,
            "wall {k}: {fw:e} vs {:e}",
            pr * len
        );
    }
}

/// Removing contacts merges domains: the fluid content is conserved and the merged pressure is
/// the volume-weighted mean.
#[test]
fn merging_conserves_fluid_mass() {
    let (mut p, w, sh) = sample(0.3, 2.5e-3, 9);
    p.fluid.boundary = hbsfrac::params::FarBoundary::NoFlow;
    // no volume floor: every domain's volume is its true void, so sum(p V) is comparable
    p.fluid.volume_floor = 1e-9;
    let mut f = Fluid::new(&w, &p.fluid, sh, None, 0.0).unwrap();
    // give every domain its own pressure
    let kf = f.kf();
    for d in 0..f.dom.len() {
        let pd = 1e6 * (1.0 + (d % 7) as f64);
        f.dom.excess[d] = f.dom.volume[d] * pd / kf + (f.dom.volume[d] - f.dom.reference[d]);
    }
    f.dom.update_pressures(0.0, kf);
    let total = |f: &Fluid| -> f64 {
        (0..f.dom.len())
            .map(|d| f.dom.reference[d] + f.dom.excess[d])
            .sum()
    };
    let before = total(&f);
    let n_before = f.dom.len();
    // drop the network contacts with a surface gap (no lens: the void stays the same space)
    // in a disk through the middle; the domains on their two sides merge
    let cx = 0.5 * (w.walls[0].pos + w.walls[1].pos);
    let cy = 0.5 * (w.walls[2].pos + w.walls[3].pos);
    let mut edges = f.edges.clone();
    edges.pp.retain(|&(i, j)| {
        let (pi, pj) = (w.p.pos[i as usize], w.p.pos[j as usize]);
        let gap = (pj - pi).norm() - w.p.radius[i as usize] - w.p.radius[j as usize];
        !(gap > 0.0 && ((pi + pj) * 0.5 - Vec2::new(cx, cy)).norm() < 6e-4)
    });
    assert!(
        edges.pp.len() + 3 <= f.edges.pp.len(),
        "too few gapped contacts"
    );
    let pv_before: f64 = (0..f.dom.len())
        .map(|d| f.dom.pressure[d] * f.dom.volume[d])
        .sum();
    let old_half = f.topo.half_edges.clone();
    let (p_old, v_old) = (f.dom.pressure.clone(), f.dom.volume.clone());
    f.rebuild_with(&w, edges);
    // domain by domain: each new domain is the union of the old ones whose boundary it
    // keeps (found from the half-edges both networks share); its volume is theirs, and its
    // pressure their volume-weighted mean, which leaves an unmerged domain's as it was
    let mut sources = vec![std::collections::BTreeSet::new(); f.dom.len()];
    for &(a, b, dn) in &f.topo.half_edges {
        if let Ok(k) = old_half.binary_search_by(|&(x, y, _)| (x, y).cmp(&(a, b))) {
            sources[dn as usize].insert(old_half[k].2 as usize);
        }
    }
    let mut owner = vec![None; v_old.len()];
    let mut merged = 0;
    for (dn, src) in sources.iter().enumerate() {
        assert!(!src.is_empty(), "new domain {dn} keeps no old boundary");
        for &d in src {
            assert!(owner[d].is_none(), "old domain {d} in two new ones");
            owner[d] = Some(dn);
        }
        let vsum: f64 = src.iter().map(|&d| v_old[d]).sum();
        let pv: f64 = src.iter().map(|&d| p_old[d] * v_old[d]).sum();
        let (v, p) = (f.dom.volume[dn], f.dom.pressure[dn]);
        assert!(
            (v - vsum).abs() < 1e-9 * vsum,
            "domain {dn}: volume {v:e}, its parts' {vsum:e}"
        );
        assert!(
            (p - pv / vsum).abs() < 1e-9 * (pv / vsum),
            "domain {dn} from {src:?}: {p:e} Pa, the volume-weighted mean {:e}",
            pv / vsum
        );
        merged += usize::from(src.len() > 1);
    }
    assert!(merged >= 1, "no domains merged");
    let after = total(&f);
    assert!(f.dom.len() < n_before);
    assert!(
        (after - before).abs() < 1e-12 * before,
        "content {before:e} -> {after:e}"
    );
    // the new network still tiles the box
    let (sum, area) = tiling(&f, &w);
    assert!((sum - area).abs() < 1e-9 * area, "{sum:e} vs {area:e}");
    // sum(p V) = Kf*(sum M - sum V) with the same void: volume-weighted merging keeps it
    let pv_after: f64 = (0..f.dom.len())
        .map(|d| f.dom.pressure[d] * f.dom.volume[d])
        .sum();
    assert!(
        (pv_after - pv_before).abs() < 1e-6 * pv_before,
        "{pv_before:e} -> {pv_after:e}; floored {} extra {:e} of {:e}",
        f.geom
            .raw_volume
            .iter()
            .zip(&f.dom.volume)
            .filter(|(r, v)| r < v)
            .count(),
        f.geom
            .raw_volume
            .iter()
            .zip(&f.dom.volume)
            .map(|(r, v)| v - r)
            .sum::<f64>(),
        f.dom.volume.iter().sum::<f64>()
    );
}

/// Kirkpatrick's effective medium against its closed forms: a uniform network is itself; on a
/// square lattice (z = 4) a 50/50 mix of two conductances gives their geometric mean exactly;
/// a fraction p of unit bonds among near-zero ones gives (p*z/2 - 1)/(z/2 - 1); no network
/// for z <= 2. The aperture gain is 1 with no compression and scales a uniform narrowing back.
#[test]
fn effective_medium_meets_its_closed_forms() {
    use hbsfrac::fluid::{compression_aperture_gain, effective_medium_conductance as em};
    let close = |a: f64, b: f64, tol: f64| (a - b).abs() <= tol * b.abs();
    assert!(close(em(&[3.0; 10], 3.3).unwrap(), 3.0, 1e-13));
    let mix: Vec<f64> = (0..1000)
        .map(|k| if k % 2 == 0 { 1e-3 } else { 4.0 })
        .collect();
    assert!(close(em(&mix, 4.0).unwrap(), (4e-3f64).sqrt(), 1e-12));
    for (z, p) in [(3.2, 0.8), (4.0, 0.7), (6.0, 0.5)] {
        let n = 10_000;
        let ones = (p * n as f64).round() as usize;
        let g: Vec<f64> = (0..n).map(|k| if k < ones { 1.0 } else { 1e-14 }).collect();
        let expect = (p * z / 2.0 - 1.0) / (z / 2.0 - 1.0);
        assert!(close(em(&g, z).unwrap(), expect, 1e-6), "z {z} p {p}");
    }
    assert!(em(&[1.0, 2.0], 2.0).is_none() && em(&[], 3.0).is_none());
    assert!(em(&[1.0, 0.0], 3.0).is_none() && em(&[1.0, f64::NAN], 3.0).is_none());
    // pipes (Lp, gap, Fn): no compressive force, no gain; every force equal to F0 halves
    // every aperture, and the gain is 2 whatever the lengths
    let free = [(1e-4, 0.0, 0.0), (2e-4, 0.0, -5.0), (3e-4, 0.0, 0.0)];
    assert!(close(
        compression_aperture_gain(&free, 10.0, 3.2).unwrap(),
        1.0,
        1e-12
    ));
    let pressed = [
        (1e-4, -1e-7, 10.0),
        (2e-4, -1e-7, 10.0),
        (3e-4, -1e-7, 10.0),
    ];
    assert!(close(
        compression_aperture_gain(&pressed, 10.0, 3.2).unwrap(),
        2.0,
        1e-12
    ));
}

/// Permeability by steady flow across consolidated samples against k0*(1 - Sh)^2.5: the raw
/// ratio of the a0 formula is reported, one Sh-independent aperture factor is fitted at Sh = 0
/// (seeds 1, 2), and with it the measured permeability at Sh = 0.5 on other seeds (3, 4) is
/// compared with the target, within the 15 % (the model gives 4 % high on these seeds;
/// docs/fluid.md). The measured permeability is sqrt(kx*ky), the scalar of the sample made
/// anisotropic by sigma_y > sigma_x; kx and ky are steady flows across x and across y.
#[test]
fn permeability_meets_the_tokyo_target_with_one_factor() {
    use hbsfrac::fluid::permeability::{fit_factor, measure};
    let size = 4e-3;
    let show = |what: &str, r: &hbsfrac::fluid::permeability::PermeabilityPoint| {
        eprintln!(
            "{what} Sh {:.3} seed {}: a0 {:.3e} m (formula {:.3e}), kx {:.3e} ky {:.3e} \
             sqrt(kx ky) {:.3e} vs target {:.3e} (ratio {:.3})",
            r.hydrate_saturation,
            r.seed,
            r.initial_aperture_m,
            r.formula_aperture_m,
            r.measured_x_m2,
            r.measured_y_m2,
            r.measured_m2,
            r.target_m2,
            r.ratio()
        );
    };
    // the raw ratio: no factor
    let mut raw = Vec::new();
    for seed in [1, 2] {
        let mut p = Params::default();
        p.sample.hydrate_saturation = 0.0;
        p.seed = seed;
        raw.extend(measure(&p, size, &[1.0]).unwrap());
    }
    for r in &raw {
        show("raw", r);
        assert!(r.measured_m2 > 0.0 && r.ratio().is_finite());
        // the consolidated sample is anisotropic: sigma_y > sigma_x narrows the pipes of
        // the contacts pressed along y, which carry the flow across x
        assert!(r.measured_y_m2 > 1.2 * r.measured_x_m2, "ky/kx");
    }
    let f = fit_factor(&raw);
    let default = Params::default().fluid.aperture_factor;
    eprintln!("fitted aperture factor {f:.4} (default {default})");
    // the default is this fit, rounded
    assert!((f - default).abs() < 0.02, "factor {f}, default {default}");
    for seed in [3, 4] {
        let mut p = Params::default();
        p.sample.hydrate_saturation = 0.5;
        p.seed = seed;
        let m = &measure(&p, size, &[f]).unwrap()[0];
        show("fitted", m);
        assert!(
            (m.ratio() - 1.0).abs() < 0.15,
            "Sh 0.5 seed {seed}: measured/target = {:.3}",
            m.ratio()
        );
    }
}

/// The network stage asks whether the candidate contacts changed without building them
/// (`edges_changed`); it must agree with building them and comparing (`select_edges`), for the
/// set itself and for sets that differ from it by a pair or a wall contact either way.
#[test]
fn edge_change_detection_agrees_with_rebuilding_the_set() {
    use hbsfrac::fluid::network::{edges_changed, select_edges, EdgeSet};
    let (_p, w, _sh) = sample(0.3, 2.5e-3, 11);
    // a gap band wide enough that the hysteresis lookup in `prev` decides some pairs
    let gap_off = 2e-6;
    let base = select_edges(&w, &EdgeSet::default(), 0.0);
    assert!(base.pp.len() > 100 && !base.pw.is_empty());
    let same = select_edges(&w, &base, gap_off);
    let mut variants = vec![base.clone(), same.clone(), EdgeSet::default()];
    for k in [0, base.pp.len() / 2, base.pp.len() - 1] {
        let mut v = same.clone();
        v.pp.remove(k);
        variants.push(v);
    }
    let mut extra = same.clone();
    extra.pp.push((u32::MAX - 1, u32::MAX));
    variants.push(extra);
    let mut no_wall = same.clone();
    no_wall.pw.pop();
    variants.push(no_wall);
    // a pair before every contact's key, and pairs about the middle of the contacts (where
    // two threads cut them)
    let mut first = same.clone();
    first.pp.insert(0, (0, 0));
    variants.push(first);
    let mid = w.contacts[w.contacts.len() / 2].clone();
    let k = same.pp.partition_point(|&p| p < (mid.i, mid.j));
    for at in [k.saturating_sub(1), k, (k + 1).min(same.pp.len() - 1)] {
        let mut v = same.clone();
        v.pp.remove(at);
        variants.push(v);
    }
    let mut moved = same.clone();
    moved.pp[k] = (mid.i, mid.j + 1_000_000);
    moved.pp.sort_unstable();
    variants.push(moved);
    // one thread with no team (through rayon, one part), and the team of two threads
    let mut w2 = w.clone();
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(2)
        .build()
        .unwrap();
    pool.install(|| w2.ensure_team());
    assert_eq!(w2.team().map(|t| t.size()), Some(2));
    for w in [&w, &w2] {
        let mut changes = 0;
        for prev in &variants {
            let rebuilt = select_edges(w, prev, gap_off) != *prev;
            assert_eq!(edges_changed(w, prev, gap_off), rebuilt);
            changes += rebuilt as usize;
        }
        assert!(!edges_changed(w, &select_edges(w, &same, gap_off), gap_off));
        assert!(
            changes >= 10,
            "only {changes} of the variants changed the set"
        );
    }
}
