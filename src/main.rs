//! The `caustica` command line: render, compare, converge, crosscheck, filter,
//! info.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

use clap::{Args, Parser, Subcommand};

use caustica::accel::{self, crosscheck, Backend};
use caustica::film::{read_image, write_image, Aov};
use caustica::integrators::{self, Context};
use caustica::render::{render_with, Adaptive, RenderSettings};
use caustica::scene::light::Lights;
use caustica::scene::{load_scene, Scene};
use caustica::{cancel, filter, parts, report, sampling};

mod cli;

#[derive(Parser)]
#[command(
    name = "caustica",
    version,
    about = "Biased Monte Carlo global illumination: photon mapping, irradiance caching, filtering"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Args)]
struct SceneArgs {
    /// Scene file (Mitsuba 3 XML subset, see scenes/README.md).
    scene: PathBuf,
    /// Set a scene parameter: `-D name=value` overrides `<default name=…>`.
    #[arg(short = 'D', value_name = "NAME=VALUE")]
    defines: Vec<String>,
    /// Worker threads, 1 to 1024 (default: all cores).
    #[arg(long, value_parser = cli::threads, allow_negative_numbers = true)]
    threads: Option<usize>,
}

#[derive(Args)]
struct RenderArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Output image; the format follows the extension. Default: <scene>.exr.
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Samples per pixel (overrides the file's sampler sample_count; with
    /// --time, the upper bound).
    #[arg(long, value_parser = cli::spp, allow_negative_numbers = true)]
    spp: Option<u32>,
    /// Seed of the sample streams.
    #[arg(long, default_value_t = 0, value_parser = cli::seed, allow_negative_numbers = true)]
    seed: u64,
    /// Set an integrator parameter, e.g. `-P global_photons=1000000` or
    /// `-P component=caustics` (after --integrator; typed as boolean,
    /// integer, float or string by its form). `-P inner.NAME=VALUE` sets a
    /// parameter of the nested integrator (irrcache wraps photonmapper).
    #[arg(short = 'P', value_name = "NAME=VALUE")]
    params: Vec<String>,
    /// Write what was built (photon maps, caches) and the render's counters
    /// as JSON to this file.
    #[arg(long, value_name = "FILE.json")]
    report: Option<PathBuf>,
    /// Sampler: independent, stratified, lhs, multijitter, halton, sobol or
    /// ldsampler (overrides the file's; its parameters are dropped if the name differs).
    #[arg(long)]
    sampler: Option<String>,
    /// Adaptive sampling: a pixel stops once the standard error of its mean
    /// luminance is below THRESHOLD times the mean (overrides the sampler's
    /// adaptive_threshold).
    #[arg(long, value_name = "THRESHOLD", allow_negative_numbers = true)]
    adaptive: Option<f64>,
    /// Render for this many seconds (whole passes; the pass running at the
    /// deadline is dropped); --spp, if given, is the upper bound.
    #[arg(long, value_name = "SECONDS", allow_negative_numbers = true)]
    time: Option<f64>,
    /// Stop once the image's estimated relMSE is at most E: the noise from
    /// the difference of the even- and odd-sample half images, plus the
    /// error floor (bias) the integrator's pilot estimates. With --time too,
    /// whichever comes first; --spp, if given, is the upper bound.
    #[arg(long, value_name = "E", allow_negative_numbers = true)]
    target_error: Option<f64>,
    /// Debug outputs beside the image as <stem>.<aov>.exr: albedo, normal,
    /// depth, spp (repeat the flag or separate names by commas).
    #[arg(long, value_name = "AOV")]
    aov: Vec<String>,
    /// Integrator (overrides the file's; its parameters are dropped if the name differs).
    #[arg(long)]
    integrator: Option<String>,
    /// Intersection backend: embree or bvh.
    #[arg(long)]
    accel: Option<String>,
    /// Exposure in stops for PNG output.
    #[arg(long, default_value_t = 0.0, value_parser = cli::exposure, allow_negative_numbers = true)]
    exposure: f32,
    /// No progress bar and no summary line.
    #[arg(long, short)]
    quiet: bool,
    /// Filter the image before writing it: lowpass, median, adaptive,
    /// splat, diffusion or bilateral (bilateral and diffusion render the
    /// albedo, normal and depth AOVs for their guide).
    #[arg(long, value_name = "METHOD")]
    filter: Option<String>,
    #[command(flatten)]
    parts: PartFlags,
}

/// Rendering in parts and resuming (see `caustica::parts`).
#[derive(Args)]
struct PartFlags {
    /// Render part I of N (I from 0): the I-th of N equal sample ranges of
    /// the total spp, written as a part file (-o must be .exr) for `caustica
    /// merge`. With --time, --spp is required (the total the parts divide).
    #[arg(long, value_name = "I/N")]
    part: Option<String>,
    /// Continue the render (or part) whose state is in FILE (a part file,
    /// or the <stem>.partial.exr an interrupted render leaves) to its full
    /// spp; same scene, flags and seed.
    #[arg(long, value_name = "FILE.exr")]
    resume: Option<PathBuf>,
    /// Write what the integrator builds before rendering (photon maps,
    /// irradiance cache) to FILE, for --load-preprocess.
    #[arg(long, value_name = "FILE")]
    save_preprocess: Option<PathBuf>,
    /// Use the photon maps / irradiance cache in FILE instead of building
    /// them; refused unless made for this scene, integrator and seed.
    #[arg(long, value_name = "FILE", conflicts_with = "save_preprocess")]
    load_preprocess: Option<PathBuf>,
}

