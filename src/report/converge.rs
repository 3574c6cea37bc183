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

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use crate::accel::{self, Backend};
use crate::film::output::write_file_atomically;
use crate::film::{read_image, write_image, Image};
use crate::integrators::{self, Context, INTEGRATORS};
use crate::render::{render_with, RenderSettings};
use crate::sampling;
use crate::scene::light::Lights;
use crate::scene::{load_scene, IntegratorSpec, Scene, Value};

use super::plot::{self, Curve, LineKind, LogLogPlot};
use super::RELMSE_EPSILON;

/// Error of N renders (seeds) against a reference.
#[derive(Clone, Debug, PartialEq)]
pub struct ErrorSplit {
    pub seeds: usize,
    /// Mean over seeds of relMSE.
    pub relmse: f64,
    /// Mean over seeds of RMSE.
    pub rmse: f64,
    /// Relative squared bias (see the module documentation); `None` below
    /// two seeds.
    pub bias2: Option<f64>,
    /// Relative variance of one render; `None` below two seeds.
    pub variance: Option<f64>,
    /// Pixel channels compared (finite in every image and the reference).
    pub compared: u64,
}

fn same_size(a: &Image, b: &Image, what: &str) -> Result<(), String> {
    let n = b.width as usize * b.height as usize;
    if a.width != b.width || a.height != b.height || a.pixels.len() != n || b.pixels.len() != n {
        return Err(format!(
            "{what} is {}x{} but the reference is {}x{}; images of the same size are needed",
            a.width, a.height, b.width, b.height
        ));
    }
    Ok(())
}

/// The bias²/variance split of `images` (one per seed) against `reference`,
/// in f64 (see the module documentation).
pub fn split_error(images: &[Image], reference: &Image) -> Result<ErrorSplit, String> {
    if images.is_empty() {
        return Err("no images to compare".into());
    }
    for (k, im) in images.iter().enumerate() {
        same_size(im, reference, &format!("image {k}"))?;
    }
    let n = images.len();
    let nf = n as f64;
    let mut rel = vec![0.0f64; n];
    let mut se = vec![0.0f64; n];
    let (mut bias2, mut var) = (0.0f64, 0.0f64);
    let mut compared = 0u64;
    let mut xs = vec![0.0f64; n];
    for (p, r) in reference.pixels.iter().enumerate() {
        for (c, &rc) in r.iter().enumerate() {
            let rv = rc as f64;
            if !rv.is_finite() {
                continue;
            }
            let mut ok = true;
            for (k, im) in images.iter().enumerate() {
                xs[k] = im.pixels[p][c] as f64;
                ok &= xs[k].is_finite();
            }
            if !ok {
                continue;
            }
            compared += 1;
            let w = 1.0 / (rv * rv + RELMSE_EPSILON);
            let m = xs.iter().sum::<f64>() / nf;
            for k in 0..n {
                let d = xs[k] - rv;
                se[k] += d * d;
                rel[k] += w * d * d;
            }
            if n >= 2 {
                let v = xs.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (nf - 1.0);
                let d = m - rv;
                bias2 += w * (d * d - v / nf);
                var += w * v;
            }
        }
    }
    if compared == 0 {
        return Err("no pixel is finite in both the images and the reference".into());
    }
    let c = compared as f64;
    Ok(ErrorSplit {
        seeds: n,
        relmse: rel.iter().sum::<f64>() / c / nf,
        rmse: se.iter().map(|s| (s / c).sqrt()).sum::<f64>() / nf,
        bias2: (n >= 2).then(|| bias2 / c),
        variance: (n >= 2).then(|| var / c),
        compared,
    })
}

/// The reference made from two independent halves `a` (of `na` samples per
/// pixel) and `b` (`nb`): their spp-weighted mean.
pub fn combine_halves(a: &Image, na: u32, b: &Image, nb: u32) -> Result<Image, String> {
    same_size(a, b, "the first half")?;
    let (wa, wb) = (na as f64, nb as f64);
    let t = (wa + wb).max(1.0);
    let pixels = a
        .pixels
        .iter()
        .zip(&b.pixels)
        .map(|(x, y)| [0, 1, 2].map(|c| ((x[c] as f64 * wa + y[c] as f64 * wb) / t) as f32))
        .collect();
    Ok(Image {
        width: a.width,
        height: a.height,
        pixels,
    })
}

/// The relMSE noise of the reference [`combine_halves`] makes from two
/// independent halves of `na` and `nb` samples per pixel, from their
/// difference: per pixel channel the per-sample variance is estimated as
/// `(a - b)² / (1/na + 1/nb)`, so the variance of the combined mean is
/// `(a - b)² na nb / (na + nb)²`; weighted by `1 / (r² + 0.01)` with `r`
/// the combined reference and averaged over pixel channels. This is the
/// expected relMSE of the reference against the exact image.
pub fn reference_noise(a: &Image, na: u32, b: &Image, nb: u32) -> Result<f64, String> {
    let r = combine_halves(a, na, b, nb)?;
    let (fa, fb) = (na as f64, nb as f64);
    let k = fa * fb / ((fa + fb) * (fa + fb)).max(1.0);
    let (mut sum, mut n) = (0.0f64, 0u64);
    for ((x, y), rr) in a.pixels.iter().zip(&b.pixels).zip(&r.pixels) {
        for c in 0..3 {
            let (x, y, rv) = (x[c] as f64, y[c] as f64, rr[c] as f64);
            if !(x.is_finite() && y.is_finite()) {
                continue;
            }
            sum += (x - y) * (x - y) * k / (rv * rv + RELMSE_EPSILON);
            n += 1;
        }
    }
    if n == 0 {
        return Err("the reference halves have no finite pixel".into());
    }
    Ok(sum / n as f64)
}

