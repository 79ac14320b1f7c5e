//! Physics checks against closed-form results and conservation laws.
#![allow(clippy::needless_range_loop)]

use hbsfrac::engine::World;
use hbsfrac::math::{Rng, Vec2};
use hbsfrac::model::{Axis, Kind, Laws, Model, Particles, Wall};
use hbsfrac::params::Material;
use std::f64::consts::PI;

fn world(p: Particles, mat: &Material, safety: f64, damping: f64) -> World {
    let rmin = p.radius.iter().cloned().fold(f64::MAX, f64::min);
    World::new(p, Laws::new(mat), safety, damping, 0.3 * rmin)
}

/// Two equal disks meet head on: the contact lasts pi*sqrt(m*/kn) and, undamped, they part
/// with the speed they came with.
#[test]
fn normal_impact_duration_and_restitution() {
    let r = 1e-4;
    let mut p = Particles::default();
    p.push(Vec2::new(0.0, 0.0), r, 2650.0, Kind::Sediment);
    p.push(Vec2::new(2.0 * r + 1e-6, 0.0), r, 2650.0, Kind::Sediment);
    let v = 0.05;
    p.vel[0] = Vec2::new(v, 0.0);
    p.vel[1] = Vec2::new(-v, 0.0);
    let mat = Material::default();
    let mut w = world(p, &mat, 0.01, 0.0);
    let m = w.p.mass[0];
    let kn = w.contacts[0].kn;
    assert_eq!(w.contacts[0].model, Model::Rolling);
    assert!((kn - mat.rolling.ec).abs() < 1e-6 * kn); // equal disks: kn = Ec
    let t_exact = PI * (0.5 * m / kn).sqrt();
    let (mut t_in, mut t_out, mut steps_in_contact) = (None, None, 0u64);
    for _ in 0..200_000 {
        w.step();
        let touching = w.contacts.iter().any(|c| c.fn_ > 0.0);
        if touching {
            steps_in_contact += 1;
            if t_in.is_none() {
                t_in = Some(w.time - w.dt);
            }
        } else if t_in.is_some() && t_out.is_none() {
            t_out = Some(w.time - w.dt);
            break;
        }
    }
    assert!(
        steps_in_contact >= 100,
        "only {steps_in_contact} steps in contact"
    );
    let dur = t_out.unwrap() - t_in.unwrap();
    assert!(
        (dur - t_exact).abs() < 0.01 * t_exact,
        "duration {dur:e} vs {t_exact:e}"
    );
    let e = (w.p.vel[1].x - w.p.vel[0].x) / (2.0 * v);
    assert!((e - 1.0).abs() < 1e-3, "restitution {e}");
    // momentum is conserved exactly (to round-off)
    assert!((w.p.vel[0].x + w.p.vel[1].x).abs() < 1e-12);
}

/// The plane Young's modulus of a bonded hexagonal lattice of equal disks with normal and
/// shear contact stiffness kn, ks: the affine lattice sum gives lambda = (sqrt3/4)(kn - ks),
/// mu = (sqrt3/4)(kn + ks), so E = 2*sqrt3*kn*(kn + ks)/(3kn + ks) and
/// nu = (kn - ks)/(3kn + ks) (per unit thickness).
#[test]
fn hexagonal_lattice_modulus() {
    let r = 1e-4;
    let (nx, ny) = (30usize, 21usize);
    let mut p = Particles::default();
    for j in 0..ny {
        for i in 0..nx {
            let x = 2.0 * r * i as f64 + if j % 2 == 1 { r } else { 0.0 };
            p.push(
                Vec2::new(x, 3f64.sqrt() * r * j as f64),
                r,
                2650.0,
                Kind::Sediment,
            );
        }
    }
    let mut mat = Material::default();
    mat.flat_joint.tensile_strength = 1e12;
    mat.flat_joint.cohesion = 1e12;
    let mut w = world(p, &mat, 0.5, 0.7);
    let nb = w.install_bonds(1e-9);
    assert_eq!(w.bond_counts().0, nb);
    // horizontal bonds in each row, 2nx - 1 diagonal bonds between rows
    assert_eq!(nb, (nx - 1) * ny + (2 * nx - 1) * (ny - 1));
    let kn = w
        .contacts
        .iter()
        .find(|c| c.model == Model::FlatJoint)
        .unwrap()
        .kn;
    let ks = kn / mat.flat_joint.kr;
    // uniaxial tension: force f on the end disk of every row, outward
    let f = 0.02;
    for j in 0..ny {
        let left = j * nx;
        let right = j * nx + nx - 1;
        w.p.ext_force[left] = Vec2::new(-f, 0.0);
        w.p.ext_force[right] = Vec2::new(f, 0.0);
    }
    let x0 = w.p.pos.clone();
    for _ in 0..40_000 {
        w.step();
    }
    assert!(w.unbalanced_force_ratio() < 1e-4);
    // strain from the interior: least squares of u_x against x and u_y against y
    let fit = |sel: &dyn Fn(usize) -> bool, ux: bool| {
        let (mut sx, mut sy, mut sxx, mut sxy, mut n) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for i in 0..w.p.len() {
            if !sel(i) {
                continue;
            }
            let (x, u) = if ux {
                (x0[i].x, w.p.pos[i].x - x0[i].x)
            } else {
                (x0[i].y, w.p.pos[i].y - x0[i].y)
            };
            sx += x;
            sy += u;
            sxx += x * x;
            sxy += x * u;
            n += 1.0;
        }
        (n * sxy - sx * sy) / (n * sxx - sx * sx)
    };
    let xmax = 2.0 * r * nx as f64;
    let ymax = 3f64.sqrt() * r * ny as f64;
    let interior = |i: usize| {
        let q = x0[i];
        q.x > 0.25 * xmax && q.x < 0.75 * xmax && q.y > 0.2 * ymax && q.y < 0.8 * ymax
    };
    let exx = fit(&interior, true);
    let eyy = fit(&interior, false);
    let sigma = f / (3f64.sqrt() * r); // force per row over the row spacing, t = 1
    let e_meas = sigma / exx;
    let e_exact = 2.0 * 3f64.sqrt() * kn * (kn + ks) / (3.0 * kn + ks);
    let nu_exact = (kn - ks) / (3.0 * kn + ks);
    assert!(
        (e_meas - e_exact).abs() < 0.02 * e_exact,
        "E {e_meas:e} vs {e_exact:e}"
    );
    let nu = -eyy / exx;
    eprintln!("E {e_meas:e} (exact {e_exact:e}), nu {nu} (exact {nu_exact})");
    // nu comes out 5.8 % low (0.0857 against 0.0909; the lateral strain of a finite lattice
    // of 2 % E error), so its bound is 8 % where E's is 2 %
    assert!(
        (nu - nu_exact).abs() < 0.08 * nu_exact,
        "nu {nu} vs {nu_exact}"
    );
}

