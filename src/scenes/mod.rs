//! Scenes: each sets up what it needs from a prepared sample and advances its own loading.
//! A dry scene builds no flow network and the cycle carries no fluid stage.

pub mod biaxial;
pub mod brazilian;

pub use biaxial::Biaxial;
pub use brazilian::Brazilian;

use crate::engine::World;
use crate::monitor::CrackMonitor;

/// The loading stage of a scene.
#[derive(Clone, serde::Serialize, serde::Deserialize)]
pub enum SceneState {
    Brazilian(Brazilian),
    Biaxial(Biaxial),
}

impl SceneState {
    /// Advance by up to `n` cycles; cracks go to `mon`. Returns true when the scene's end
    /// rule is met.
    pub fn advance(&mut self, w: &mut World, mon: &mut CrackMonitor, n: u64) -> bool {
        match self {
            SceneState::Brazilian(s) => s.advance(w, mon, n),
            SceneState::Biaxial(s) => s.advance(w, mon, n),
        }
    }
    /// Fraction of the scene done, by its end rule (for progress bars).
    pub fn progress(&self) -> f64 {
        match self {
            SceneState::Brazilian(s) => s.progress(),
            SceneState::Biaxial(s) => s.progress(),
        }
    }
    pub fn finished(&self) -> bool {
        match self {
            SceneState::Brazilian(s) => s.finished,
            SceneState::Biaxial(s) => s.finished,
        }
    }
}