#[derive(Args)]
struct ConvergeArgs {
    #[command(flatten)]
    scene: SceneArgs,
    /// Integrators to study, e.g. `path,photonmapper`.
    #[arg(long, value_delimiter = ',', required = true)]
    methods: Vec<String>,
    /// Largest wall-time budget per render in seconds; the rungs are
    /// BUDGET / 2^k (preprocess included). With --sweep: every render's
    /// budget (equal time at every setting).
    #[arg(
        long,
        value_name = "SECONDS",
        allow_negative_numbers = true,
        required_unless_present = "sweep"
    )]
    budget: Option<f64>,
    /// Rungs over a parameter instead of budgets, e.g. `--sweep
    /// photonmapper.global_photons=1000,4000,16000` (repeatable: lists of
    /// one method are zipped; every method must be swept).
    #[arg(long, value_name = "METHOD.NAME=V1,V2,...")]
    sweep: Vec<String>,
    /// Measure the error over pixels X0..X1, Y0..Y1 only (X1, Y1
    /// exclusive), e.g. to leave out fireflies no parameter changes.
    #[arg(long, value_name = "X0,Y0,X1,Y1")]
    crop: Option<String>,
    /// With --sweep: samples per pixel of each render (no time limit).
    #[arg(long, value_parser = cli::count, allow_negative_numbers = true, conflicts_with = "budget")]
    spp: Option<usize>,
    /// Reference image (.exr); without it one is rendered with `path`.
    #[arg(long)]
    reference: Option<PathBuf>,
    /// Wall time of the reference rendered without --reference (default: 8
    /// x --budget).
    #[arg(
        long,
        value_name = "SECONDS",
        conflicts_with = "reference",
        allow_negative_numbers = true
    )]
    reference_budget: Option<f64>,
    /// Renders per method and budget (different seeds); two or more split
    /// the error into bias² and variance.
    #[arg(long, default_value_t = 3, value_parser = cli::count, allow_negative_numbers = true)]
    seeds: usize,
    /// Number of budgets.
    #[arg(long, default_value_t = 5, value_parser = cli::count, allow_negative_numbers = true)]
    steps: usize,
    /// First seed.
    #[arg(long, default_value_t = 0, value_parser = cli::seed, allow_negative_numbers = true)]
    seed: u64,
    /// Output folder for converge.csv, converge.md, converge.png.
    #[arg(short, long, default_value = "converge-out")]
    output: PathBuf,
    /// Set a method's parameter, e.g. `-P photonmapper.gather_rays=16`.
    #[arg(short = 'P', value_name = "METHOD.NAME=VALUE")]
    params: Vec<String>,
    /// Intersection backend: embree or bvh.
    #[arg(long)]
    accel: Option<String>,
    /// No line per render on stderr.
    #[arg(long, short)]
    quiet: bool,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene to an image (.exr linear float, or .png sRGB).
    Render(Box<RenderArgs>),
    /// Compare an image with a reference: RMSE, relMSE, MAE, largest error, PSNR.
    Compare {
        /// The image to judge (.exr or .png).
        image: PathBuf,
        /// The reference (.exr or .png), of the same size.
        reference: PathBuf,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
        /// Write an error image: .png a false-colour map of the relative
        /// error (viridis, log scale 1e-3 to 1), .exr the raw per-pixel relMSE.
        #[arg(short, long, value_name = "ERRORIMAGE")]
        output: Option<PathBuf>,
    },
    /// Error against run time: each method at a ladder of time budgets and
    /// seeds, the error split into bias² and variance (CSV, Markdown, plot).
    Converge(Box<ConvergeArgs>),
    /// Fire the same rays at Embree and at the Rust BVH and count disagreements.
    Crosscheck {
        #[command(flatten)]
        scene: SceneArgs,
        /// Number of rays (1 to 2^32, within the memory).
        #[arg(long, default_value_t = 1_000_000, value_parser = cli::rays, allow_negative_numbers = true)]
        rays: usize,
        /// Seed of the ray generator.
        #[arg(long, default_value_t = 1, value_parser = cli::seed, allow_negative_numbers = true)]
        seed: u64,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Filter an image: lowpass, median, adaptive, splat, diffusion, bilateral.
    Filter {
        /// The image to filter (.exr or .png).
        input: PathBuf,
        /// The filtered image (.exr or .png).
        #[arg(short, long)]
        output: PathBuf,
        /// lowpass, median, adaptive, splat, diffusion or bilateral.
        #[arg(long)]
        method: String,
        /// Albedo AOV (`render --aov albedo`); with --normal and --depth.
        #[arg(long)]
        albedo: Option<PathBuf>,
        /// Normal AOV (`render --aov normal`).
        #[arg(long)]
        normal: Option<PathBuf>,
        /// Depth AOV (`render --aov depth`).
        #[arg(long)]
        depth: Option<PathBuf>,
    },
    /// Merge part files (`render --part I/N`) into one image; refuses parts
    /// of different renders, duplicated and (by default) missing ranges.
    Merge {
        /// The part files (.exr), in any order.
        #[arg(required = true)]
        parts: Vec<PathBuf>,
        /// The merged image: .exr (itself a part file, viewable RGB) or .png.
        #[arg(short, long)]
        output: PathBuf,
        /// Merge the parts that are there when ranges are missing (each
        /// pixel is the mean of the samples it has).
        #[arg(long)]
        allow_missing: bool,
        /// Exposure in stops for PNG output.
        #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
        exposure: f32,
    },
    /// Describe a scene: shapes, triangles, emitters, BSDFs, bounds.
    Info {
        #[command(flatten)]
        scene: SceneArgs,
    },
}

