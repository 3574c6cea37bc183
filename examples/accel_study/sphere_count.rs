//! `SPHERE_COUNT=1`: where analytic spheres stop paying (part of
//! `examples/accel_study.rs`).

use super::*;

/// One pass of [`sphere_count`]'s queries: `rays` through
/// [`Accel::intersect_batch`] and `shadows` through
/// [`Accel::occluded_batch`], 256 at a time; the number of hits and of
/// blocked shadow rays. Not inlined, so that `valgrind --tool=callgrind
/// --toggle-collect='*sphere_count_queries*'` counts these alone.
#[inline(never)]
fn sphere_count_queries(s: &dyn Accel, rays: &[Ray], shadows: &[Ray]) -> (usize, usize) {
    let (mut hits, mut occ) = ([None; 256], [false; 256]);
    let (mut nh, mut no) = (0, 0);
    for c in rays.chunks(256) {
        s.intersect_batch(c, &mut hits[..c.len()]);
        nh += hits[..c.len()].iter().filter(|h| h.is_some()).count();
    }
    for c in shadows.chunks(256) {
        s.occluded_batch(c, &mut occ[..c.len()]);
        no += occ[..c.len()].iter().filter(|&&o| o).count();
    }
    (nh, no)
}

/// `SPHERE_COUNT=1`: where analytic spheres stop paying. The glass box's
/// room (`scenes/cornell-both-maps.xml` without its spheres) with `N`
/// spheres of radius 0.12 on a jittered grid inside it (`NS`, default
/// `1,2,4,8,16,32,64`), built with the spheres analytic and in Embree
/// (`MODE=analytic|embree`, default both); `RAYS` (default 20,000)
/// closest-hit rays from uniform points in the room in uniform directions
/// and as many shadow rays from them to uniform points of the light,
/// through the batch methods ([`sphere_count_queries`]). Prints wall
/// Mrays/s (interleaved, `REPS`, default 5, median) and, under callgrind
/// with `--toggle-collect='*sphere_count_queries*'`, the instruction count
/// is per N and mode (run one `NS`/`MODE` pair per process, `REPS=1`).
pub(super) fn sphere_count() {
    use caustica::accel::embree::{EmbreeScene, EmbreeTuning};
    let env = |k: &str, d: usize| {
        std::env::var(k)
            .ok()
            .and_then(|s| s.parse().ok())
            .unwrap_or(d)
    };
    let (n_rays, reps) = (env("RAYS", 20_000), env("REPS", 5));
    let ns: Vec<usize> = std::env::var("NS")
        .unwrap_or_else(|_| "1,2,4,8,16,32,64".into())
        .split(',')
        .filter_map(|s| s.trim().parse().ok())
        .collect();
    let mode = std::env::var("MODE").unwrap_or_default();
    let scene =
        caustica::scene::load_scene(std::path::Path::new("scenes/cornell-both-maps.xml"), &[])
            .expect("scenes/cornell-both-maps.xml");
    let room: Vec<&Geometry> = scene
        .geometries()
        .into_iter()
        .filter(|g| !matches!(g, Geometry::Sphere { .. }))
        .collect();
    let mut sm = Sampler::new(77, 0, 0);
    let mut in_room = || Vec3::new(sm.next_1d(), sm.next_1d(), sm.next_1d()) * 1.9 - 0.95;
    let rays: Vec<Ray> = (0..n_rays)
        .map(|i| {
            let mut s = Sampler::new(78, i as u64, 0);
            Ray::new(in_room(), warp::square_to_uniform_sphere(s.next_2d()))
        })
        .collect();
    let shadows: Vec<Ray> = rays
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let mut s = Sampler::new(79, i as u64, 0);
            let p = Vec3::new(0.5 * s.next_1d() - 0.25, 0.99, 0.4 * s.next_1d() - 0.2);
            let mut sh = Ray::new(r.o, p - r.o);
            sh.tmax = 1.0 - 1e-3;
            sh
        })
        .collect();
    println!(
        "| spheres | mode | hits | shadow rays blocked | Mrays/s 1 thread (median of {reps}) |"
    );
    println!("|---|---|---|---|---|");
    for &n in &ns {
        // A jittered k x k x k grid, the first n cells.
        let k = (n as f64).cbrt().ceil() as usize;
        let mut sj = Sampler::new(80, n as u64, 0);
        let balls: Vec<Geometry> = (0..n)
            .map(|i| {
                let cell = Vec3::new((i % k) as f32, ((i / k) % k) as f32, (i / (k * k)) as f32);
                let j = Vec3::new(sj.next_1d(), sj.next_1d(), sj.next_1d());
                Geometry::Sphere {
                    center: (cell + 0.25 + 0.5 * j) / k as f32 * 1.7 - 0.85,
                    radius: 0.12,
                }
            })
            .collect();
        let mut geoms = room.clone();
        geoms.extend(balls.iter());
        let modes: Vec<(&str, usize)> = [("analytic", usize::MAX), ("embree", 0)]
            .into_iter()
            .filter(|(m, _)| mode.is_empty() || mode == *m)
            .collect();
        let scenes: Vec<(&str, EmbreeScene)> = modes
            .iter()
            .map(|&(m, max)| {
                let tuning = EmbreeTuning {
                    quality: caustica::accel::embree::default_quality(&geoms),
                    analytic_spheres_max: max,
                    ..EmbreeTuning::default()
                };
                (
                    m,
                    EmbreeScene::build_tuned(&geoms, &tuning).expect("embree"),
                )
            })
            .collect();
        let mut rates = vec![Vec::new(); scenes.len()];
        let mut counts = vec![(0, 0); scenes.len()];
        for _ in 0..reps {
            for (k, (_, s)) in scenes.iter().enumerate() {
                let t0 = Instant::now();
                counts[k] = sphere_count_queries(s, &rays, &shadows);
                rates[k].push(2.0 * n_rays as f64 / t0.elapsed().as_secs_f64() / 1e6);
            }
        }
        for (k, (m, _)) in scenes.iter().enumerate() {
            println!(
                "| {n} | {m} | {} | {} | {:.2} |",
                counts[k].0,
                counts[k].1,
                median(rates[k].clone())
            );
        }
    }
}
