//! What the material is: particles, the contact laws (one file each) and the walls.

pub mod block;
pub mod bond;
pub mod contact;
pub mod flat_joint;
pub mod hooke;
pub mod linear;
pub mod parallel_bond;
pub mod particles;
pub mod rolling;
pub mod walls;

pub use bond::CrackMode;
pub use contact::{Contact, ContactType, Laws, Model};
pub use particles::{Kind, Particles};
pub use walls::{Axis, Wall};