/// `steps` budgets spaced by factors of 2, the largest `budget`.
pub fn budget_ladder(budget: f64, steps: usize) -> Vec<f64> {
    (0..steps)
        .map(|k| budget / 2f64.powi((steps - 1 - k) as i32))
        .collect()
}

/// A command-line parameter value typed by its form, as `render -P` does:
/// `true`/`false`, an integer, a float, else a string.
pub fn parse_value(v: &str) -> Value {
    match v {
        "true" => Value::Boolean(true),
        "false" => Value::Boolean(false),
        _ => match (v.parse::<i64>(), v.parse::<f64>()) {
            (Ok(i), _) => Value::Integer(i),
            (_, Ok(f)) => Value::Float(f),
            _ => Value::String(v.to_string()),
        },
    }
}

/// What to study.
#[derive(Clone, Debug)]
pub struct Config {
    pub scene: PathBuf,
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
    pub seed: u64,
    /// An existing reference image; `None`: render one with `path`.
    pub reference: Option<PathBuf>,
    /// Wall time for the reference made here (default 8 x `budget`).
    pub reference_budget: Option<f64>,
    pub out_dir: PathBuf,
    pub backend: Backend,
    /// One line per render on stderr.
    pub progress: bool,
}

/// One row of the results: a method at a rung.
#[derive(Clone, Debug)]
pub struct Row {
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
    pub error: ErrorSplit,
}

/// Where the reference came from.
#[derive(Clone, Debug)]
pub enum ReferenceInfo {
    /// Read from a file; its noise is not known here.
    File(PathBuf),
    /// Rendered here with `path` as two halves of independent seeds.
    Rendered {
        path: PathBuf,
        /// Wall time of both halves.
        seconds: f64,
        budget: f64,
        spp: (u32, u32),
        seeds: (u64, u64),
        /// Expected relMSE of the reference ([`reference_noise`]).
        noise_relmse: f64,
    },
}

/// A finished study.
#[derive(Clone, Debug)]
pub struct Study {
    pub scene: PathBuf,
    pub defines: Vec<(String, String)>,
    pub width: u32,
    pub height: u32,
    pub threads: usize,
    pub accel: String,
    pub seeds: usize,
    pub seed: u64,
    /// Each method with its parameters as used.
    pub methods: Vec<(String, String)>,
    pub reference: ReferenceInfo,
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

fn method_specs(scene: &Scene, cfg: &Config) -> Result<Vec<IntegratorSpec>, String> {
    if cfg.methods.is_empty() {
        return Err("--methods: name at least one integrator".into());
    }
    let mut specs: Vec<IntegratorSpec> = Vec::new();
    for m in &cfg.methods {
        if !INTEGRATORS.contains(&m.as_str()) {
            return Err(format!(
                "unknown method '{m}'; the methods are the integrators: {}",
                INTEGRATORS.join(", ")
            ));
        }
        if specs.iter().any(|s| &s.kind == m) {
            return Err(format!("method '{m}' is named twice in --methods"));
        }
        // The scene's parameters apply when it names the same integrator.
        specs.push(if scene.integrator.kind == *m {
            scene.integrator.clone()
        } else {
            IntegratorSpec {
                kind: m.clone(),
                ..Default::default()
            }
        });
    }
    for p in &cfg.params {
        let (key, value) = p
            .split_once('=')
            .ok_or_else(|| format!("-P {p}: expected METHOD.NAME=VALUE"))?;
        let (method, name) = key
            .split_once('.')
            .filter(|(m, n)| !m.is_empty() && !n.is_empty())
            .ok_or_else(|| {
                format!("-P {p}: expected METHOD.NAME=VALUE, e.g. -P photonmapper.gather_rays=16")
            })?;
        let spec = specs
            .iter_mut()
            .find(|s| s.kind == method)
            .ok_or_else(|| format!("-P {p}: '{method}' is not one of --methods"))?;
        set_param(spec, name, parse_value(value)).map_err(|e| format!("-P {p}: {e}"))?;
    }
    // Unknown or ill-typed parameters fail here, before any render.
    for s in &specs {
        integrators::create(s).map_err(|e| format!("method '{}': {e}", s.kind))?;
    }
    Ok(specs)
}

/// Set `name` on `spec`; `INNER.NAME` sets it on the nested integrator
/// (e.g. `irrcache`'s `photonmapper.global_photons`), made if absent.
fn set_param(spec: &mut IntegratorSpec, name: &str, v: Value) -> Result<(), String> {
    match name.split_once('.') {
        None => {
            spec.props.values.insert(name.to_string(), v);
            Ok(())
        }
        Some((inner, rest)) => {
            let n = spec.nested.get_or_insert_with(|| {
                Box::new(IntegratorSpec {
                    kind: inner.to_string(),
                    ..Default::default()
                })
            });
            if n.kind != inner {
                return Err(format!("'{}' wraps '{}', not '{inner}'", spec.kind, n.kind));
            }
            set_param(n, rest, v)
        }
    }
}

fn describe(spec: &IntegratorSpec) -> String {
    let own = if spec.props.values.is_empty() {
        "defaults".to_string()
    } else {
        spec.props
            .values
            .iter()
            .map(|(k, v)| format!("{k}={}", value_text(v)))
            .collect::<Vec<_>>()
            .join(", ")
    };
    match &spec.nested {
        Some(n) => format!("{own}; around `{}`: {}", n.kind, describe(n)),
        None => own,
    }
}

fn positive(flag: &str, v: f64) -> Result<f64, String> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!(
            "{flag} must be a positive number of seconds, got {v}"
        ))
    }
}

/// One time-budgeted render.
struct Shot {
    image: Image,
    seconds: f64,
    preprocess: f64,
    spp: u32,
}

