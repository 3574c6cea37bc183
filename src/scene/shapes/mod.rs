//! Shape plugins, one file each with its Mitsuba-style parameter block at
//! the top (the older analytic shapes, `cylinder` and the curves, live in
//! `src/scene/` beside this module).

pub mod sdfgrid;