fn parse_defines(d: &[String]) -> Result<Vec<(String, String)>, String> {
    cli::assignments("-D", d)
}

fn load(args: &SceneArgs) -> Result<Scene, String> {
    let defines = parse_defines(&args.defines)?;
    let scene = load_scene(&args.scene, &defines).map_err(|e| e.to_string())?;
    accel::check_point("the camera", scene.camera.to_world.w_axis.truncate())
        .map_err(|e| format!("{}: {e}", args.scene.display()))?;
    Ok(scene)
}

fn thread_pool(threads: Option<usize>) -> Result<rayon::ThreadPool, String> {
    let mut b = rayon::ThreadPoolBuilder::new();
    if let Some(n) = threads {
        if n == 0 {
            return Err("--threads must be at least 1".into());
        }
        b = b.num_threads(n);
    }
    b.build()
        .map_err(|e| format!("could not start the worker threads: {e}"))
}

fn default_output(scene: &Path) -> PathBuf {
    let stem = scene
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "render".into());
    PathBuf::from(format!("{stem}.exr"))
}

/// `<stem>.<aov>.exr` beside the output image.
fn aov_path(output: &Path, aov: Aov) -> PathBuf {
    let stem = output
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "render".into());
    output.with_file_name(format!("{stem}.{}.exr", aov.name()))
}

fn positive_seconds(flag: &str, v: f64) -> Result<f64, String> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(format!("{flag} must be a positive number, got {v}"))
    }
}

/// The rules of --part and --resume that need no scene.
fn parts_flags_check(
    a: &RenderArgs,
    output: &Path,
    part: bool,
    guided_filter: bool,
) -> Result<(), String> {
    let p = &a.parts;
    if part && caustica::film::ImageFormat::from_path(output)? != caustica::film::ImageFormat::Exr {
        return Err(format!(
            "{}: a part is written as a part file: the output must end in .exr",
            output.display()
        ));
    }
    if part && (a.filter.is_some() || !a.aov.is_empty()) {
        return Err("--filter and --aov apply to the merged image, not to a part".into());
    }
    if p.resume.is_some() && (guided_filter || !a.aov.is_empty()) {
        return Err(
            "--aov (and filters guided by AOVs) cannot be resumed: the AOVs of the \
                    samples before the interruption are not kept"
                .into(),
        );
    }
    if (part || p.resume.is_some()) && a.time.is_some() && a.spp.is_none() {
        return Err(
            "--time with --part or --resume needs --spp: the total that the sample ranges divide"
                .into(),
        );
    }
    Ok(())
}