fn shoot(
    ctx: &Context,
    scene: &Scene,
    spec: &IntegratorSpec,
    seed: u64,
    budget: Option<f64>,
    spp: u32,
) -> Result<Shot, String> {
    let mut integ = integrators::create(spec)?;
    let nominal = scene.sampler.sample_count.max(1);
    let setup = sampling::setup_from_spec(&scene.sampler, seed, nominal)?;
    let t = Instant::now();
    let mut log = Vec::new();
    // The budget bounds the preprocess too: it sizes itself to the rung.
    integ.set_deadline(budget.map(|b| t + Duration::from_secs_f64(b)));
    integ.preprocess(ctx, seed, &mut log)?;
    let pre = t.elapsed().as_secs_f64();
    // The first pass always completes; a tiny limit means "one pass".
    let settings = match budget {
        Some(b) => RenderSettings {
            time_limit: Some(Duration::from_secs_f64((b - pre).max(1e-6))),
            ..RenderSettings::new(setup.config, u32::MAX)
        },
        None => RenderSettings::new(setup.config, spp),
    };
    let r = render_with(ctx, integ.as_ref(), &settings, crate::cancel::flag());
    crate::cancel::check()?;
    Ok(Shot {
        image: r.film.image(),
        seconds: pre + r.elapsed_completed.as_secs_f64(),
        preprocess: pre,
        spp: r.spp_done,
    })
}

/// The `x0..x1` by `y0..y1` part of `im`.
pub fn crop_image(im: &Image, c: [u32; 4]) -> Image {
    let [x0, y0, x1, y1] = c;
    let mut out = Image::new(x1 - x0, y1 - y0);
    for y in y0..y1 {
        for x in x0..x1 {
            out.pixels[((y - y0) * (x1 - x0) + (x - x0)) as usize] = im.get(x, y);
        }
    }
    out
}

/// Parse `--crop X0,Y0,X1,Y1` for a `w` x `h` image.
pub fn parse_crop(s: &str, w: u32, h: u32) -> Result<[u32; 4], String> {
    let v: Vec<u32> = s
        .split(',')
        .map(|t| t.trim().parse::<u32>())
        .collect::<Result<_, _>>()
        .map_err(|_| format!("--crop {s}: expected four pixel coordinates X0,Y0,X1,Y1"))?;
    match v[..] {
        [x0, y0, x1, y1] if x0 < x1 && y0 < y1 && x1 <= w && y1 <= h => Ok([x0, y0, x1, y1]),
        [_, _, _, _] => Err(format!(
            "--crop {s}: need X0 < X1 <= {w} and Y0 < Y1 <= {h} (the image is {w}x{h}; X1, Y1 exclusive)"
        )),
        _ => Err(format!("--crop {s}: expected four pixel coordinates X0,Y0,X1,Y1")),
    }
}

/// A sweep value that leaves the parameter unset at its rung.
pub const UNSET: &str = "default";

/// One rung of the study: a budget, or a sweep's setting.
struct Rung {
    budget: Option<f64>,
    /// Per method: the parameters this rung sets.
    overrides: Vec<Vec<(String, Value)>>,
    setting: Option<(f64, String)>,
}

fn value_text(v: &Value) -> String {
    match v {
        Value::Integer(i) => i.to_string(),
        Value::Float(f) => f.to_string(),
        Value::Boolean(b) => b.to_string(),
        Value::String(s) => s.clone(),
        other => format!("{other:?}"),
    }
}

/// The rungs of a sweep (see the module documentation), and the swept
/// names of the first method (the x axis first).
fn sweep_rungs(cfg: &Config, specs: &[IntegratorSpec]) -> Result<(Vec<Rung>, Vec<String>), String> {
    // Per method: (name, values).
    let mut lists: Vec<Vec<(String, Vec<Value>)>> = specs.iter().map(|_| Vec::new()).collect();
    for p in &cfg.sweep {
        let (key, values) = p
            .split_once('=')
            .ok_or_else(|| format!("--sweep {p}: expected METHOD.NAME=V1,V2,..."))?;
        let (method, name) = key
            .split_once('.')
            .filter(|(m, n)| !m.is_empty() && !n.is_empty())
            .ok_or_else(|| {
                format!("--sweep {p}: expected METHOD.NAME=V1,V2,..., e.g. --sweep photonmapper.global_photons=1000,4000")
            })?;
        let i = specs
            .iter()
            .position(|s| s.kind == method)
            .ok_or_else(|| format!("--sweep {p}: '{method}' is not one of --methods"))?;
        if lists[i].iter().any(|(n, _)| n == name) {
            return Err(format!("--sweep {p}: {method}.{name} is swept twice"));
        }
        let vals: Vec<Value> = values
            .split(',')
            .filter(|v| !v.is_empty())
            .map(parse_value)
            .collect();
        if vals.is_empty() {
            return Err(format!("--sweep {p}: no values"));
        }
        lists[i].push((name.to_string(), vals));
    }
    let mut len = None;
    for (i, l) in lists.iter().enumerate() {
        if l.is_empty() {
            return Err(format!(
                "--sweep: method '{}' of --methods is not swept; with --sweep every method needs one",
                specs[i].kind
            ));
        }
        for (name, v) in l {
            match len {
                None => len = Some(v.len()),
                Some(n) if n != v.len() => {
                    return Err(format!(
                        "--sweep {}.{name}: {} values, but another sweep has {n}; the lists are zipped and need the same length",
                        specs[i].kind,
                        v.len()
                    ))
                }
                _ => {}
            }
        }
    }
    let n = len.unwrap_or(0);
    let mut rungs = Vec::new();
    for j in 0..n {
        let x = match &lists[0][0].1[j] {
            Value::Integer(i) => *i as f64,
            Value::Float(f) => *f,
            _ => (j + 1) as f64,
        };
        let text = lists
            .iter()
            .flatten()
            .map(|(k, v)| format!("{k}={}", value_text(&v[j])))
            .collect::<Vec<_>>()
            .join(" ");
        // `default`: the parameter is left unset at this rung (the
        // integrator's default; under --budget, what the budget chooses).
        let overrides: Vec<Vec<(String, Value)>> = lists
            .iter()
            .map(|l| {
                l.iter()
                    .filter(|(_, v)| v[j] != Value::String(UNSET.into()))
                    .map(|(name, v)| (name.clone(), v[j].clone()))
                    .collect()
            })
            .collect();
        rungs.push(Rung {
            budget: cfg.budget,
            overrides,
            setting: Some((x, text)),
        });
    }
    // Every setting must be valid before any render.
    for r in &rungs {
        for (s, o) in specs.iter().zip(&r.overrides) {
            let mut s = s.clone();
            for (k, v) in o {
                set_param(&mut s, k, v.clone())?;
            }
            integrators::create(&s).map_err(|e| format!("--sweep, method '{}': {e}", s.kind))?;
        }
    }
    Ok((rungs, lists[0].iter().map(|(n, _)| n.clone()).collect()))
}

