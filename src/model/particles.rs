//! Particles as a structure of arrays.

use super::block::Kinematics;
use crate::math::Vec2;
use serde::{Deserialize, Serialize};

/// The two particle kinds of the model.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Kind {
    Sediment,
    Hydrate,
}

/// Disks of unit out-of-plane thickness (t = 1 m).
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub struct Particles {
    pub pos: Vec<Vec2>,
    /// Velocity at the last half step.
    pub vel: Vec<Vec2>,
    pub omega: Vec<f64>,
    pub theta: Vec<f64>,
    pub radius: Vec<f64>,
    pub density: Vec<f64>,
    pub kind: Vec<Kind>,
    /// True mass rho*pi*r^2*t and moment of inertia m*r^2/2.
    pub mass: Vec<f64>,
    pub inertia: Vec<f64>,
    /// Inertial mass and inertia used by the integrator (differ from the true ones only under
    /// density scaling).
    pub imass: Vec<f64>,
    pub iinertia: Vec<f64>,
    /// Net force and moment of the last step (contacts, walls and external loads; no damping).
    pub force: Vec<Vec2>,
    pub moment: Vec<f64>,
    /// External loads added to the contact forces (the fluid pressure in hydraulic fracturing).
    pub ext_force: Vec<Vec2>,
}

impl Particles {
    pub fn len(&self) -> usize {
        self.pos.len()
    }
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }
    pub fn push(&mut self, pos: Vec2, radius: f64, density: f64, kind: Kind) {
        self.pos.push(pos);
        self.vel.push(Vec2::ZERO);
        self.omega.push(0.0);
        self.theta.push(0.0);
        self.radius.push(radius);
        self.density.push(density);
        self.kind.push(kind);
        self.mass.push(0.0);
        self.inertia.push(0.0);
        self.imass.push(0.0);
        self.iinertia.push(0.0);
        self.force.push(Vec2::ZERO);
        self.moment.push(0.0);
        self.ext_force.push(Vec2::ZERO);
        self.update_mass(self.len() - 1);
    }
    /// Recompute the true and inertial mass of particle i from its radius and density.
    pub fn update_mass(&mut self, i: usize) {
        let r = self.radius[i];
        let m = self.density[i] * std::f64::consts::PI * r * r;
        self.mass[i] = m;
        self.inertia[i] = 0.5 * m * r * r;
        self.imass[i] = self.mass[i];
        self.iinertia[i] = self.inertia[i];
    }
    /// Make the transient buffers match the particle count (after deserialisation).
    /// What the contact pass needs: the kinematics it reads, and the forces and moments it
    /// sums into, set first to the external forces and zero.
    pub fn contact_pass_arrays(&mut self) -> (Kinematics<'_>, &mut [Vec2], &mut [f64]) {
        self.force.copy_from_slice(&self.ext_force);
        self.moment.fill(0.0);
        let k = Kinematics {
            pos: &self.pos,
            vel: &self.vel,
            omega: &self.omega,
            radius: &self.radius,
        };
        (k, &mut self.force, &mut self.moment)
    }
    pub fn ensure_buffers(&mut self) {
        let n = self.len();
        self.force.resize(n, Vec2::ZERO);
        self.moment.resize(n, 0.0);
        self.ext_force.resize(n, Vec2::ZERO);
    }
    /// Keep only the particles for which `keep` is true; returns the old-to-new index map
    /// (`u32::MAX` for removed particles).
    pub fn retain(&mut self, keep: &[bool]) -> Vec<u32> {
        let mut map = vec![u32::MAX; self.len()];
        let mut k = 0u32;
        for (i, m) in map.iter_mut().enumerate() {
            if keep[i] {
                *m = k;
                k += 1;
            }
        }
        fn filt<T: Clone>(v: &mut Vec<T>, keep: &[bool]) {
            let mut i = 0;
            v.retain(|_| {
                let r = keep[i];
                i += 1;
                r
            });
        }
        filt(&mut self.pos, keep);
        filt(&mut self.vel, keep);
        filt(&mut self.omega, keep);
        filt(&mut self.theta, keep);
        filt(&mut self.radius, keep);
        filt(&mut self.density, keep);
        filt(&mut self.kind, keep);
        filt(&mut self.mass, keep);
        filt(&mut self.inertia, keep);
        filt(&mut self.imass, keep);
        filt(&mut self.iinertia, keep);
        filt(&mut self.force, keep);
        filt(&mut self.moment, keep);
        filt(&mut self.ext_force, keep);
        map
    }
    /// Apply a permutation: new particle k is old particle `order[k]`.
    pub fn permute(&mut self, order: &[usize]) {
        fn perm<T: Clone>(v: &mut Vec<T>, order: &[usize]) {
            *v = order.iter().map(|&i| v[i].clone()).collect();
        }
        perm(&mut self.pos, order);
        perm(&mut self.vel, order);
        perm(&mut self.omega, order);
        perm(&mut self.theta, order);
        perm(&mut self.radius, order);
        perm(&mut self.density, order);
        perm(&mut self.kind, order);
        perm(&mut self.mass, order);
        perm(&mut self.inertia, order);
        perm(&mut self.imass, order);
        perm(&mut self.iinertia, order);
        perm(&mut self.force, order);
        perm(&mut self.moment, order);
        perm(&mut self.ext_force, order);
    }
    /// Kinetic energy with the inertial masses.
    pub fn kinetic_energy(&self) -> f64 {
        let mut e = 0.0;
        for i in 0..self.len() {
            e += 0.5 * self.imass[i] * self.vel[i].norm2()
                + 0.5 * self.iinertia[i] * self.omega[i] * self.omega[i];
        }
        e
    }
}
