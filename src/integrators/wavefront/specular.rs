//! The wavefront's vertex at a sphere with a smooth `dielectric` or
//! `conductor` of constant reflectances (the glass and mirror balls of the
//! caustic scenes), one lane at a time: what `Path::vertex` computes there,
//! without what a delta BSDF does not read.
//!
//! At such a hit the scalar vertex builds the full `Interaction` (the uv by
//! two inverse trigonometric calls, the tangents), looks for emission (a
//! sphere is never an emitter inside the wavefront's subset: its emitters
//! are all on triangle meshes), draws and drops the light sample's 2D
//! sample ([`crate::scene::bsdf::has_smooth`] is false) and the direction's
//! (a delta lobe reads only the lobe choice), and samples the BSDF through
//! the general dispatch. A delta lobe needs only the point, its error bound
//! and the normal (pbrt-v4 §6.8.5: the hit reprojected onto the sphere), the
//! cosine of `wo` with the normal and the Fresnel term of that cosine
//! (Hecht eq. 4.42-4.43 for the dielectric, Moeller for the conductor:
//! [`fresnel`]). [`SmoothSphere::vertex`] computes exactly the expressions
//! of `shape::local_geometry`'s sphere arm, `bsdf::sample_plain` with
//! `Dielectric::sample` or `Conductor::sample`, and `Path::vertex`'s
//! throughput update, spawn and Russian roulette, in the same order, so a
//! path is the same bits either way (tested against `Path::vertex` below),
//! and it moves the sampler over the same dimensions (the skipped ones by
//! [`Sampler::skip`]). As in `Path::vertex`, a delta bounce leaves
//! `prev_pdf` infinite, so emission found by the next ray gets MIS weight 1
//! (Veach 1997 §9.2: light sampling could not have produced it).
//!
//! The same specialisation as the photon pass's sphere bounce
//! (`photon::bounce::scatter_smooth_sphere`), for radiance (the refraction's
//! `1 / eta^2` kept, `eta^2` into the roulette's `eta_scale`).

use glam::Vec3;

use super::kernel::Params;
use crate::geometry::{gamma, Frame, Hit, SurfacePoint};
use crate::integrators::path::{PathVertex, Q_MAX, SAFETY_DEPTH};
use crate::integrators::Stats;
use crate::sampling::Sampler;
use crate::scene::bsdf::{self, fresnel};
use crate::scene::texture::Texture;
use crate::scene::{Bsdf, Geometry, Shape, Spectrum};

/// The delta lobes [`SmoothSphere::vertex`] samples, with their constant
/// reflectances (a textured one takes the scalar per-vertex code).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SmoothLobe {
    /// `dielectric`: relative index `int_ior / ext_ior`,
    /// `specular_reflectance`, `specular_transmittance`.
    Dielectric {
        /// Relative index.
        eta: f32,
        /// `specular_reflectance`.
        r: Spectrum,
        /// `specular_transmittance`.
        t: Spectrum,
    },
    /// `conductor` with `eta = 0, k = 1` (Mitsuba's `material = "none"`):
    /// [`fresnel::conductor`] is exactly 1 at every angle there (`a = 0`,
    /// so `R_s` and `R_p` are a sum over itself), so the weight is
    /// `specular_reflectance` itself, bit for bit, without the call.
    Mirror {
        /// `specular_reflectance`.
        r: Spectrum,
    },
    /// `conductor`: complex index `eta + i k`, `specular_reflectance`.
    Conductor {
        /// Real part of the index.
        eta: Spectrum,
        /// Imaginary part of the index.
        k: Spectrum,
        /// `specular_reflectance`.
        r: Spectrum,
    },
}

/// A sphere whose hits [`SmoothSphere::vertex`] shades.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmoothSphere {
    /// Centre.
    pub center: Vec3,
    /// Radius.
    pub radius: f32,
    /// `flip_normals`: the normal points inwards.
    pub flip: bool,
    /// The BSDF's delta lobe.
    pub lobe: SmoothLobe,
}