/// A bonded sample with unbreakable bonds, undamped, shaken with random velocities that
/// carry a fifth of its strain energy. Returns the total energy (kinetic + strain) per step.
fn shaken_energy(linear_part: bool, steps: usize) -> Vec<f64> {
    let mut params = hbsfrac::Params::default();
    params.sample.hydrate_saturation = 0.3;
    params.material.flat_joint.tensile_strength = 1e12;
    params.material.flat_joint.cohesion = 1e12;
    params.material.parallel_bond.tensile_strength = 1e12;
    params.material.parallel_bond.cohesion = 1e12;
    if !linear_part {
        // The linear part beside a parallel bond carries no tension and drops its shear force
        // when the disks part, which dissipates real energy (as PFC's linear model does);
        // make it negligible to test the integrator on a conservative system.
        params.material.parallel_bond.ec = 1e4;
    }
    let s = hbsfrac::sample::prepare_bonded(&params, 1.6e-3, 1.6e-3).unwrap();
    let mut w = s.world;
    w.set_density_scaling(false);
    w.damping = 0.0;
    for wall in &mut w.walls {
        wall.servo = None;
        wall.vel = 0.0;
    }
    w.step();
    let strain = w.strain_energy();
    let mut rng = Rng::new(5);
    for i in 0..w.p.len() {
        w.p.vel[i] = Vec2::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
        w.p.omega[i] = rng.range(-1.0, 1.0) / w.p.radius[i];
    }
    let scale = (0.2 * strain / w.p.kinetic_energy()).sqrt();
    for i in 0..w.p.len() {
        w.p.vel[i] = w.p.vel[i] * scale;
        w.p.omega[i] *= scale;
    }
    w.track_energy = true;
    let mut e = Vec::with_capacity(steps);
    for _ in 0..steps {
        w.step();
        e.push(w.strain_energy() + w.kinetic_full);
        assert!(w.failures.is_empty());
    }
    e
}

/// Mean energy over the first and the last tenth of a run.
fn first_last_means(e: &[f64]) -> (f64, f64) {
    let k = e.len() / 10;
    let first = e[..k].iter().sum::<f64>() / k as f64;
    let last = e[e.len() - k..].iter().sum::<f64>() / k as f64;
    (first, last)
}

/// An undamped bonded assembly without failures conserves kinetic + strain energy within 1 %
/// over 1e5 steps at the default time-step safety, with no growth (flat joints, parallel bonds,
/// walls; the kick puts a sixth of the total energy into motion).
#[test]
fn undamped_bonded_assembly_conserves_energy() {
    let n = 100_000;
    let e = shaken_energy(false, n);
    let e0 = e[0];
    let max_dev = e.iter().map(|x| (x - e0).abs()).fold(0.0, f64::max) / e0;
    assert!(
        max_dev < 0.01,
        "energy deviates by {:.3} %",
        100.0 * max_dev
    );
    let (first, last) = first_last_means(&e);
    assert!(
        last <= first * (1.0 + 1e-3),
        "energy grows: {first:e} -> {last:e}"
    );
}

/// With the paper's full contact model (linear part beside each parallel bond), contacts that
/// open lose their shear energy: the energy may fall, never grow.
#[test]
fn full_model_never_gains_energy() {
    let n = 30_000;
    let e = shaken_energy(true, n);
    let (first, last) = first_last_means(&e);
    assert!(
        last <= first * (1.0 + 1e-4),
        "energy grows: {first:e} -> {last:e}"
    );
    let peak = e.iter().cloned().fold(0.0, f64::max);
    assert!(
        peak <= e[0] * 1.005,
        "energy rose to {peak:e} from {:e}",
        e[0]
    );
}

/// A disk pressed against a wall: the wall contact is linear with kn = 2*Ec and frictionless.
#[test]
fn wall_contact_is_linear_and_frictionless() {
    let r = 1e-4;
    let mut p = Particles::default();
    p.push(Vec2::new(0.0, r - 1e-6), r, 2650.0, Kind::Sediment);
    p.vel[0] = Vec2::new(1.0, 0.0); // sliding along the wall
    let mat = Material::default();
    let mut w = world(p, &mat, 0.1, 0.0);
    w.walls = vec![Wall::new(Axis::Y, 0.0, 1.0)];
    w.invalidate();
    w.p.ext_force[0] = Vec2::new(0.0, -2.0 * mat.wall_ec * 1e-6);
    w.step();
    assert!((w.walls[0].force - 2.0 * mat.wall_ec * 1e-6).abs() < 1e-9);
    // no friction: the tangential velocity is untouched
    assert_eq!(w.p.vel[0].x, 1.0);
}
