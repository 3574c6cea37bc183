//! The bundle an integrator or a photon pass reads while rendering: the
//! scene, its acceleration structure and its lights. It sits below
//! [`crate::integrators`] (which re-exports it) so that [`crate::photon`]
//! takes it without importing from the layer above.

use crate::accel::Accel;
use crate::scene::light::Lights;
use crate::scene::Scene;

/// What an integrator reads while rendering.
pub struct Context<'a> {
    /// The loaded scene.
    pub scene: &'a Scene,
    /// Its acceleration structure (Embree or the Rust BVH).
    pub accel: &'a dyn Accel,
    /// Its emitters' samplers and the power distribution over them.
    pub lights: &'a Lights,
}
