//! The `caustica` command line: render, compare, converge, crosscheck, filter,
//! info.

//!
//! This file holds the flags; each subcommand's body is in `cli/`.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Args, Parser, Subcommand};

use caustica::{cancel, filter};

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
    /// How a pass's camera samples are spread over the pixels: `uniform`
    /// (every pixel the same) or `variance` (after 16 spp, in proportion to
    /// each pixel's estimated sqrt(weighted variance); box filter only).
    /// Default: variance for irrcache and photonmapper under --time or
    /// --target-error, else uniform. With variance, --spp bounds the mean
    /// samples per pixel (a pixel may take up to 32x the mean).
    #[arg(long, value_name = "uniform|variance")]
    allocation: Option<String>,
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

fn main() -> ExitCode {
    // A write past the file-size limit (`ulimit -f`) fails with EFBIG, which
    // the writers report and clean up after (no half-written temporary
    // file), instead of SIGXFSZ's default action ending the process
    // mid-write. Any handler does that; this one only sets a flag no one
    // reads.
    #[cfg(unix)]
    let _ = signal_hook::flag::register(
        signal_hook::consts::SIGXFSZ,
        std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false)),
    );
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Render(args) => cli::render::run(*args),
        Command::Compare {
            image,
            reference,
            json,
            output,
        } => cli::compare::run(&image, &reference, json, output),
        Command::Converge(args) => cli::converge::run(*args),
        Command::Crosscheck {
            scene,
            rays,
            seed,
            json,
        } => cli::crosscheck::run(&scene, rays, seed, json),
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
        Command::Info { scene } => cli::info::run(&scene),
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