/// Run the study and write `converge.csv`, `converge.md`, `converge.png`
/// (and `reference.exr` when the reference is made here) into the output
/// folder, each atomically.
pub fn run(cfg: &Config) -> Result<Study, String> {
    let start = Instant::now();
    match (cfg.budget, cfg.sweep.is_empty(), cfg.spp) {
        (Some(b), _, None) => {
            positive("--budget", b)?;
        }
        (None, false, Some(n)) if n > 0 => {}
        (None, false, Some(_)) => return Err("--spp must be at least 1".into()),
        (Some(_), _, Some(_)) => {
            return Err("--spp and --budget exclude each other: a sweep renders either a fixed number of samples or a fixed time".into())
        }
        (None, true, _) => {
            return Err("--budget is needed (a ladder of budgets), unless --sweep with --spp".into())
        }
        (None, false, None) => {
            return Err("--sweep needs --spp N (fixed samples per render) or --budget S (equal time per render)".into())
        }
    }
    if cfg.spp.is_some() && cfg.sweep.is_empty() {
        return Err("--spp applies to --sweep only".into());
    }
    if cfg.steps == 0 {
        return Err("--steps must be at least 1".into());
    }
    if cfg.seeds == 0 {
        return Err("--seeds must be at least 1".into());
    }
    if let Some(b) = cfg.reference_budget {
        positive("--reference-budget", b)?;
    }
    let scene = load_scene(&cfg.scene, &cfg.defines).map_err(|e| e.to_string())?;
    let specs = method_specs(&scene, cfg)?;
    let (rungs, swept) = if cfg.sweep.is_empty() {
        let budgets = budget_ladder(cfg.budget.unwrap_or(1.0), cfg.steps);
        let rungs = budgets
            .iter()
            .map(|&b| Rung {
                budget: Some(b),
                overrides: specs.iter().map(|_| Vec::new()).collect(),
                setting: None,
            })
            .collect();
        (rungs, None)
    } else {
        let (r, names) = sweep_rungs(cfg, &specs)?;
        (r, Some(names))
    };
    let (w, h) = (scene.film.width, scene.film.height);
    let given = match &cfg.reference {
        Some(p) => {
            let r = read_image(p).map_err(|e| format!("cannot read the reference: {e}"))?;
            if (r.width, r.height) != (w, h) {
                return Err(format!(
                    "the reference {} is {}x{} but the scene renders {w}x{h} \
                     (set the resolution with -D, e.g. -D res={})",
                    p.display(),
                    r.width,
                    r.height,
                    r.width
                ));
            }
            Some(r)
        }
        None => None,
    };
    std::fs::create_dir_all(&cfg.out_dir).map_err(|e| {
        format!(
            "{}: could not create the output folder: {e}",
            cfg.out_dir.display()
        )
    })?;
    // Fail on an unwritable folder now, not after the study.
    let probe = cfg.out_dir.join(".converge-probe");
    write_file_atomically(&probe, b"")?;
    let _ = std::fs::remove_file(&probe);

    let acc = accel::build_for_scene(cfg.backend, &scene)?;
    let lights = Lights::new(&scene);
    let ctx = Context {
        scene: &scene,
        accel: acc.as_ref(),
        lights: &lights,
    };
    let say = |s: String| {
        if cfg.progress {
            eprintln!("{s}");
        }
    };

    let (reference, ref_info) = match given {
        Some(r) => (
            r,
            ReferenceInfo::File(cfg.reference.clone().unwrap_or_default()),
        ),
        None => {
            let budget = cfg
                .reference_budget
                .or(cfg.budget.map(|b| 8.0 * b))
                .ok_or("a sweep at fixed --spp needs --reference or --reference-budget")?;
            // `path` as the study configures it, else the scene's or the defaults.
            let spec = specs
                .iter()
                .find(|s| s.kind == "path")
                .cloned()
                .unwrap_or_else(|| {
                    if scene.integrator.kind == "path" {
                        scene.integrator.clone()
                    } else {
                        IntegratorSpec {
                            kind: "path".into(),
                            ..Default::default()
                        }
                    }
                });
            say(format!(
                "reference: path, two halves of {:.1} s each (seeds {:#x}, {:#x})",
                budget / 2.0,
                REFERENCE_SEEDS.0,
                REFERENCE_SEEDS.1
            ));
            let t = Instant::now();
            let a = shoot(
                &ctx,
                &scene,
                &spec,
                REFERENCE_SEEDS.0,
                Some(budget / 2.0),
                0,
            )?;
            let b = shoot(
                &ctx,
                &scene,
                &spec,
                REFERENCE_SEEDS.1,
                Some(budget / 2.0),
                0,
            )?;
            let seconds = t.elapsed().as_secs_f64();
            let r = combine_halves(&a.image, a.spp, &b.image, b.spp)?;
            let noise = reference_noise(&a.image, a.spp, &b.image, b.spp)?;
            let path = cfg.out_dir.join("reference.exr");
            write_image(&r, &path, 0.0)?;
            say(format!(
                "reference: {} + {} spp in {seconds:.1} s, estimated noise relMSE {noise:.3e}; wrote {}",
                a.spp,
                b.spp,
                path.display()
            ));
            (
                r,
                ReferenceInfo::Rendered {
                    path,
                    seconds,
                    budget,
                    spp: (a.spp, b.spp),
                    seeds: REFERENCE_SEEDS,
                    noise_relmse: noise,
                },
            )
        }
    };

    // The error is measured over the crop, when given.
    let crop = cfg
        .crop
        .as_deref()
        .map(|c| parse_crop(c, w, h))
        .transpose()?;
    let cropped = |im: &Image| match crop {
        Some(c) => crop_image(im, c),
        None => im.clone(),
    };
    let measured = cropped(&reference);
    // shots[method][rung] = one per seed.
    let mut shots: Vec<Vec<Vec<Shot>>> = specs
        .iter()
        .map(|_| rungs.iter().map(|_| Vec::new()).collect())
        .collect();
    for k in 0..cfg.seeds {
        let seed = cfg.seed.wrapping_add(k as u64);
        for (j, rung) in rungs.iter().enumerate() {
            for (i, spec) in specs.iter().enumerate() {
                let mut spec = spec.clone();
                for (name, v) in &rung.overrides[i] {
                    set_param(&mut spec, name, v.clone())?;
                }
                let s = shoot(&ctx, &scene, &spec, seed, rung.budget, cfg.spp.unwrap_or(1))?;
                let e = super::metrics(&cropped(&s.image), &measured)?;
                let at = match (&rung.setting, rung.budget) {
                    (Some((_, t)), Some(b)) => format!("{t}, budget {b:.3} s"),
                    (Some((_, t)), None) => t.clone(),
                    (None, b) => format!("budget {:8.3} s", b.unwrap_or(f64::NAN)),
                };
                say(format!(
                    "{:<14} {at}  seed {seed:3}: {:6} spp in {:8.3} s (preprocess {:.3} s), relMSE {:.3e}",
                    spec.kind, s.spp, s.seconds, s.preprocess, e.relmse
                ));
                shots[i][j].push(s);
            }
        }
    }
    let mut rows = Vec::new();
    for (i, spec) in specs.iter().enumerate() {
        for (j, rung) in rungs.iter().enumerate() {
            let b = rung.budget.unwrap_or(f64::NAN);
            let ss = std::mem::take(&mut shots[i][j]);
            let n = ss.len() as f64;
            let mean = |f: &dyn Fn(&Shot) -> f64| ss.iter().map(f).sum::<f64>() / n;
            let seconds = mean(&|s| s.seconds);
            let preprocess = mean(&|s| s.preprocess);
            let spp = mean(&|s| s.spp as f64);
            let images: Vec<Image> = ss.into_iter().map(|s| cropped(&s.image)).collect();
            rows.push(Row {
                method: spec.kind.clone(),
                budget: b,
                setting: rung.setting.clone(),
                seconds,
                preprocess,
                spp,
                error: split_error(&images, &measured)?,
            });
        }
    }
    let study = Study {
        scene: cfg.scene.clone(),
        defines: cfg.defines.clone(),
        width: w,
        height: h,
        threads: rayon::current_num_threads(),
        accel: acc.name().to_string(),
        seeds: cfg.seeds,
        seed: cfg.seed,
        methods: specs
            .iter()
            .map(|s| (s.kind.clone(), describe(s)))
            .collect(),
        reference: ref_info,
        rows,
        total_seconds: start.elapsed().as_secs_f64(),
        swept,
        crop,
    };
    write_outputs(&study, &cfg.out_dir)?;
    Ok(study)
}

