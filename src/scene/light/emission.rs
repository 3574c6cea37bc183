//! Emission sampling for photon tracing: a ray leaving an emitter with the
//! flux it carries (the seed, slide 76), and the disc distant lights emit from.

use super::*;

/// A ray leaving an emitter and the flux it carries (for photon tracing):
/// `power` is the emitter's flux divided by the density of the sample
/// (position x direction x emitter choice), so that the mean over many
/// samples is the total emitted flux. Dividing by the number of photons
/// emitted gives each photon's power (the seed, slide 76).
#[derive(Clone, Copy, Debug)]
pub struct EmissionSample {
    /// The ray leaving the emitter.
    pub ray: Ray,
    /// Flux over the sample's density (position, direction and emitter choice).
    pub power: Spectrum,
    /// Index of the emitter in [`Scene::emitters`].
    pub emitter: usize,
    /// Front normal at the emission point (area lights; else the direction).
    pub normal: Vec3,
    /// Area lights: the radiance leaving the emission point on its front
    /// side (the texture's value there for a textured emitter); zero for
    /// other emitters.
    pub radiance: Spectrum,
}

impl Lights {
    /// The disc perpendicular to `d` that covers the scene's bounding sphere,
    /// centred `radius` up-stream of the centre: distant lights (directional,
    /// environment) emit photons from it. Returns the origin and the disc's
    /// area.
    fn distant_origin(&self, scene: &Scene, d: Vec3, u: Vec2) -> (Vec3, f32) {
        let b = scene.bounds();
        let c = if b.is_empty() { Vec3::ZERO } else { b.center() };
        let r = self.scene_radius * 1.001;
        let f = Frame::from_normal(d);
        let q = warp::square_to_disk_concentric(u) * r;
        (c - d * r + f.s * q.x + f.t * q.y, PI * r * r)
    }

    /// Sample a photon's starting ray from all emitters, chosen in proportion
    /// to power. Area lights: uniform position, cosine-distributed direction
    /// about the front normal (the seed, slide 79); point lights: uniform
    /// directions (slide 78); spots: uniform in the cutoff cone; distant
    /// lights: from a disc covering the scene. `None` when nothing emits or
    /// the sample carries no power.
    pub fn sample_emission(
        &self,
        scene: &Scene,
        u_choice: f32,
        u_pos: Vec2,
        u_dir: Vec2,
        u_extra: f32,
    ) -> Option<EmissionSample> {
        let choice = self.choice.as_ref()?;
        let (idx, p_choice, _) = choice.sample(u_choice);
        let pc = p_choice as f32;
        let out_le = |o: SurfacePoint, d: Vec3, power: Spectrum, radiance: Spectrum| {
            (power.max_element() > 0.0 && power.is_finite()).then(|| EmissionSample {
                ray: o.spawn_ray(d),
                power,
                emitter: idx,
                normal: o.n,
                radiance,
            })
        };
        let out = |o: SurfacePoint, d: Vec3, power: Spectrum| out_le(o, d, power, Vec3::ZERO);
        let at = |p: Vec3| SurfacePoint {
            p,
            p_error: Vec3::ZERO,
            n: Vec3::Z,
        };
        match &scene.emitters[idx] {
            Emitter::Area {
                shape,
                radiance,
                texture,
            } => {
                let EmitterSampler::Area(Some(sm)) = &self.samplers[idx] else {
                    return None;
                };
                let s = sm.sample(&scene.shapes[*shape], u_extra, u_pos);
                let le = match texture {
                    None => *radiance,
                    Some(t) => *radiance * texture_at(scene, *shape, t, &s.point, s.prim, s.bary),
                };
                let local = warp::square_to_cosine_hemisphere(u_dir);
                let d = Frame::from_normal(s.point.n).to_world(local);
                // L cos / (p_A * cos/pi) = pi A L.
                out_le(s.point, d, le * (PI * sm.area() / pc), le)
            }
            Emitter::Point {
                position,
                intensity,
            } => {
                let d = warp::square_to_uniform_sphere(u_dir);
                let mut r = at(*position);
                r.n = d;
                out(r, d, *intensity * (4.0 * PI / pc))
            }
            e @ Emitter::Spot {
                to_world,
                cutoff_angle,
                ..
            } => {
                let cos_max = cutoff_angle.cos();
                let cos_t = 1.0 - u_dir.x * (1.0 - cos_max);
                let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
                let phi = 2.0 * PI * u_dir.y;
                let local = Vec3::new(sin_t * phi.cos(), sin_t * phi.sin(), cos_t);
                let d = to_world.transform_vector3(local).normalize_or_zero();
                let pdf = 1.0 / (2.0 * PI * (1.0 - cos_max));
                let mut r = at(to_world.transform_point3(Vec3::ZERO));
                r.n = d;
                out(r, d, spot_intensity_local(e, local) / (pdf * pc))
            }
            Emitter::Projector(p) => {
                let (uv, pdf) = match &self.samplers[idx] {
                    EmitterSampler::Projector(Some(dist)) => dist.sample(u_dir),
                    _ => (u_dir, 1.0),
                };
                let (d, power) = p.emit(uv, pdf)?;
                let mut r = at(p.position());
                r.n = d;
                out(r, d, power / pc)
            }
            Emitter::Directional {
                direction,
                irradiance,
            } => {
                let (o, area) = self.distant_origin(scene, *direction, u_pos);
                let mut r = at(o);
                r.n = *direction;
                out(r, *direction, *irradiance * (area / pc))
            }
            Emitter::Constant { radiance } => {
                // Light arriving from wi travels along -wi.
                let wi = warp::square_to_uniform_sphere(u_dir);
                let (o, area) = self.distant_origin(scene, -wi, u_pos);
                let mut r = at(o);
                r.n = -wi;
                out(r, -wi, *radiance * (area / (warp::UNIFORM_SPHERE_PDF * pc)))
            }
            Emitter::Envmap {
                image,
                scale,
                to_world,
            } => {
                let EmitterSampler::Envmap {
                    dist: Some(dist), ..
                } = &self.samplers[idx]
                else {
                    return None;
                };
                let (uv, pdf_uv) = dist.sample(u_dir);
                let (local, st) = envmap_direction(uv);
                if !(pdf_uv > 0.0 && st > 0.0) {
                    return None;
                }
                let wi = to_world.transform_vector3(local).normalize_or_zero();
                let pdf = pdf_uv / (2.0 * PI * PI * st);
                let (o, area) = self.distant_origin(scene, -wi, u_pos);
                let mut r = at(o);
                r.n = -wi;
                out(
                    r,
                    -wi,
                    envmap_lookup(image, uv) * (*scale * area / (pdf * pc)),
                )
            }
        }
    }
}
