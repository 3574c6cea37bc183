//! `direct`: direct illumination by next-event estimation and BSDF sampling,
//! combined by multiple importance sampling.
//!
//! Parameters (Mitsuba 3's `direct`):
//! - `emitter_samples` (integer, default 1): light samples per shading point.
//! - `bsdf_samples` (integer, default 1): BSDF samples per shading point.
//! - `hide_emitters` (boolean, default false): emitters seen directly by the
//!   camera render black.
//!
//! With `n_e` light samples of density `p_e` and `n_b` BSDF samples of
//! density `p_b`, each sample is weighted by the power heuristic over the
//! sample counts, `w_e = (n_e p_e)^2 / ((n_e p_e)^2 + (n_b p_b)^2)` and
//! symmetrically (Veach 1997, eq. 9.13); delta lights and delta lobes have no
//! competing strategy and weight 1.

use glam::Vec3;

use super::{check_params, Context, Integrator, Stats};
use crate::geometry::Ray;
use crate::sampling::Sampler;
use crate::scene::light::{area_emission_at, NoSample};
use crate::scene::shape::surface_interaction;
use crate::scene::{bsdf, Emitter, Properties};

/// Direct illumination with MIS.
#[derive(Clone, Debug)]
pub struct Direct {
    /// `emitter_samples`: light samples per shading point.
    pub emitter_samples: u32,
    /// `bsdf_samples`: BSDF samples per shading point.
    pub bsdf_samples: u32,
    /// `hide_emitters`: emitters seen directly by the camera render black.
    pub hide_emitters: bool,
}

impl Direct {
    /// Build from Mitsuba's `direct` parameters.
    pub fn from_props(p: &Properties) -> Result<Direct, String> {
        check_params(
            "direct",
            p,
            &["emitter_samples", "bsdf_samples", "hide_emitters"],
        )?;
        let ne = p.integer("emitter_samples", 1)?;
        let nb = p.integer("bsdf_samples", 1)?;
        for (name, n) in [("emitter_samples", ne), ("bsdf_samples", nb)] {
            if !(0..=1024).contains(&n) {
                return Err(format!(
                    "integrator 'direct': {name} must be in 0..=1024, got {n}"
                ));
            }
        }
        if ne + nb == 0 {
            return Err(
                "integrator 'direct': emitter_samples and bsdf_samples cannot both be 0".into(),
            );
        }
        Ok(Direct {
            emitter_samples: ne as u32,
            bsdf_samples: nb as u32,
            hide_emitters: p.boolean("hide_emitters", false)?,
        })
    }
}

/// Power heuristic over sample counts.
fn mis(na: f32, pa: f32, nb: f32, pb: f32) -> f32 {
    let (a, b) = ((na * pa).powi(2), (nb * pb).powi(2));
    if !a.is_finite() {
        1.0
    } else if a + b > 0.0 {
        a / (a + b)
    } else {
        0.0
    }
}

impl Integrator for Direct {
    fn name(&self) -> &'static str {
        "direct"
    }

    fn li(&self, ctx: &Context, ray: &Ray, sampler: &mut Sampler, stats: &mut Stats) -> Vec3 {
        let scene = ctx.scene;
        stats.rays += 1;
        let Some(hit) = ctx.accel.intersect(ray) else {
            return if self.hide_emitters {
                Vec3::ZERO
            } else {
                ctx.lights.env_radiance(scene, ray.d.normalize())
            };
        };
        let si = hit.geom_id as usize;
        let shape = &scene.shapes[si];
        let it = surface_interaction(shape, si, ray, &hit);
        let mut l = Vec3::ZERO;
        if let (Some(e), false) = (shape.emitter, self.hide_emitters) {
            if let em @ Emitter::Area { .. } = &scene.emitters[e] {
                l += area_emission_at(em, &it);
            }
        }
        let b = &scene.bsdfs[shape.bsdf];
        let (ne, nb) = (self.emitter_samples as f32, self.bsdf_samples as f32);
        if bsdf::has_smooth(b) {
            for _ in 0..self.emitter_samples {
                let u_choice = sampler.next_1d();
                let u = sampler.next_2d();
                let u_extra = sampler.next_1d();
                let ls = match ctx.lights.sample(scene, &it, u_choice, u, u_extra) {
                    Ok(ls) => ls,
                    Err(NoSample::Guarded) => {
                        stats.guarded += 1;
                        continue;
                    }
                    Err(NoSample::Dark) => continue,
                };
                let f = bsdf::eval(b, &it, ls.wi);
                if f == Vec3::ZERO {
                    continue;
                }
                stats.shadow_rays += 1;
                if !ctx.accel.occluded(&ls.shadow) {
                    let w = if ls.delta {
                        1.0
                    } else {
                        mis(ne, ls.pdf, nb, bsdf::pdf(b, &it, ls.wi))
                    };
                    l += f * ls.weight * (w / ne);
                }
            }
        }
        for _ in 0..self.bsdf_samples {
            let u_lobe = sampler.next_1d();
            let u = sampler.next_2d();
            let Some(bs) = bsdf::sample(b, &it, u_lobe, u) else {
                continue;
            };
            if !(bs.pdf > 0.0) || !bs.weight.is_finite() {
                stats.guarded += 1;
                continue;
            }
            // Without light samples, or for a delta lobe, BSDF sampling is
            // the only strategy.
            let alone = bs.delta || self.emitter_samples == 0 || !bsdf::has_smooth(b);
            let r = it.point.spawn_ray(bs.wi);
            stats.rays += 1;
            match ctx.accel.intersect(&r) {
                None => {
                    let le = ctx.lights.env_radiance(scene, bs.wi);
                    if le != Vec3::ZERO {
                        let w = if alone {
                            1.0
                        } else {
                            mis(nb, bs.pdf, ne, ctx.lights.pdf_env(scene, bs.wi))
                        };
                        l += bs.weight * le * (w / nb);
                    }
                }
                Some(h) => {
                    let s2 = h.geom_id as usize;
                    let sh2 = &scene.shapes[s2];
                    let Some(e) = sh2.emitter else { continue };
                    let em @ Emitter::Area { .. } = &scene.emitters[e] else {
                        continue;
                    };
                    let it2 = surface_interaction(sh2, s2, &r, &h);
                    let le = area_emission_at(em, &it2);
                    if le == Vec3::ZERO {
                        continue;
                    }
                    let w = if alone {
                        1.0
                    } else {
                        mis(
                            nb,
                            bs.pdf,
                            ne,
                            ctx.lights.pdf_area(scene, e, &it.point, &it2.point),
                        )
                    };
                    l += bs.weight * le * (w / nb);
                }
            }
        }
        l
    }
}
