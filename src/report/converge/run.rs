//! Running a study: the reference, the time-budgeted renders interleaved
//! by seed, rung and method, and the rows of their error.

use std::time::{Duration, Instant};

use crate::accel;
use crate::film::output::write_file_atomically;
use crate::film::{read_image, write_image, Image};
use crate::integrators::{self, Context};
use crate::render::{render_with, RenderSettings};
use crate::sampling;
use crate::scene::light::Lights;
use crate::scene::{load_scene, IntegratorSpec, Scene};

use super::error::{budget_ladder, combine_halves, reference_noise, split_error};
use super::methods::{describe, method_specs, set_param, sweep_rungs, Rung};
use super::output::write_outputs;
use super::{Config, ReferenceInfo, Row, Study, REFERENCE_SEEDS};

/// Longest budget accepted, in seconds (about 31 years; `render --time`
/// caps at the same): beyond it `Duration::from_secs_f64` of the reference
/// budget (8 x `--budget`) or a deadline could overflow and panic.
const MAX_BUDGET_SECONDS: f64 = 1e9;

fn positive(flag: &str, v: f64) -> Result<f64, String> {
    if v.is_finite() && v > 0.0 && v <= MAX_BUDGET_SECONDS {
        Ok(v)
    } else {
        Err(format!(
            "{flag} must be a positive number of seconds, at most {MAX_BUDGET_SECONDS:e}, got {v}"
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
                let e = crate::report::metrics(&cropped(&s.image), &measured)?;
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