/// Write `converge.csv`, `converge.md` and `converge.png` into `dir`.
pub fn write_outputs(study: &Study, dir: &Path) -> Result<(), String> {
    write_file_atomically(&dir.join("converge.csv"), study.csv().as_bytes())?;
    write_file_atomically(&dir.join("converge.md"), study.markdown().as_bytes())?;
    write_file_atomically(&dir.join("converge.png"), &study.plot_png()?)?;
    Ok(())
}

/// The columns of `converge.csv`.
pub const CSV_HEADER: &str =
    "method,budget_s,seconds_actual,preprocess_s,spp,seeds,relmse,rmse,bias2,variance";

fn opt(v: Option<f64>) -> String {
    v.map(|v| format!("{v:.6e}")).unwrap_or_default()
}

/// Least-squares slope of log10(y) against log10(x) over positive points
/// (`None` below two distinct x).
pub fn log_slope(points: &[(f64, f64)]) -> Option<f64> {
    let p: Vec<(f64, f64)> = points
        .iter()
        .filter(|(x, y)| *x > 0.0 && *y > 0.0 && x.is_finite() && y.is_finite())
        .map(|(x, y)| (x.log10(), y.log10()))
        .collect();
    let n = p.len() as f64;
    if p.len() < 2 {
        return None;
    }
    let mx = p.iter().map(|q| q.0).sum::<f64>() / n;
    let my = p.iter().map(|q| q.1).sum::<f64>() / n;
    let sxx = p.iter().map(|q| (q.0 - mx).powi(2)).sum::<f64>();
    let sxy = p.iter().map(|q| (q.0 - mx) * (q.1 - my)).sum::<f64>();
    (sxx > 1e-6).then(|| sxy / sxx)
}

