//! Error against run time (`caustica converge`): each method renders at a
//! ladder of wall-time budgets with several seeds, and the error against a
//! reference is split into bias² and variance.
//!
//! ## The split
//!
//! For one method at one budget, seeds `s = 1..N` give images `x_s`. Per
//! pixel channel `i` (left out where any image or the reference is not
//! finite), with weight `w_i = 1 / (r_i² + 0.01)` as in relMSE
//! ([`super::RELMSE_EPSILON`]):
//!
//! - `m_i` = mean over seeds of `x_{s,i}`, `v_i` = their unbiased sample
//!   variance (divisor `N - 1`);
//! - **variance** = mean over `i` of `w_i v_i`: the expected relMSE of one
//!   render due to its noise alone;
//! - **bias²** = mean over `i` of `w_i ((m_i - r_i)² - v_i / N)`: the squared
//!   error of the seed mean, less its own expected noise `v_i / N`, so an
//!   unbiased method gives 0 on average (single estimates can be slightly
//!   negative);
//! - **relMSE** = mean over seeds of each render's relMSE; algebraically
//!   `relMSE = bias² + variance` exactly (same pixel set).
//!
//! The reference's own error is the same in every render, so it lands in
//! bias²: no bias below the reference's noise can be resolved. When the
//! study makes its reference it estimates that noise ([`reference_noise`])
//! and reports it, and the plot draws it as a guide line.
//!
//! ## Time
//!
//! Each render of a rung gets the rung's budget of wall time in all: the
//! integrator's preprocess (photon tracing) first, then progressive passes
//! with the time left ([`crate::render::render_with`] with a time limit: no
//! pass starts after the deadline, the pass running at it is dropped, the
//! first pass always completes). `seconds_actual` is preprocess plus the
//! completed passes, which can exceed the budget when the preprocess or the
//! first pass alone takes longer. The scene's acceleration structure is
//! built once and not counted. Renders are interleaved (seed, then rung,
//! then method) so that a change in the machine's load falls on all methods
//! alike. Integrators that drive their own passes (`sppm`: a camera pass and
//! a photon pass per pass) go through the same call and the same deadline;
//! their `spp` column counts passes.
//!
//! ## Parameter sweeps (consistency)
//!
//! With `--sweep METHOD.NAME=V1,V2,...` (repeatable; the lists of one
//! method are zipped, so `-s photonmapper.global_photons=1000,4000 -s
//! photonmapper.caustic_photons=250,1000` scales both maps together) the
//! rungs are the settings instead of budgets: every method in `--methods`
//! is swept, all lists have the same length, and each render gets either a
//! fixed `--spp` (no time limit: the same camera samples at every setting,
//! so what changes from rung to rung is the parameter's effect) or
//! `--budget` seconds (equal time at every setting). The plot's x axis is
//! each method's first swept value; the `setting` column says the rest.
//! The value `default` leaves a parameter unset at its rung (the
//! integrator's default, or under `--budget` what the budget chooses), so
//! `--budget 4 --sweep photonmapper.gather_rays=default,16,64` sets the
//! automatic choice beside hand settings at equal time (a non-numeric
//! first value puts the rung's index on the x axis).
//! This is how the consistency of a biased method shows: its bias² falls
//! as the photon count grows, where a time ladder at fixed photon counts
//! shows it flatten.
//!
//! ## Files
//!
//! `error.rs` the split, the reference's noise and the slopes; `methods.rs`
//! the methods' integrator specs (`-P`) and a sweep's rungs; `run.rs` the
//! renders; `output.rs` the CSV, Markdown and plot; `tests.rs` the split's
//! tests.

mod error;
mod methods;
mod output;
mod run;
#[cfg(test)]
mod tests;

use std::path::PathBuf;

use crate::accel::Backend;

pub use error::{
    budget_ladder, combine_halves, log_slope, reference_noise, split_error, ErrorSplit,
};
pub use methods::{parse_value, UNSET};
pub use output::{write_outputs, CSV_HEADER};
pub use run::{crop_image, parse_crop, run};