fn cmd_render(a: RenderArgs) -> Result<(), String> {
    // `--time` bounds the whole run from here: loading, preprocessing,
    // rendering and writing.
    let run_start = Instant::now();
    let args = &a.scene;
    let output = a
        .output
        .clone()
        .unwrap_or_else(|| default_output(&args.scene));
    // Fail on bad flags and a bad output name before any work is done.
    caustica::film::ImageFormat::from_path(&output)?;
    cli::check_writable(&output, "-o")?;
    if let Some(r) = &a.report {
        cli::check_writable(r, "--report")?;
    }
    let aovs = Aov::parse_list(&a.aov)?;
    let filter = a.filter.as_deref().map(filter::Method::parse).transpose()?;
    let part = a.parts.part.as_deref().map(parts::parse_part).transpose()?;
    let stateful = part.is_some() || a.parts.resume.is_some();
    parts_flags_check(
        &a,
        &output,
        part.is_some(),
        filter.is_some_and(|m| m.uses_guide()),
    )?;
    let mut render_aovs = aovs.clone();
    if filter.is_some_and(|m| m.uses_guide()) {
        render_aovs.extend(filter::GUIDE_AOVS);
        render_aovs.sort();
        render_aovs.dedup();
    }
    let time_limit = match a.time {
        Some(t) => Some(Duration::from_secs_f64(
            positive_seconds("--time", t)?.min(1e9),
        )),
        None => None,
    };
    if let Some(t) = a.adaptive {
        positive_seconds("--adaptive", t)
            .map_err(|_| format!("--adaptive must be a positive number, got {t}"))?;
    }
    if let Some(e) = a.target_error {
        if !(e.is_finite() && e > 0.0) {
            return Err(format!(
                "--target-error must be a positive relMSE (e.g. 0.001), got {e}"
            ));
        }
        if stateful {
            return Err("--target-error cannot be split into parts or resumed (each part would stop on its own estimate)".into());
        }
    }
    let mut scene = load(args)?;
    if let Some(name) = a.integrator {
        if name != scene.integrator.kind {
            scene.integrator.kind = name;
            scene.integrator.props = Default::default();
            scene.integrator.nested = None;
        }
    }
    cli::apply_params(&mut scene.integrator, &a.params)?;
    if let Some(name) = a.sampler {
        if name != scene.sampler.kind {
            scene.sampler.kind = name;
            scene.sampler.props = Default::default();
        }
    }
    let nominal = a.spp.unwrap_or(scene.sampler.sample_count);
    if nominal == 0 {
        return Err("--spp must be at least 1".into());
    }
    let setup = sampling::setup_from_spec(&scene.sampler, a.seed, nominal)?;
    let pattern = setup.config.sample_count();
    if pattern != nominal && !a.quiet {
        eprintln!(
            "warning: sampler '{}' needs {}; {nominal} samples per pixel rounded up to {pattern}",
            setup.name,
            match setup.name.as_str() {
                "stratified" => "a square sample count",
                "ldsampler" => "a square power of two as sample count",
                _ => "an m x k grid with m = floor(sqrt(n))",
            }
        );
    }
    // With a time budget --spp is an upper bound, and without it there is
    // none; the stratified patterns keep the nominal size.
    let max_spp = match (time_limit.is_some() || a.target_error.is_some(), a.spp) {
        (true, None) => u32::MAX,
        _ => pattern,
    };
    let adaptive = a.adaptive.or(setup.adaptive_threshold).map(|t| Adaptive {
        threshold: t,
        min_samples: setup
            .adaptive_min_samples
            .unwrap_or_else(|| Adaptive::default_min_samples(pattern)),
    });
    if stateful {
        parts::check_splittable(&scene.integrator.kind)?;
    }
    // `sppm` renders its own passes, every pixel in every photon pass.
    if scene.integrator.kind == "sppm" {
        if a.adaptive.is_some() {
            return Err("--adaptive does not apply to sppm: every pixel takes part in every photon pass (use --time or --spp for the number of passes)".into());
        }
        if a.target_error.is_some() {
            return Err("--target-error does not apply to sppm: most of its error is a bias that shrinks with the passes, which the half-image noise estimate cannot see (use --time)".into());
        }
        if setup.adaptive_threshold.is_some() && !a.quiet {
            eprintln!("warning: the sampler's adaptive_threshold is ignored by sppm (every pixel takes part in every photon pass)");
        }
    }
    if stateful && adaptive.is_some() {
        return Err(
            "adaptive sampling cannot be split into parts or resumed (pixels stop at \
                    different counts, so sample ranges do not add up): drop --adaptive and the \
                    sampler's adaptive_threshold"
                .into(),
        );
    }
    let defines = parse_defines(&args.defines)?;
    let digest = std::sync::OnceLock::new();
    let digest = || {
        digest
            .get_or_init(|| parts::digest::scene_digest(&scene, Some(&args.scene), &defines))
            .clone()
    };
    let part_info = || parts::PartInfo {
        version: env!("CARGO_PKG_VERSION").to_string(),
        scene: args.scene.display().to_string(),
        digest: digest(),
        integrator: format!("{:?}", scene.integrator),
        sampler: format!("{:?}", setup.config),
        seed: a.seed,
        width: scene.film.width,
        height: scene.film.height,
        spp: max_spp,
        ranges: Vec::new(),
        part: part.map_or("whole".into(), |(i, n)| format!("{i}/{n}")),
    };
    let pre_key = || parts::preprocess::Key {
        digest: digest(),
        integrator: format!("{:?}", scene.integrator),
        seed: a.seed,
    };
    cli::check_film_memory(
        &scene,
        adaptive.is_some(),
        render_aovs.len(),
        filter.is_some(),
    )?;
    let mut integ = integrators::create(&scene.integrator)?;
    let backend = match a.accel {
        Some(x) => Backend::parse(&x)?,
        None => Backend::default_available(),
    };
    let pool = thread_pool(args.threads)?;
    // SIGINT/SIGTERM stop every phase; a second one ends the process.
    cancel::install()?;
    let quiet = a.quiet;
    pool.install(|| {
        let t = Instant::now();
        let acc = accel::build_for_scene(backend, &scene)?;
        let build_time = t.elapsed();
        let lights = Lights::new(&scene);
        let ctx = Context {
            scene: &scene,
            accel: acc.as_ref(),
            lights: &lights,
        };
        let mut log = Vec::new();
        let tp = Instant::now();
        // Time kept back from the budget for writing the image (and the
        // filter), measured as a few ms for 256² EXR; 2% of the budget, at
        // least 20 ms.
        let write_reserve = time_limit.map(|t| (t / 50).max(Duration::from_millis(20)));
        let deadline = time_limit.map(|t| run_start + t.saturating_sub(write_reserve.unwrap_or_default()));
        // Parts must agree on what the preprocess builds and chooses, which a
        // pilot timed against the budget would not: under --part or --resume
        // the preprocess keeps the scene's parameters and only the render is
        // bounded by --time.
        if stateful && deadline.is_some() {
            log.push("--time with --part/--resume: the preprocess keeps the scene's parameters (a pilot timed against the budget could choose differently in each part); the budget bounds the render".into());
            integ.set_deadline(None);
        } else {
            integ.set_deadline(deadline);
        }
        integ.set_target_error(a.target_error);
        match &a.parts.load_preprocess {
            Some(f) => {
                let payload = parts::preprocess::load(f, &pre_key())?;
                integ
                    .load_preprocess(&ctx, &payload, &mut log)
                    .map_err(|e| format!("{}: refused: {e}", f.display()))?;
                log.push(format!("preprocessing loaded from {}", f.display()));
            }
            None => {
                if let Err(e) = integ.preprocess(&ctx, a.seed, &mut log) {
                    return Err(if cancel::cancelled() {
                        interrupted_message(&output, "during the preprocess (photon tracing, cache fill)")
                    } else {
                        e
                    });
                }
            }
        }
        // Scene analysis: what the integrator leaves out of the scene's media.
        log.extend(caustica::integrators::media_notes(integ.as_ref(), &scene.media));
        if let Some(f) = &a.parts.save_preprocess {
            let payload = integ.save_preprocess().ok_or_else(|| {
                format!(
                    "--save-preprocess: integrator '{}' builds nothing before rendering",
                    integ.name()
                )
            })?;
            parts::preprocess::save(f, &pre_key(), &payload)?;
            log.push(format!("preprocessing saved to {} ({} bytes)", f.display(), payload.len()));
        }
        let preprocess_time = tp.elapsed();
        // The render gets what is left (its first pass always completes).
        let time_limit = deadline.map(|d| d.saturating_duration_since(Instant::now()).max(Duration::from_millis(1)));
        if !quiet {
            for line in &log {
                eprintln!("{line}");
            }
        }
        let settings = RenderSettings {
            spp: max_spp,
            sampler: setup.config,
            progress: !quiet,
            adaptive,
            time_limit,
            aovs: render_aovs,
            pass_cap: None,
            target_error: a.target_error,
        };
        let (r, state) = if stateful {
            let plan = parts::cli::plan(part_info(), part, a.parts.resume.as_deref())?;
            let (r, info) = parts::cli::render_plan(&ctx, integ.as_ref(), &settings, plan, cancel::flag());
            (r, Some(info))
        } else {
            (render_with(&ctx, integ.as_ref(), &settings, cancel::flag()), None)
        };
        if r.cancelled && r.spp_done == 0 {
            return Err(interrupted_message(&output, "before the first pass completed"));
        }
        if part.is_some() {
            let info = state.clone().expect("stateful");
            if info.ranges.is_empty() {
                return Err(format!(
                    "stopped before a pass completed: {} not written",
                    output.display()
                ));
            }
            parts::cli::write_state(&output, info, r.film.clone())?;
            if !quiet {
                let st = state.as_ref().expect("stateful");
                eprintln!("{}: part {} holds samples {} of {}", output.display(), st.part, parts::format_ranges(&st.ranges), st.spp);
            }
        } else if parts::check_splittable(&scene.integrator.kind).is_ok()
            && (r.cancelled
                || state
                    .as_ref()
                    .is_some_and(|st| parts::range_len(&st.ranges) < max_spp as u64))
        {
            // An interrupted render leaves its state for --resume.
            let mut info = state.clone().unwrap_or_else(part_info);
            if info.ranges.is_empty() && r.spp_done > 0 {
                info.ranges = vec![(0, r.spp_done)];
            }
            if !info.ranges.is_empty() {
                let p = parts::cli::partial_path(&output);
                parts::cli::write_state(&p, info, r.film.clone())?;
                eprintln!("{}: the state of the completed passes; continue with --resume {}", p.display(), p.display());
            }
        }
        let mut image = r.film.image();
        let tf = Instant::now();
        if let Some(m) = filter {
            image = filter::apply(m, &image, filter::Guide::from_aovs(&r.aovs).as_ref())?;
        }
        let filter_ms = tf.elapsed().as_secs_f64() * 1e3;
        let tw = Instant::now();
        if part.is_none() {
            write_film(&image, &r.film, &output, a.exposure, quiet)?;
        }
        let write_time = tw.elapsed();
        let total = run_start.elapsed().as_secs_f64().max(1e-9);
        let setup_time = (tp - run_start).as_secs_f64();
        let phases = [
            ("setup", setup_time),
            ("preprocess", preprocess_time.as_secs_f64()),
            ("render", r.elapsed.as_secs_f64()),
            ("filter", filter_ms / 1e3),
            ("write", write_time.as_secs_f64()),
        ];
        let phase_line = phases
            .iter()
            .map(|(n, t)| format!("{n} {t:.2} s ({:.0}%)", 100.0 * t / total))
            .collect::<Vec<_>>()
            .join(", ");
        if let Some(path) = &a.report {
            let v = serde_json::json!({
                "scene": a.scene.scene.display().to_string(),
                "output": output.display().to_string(),
                "width": scene.film.width,
                "height": scene.film.height,
                "spp": r.spp_done,
                "seconds": r.elapsed_completed.as_secs_f64(),
                "preprocess_seconds": preprocess_time.as_secs_f64(),
                "wall_seconds": total,
                "time_budget_seconds": a.time,
                "target_error": r.error_estimate.as_ref().map(|e| serde_json::json!({
                    "target": e.target,
                    "estimated_relmse": e.variance + e.floor,
                    "variance": e.variance,
                    "floor": e.floor,
                    "floor_source": e.floor_source,
                    "reached": e.reached,
                })),
                "phases": phases.iter().map(|(n, t)| (n.to_string(), serde_json::json!({"seconds": t, "share": t / total}))).collect::<serde_json::Map<_, _>>(),
                "rays": r.stats.rays,
                "shadow_rays": r.stats.shadow_rays,
                "guarded": r.stats.guarded,
                "nonfinite": r.stats.nonfinite,
                "truncated_paths": r.stats.truncated,
                "log": log,
                "integrator": integ.report(),
                "maps": integ.report().get("maps").cloned().unwrap_or(serde_json::Value::Null),
            });
            caustica::film::output::write_file_atomically(path, serde_json::to_string_pretty(&v).unwrap_or_default().as_bytes())?;
        }
        for (aov, img) in r.aovs.iter().filter(|(x, _)| aovs.contains(x)) {
            write_image(img, &aov_path(&output, *aov), 0.0)?;
        }
        if !quiet {
            let secs = r.elapsed_completed.as_secs_f64().max(1e-9);
            let npix = scene.film.width as u64 * scene.film.height as u64;
            let rays = (r.stats.rays + r.stats.shadow_rays) as f64;
            let mut extra = String::new();
            if adaptive.is_some() {
                extra += &format!(
                    "; adaptive: mean {:.1} spp, {} of {npix} pixels converged",
                    r.samples as f64 / npix.max(1) as f64,
                    r.converged
                );
            }
            if let Some(t) = a.time {
                extra += &format!(
                    "; time budget {t:.2} s: {} spp reached in the {:.2} s left for rendering{}",
                    r.spp_done,
                    time_limit.unwrap_or_default().as_secs_f64(),
                    if r.timed_out {
                        " (the pass running at the deadline was dropped)"
                    } else {
                        ""
                    }
                );
            }
            if let Some(e) = &r.error_estimate {
                extra += &format!(
                    "; target relMSE {:.3e}: estimated {:.3e} (noise {:.3e} from the half images + floor {:.3e}: {}){}",
                    e.target,
                    e.variance + e.floor,
                    e.variance,
                    e.floor,
                    e.floor_source,
                    if e.reached { "" } else { ", not reached" }
                );
            } else if a.target_error.is_some() {
                extra += "; target relMSE: no estimate (fewer than 2 samples per pixel)";
            }
            if let Some(m) = filter {
                extra += &format!("; filtered with {} in {filter_ms:.1} ms", m.name());
            }
            extra += &format!("; wall {total:.2} s: {phase_line}");
            for aov in &aovs {
                extra += &format!("; wrote {}", aov_path(&output, *aov).display());
            }
            eprintln!(
                "{}: {}x{} at {} spp ({} sampler) with {} on {} ({} threads, build {:.1} ms) in {:.2} s: \
                 {:.2} Msamples/s, {:.2} Mrays/s ({} rays, {} shadow rays); \
                 {} light samples guarded, {} non-finite samples dropped, {} paths truncated{extra}{}",
                output.display(),
                scene.film.width,
                scene.film.height,
                r.spp_done,
                setup.name,
                integ.name(),
                acc.name(),
                rayon::current_num_threads(),
                build_time.as_secs_f64() * 1e3,
                secs,
                r.samples as f64 / secs / 1e6,
                rays / secs / 1e6,
                r.stats.rays,
                r.stats.shadow_rays,
                r.stats.guarded,
                r.stats.nonfinite,
                r.stats.truncated,
                if r.cancelled {
                    " — stopped early; the image holds the completed passes"
                } else {
                    ""
                }
            );
        }
        if r.cancelled {
            eprintln!(
                "interrupted by {}: wrote {} with the {} completed samples per pixel",
                cancel::name(cancel::signal().unwrap_or(cancel::SIGINT)),
                output.display(),
                r.spp_done
            );
        }
        Ok(())
    })
}

