//! `caustica render`: flags checked before any work, the scene loaded, the
//! preprocess run (or loaded), the image rendered within `--time`, filtered
//! and written with its AOVs, report and summary line.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use caustica::accel::{self, Backend};
use caustica::film::{write_image, Aov};
use caustica::integrators::{self, Context};
use caustica::render::{render_with, Adaptive, Allocation, RenderSettings};
use caustica::scene::light::Lights;
use caustica::{cancel, filter, parts, sampling};

use crate::RenderArgs;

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

/// `caustica render`.
pub fn run(a: RenderArgs) -> Result<(), String> {
    // `--time` bounds the whole run from here: loading, preprocessing,
    // rendering and writing.
    let run_start = Instant::now();
    let args = &a.scene;
    let output = a
        .output
        .clone()
        .unwrap_or_else(|| default_output(&args.scene));
    // Fail on bad flags and a bad output name before any work is done (a
    // folder first: "is a folder" says more than "unknown image format").
    super::check_writable(&output, "-o")?;
    caustica::film::ImageFormat::from_path(&output)?;
    let mut outputs = vec![("-o", output.clone())];
    if let Some(r) = &a.report {
        super::check_writable(r, "--report")?;
        outputs.push(("--report", r.clone()));
    }
    let aovs = Aov::parse_list(&a.aov)?;
    for aov in &aovs {
        let p = aov_path(&output, *aov);
        super::check_writable(&p, "--aov")?;
        outputs.push(("--aov", p));
    }
    if let Some(f) = &a.parts.save_preprocess {
        super::check_writable(f, "--save-preprocess")?;
        outputs.push(("--save-preprocess", f.clone()));
    }
    let named: Vec<(&str, &Path)> = outputs.iter().map(|(w, p)| (*w, p.as_path())).collect();
    super::check_distinct(&named)?;
    super::check_not_scene(&named, &args.scene)?;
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
    let load_start = Instant::now();
    let mut scene = super::load(args)?;
    // Reading the scene: XML, meshes, images, BSDF tables (a phase of its own).
    let load_time = load_start.elapsed().as_secs_f64();
    if let Some(name) = a.integrator {
        if name != scene.integrator.kind {
            scene.integrator.kind = name;
            scene.integrator.props = Default::default();
            scene.integrator.nested = None;
        }
    }
    super::apply_params(&mut scene.integrator, &a.params)?;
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
    let allocation = allocation_choice(
        a.allocation.as_deref(),
        a.time.is_some() || a.target_error.is_some(),
        &scene.integrator.kind,
        stateful,
        adaptive.is_some(),
    )?;
    let defines = super::parse_defines(&args.defines)?;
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
    super::check_film_memory(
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
    let pool = super::thread_pool(args.threads)?;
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
            allocation,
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
        if let Some(rep) = &r.allocation {
            log.push(rep.line());
            if !quiet {
                eprintln!("{}", rep.line());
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
        let setup_time = (tp - run_start).as_secs_f64() - load_time;
        let phases = [
            ("load", load_time),
            ("setup", setup_time.max(0.0)),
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
                "invalid_rays": acc.invalid_rays(),
                "truncated_paths": r.stats.truncated,
                "log": log,
                "allocation": r.allocation.as_ref().map(|x| serde_json::json!({
                    "used": x.used,
                    "note": x.note,
                    "uniform_spp": x.uniform_spp,
                    "passes": x.passes,
                    "spp_min": x.min,
                    "spp_median": x.median,
                    "spp_mean": x.mean,
                    "spp_max": x.max,
                    "pixels_at_cap": x.at_cap,
                    "pixels_at_floor": x.at_floor,
                })),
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
                 {} light samples guarded, {} non-finite samples dropped, {} invalid rays, {} paths truncated{extra}{}",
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
                acc.invalid_rays(),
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

/// Integrators whose render under `--time` / `--target-error` allocates
/// camera samples by variance unless `--allocation` says otherwise: the
/// photon methods, whose parameters already choose themselves from the
/// budget (see BENCHMARKS.md, branch `budgetspp`, for the numbers behind
/// this list).
const ALLOCATED_BY_DEFAULT: &[&str] = &["irrcache", "photonmapper"];

/// `--allocation`, or its default (see [`ALLOCATED_BY_DEFAULT`]).
fn allocation_choice(
    flag: Option<&str>,
    budget: bool,
    kind: &str,
    stateful: bool,
    adaptive: bool,
) -> Result<Allocation, String> {
    match flag {
        Some(x) => {
            let al = Allocation::parse(x)?;
            if al == Allocation::Variance && stateful {
                return Err("--allocation variance cannot be split into parts or resumed (pixels take different counts, so sample ranges do not add up)".into());
            }
            if al == Allocation::Variance && adaptive {
                return Err("--allocation variance and adaptive sampling both choose the samples per pixel: drop one (--adaptive, the sampler's adaptive_threshold)".into());
            }
            Ok(al)
        }
        None if budget && !stateful && !adaptive && ALLOCATED_BY_DEFAULT.contains(&kind) => {
            Ok(Allocation::Variance)
        }
        None => Ok(Allocation::Uniform),
    }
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