impl Study {
    /// The rows as CSV ([`CSV_HEADER`]); bias2 and variance are empty with
    /// one seed.
    pub fn csv(&self) -> String {
        let mut s = String::from(CSV_HEADER);
        if self.swept.is_some() {
            s.push_str(",setting");
        }
        s.push('\n');
        for r in &self.rows {
            let _ = write!(
                s,
                "{},{:.4},{:.4},{:.4},{:.1},{},{:.6e},{:.6e},{},{}",
                r.method,
                r.budget,
                r.seconds,
                r.preprocess,
                r.spp,
                r.error.seeds,
                r.error.relmse,
                r.error.rmse,
                opt(r.error.bias2),
                opt(r.error.variance)
            );
            if let Some((_, t)) = &r.setting {
                s.push(',');
                s.push_str(t);
            }
            s.push('\n');
        }
        s
    }

    /// A row's x: the sweep's first value, else its actual seconds.
    fn x_of(r: &Row) -> f64 {
        r.setting.as_ref().map_or(r.seconds, |(x, _)| *x)
    }

    /// What the x axis is.
    fn x_name(&self) -> String {
        match &self.swept {
            Some(n) => n.first().cloned().unwrap_or_default(),
            None => "seconds".into(),
        }
    }

    fn rows_of<'a>(&'a self, method: &'a str) -> impl Iterator<Item = &'a Row> + 'a {
        self.rows.iter().filter(move |r| r.method == method)
    }

    /// Slope of log relMSE against log seconds (a sweep: log of the first
    /// swept value) for `method`.
    pub fn slope(&self, method: &str) -> Option<f64> {
        let p: Vec<(f64, f64)> = self
            .rows_of(method)
            .map(|r| (Self::x_of(r), r.error.relmse))
            .collect();
        log_slope(&p)
    }

    /// Slope of log bias² against the same x (positive bias² only).
    pub fn bias_slope(&self, method: &str) -> Option<f64> {
        let p: Vec<(f64, f64)> = self
            .rows_of(method)
            .filter_map(|r| r.error.bias2.map(|b| (Self::x_of(r), b)))
            .collect();
        log_slope(&p)
    }

    /// The reference paragraph (also printed on stdout).
    pub fn reference_text(&self) -> String {
        match &self.reference {
            ReferenceInfo::File(p) => format!(
                "Reference: `{}` (read from file; its own noise is not known here and \
                 counts as bias²).",
                p.display()
            ),
            ReferenceInfo::Rendered {
                path,
                seconds,
                budget,
                spp,
                seeds,
                noise_relmse,
            } => format!(
                "Reference: rendered here with `path` in {seconds:.1} s (budget {budget:.1} s as two \
                 halves of seeds {:#x} and {:#x}: {} + {} spp), written to `{}`. Its own noise, \
                 estimated from the difference of the halves: relMSE {noise_relmse:.3e}; it counts \
                 as bias² in every row, so bias² below about that is not resolved.",
                seeds.0,
                seeds.1,
                spp.0,
                spp.1,
                path.display()
            ),
        }
    }

    /// The Markdown table of the rows, without the heading.
    pub fn table(&self) -> String {
        let sweep = self.swept.is_some();
        let mut s = String::from(if sweep {
            "| method | setting | budget s | actual s | preprocess s | spp | relMSE | RMSE | bias² | variance |\n\
             |---|---|---|---|---|---|---|---|---|---|\n"
        } else {
            "| method | budget s | actual s | preprocess s | spp | relMSE | RMSE | bias² | variance |\n\
             |---|---|---|---|---|---|---|---|---|\n"
        });
        let e = |v: Option<f64>| v.map(|v| format!("{v:.3e}")).unwrap_or_else(|| "–".into());
        for r in &self.rows {
            let setting = r
                .setting
                .as_ref()
                .map(|(_, t)| format!(" {t} |"))
                .unwrap_or_default();
            let budget = if r.budget.is_finite() {
                format!("{:.3}", r.budget)
            } else {
                "–".into()
            };
            let _ = writeln!(
                s,
                "| {} |{setting} {budget} | {:.3}{} | {:.3} | {:.1} | {:.3e} | {:.3e} | {} | {} |",
                r.method,
                r.seconds,
                if r.seconds > r.budget * 1.05 {
                    " (over)"
                } else {
                    ""
                },
                r.preprocess,
                r.spp,
                r.error.relmse,
                r.error.rmse,
                e(r.error.bias2),
                e(r.error.variance)
            );
        }
        s
    }

    /// One line per method: slope of the relMSE curve, and the bias share
    /// at the largest budget (a sweep: also the slope of bias², and the
    /// share at the last setting).
    pub fn slopes_text(&self) -> String {
        let mut s = String::new();
        let x = self.x_name();
        for (m, _) in &self.methods {
            let slope = self
                .slope(m)
                .map(|v| format!("{v:.2}"))
                .unwrap_or_else(|| "n/a (fewer than two distinct times)".into());
            if self.swept.is_some() {
                let b = self
                    .bias_slope(m)
                    .map(|v| format!("{v:.2}"))
                    .unwrap_or_else(|| "n/a".into());
                let share = self
                    .rows_of(m)
                    .last()
                    .and_then(|r| r.error.bias2.map(|b| b / r.error.relmse))
                    .map(|f| format!("; bias² is {:.0}% of relMSE at the last setting", 100.0 * f))
                    .unwrap_or_default();
                let _ = writeln!(
                    s,
                    "- `{m}`: slope of log relMSE against log {x} {slope}, of log bias² {b}{share}"
                );
                continue;
            }
            let last = self.rows_of(m).last();
            let share = last
                .and_then(|r| r.error.bias2.map(|b| b / r.error.relmse))
                .map(|f| {
                    format!(
                        "; bias² is {:.0}% of relMSE at the largest budget",
                        100.0 * f
                    )
                })
                .unwrap_or_default();
            let _ = writeln!(
                s,
                "- `{m}`: slope of log relMSE against log seconds {slope}{share}"
            );
        }
        s
    }

    /// The whole `converge.md`.
    pub fn markdown(&self) -> String {
        let mut s = String::new();
        match &self.swept {
            Some(names) => {
                let _ = writeln!(
                    s,
                    "# Error against {}: `{}`\n\nSwept: {} (rows of one method zipped).\n",
                    self.x_name(),
                    self.scene.display(),
                    names.join(", ")
                );
            }
            None => {
                let _ = writeln!(s, "# Error against run time: `{}`\n", self.scene.display());
            }
        }
        let defines = if self.defines.is_empty() {
            "none".to_string()
        } else {
            self.defines
                .iter()
                .map(|(k, v)| format!("`-D {k}={v}`"))
                .collect::<Vec<_>>()
                .join(" ")
        };
        let _ = writeln!(
            s,
            "{}x{} pixels, defines {defines}; {} seed(s) from {} per method and budget; {} threads, \
             {}; study took {:.1} s.\n",
            self.width,
            self.height,
            self.seeds,
            self.seed,
            self.threads,
            self.accel,
            self.total_seconds
        );
        for (m, p) in &self.methods {
            let _ = writeln!(s, "- `{m}`: {p}");
        }
        if let Some([x0, y0, x1, y1]) = self.crop {
            let _ = writeln!(
                s,
                "\nThe error is measured over pixels x {x0}..{x1}, y {y0}..{y1} only (--crop)."
            );
        }
        let _ = writeln!(s, "\n{}\n", self.reference_text());
        s += &self.table();
        let _ = writeln!(
            s,
            "\nrelMSE and RMSE are means over seeds; bias² and variance are in relMSE units \
             (per pixel channel weighted by 1/(ref² + 0.01)), bias² + variance = relMSE. \
             \"actual s\" is preprocess plus the completed passes, averaged over seeds \
             (\"over\": the preprocess or the first pass alone took longer than the budget). \
             Rows of one method with the same spp in every seed hold the same images \
             (same seeds, same sample indices).\n"
        );
        s += &self.slopes_text();
        s
    }

    /// The log–log plot: relMSE (solid) and bias² (dashed) of each method
    /// against seconds, and the reference's noise (dotted) when known.
    pub fn plot_png(&self) -> Result<Vec<u8>, String> {
        let mut curves = Vec::new();
        for (i, (m, _)) in self.methods.iter().enumerate() {
            let rows: Vec<&Row> = self.rows_of(m).collect();
            curves.push(Curve {
                label: format!("{m} relMSE"),
                points: rows
                    .iter()
                    .map(|r| (Self::x_of(r), r.error.relmse))
                    .collect(),
                colour: i,
                style: LineKind::Solid,
            });
            if self.seeds >= 2 {
                curves.push(Curve {
                    label: format!("{m} bias^2"),
                    points: rows
                        .iter()
                        .map(|r| (Self::x_of(r), r.error.bias2.unwrap_or(f64::NAN)))
                        .collect(),
                    colour: i,
                    style: LineKind::Dashed,
                });
            }
        }
        if let ReferenceInfo::Rendered { noise_relmse, .. } = &self.reference {
            let x0 = self.rows.first().map_or(1.0, Self::x_of);
            curves.push(Curve {
                label: "reference noise".into(),
                points: vec![(x0, *noise_relmse)],
                colour: 0,
                style: LineKind::Guide,
            });
        }
        let name = self
            .scene
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        plot::render_png(&LogLogPlot {
            title: match &self.swept {
                Some(_) => format!(
                    "{name}: error against {} ({} seeds)",
                    self.x_name(),
                    self.seeds
                ),
                None => format!("{name}: error against time ({} seeds)", self.seeds),
            },
            x_label: self.x_name(),
            y_label: "relMSE".into(),
            curves,
            width: 800,
            height: 560,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// SplitMix64 and Box–Muller: deterministic normal deviates.
    struct Rng(u64);
    impl Rng {
        fn u(&mut self) -> f64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
        }
        fn normal(&mut self) -> f64 {
            let (a, b) = (self.u().max(1e-300), self.u());
            (-2.0 * a.ln()).sqrt() * (std::f64::consts::TAU * b).cos()
        }
    }

    const W: u32 = 64;
    const H: u32 = 64;

    fn reference(rng: &mut Rng) -> Image {
        let mut r = Image::new(W, H);
        for p in &mut r.pixels {
            *p = [0, 1, 2].map(|_| (2.0 * rng.u()) as f32);
        }
        r
    }

    /// `n` images: reference + beta * s + gamma * s * N(0, 1), with
    /// s = sqrt(r² + 0.01), so relative bias² is beta² and relative
    /// variance gamma² exactly in expectation.
    fn noisy(rng: &mut Rng, r: &Image, n: usize, beta: f64, gamma: f64) -> Vec<Image> {
        (0..n)
            .map(|_| {
                let mut im = r.clone();
                for p in &mut im.pixels {
                    for c in p.iter_mut() {
                        let rv = *c as f64;
                        let s = (rv * rv + RELMSE_EPSILON).sqrt();
                        *c = (rv + beta * s + gamma * s * rng.normal()) as f32;
                    }
                }
                im
            })
            .collect()
    }

    // 64 x 64 x 3 = 12288 pixel channels, 4 seeds. Standard errors of the
    // estimates: variance gamma² sqrt(2 / (3 x 12288)) ~ 0.7%; bias²
    // sqrt(4 beta² gamma² / N + 2 gamma⁴ / (N (N - 1))) / sqrt(12288),
    // about 2.4% of beta² = 0.01 with gamma = 0.2. Tolerances: 5% on the
    // variance and 10% on bias² (4 standard errors or more).
    #[test]
    fn recovers_a_known_bias_and_variance() {
        let mut rng = Rng(7);
        let r = reference(&mut rng);
        let (beta, gamma) = (0.1, 0.2);
        let ims = noisy(&mut rng, &r, 4, beta, gamma);
        let e = split_error(&ims, &r).unwrap();
        let (b2, v) = (e.bias2.unwrap(), e.variance.unwrap());
        assert!((v / (gamma * gamma) - 1.0).abs() < 0.05, "variance {v}");
        assert!((b2 / (beta * beta) - 1.0).abs() < 0.10, "bias² {b2}");
        // relMSE is the sum of the two, exactly (same pixel set).
        assert!((e.relmse - (b2 + v)).abs() < 1e-12 * e.relmse, "{e:?}");
        assert!((e.relmse - (beta * beta + gamma * gamma)).abs() < 0.05 * e.relmse);
        assert_eq!((e.seeds, e.compared), (4, 3 * (W * H) as u64));
    }

    // Without a bias the estimate is zero within its noise: standard error
    // sqrt(2 gamma⁴ / (N (N - 1)) / 12288) = 1.0e-4 for gamma = 0.2 and
    // N = 3; the bound 5e-4 is 5 standard errors, 1.25% of the variance.
    #[test]
    fn unbiased_noise_gives_zero_bias() {
        let mut rng = Rng(11);
        let r = reference(&mut rng);
        let ims = noisy(&mut rng, &r, 3, 0.0, 0.2);
        let e = split_error(&ims, &r).unwrap();
        assert!(e.bias2.unwrap().abs() < 5e-4, "{e:?}");
        assert!((e.variance.unwrap() / 0.04 - 1.0).abs() < 0.05, "{e:?}");
        // A constant offset with no noise: all bias, exactly.
        let ims = noisy(&mut rng, &r, 2, 0.3, 0.0);
        let e = split_error(&ims, &r).unwrap();
        assert!((e.bias2.unwrap() - 0.09).abs() < 1e-6, "{e:?}");
        assert!(e.variance.unwrap() < 1e-12);
    }

    #[test]
    fn absolute_rmse_one_seed_and_bad_input() {
        let r = Image::new(2, 1);
        let mut x = r.clone();
        x.pixels[0] = [1.0, 1.0, 1.0];
        let e = split_error(std::slice::from_ref(&x), &r).unwrap();
        assert!((e.rmse - 0.5f64.sqrt()).abs() < 1e-12);
        assert!((e.relmse - 0.5 / 0.01).abs() < 1e-9);
        assert_eq!((e.bias2, e.variance), (None, None));
        assert!(split_error(&[], &r).is_err());
        let err = split_error(&[Image::new(3, 1)], &r).unwrap_err();
        assert!(err.contains("3x1") && err.contains("2x1"), "{err}");
        // A non-finite channel in one seed leaves that channel out of all.
        let mut y = x.clone();
        y.pixels[1][2] = f32::NAN;
        let e = split_error(&[x, y], &r).unwrap();
        assert_eq!(e.compared, 5);
    }

    // Two halves of n1 = 100 and n2 = 300 samples of per-sample relative
    // standard deviation 1: the combined reference has relative variance
    // 1/400 = 2.5e-3. One difference image estimates it per channel with
    // a chi-square(1) factor, so over 12288 channels within ~1.3%; bound 5%.
    #[test]
    fn reference_noise_from_two_halves() {
        let mut rng = Rng(3);
        let r = reference(&mut rng);
        let half = |rng: &mut Rng, n: f64| noisy(rng, &r, 1, 0.0, 1.0 / n.sqrt()).remove(0);
        let a = half(&mut rng, 100.0);
        let b = half(&mut rng, 300.0);
        let noise = reference_noise(&a, 100, &b, 300).unwrap();
        assert!((noise / 2.5e-3 - 1.0).abs() < 0.05, "{noise}");
        let c = combine_halves(&a, 100, &b, 300).unwrap();
        let p = 5;
        let want = (a.pixels[p][0] as f64 * 100.0 + b.pixels[p][0] as f64 * 300.0) / 400.0;
        assert!((c.pixels[p][0] as f64 - want).abs() < 1e-6);
        // Measured against the exact image, the combined reference's relMSE
        // is what the estimate says (the relMSE weights use the exact
        // image here, the noisy one in the estimate: close at this noise).
        let m = super::super::metrics(&c, &r).unwrap().relmse;
        assert!((m / noise - 1.0).abs() < 0.08, "{m} vs {noise}");
    }

    #[test]
    fn ladder_slope_and_values() {
        assert_eq!(budget_ladder(8.0, 4), vec![1.0, 2.0, 4.0, 8.0]);
        assert_eq!(budget_ladder(3.0, 1), vec![3.0]);
        let s = log_slope(&[(1.0, 1.0), (10.0, 0.1), (100.0, 0.01)]).unwrap();
        assert!((s + 1.0).abs() < 1e-12);
        assert_eq!(log_slope(&[(1.0, 1.0), (1.0, 0.5)]), None);
        assert_eq!(parse_value("16"), Value::Integer(16));
        assert_eq!(parse_value("0.5"), Value::Float(0.5));
        assert_eq!(parse_value("false"), Value::Boolean(false));
        assert_eq!(parse_value("cone"), Value::String("cone".into()));
    }
}