/// The error of a render stopped by a signal before anything was written.
fn interrupted_message(output: &Path, when: &str) -> String {
    format!(
        "interrupted by {} {when}: nothing written{}",
        cancel::name(cancel::signal().unwrap_or(cancel::SIGINT)),
        if output.exists() {
            format!(" ({} is left as it was)", output.display())
        } else {
            String::new()
        }
    )
}

fn cmd_compare(
    image: &Path,
    reference: &Path,
    json: bool,
    output: Option<PathBuf>,
) -> Result<(), String> {
    if let Some(o) = &output {
        caustica::film::ImageFormat::from_path(o)?;
        cli::check_writable(o, "-o")?;
    }
    let img = read_image(image)?;
    let reference_img = read_image(reference)?;

    let m = report::metrics(&img, &reference_img).map_err(|e| {
        format!(
            "cannot compare {} with {}: {e}",
            image.display(),
            reference.display()
        )
    })?;
    if m.compared == 0 {
        return Err(format!(
            "cannot compare {} with {}: no pixel is finite in both ({} of {} pixels of the image \
             and {} of the reference are NaN or infinite)",
            image.display(),
            reference.display(),
            m.nonfinite,
            img.pixels.len(),
            m.nonfinite_reference
        ));
    }
    if let Some(o) = &output {
        report::write_error_image(o, &img, &reference_img)?;
    }
    if json {
        println!("{}", m.to_json());
    } else {
        println!("image       {}", image.display());
        println!("reference   {}", reference.display());
        println!("{}", m.to_text());
        if let Some(o) = &output {
            println!("error image {}", o.display());
        }
    }
    Ok(())
}

