//! Planar, axis-aligned, frictionless walls with a linear normal contact (kn = 2*Ec, from
//! A = 2r and L = r), and the servo control that holds a wall stress.

use crate::math::Vec2;
use serde::{Deserialize, Serialize};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Axis {
    X,
    Y,
}

/// A wall is the line `coord(axis) = pos`; particles lie on the side `normal` (+1 or -1).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Wall {
    pub axis: Axis,
    pub pos: f64,
    pub normal: f64,
    pub vel: f64,
    /// Total normal force the particles exert on the wall (N per metre), last step.
    pub force: f64,
    /// Sum of the normal stiffnesses of its contacts, last step.
    pub stiffness: f64,
    pub contacts: u32,
    /// Force on the wall from outside the contact pass (fluid pressure), N per metre, along
    /// the same sign as `force` (pushing the wall away from the particles).
    pub ext_force: f64,
    /// Servo target stress (Pa), when servo-controlled.
    pub servo: Option<f64>,
}

impl Wall {
    pub fn new(axis: Axis, pos: f64, normal: f64) -> Self {
        Wall {
            axis,
            pos,
            normal,
            vel: 0.0,
            force: 0.0,
            stiffness: 0.0,
            contacts: 0,
            ext_force: 0.0,
            servo: None,
        }
    }
    /// Overlap of a disk at coordinate `c` (along the wall axis) with radius r.
    #[inline]
    pub fn overlap(&self, c: f64, r: f64) -> f64 {
        r - self.normal * (c - self.pos)
    }
    /// Overlap of a disk centred at `x` with radius r.
    #[inline]
    pub fn overlap_at(&self, x: Vec2, r: f64) -> f64 {
        let c = match self.axis {
            Axis::X => x.x,
            Axis::Y => x.y,
        };
        self.overlap(c, r)
    }
}

/// Servo velocity of a wall, PFC style: `v = G*(sigma - sigma_target)` with
/// `G = alpha*A/(k*dt)`, k the wall's contact stiffness and A its length; the wall moves
/// toward the particles when the stress is too low. Capped at `vmax`.
pub fn servo_velocity(
    wall: &Wall,
    target: f64,
    length: f64,
    dt: f64,
    alpha: f64,
    vmax: f64,
) -> f64 {
    let stress = wall.force / length;
    // positive "closing" speed means moving along +normal (toward the particles)
    let closing = if wall.stiffness > 0.0 {
        let g = alpha * length / (wall.stiffness * dt);
        (g * (target - stress)).clamp(-vmax, vmax)
    } else {
        vmax
    };
    closing * wall.normal
}
