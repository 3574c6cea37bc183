//! `caustica crosscheck`: the same rays fired at Embree and at the Rust BVH,
//! disagreements counted.

use std::time::Instant;

use caustica::accel::{self, crosscheck, Backend};

use crate::cli::outln;
use crate::SceneArgs;

/// `caustica crosscheck`.
pub fn run(args: &SceneArgs, rays: usize, seed: u64, json: bool) -> Result<(), String> {
    let scene = super::load(args)?;
    let pool = super::thread_pool(args.threads)?;
    pool.install(|| {
        let geoms = scene.geometries();
        let t = Instant::now();
        let a = accel::build_with(
            Backend::Embree,
            &geoms,
            scene.embree_use_robust_intersections,
        )?;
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
                "invalid_answers_embree": rep.invalid_answers_a,
                "invalid_answers_bvh": rep.invalid_answers_b,
                "embree_build_ms": ta.as_secs_f64() * 1e3,
                "bvh_build_ms": tb.as_secs_f64() * 1e3,
            });
            outln!("{v}");
        } else {
            outln!("rays                     {}", rep.rays);
            outln!("hit/miss disagreements   {}", rep.hit_mismatches);
            outln!(
                "id disagreements         {} (plus {} ties within {:e} relative)",
                rep.id_mismatches,
                rep.ties,
                crosscheck::TIE_TOLERANCE
            );
            outln!(
                "boundary grazes          {} (hit or miss decided by rounding, see --help)",
                rep.boundary
            );
            outln!(
                "max rel. distance diff   {:e} (across the surface: {:e})",
                rep.max_rel_distance_diff, rep.max_rel_normal_diff
            );
            outln!("self-hit disagreements   {}", rep.self_hit_disagreements);
            outln!(
                "batch vs one-ray diffs   {} / {} (embree / bvh; occlusion vs hit: {} / {})",
                rep.batch_mismatches_a,
                rep.batch_mismatches_b,
                rep.occluded_mismatches_a,
                rep.occluded_mismatches_b
            );
            outln!(
                "invalid-ray answers      {} / {} (embree / bvh; spoiled rays not a miss, or not counted)",
                rep.invalid_answers_a, rep.invalid_answers_b
            );
            outln!(
                "self-hits embree / bvh   {} / {}",
                rep.self_hits_a, rep.self_hits_b
            );
            outln!(
                "embree                   {:.2} Mrays/s (build {:.1} ms)",
                rep.mrays_a,
                ta.as_secs_f64() * 1e3
            );
            outln!(
                "bvh                      {:.2} Mrays/s (build {:.1} ms)",
                rep.mrays_b,
                tb.as_secs_f64() * 1e3
            );
            for e in &rep.examples {
                outln!("  {e}");
            }
        }
        Ok(())
    })
}