fn cmd_converge(a: ConvergeArgs) -> Result<(), String> {
    let cfg = report::converge::Config {
        scene: a.scene.scene.clone(),
        defines: parse_defines(&a.scene.defines)?,
        methods: a.methods,
        params: a.params,
        budget: a.budget,
        sweep: a.sweep,
        crop: a.crop,
        spp: a.spp.map(|n| n.min(u32::MAX as usize) as u32),
        steps: a.steps,
        seeds: a.seeds,
        seed: a.seed,
        reference: a.reference,
        reference_budget: a.reference_budget,
        out_dir: a.output.clone(),
        backend: match a.accel {
            Some(x) => Backend::parse(&x)?,
            None => Backend::default_available(),
        },
        progress: !a.quiet,
    };
    cancel::install()?;
    let study = thread_pool(a.scene.threads)?
        .install(|| report::converge::run(&cfg))
        .map_err(|e| {
            if cancel::cancelled() {
                format!(
                    "interrupted by {}: the study stopped; nothing more written in {}",
                    cancel::name(cancel::signal().unwrap_or(cancel::SIGINT)),
                    a.output.display()
                )
            } else {
                e
            }
        })?;
    println!("{}\n", study.reference_text());
    print!("{}\n{}", study.table(), study.slopes_text());
    println!(
        "study took {:.1} s; wrote converge.csv, converge.md, converge.png in {}",
        study.total_seconds,
        a.output.display()
    );
    Ok(())
}

