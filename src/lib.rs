//! caustica: biased Monte Carlo global illumination (photon mapping,
//! irradiance caching, filtering) beside an unbiased reference, after
//! H. W. Jensen, *Biased Monte Carlo Ray Tracing* (SIGGRAPH 2002 course).
//!
//! Layout: [`accel`] (intersection interface, Embree, our BVH), [`scene`]
//! (loading, shapes, materials, lights, camera), [`media`] (participating
//! media and phase functions), [`sampling`], [`integrators`]
//! (one file per method), [`film`], [`filter`] (noise filters of the final
//! image), [`render`] (the parallel driver) and [`report`] (statistics of a
//! render).

// `!(x > 0.0)` is written on purpose throughout: unlike `x <= 0.0` it is also
// true for NaN, which is how densities and distances are guarded at the source.
#![allow(clippy::neg_cmp_op_on_partial_ord)]
// Every public item carries a doc comment (CI's clippy denies warnings).
#![warn(missing_docs)]

pub mod accel;
pub mod cache;
pub mod cancel;
pub mod codec;
pub mod context;
pub mod film;
pub mod filter;
pub mod fuzzing;
pub mod geometry;
pub mod integrators;
pub mod media;
pub mod memory;
pub mod parts;
pub mod photon;
pub mod render;
pub mod report;
pub mod sampling;
pub mod scene;