impl SmoothSphere {
    /// `shape` with BSDF `b`, if it is a sphere that emits nothing with a
    /// smooth `dielectric` or `conductor` whose reflectances are constants.
    pub fn of(shape: &Shape, b: &Bsdf) -> Option<SmoothSphere> {
        let Geometry::Sphere { center, radius } = shape.geometry else {
            return None;
        };
        if shape.emitter.is_some() {
            return None;
        }
        let lobe = match b {
            Bsdf::Dielectric(d) => match (&d.specular_reflectance, &d.specular_transmittance) {
                (Texture::Constant(r), Texture::Constant(t)) => SmoothLobe::Dielectric {
                    eta: d.eta,
                    r: *r,
                    t: *t,
                },
                _ => return None,
            },
            Bsdf::Conductor(c) => match &c.specular_reflectance {
                Texture::Constant(r) if c.eta == Vec3::ZERO && c.k == Vec3::ONE => {
                    SmoothLobe::Mirror { r: *r }
                }
                Texture::Constant(r) => SmoothLobe::Conductor {
                    eta: c.eta,
                    k: c.k,
                    r: *r,
                },
                _ => return None,
            },
            _ => return None,
        };
        Some(SmoothSphere {
            center,
            radius,
            flip: shape.flip_normals,
            lobe,
        })
    }