fn cmd_crosscheck(args: &SceneArgs, rays: usize, seed: u64, json: bool) -> Result<(), String> {
    let scene = load(args)?;
    let pool = thread_pool(args.threads)?;
    pool.install(|| {
        let geoms = scene.geometries();
        let t = Instant::now();
        let a = accel::build(Backend::Embree, &geoms)?;
        let ta = t.elapsed();
        let t = Instant::now();
        let b = accel::build(Backend::Bvh, &geoms)?;
        let tb = t.elapsed();
        caustica::memory::Need::new()
            .add(
                "test rays",
                rays as u64,
                std::mem::size_of::<crosscheck::TestRay>() as u64,
            )
            .check(&format!("crosscheck --rays {rays}"), "lower --rays")?;
        let test_rays = crosscheck::generate_rays(&scene, rays, seed);
        let rep = crosscheck::crosscheck(a.as_ref(), b.as_ref(), &test_rays, &scene);
        if json {
            let v = serde_json::json!({
                "rays": rep.rays,
                "hit_mismatches": rep.hit_mismatches,
                "id_mismatches": rep.id_mismatches,
                "max_rel_distance_diff": rep.max_rel_distance_diff,
                "ties": rep.ties,
                "boundary": rep.boundary,
                "self_hit_disagreements": rep.self_hit_disagreements,
                "max_rel_normal_diff": rep.max_rel_normal_diff,
                "self_hits_embree": rep.self_hits_a,
                "self_hits_bvh": rep.self_hits_b,
                "embree_mrays": rep.mrays_a,
                "bvh_mrays": rep.mrays_b,
                "batch_mismatches_embree": rep.batch_mismatches_a,
                "batch_mismatches_bvh": rep.batch_mismatches_b,
                "occluded_mismatches_embree": rep.occluded_mismatches_a,
                "occluded_mismatches_bvh": rep.occluded_mismatches_b,
                "embree_build_ms": ta.as_secs_f64() * 1e3,
                "bvh_build_ms": tb.as_secs_f64() * 1e3,
            });
            println!("{v}");
        } else {
            println!("rays                     {}", rep.rays);
            println!("hit/miss disagreements   {}", rep.hit_mismatches);
            println!(
                "id disagreements         {} (plus {} ties within {:e} relative)",
                rep.id_mismatches,
                rep.ties,
                crosscheck::TIE_TOLERANCE
            );
            println!(
                "boundary grazes          {} (hit or miss decided by rounding, see --help)",
                rep.boundary
            );
            println!(
                "max rel. distance diff   {:e} (across the surface: {:e})",
                rep.max_rel_distance_diff, rep.max_rel_normal_diff
            );
            println!("self-hit disagreements   {}", rep.self_hit_disagreements);
            println!(
                "batch vs one-ray diffs   {} / {} (embree / bvh; occlusion vs hit: {} / {})",
                rep.batch_mismatches_a,
                rep.batch_mismatches_b,
                rep.occluded_mismatches_a,
                rep.occluded_mismatches_b
            );
            println!(
                "self-hits embree / bvh   {} / {}",
                rep.self_hits_a, rep.self_hits_b
            );
            println!(
                "embree                   {:.2} Mrays/s (build {:.1} ms)",
                rep.mrays_a,
                ta.as_secs_f64() * 1e3
            );
            println!(
                "bvh                      {:.2} Mrays/s (build {:.1} ms)",
                rep.mrays_b,
                tb.as_secs_f64() * 1e3
            );
            for e in &rep.examples {
                println!("  {e}");
            }
        }
        Ok(())
    })
}