/// What to study.
#[derive(Clone, Debug)]
pub struct Config {
    /// The scene file.
    pub scene: PathBuf,
    /// `-D NAME=VALUE`: the scene's `$NAME` defaults overridden.
    pub defines: Vec<(String, String)>,
    /// Integrator names, in plot order.
    pub methods: Vec<String>,
    /// `-P method.name=value`, as written.
    pub params: Vec<String>,
    /// The largest rung, in seconds (with `sweep`: every render's budget;
    /// `None` there means a fixed `spp` instead).
    pub budget: Option<f64>,
    /// `METHOD.NAME=V1,V2,...`: rungs over parameter values instead of
    /// budgets (see the module documentation).
    pub sweep: Vec<String>,
    /// Samples per pixel of each render of a sweep (no time limit).
    pub spp: Option<u32>,
    /// Pixels `x0, y0, x1, y1` (half-open) the error is measured over;
    /// `None`: the whole image.
    pub crop: Option<String>,
    /// Rungs (budgets `budget / 2^k`).
    pub steps: usize,
    /// Renders per rung and method; seeds `seed .. seed + seeds`.
    pub seeds: usize,
    /// The first seed.
    pub seed: u64,
    /// An existing reference image; `None`: render one with `path`.
    pub reference: Option<PathBuf>,
    /// Wall time for the reference made here (default 8 x `budget`).
    pub reference_budget: Option<f64>,
    /// Where `converge.csv`, `.md`, `.png` (and `reference.exr`) go.
    pub out_dir: PathBuf,
    /// Intersection backend of every render.
    pub backend: Backend,
    /// One line per render on stderr.
    pub progress: bool,
}

/// One row of the results: a method at a rung.
#[derive(Clone, Debug)]
pub struct Row {
    /// The integrator.
    pub method: String,
    /// The rung's budget; NaN for a sweep at fixed spp.
    pub budget: f64,
    /// A sweep's rung: the first swept value (the plot's x) and every
    /// swept parameter as `name=value`.
    pub setting: Option<(f64, String)>,
    /// Mean over seeds of preprocess plus completed passes.
    pub seconds: f64,
    /// Mean over seeds of the preprocess (photon pass).
    pub preprocess: f64,
    /// Mean over seeds of the samples per pixel reached.
    pub spp: f64,
    /// The error over the seeds against the reference.
    pub error: ErrorSplit,
}

/// Where the reference came from.
#[derive(Clone, Debug)]
pub enum ReferenceInfo {
    /// Read from a file; its noise is not known here.
    File(PathBuf),
    /// Rendered here with `path` as two halves of independent seeds.
    Rendered {
        /// Where it was written (`reference.exr` in the output folder).
        path: PathBuf,
        /// Wall time of both halves.
        seconds: f64,
        /// Wall time asked for, both halves together.
        budget: f64,
        /// Samples per pixel each half reached.
        spp: (u32, u32),
        /// The halves' seeds ([`REFERENCE_SEEDS`]).
        seeds: (u64, u64),
        /// Expected relMSE of the reference ([`reference_noise`]).
        noise_relmse: f64,
    },
}

/// A finished study.
#[derive(Clone, Debug)]
pub struct Study {
    /// The scene file.
    pub scene: PathBuf,
    /// The `-D` defines, as given.
    pub defines: Vec<(String, String)>,
    /// Image width in pixels.
    pub width: u32,
    /// Image height in pixels.
    pub height: u32,
    /// Worker threads of every render.
    pub threads: usize,
    /// The intersection backend used.
    pub accel: String,
    /// Renders per method and rung.
    pub seeds: usize,
    /// The first seed.
    pub seed: u64,
    /// Each method with its parameters as used.
    pub methods: Vec<(String, String)>,
    /// Where the reference came from.
    pub reference: ReferenceInfo,
    /// Per method, one row per rung.
    pub rows: Vec<Row>,
    /// Wall time of the whole study.
    pub total_seconds: f64,
    /// A sweep: the swept parameter names (the x axis first).
    pub swept: Option<Vec<String>>,
    /// The pixels the error is measured over (`None`: all).
    pub crop: Option<[u32; 4]>,
}

/// Seeds of the reference's two halves: far from any study seed.
pub const REFERENCE_SEEDS: (u64, u64) = (0x5EED_0000_0001, 0x5EED_0000_0002);
