//! Which maps [`PhotonMapper`](super::PhotonMapper) builds: the scene
//! analysis that leaves out what a scene does not need (no caustic map
//! without a purely specular surface, no global map where nothing receives
//! indirect light, no photon pass without emitters).

use glam::Vec3;

use crate::photon::aim::specular_shapes;
use crate::scene::{bsdf, Geometry, Scene};

/// Whether a map is built, and why.
#[derive(Clone, Debug, PartialEq)]
pub struct MapPlan {
    /// Whether the map is built.
    pub build: bool,
    /// Why, or why not, for the log and the report.
    pub reason: String,
}

/// Decide which maps the scene needs (the users' "leave out what a scene
/// does not need").
pub fn plan_maps(scene: &Scene, global: usize, caustic: usize) -> (MapPlan, MapPlan) {
    let no = |r: &str| MapPlan {
        build: false,
        reason: r.to_string(),
    };
    if scene.emitters.is_empty() {
        let r = "the scene has no emitters: no photon pass";
        return (no(r), no(r));
    }
    let smooth: Vec<usize> = (0..scene.shapes.len())
        .filter(|&i| bsdf::has_smooth(&scene.bsdfs[scene.shapes[i].bsdf]))
        .collect();
    let specular = specular_shapes(scene);
    let caustic_plan = if caustic == 0 {
        no("caustic_photons = 0")
    } else if specular.is_empty() {
        no("no shape has a purely specular BSDF (mirror or glass), so no caustic paths (L S+ D) exist")
    } else if smooth.is_empty() {
        no("no shape has a non-specular BSDF to receive caustics")
    } else {
        MapPlan {
            build: true,
            reason: format!("{} specular shape(s) can focus light", specular.len()),
        }
    };
    // Indirect light needs light to leave one surface and reach another
    // non-specular one (or a concave one to reach itself).
    let single_convex = scene.shapes.len() == 1
        && match &scene.shapes[0].geometry {
            Geometry::Sphere { .. } => !scene.shapes[0].flip_normals,
            Geometry::Mesh(m) => is_planar(m),
            // An open tube sees its own inside; instances: not analysed.
            Geometry::Cylinder(_)
            | Geometry::Instance(_)
            | Geometry::Curves(_)
            | Geometry::SdfGrid(_) => false,
        };
    let global_plan = if global == 0 {
        no("global_photons = 0")
    } else if smooth.is_empty() {
        no("no shape has a non-specular BSDF: nothing stores photons")
    } else if single_convex {
        no("the only shape is convex (a plane or a sphere seen from outside): it receives no indirect light")
    } else {
        MapPlan {
            build: true,
            reason: format!(
                "{} non-specular shape(s) receive indirect light",
                smooth.len()
            ),
        }
    };
    (global_plan, caustic_plan)
}

fn is_planar(m: &crate::scene::TriangleMesh) -> bool {
    let mut n0: Option<Vec3> = None;
    for i in 0..m.indices.len() {
        let [a, b, c] = crate::scene::shape::triangle(m, i);
        let n = (b - a).cross(c - a).normalize_or_zero();
        match n0 {
            None => n0 = Some(n),
            Some(m0) if (m0 - n).length() > 1e-4 || (a - m.positions[0]).dot(m0).abs() > 1e-4 => {
                return false
            }
            _ => {}
        }
    }
    true
}