fn cmd_info(args: &SceneArgs) -> Result<(), String> {
    let defines = parse_defines(&args.defines)?;
    let (scene, textures) = caustica::scene::xml::load_scene_with_textures(&args.scene, &defines)
        .map_err(|e| e.to_string())?;
    accel::check_point("the camera", scene.camera.to_world.w_axis.truncate())
        .map_err(|e| format!("{}: {e}", args.scene.display()))?;
    // The integrator is made as `render` would make it, so info refuses what
    // render refuses.
    integrators::create(&scene.integrator)?;
    // And the sampler, for the same reason (seed and spp do not matter here).
    caustica::sampling::setup_from_spec(&scene.sampler, 0, scene.sampler.sample_count)?;
    print!("{}", cli::info::summary(&args.scene, &scene, &textures));
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => cmd_render(*args),
        Command::Compare {
            image,
            reference,
            json,
            output,
        } => cmd_compare(&image, &reference, json, output),
        Command::Converge(args) => cmd_converge(*args),
        Command::Crosscheck {
            scene,
            rays,
            seed,
            json,
        } => cmd_crosscheck(&scene, rays, seed, json),
        Command::Filter {
            input,
            output,
            method,
            albedo,
            normal,
            depth,
        } => cli::check_writable(&output, "-o").and_then(|()| {
            filter::cli::run(
                &input,
                &output,
                &method,
                filter::cli::GuidePaths {
                    albedo: albedo.as_deref(),
                    normal: normal.as_deref(),
                    depth: depth.as_deref(),
                },
            )
            .map(|line| eprintln!("{line}"))
        }),
        Command::Merge {
            parts,
            output,
            allow_missing,
            exposure,
        } => caustica::parts::cli::run_merge(&parts, &output, allow_missing, exposure)
            .map(|line| eprintln!("{line}")),
        Command::Info { scene } => cmd_info(&scene),
    };
    match result {
        // An interrupted command says so (above) and exits with 128 + the
        // signal's number, whether or not it wrote the completed passes.
        _ if cancel::cancelled() => {
            if let Err(e) = result {
                eprintln!("error: {e}");
            }
            ExitCode::from(cancel::exit_code())
        }
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e}");
            ExitCode::FAILURE
        }
    }
}

/// Write the image, and the integrator's extra film channels (`moment`,
/// `aov`) beside R, G, B when the output is EXR, as Mitsuba does.
fn write_film(
    image: &caustica::film::Image,
    film: &caustica::film::Film,
    output: &std::path::Path,
    exposure: f32,
    quiet: bool,
) -> Result<(), String> {
    let extra = film.extra_channels();
    let exr = caustica::film::ImageFormat::from_path(output)? == caustica::film::ImageFormat::Exr;
    if extra.is_empty() || !exr {
        if !extra.is_empty() && !quiet {
            eprintln!(
                "note: the integrator's {} extra channels are written only to an .exr output",
                extra.len()
            );
        }
        return write_image(image, output, exposure);
    }
    caustica::film::output::write_exr_channels(image, &extra, output)
}
