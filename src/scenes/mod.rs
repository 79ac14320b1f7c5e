//! Scenes: each sets up what it needs from a prepared sample and advances its own loading.
//! A dry scene builds no flow network and the cycle carries no fluid stage.

pub mod biaxial;
pub mod brazilian;
pub mod hf;

pub use biaxial::Biaxial;
pub use brazilian::Brazilian;
pub use hf::Hf;

use crate::engine::World;
use crate::monitor::CrackMonitor;

/// The loading stage of a scene.
#[derive(Clone, serde::Serialize, serde::Deserialize)]
pub enum SceneState {
    Brazilian(Brazilian),
    Biaxial(Biaxial),
    Hf(Box<Hf>),
}

impl SceneState {
    /// Advance by up to `n` cycles (the hf scene also stops at the cycle boundary nearest
    /// to injection time `until`); cracks go to `mon`. Returns true when the scene's end
    /// rule is met.
    pub fn advance(
        &mut self,
        w: &mut World,
        mon: &mut CrackMonitor,
        n: u64,
        until: f64,
    ) -> crate::error::Result<bool> {
        match self {
            SceneState::Brazilian(s) => Ok(s.advance(w, mon, n)),
            SceneState::Biaxial(s) => Ok(s.advance(w, mon, n)),
            SceneState::Hf(s) => s.advance(w, mon, n, until),
        }
    }
    /// Fraction of the scene done, by its end rule (for progress bars).
    pub fn progress(&self, w: &World) -> f64 {
        match self {
            SceneState::Brazilian(s) => s.progress(),
            SceneState::Biaxial(s) => s.progress(),
            SceneState::Hf(s) => s.progress(w),
        }
    }
    pub fn finished(&self) -> bool {
        match self {
            SceneState::Brazilian(s) => s.finished,
            SceneState::Biaxial(s) => s.finished,
            SceneState::Hf(s) => s.finished,
        }
    }
}