    /// `Path::vertex` at `hit` on this sphere (on `v.ray`): no emission, no
    /// light sample, the delta lobe sampled with the lobe choice drawn from
    /// `sampler`, the throughput, `eta^2`, the MIS state and the ray
    /// updated, Russian roulette from `params.rr_depth`. `true` if the path
    /// goes on along `v.ray`; the same decisions, draws, counters and bits
    /// as `Path::vertex` (which also never gives a shadow ray here).
    #[inline]
    pub fn vertex(
        &self,
        params: &Params,
        v: &mut PathVertex,
        hit: &Hit,
        sampler: &mut Sampler,
        stats: &mut Stats,
    ) -> bool {
        if v.depth.saturating_add(1) >= params.max_depth {
            return false;
        }
        if v.depth >= SAFETY_DEPTH {
            stats.truncated += 1;
            return false;
        }
        // `local_geometry`'s sphere arm without the uv: the hit reprojected
        // onto the sphere and its error bound (pbrt-v4 §6.8.5).
        let (center, radius) = (self.center, self.radius);
        let raw = v.ray.at(hit.t);
        let dir = (raw - center).normalize_or_zero();
        let dir = if dir == Vec3::ZERO { Vec3::Z } else { dir };
        let p = center + dir * radius;
        let p_error = gamma(5) * (dir * radius).abs() + gamma(2) * (center.abs() + p.abs());
        let n = if self.flip { -dir } else { dir };
        let wo = (-v.ray.d).normalize_or_zero();
        // The sampler's layout per vertex: the light's 2D sample (not used
        // by a delta BSDF), the lobe, the direction's 2D sample (not read by
        // a delta lobe), the roulette.
        sampler.skip(2);
        let u_lobe = sampler.next_1d();
        sampler.skip(2);
        // `bsdf::sample_plain` in the shading frame (the normal's: a sphere
        // has no other).
        let fr = Frame::from_normal(n);
        let wo_l = fr.to_local(wo);
        let iface = match self.lobe {
            SmoothLobe::Dielectric { eta, .. } => Some(eta),
            _ => None,
        };
        let (wi_l, mut weight, pdf, _transmission, mut eta) = match self.lobe {
            SmoothLobe::Dielectric { eta, r, t } => {
                let (f, cos_t, eta_it, eta_ti) = fresnel::dielectric(wo_l.z, eta);
                let tr = 1.0 - f;
                if u_lobe < f {
                    (fresnel::reflect(wo_l), r, f, false, 1.0)
                } else if tr > 0.0 {
                    let wi = fresnel::refract(wo_l, cos_t, eta_ti);
                    (wi, t * (eta_ti * eta_ti), tr, true, eta_it)
                } else {
                    return false;
                }
            }
            SmoothLobe::Mirror { r } => {
                // One-sided: seen from the front (of the shading frame) only.
                if wo_l.z <= 0.0 {
                    return false;
                }
                (fresnel::reflect(wo_l), r, 1.0, false, 1.0)
            }
            SmoothLobe::Conductor { eta, k, r } => {
                if wo_l.z <= 0.0 {
                    return false;
                }
                let w = r * fresnel::conductor_rgb(wo_l.z, eta, k);
                (fresnel::reflect(wo_l), w, 1.0, false, 1.0)
            }
        };
        let wi = fr.to_world(wi_l).normalize_or_zero();
        if wi == Vec3::ZERO {
            return false;
        }
        if let Some(eta_int) = iface {
            // `sample_plain` of a dielectric: no geometric test, the
            // radiance scaling by the geometric side (`bsdf::geometric_eta`).
            let (k, eta_g) = bsdf::geometric_eta(eta_int, wo.dot(n), wi.dot(n), eta);
            if k != 1.0 {
                weight *= k;
            }
            eta = eta_g;
        }
        if !(weight.is_finite() && pdf > 0.0 && pdf.is_finite()) {
            return false;
        }
        // `Path::vertex` from the BSDF sample on.
        v.beta *= weight;
        if eta != 1.0 {
            v.eta_scale *= eta * eta;
        }
        v.prev_p = p;
        v.prev_pdf = f32::INFINITY;
        v.ray = SurfacePoint { p, p_error, n }.spawn_ray(wi);
        v.depth += 1;
        let u_rr = sampler.next_1d();
        let m = v.beta.max_element();
        if m <= 0.0 {
            return false;
        }
        if v.depth >= params.rr_depth {
            let q = (m * v.eta_scale).min(Q_MAX);
            if u_rr >= q {
                return false;
            }
            v.beta /= q;
        }
        true
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::accel::{self, Backend};
    use crate::context::Context;
    use crate::geometry::Ray;
    use crate::integrators::path::Path;
    use crate::sampling::warp::square_to_uniform_sphere;
    use crate::scene::bsdf::{Conductor, Dielectric};
    use crate::scene::light::Lights;

    /// What a vertex leaves: the next ray (origin, direction, `tmin`,
    /// `tmax`), throughput, radiance, previous point, `prev_pdf`,
    /// `eta_scale` and depth, as bits.
    fn bits(v: &PathVertex) -> ([[u32; 3]; 5], [u32; 5]) {
        let f = |x: f32| x.to_bits();
        (
            [v.ray.o, v.ray.d, v.beta, v.l, v.prev_p].map(|w| w.to_array().map(f)),
            [
                f(v.ray.tmin),
                f(v.ray.tmax),
                f(v.prev_pdf),
                f(v.eta_scale),
                v.depth,
            ],
        )
    }

    /// The specialised vertex is `Path::vertex` bit for bit: the glass box's
    /// glass ball made each of a set of smooth dielectrics (index above,
    /// below and equal to 1, tinted) and conductors (the ideal mirror,
    /// white and tinted, which skip the Fresnel call; a gold-like complex
    /// index, tinted), with and without `flip_normals`,
    /// hit from outside and inside by unnormalised rays at random points,
    /// for path states before, at and past `rr_depth`, at `max_depth - 1`
    /// and with `eta_scale` other than 1: the same decision (alive), no
    /// shadow ray, the same next ray, throughput, MIS state, `eta_scale`,
    /// depth, counters and the sampler at the same dimension with the same
    /// next draw.
    #[test]
    fn smooth_sphere_vertex_is_the_scalar_vertex() {
        let path = std::path::Path::new("scenes/cornell-both-maps.xml");
        let mut scene = crate::scene::load_scene(path, &[]).unwrap();
        let ball = scene
            .shapes
            .iter()
            .position(|s| s.name == "glass_sphere")
            .expect("the scene's glass ball");
        let Geometry::Sphere { center, radius } = scene.shapes[ball].geometry else {
            panic!("the glass ball is a sphere")
        };
        let tint = Vec3::new(0.9, 0.6, 0.3);
        let dielectric = |eta: f32, r: Vec3, t: Vec3| {
            Bsdf::Dielectric(Dielectric {
                eta,
                specular_reflectance: Texture::Constant(r),
                specular_transmittance: Texture::Constant(t),
            })
        };
        let variants = [
            dielectric(1.5, Vec3::ONE, Vec3::ONE),
            dielectric(1.0 / 1.333, Vec3::ONE, Vec3::ONE),
            dielectric(1.0, Vec3::ONE, Vec3::ONE),
            dielectric(2.4, tint, Vec3::splat(0.7)),
            Bsdf::Conductor(Conductor::mirror()),
            Bsdf::Conductor(Conductor {
                specular_reflectance: Texture::Constant(tint),
                ..Conductor::mirror()
            }),
            Bsdf::Conductor(Conductor {
                eta: Vec3::new(0.143, 0.374, 1.442),
                k: Vec3::new(3.983, 2.385, 1.603),
                specular_reflectance: Texture::Constant(tint),
            }),
        ];
        let scalar = Path {
            max_depth: 8,
            rr_depth: 3,
            hide_emitters: false,
        };
        let params = Params {
            max_depth: scalar.max_depth,
            rr_depth: scalar.rr_depth,
            hide_emitters: scalar.hide_emitters,
        };
        let mut rng = Sampler::new(11, 0, 0);
        let (mut alive, mut reflected, mut refracted, mut ended) = (0, 0, 0, 0);
        for (vi, bsdf) in variants.iter().enumerate() {
            for flip in [false, true] {
                let bi = scene.shapes[ball].bsdf;
                scene.bsdfs[bi] = bsdf.clone();
                scene.shapes[ball].flip_normals = flip;
                let sphere = SmoothSphere::of(&scene.shapes[ball], &scene.bsdfs[bi])
                    .expect("a smooth sphere");
                if let Bsdf::Conductor(c) = bsdf {
                    let ideal = c.eta == Vec3::ZERO && c.k == Vec3::ONE;
                    assert_eq!(matches!(sphere.lobe, SmoothLobe::Mirror { .. }), ideal);
                }
                let acc = accel::build_for_scene(Backend::default_available(), &scene).unwrap();
                let lights = Lights::new(&scene);
                let ctx = Context {
                    scene: &scene,
                    accel: acc.as_ref(),
                    lights: &lights,
                };
                for i in 0..300u64 {
                    // A point on the ball, and an origin outside or inside.
                    let q = center + square_to_uniform_sphere(rng.next_2d()) * radius;
                    let w = square_to_uniform_sphere(rng.next_2d());
                    let o = if i % 2 == 0 {
                        q + w * (radius * (0.1 + 3.0 * rng.next_1d()))
                    } else {
                        center + w * (radius * 0.9 * rng.next_1d())
                    };
                    let scale = 0.25 + 2.0 * rng.next_1d();
                    let hit = Hit {
                        t: 1.0 / scale,
                        geom_id: ball as u32,
                        prim_id: 0,
                        u: 0.0,
                        v: 0.0,
                        ng: Vec3::Z,
                    };
                    for (depth, eta_scale) in [(0, 1.0), (2, 1.0), (3, 2.25), (6, 0.4), (7, 1.0)] {
                        let mut v0 = PathVertex::new(Ray::new(o, (q - o) * scale), depth);
                        v0.beta = Vec3::new(0.8, 0.5, 0.3);
                        v0.l = Vec3::new(0.1, 0.2, 0.3);
                        v0.prev_p = o;
                        v0.prev_pdf = 0.7;
                        v0.eta_scale = eta_scale;
                        let s0 = Sampler::new(9, i, (vi * 2 + flip as usize) as u64);
                        let (mut va, mut sa, mut ta) = (v0, s0.clone(), Stats::default());
                        let (mut vb, mut sb, mut tb) = (v0, s0, Stats::default());
                        let step = scalar.vertex(&ctx, &mut va, &hit, &mut sa, &mut ta, false);
                        let on = sphere.vertex(&params, &mut vb, &hit, &mut sb, &mut tb);
                        let what = format!("variant {vi} flip {flip} hit {i} depth {depth}");
                        assert_eq!(step.alive, on, "{what}");
                        assert!(
                            step.shadow.is_none(),
                            "{what}: a delta vertex has no light sample"
                        );
                        assert_eq!(ta, tb, "{what}");
                        if on {
                            assert_eq!(bits(&va), bits(&vb), "{what}");
                            assert_eq!(sa.dimension(), sb.dimension(), "{what}");
                            assert_eq!(sa.next_1d().to_bits(), sb.next_1d().to_bits(), "{what}");
                            alive += 1;
                            // Reflected: back to the side the ray came from.
                            let outward = va.ray.d.dot(va.ray.o - center) > 0.0;
                            if outward != ((o - center).length() < radius) {
                                reflected += 1;
                            } else {
                                refracted += 1;
                            }
                        } else {
                            ended += 1;
                        }
                    }
                }
            }
        }
        // Enough of each outcome to mean something: every variant reflects,
        // the dielectrics also refract, and paths end by the depth limit,
        // the one-sided conductor's back and the roulette.
        assert!(
            alive > 8_000 && reflected > 3_000 && refracted > 3_000 && ended > 3_000,
            "{alive} went on ({reflected} reflected, {refracted} refracted), {ended} ended"
        );
    }
}
