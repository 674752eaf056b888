//! The ray-cast renderer: what a pinhole camera at any pose sees of a
//! [`WorldGeometry`], with per-pixel ground truth.
//!
//! [`Renderer::new`] compiles the solid primitives once into analytic shapes
//! ([`primitive`]) under a parry3d [`Bvh`], and indexes the ground patches in
//! a uniform 2D grid ([`ground`]). Every pixel casts one ray through its
//! centre; the nearest of the primitive hit and the ground plane `z = 0`
//! wins. Camera rays all start at the camera, so a render finds their
//! candidate primitives in screen-space tiles ([`screen`], built once per
//! view) rather than walking the BVH per pixel; the hits are the same. The
//! hit is shaded with a procedural material ([`shade`]) lit by the scene's sun
//! (with a shadow ray through the same BVH; tree canopies let some light
//! through, so their shadows are dappled) and sky, then tone-mapped to sRGB.
//!
//! Besides RGB, a render returns the ground-truth aerial label, the depth
//! along the optical axis (so that the paper's back-projection, Eq. 7,
//! `Intrinsics::back_project(u, v, depth)`, recovers the camera-frame point),
//! and the object and lot seen by each pixel. The same ray decides colour and
//! labels, so they line up pixel for pixel. Rendering is a pure function of
//! the geometry and the view: the same inputs give the same bytes.
//!
//! [`Renderer::cast_ray`] and [`Renderer::distance_to_nearest`] serve the
//! range finder and the collision checks.

pub mod camera;
pub mod demo;
pub mod door_leaf;
pub mod ground;
pub mod light;
pub mod noise;
pub mod output;
pub mod primitive;
pub mod screen;
pub mod shade;
pub mod sungrid;

pub use camera::CameraView;
pub use output::{RayHit, RenderOutput};

use crate::geometry::{MaterialKind, ObjectId, Surface, WorldGeometry};
use doorstep_core::AerialClass;
use glam::Vec3;
use ground::GroundIndex;
use light::Light;
use output::Buffers;
use parry3d::bounding_volume::Aabb;
use parry3d::partitioning::{Bvh, BvhBuildStrategy};
use parry3d::query::Ray;
use primitive::{Compiled, T_EPSILON_M};
use rayon::prelude::*;
use screen::ScreenBins;
use shade::{ShadePoint, TexFrame};
use sungrid::SunGrid;

/// Object id stored for pixels that see the sky.
pub const NO_OBJECT: u32 = u32::MAX;
/// Lot id stored for pixels that see no lot.
pub const NO_LOT: u32 = u32::MAX;
/// Label given to sky pixels.
pub const SKY_CLASS: AerialClass = AerialClass::Other;

/// Leaf boxes are grown by this much so that rounding never culls a hit (m).
const AABB_MARGIN_M: f32 = 1e-3;
/// Shadow rays start this far off the surface, along its normal (m).
const SHADOW_BIAS_M: f32 = 2e-3;
/// Below this |cos| between ray and surface the texture footprint stops growing.
const MIN_FOOTPRINT_COS: f32 = 0.2;
/// Scale of the noise that breaks up canopy outlines (1/m).
const CANOPY_EDGE_FREQ_PER_M: f32 = 1.3;
/// Relative chord depth below which a grazing ray may miss a canopy.
const CANOPY_EDGE_DEPTH: f32 = 0.9;
/// Scale of the canopy gap noise for shadow rays (1/m).
const CANOPY_GAP_FREQ_PER_M: f32 = 1.6;
/// Gap threshold at zero chord length; longer chords through a canopy block more.
const CANOPY_GAP_THRESHOLD: f32 = 0.45;
/// Chord length (m) over which the gap threshold rises to its maximum.
const CANOPY_OPAQUE_CHORD_M: f32 = 3.0;
/// Maximum gap threshold (the noise must exceed it for light to pass).
const CANOPY_GAP_THRESHOLD_MAX: f32 = 0.72;

/// What a ray found, before shading.
#[derive(Debug, Clone, Copy)]
enum Hit {
    /// Compiled primitive `i` at distance `t`.
    Prim { i: u32, t: f32 },
    /// The ground plane at distance `t`.
    Ground { t: f32 },
}

/// A hit with its geometry resolved.
#[derive(Debug, Clone, Copy)]
struct Resolved {
    t: f32,
    p: Vec3,
    /// Unit normal facing the ray origin.
    n: Vec3,
    surface: Surface,
    frame: TexFrame,
}

/// The renderer: geometry compiled into a BVH, ready for any number of views.
pub struct Renderer {
    geometry: WorldGeometry,
    prims: Vec<Compiled>,
    surfaces: Vec<Surface>,
    /// Per primitive: a foliage ellipsoid (ragged silhouette, dappled shadow).
    foliage: Vec<bool>,
    bvh: Bvh,
    /// Per primitive: its leaf box `(mins, maxs)` (margin included).
    boxes: Vec<(Vec3, Vec3)>,
    ground: GroundIndex,
    light: Light,
    /// Shadow-ray candidates (`None` when the sun is too low or down).
    sun_grid: Option<SunGrid>,
    skipped: usize,
}

impl std::fmt::Debug for Renderer {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Renderer")
            .field("primitives", &self.prims.len())
            .field("ground_patches", &self.geometry.ground.len())
            .field("skipped", &self.skipped)
            .finish()
    }
}

impl Renderer {
    /// Compiles the geometry and builds the BVH (once). Degenerate primitives
    /// (non-finite coordinates, zero-area triangles) are left out and counted
    /// in [`Renderer::skipped_primitives`]; nothing in the geometry can panic it.
    pub fn new(geometry: &WorldGeometry) -> Renderer {
        let mut prims = Vec::with_capacity(geometry.primitives.len());
        let mut surfaces = Vec::with_capacity(geometry.primitives.len());
        for p in &geometry.primitives {
            if let Some(c) = Compiled::new(&p.shape) {
                prims.push(c);
                surfaces.push(p.surface);
            }
        }
        let skipped = geometry.primitives.len() - prims.len();
        let foliage = prims
            .iter()
            .zip(&surfaces)
            .map(|(c, s)| {
                matches!(c, Compiled::Ellipsoid { .. }) && s.material.kind == MaterialKind::Foliage
            })
            .collect();
        let leaves: Vec<Aabb> = prims
            .iter()
            .map(|c| {
                let (lo, hi) = c.aabb();
                Aabb::new(
                    lo - Vec3::splat(AABB_MARGIN_M),
                    hi + Vec3::splat(AABB_MARGIN_M),
                )
            })
            .collect();
        let bvh = Bvh::from_leaves(BvhBuildStrategy::Binned, &leaves);
        let light = Light::new(&geometry.lighting);
        let boxes: Vec<(Vec3, Vec3)> = leaves.iter().map(|a| (a.mins, a.maxs)).collect();
        let sun_grid = if light.sun_up {
            SunGrid::new(&boxes, light.to_sun)
        } else {
            None
        };
        Renderer {
            geometry: geometry.clone(),
            prims,
            surfaces,
            foliage,
            bvh,
            boxes,
            ground: GroundIndex::new(&geometry.ground),
            light,
            sun_grid,
            skipped,
        }
    }

    /// The geometry this renderer draws.
    pub fn geometry(&self) -> &WorldGeometry {
        &self.geometry
    }

    /// How many primitives were left out as degenerate.
    pub fn skipped_primitives(&self) -> usize {
        self.skipped
    }

    /// Renders one view on the calling thread.
    pub fn render(&self, view: &CameraView) -> RenderOutput {
        let w = view.intrinsics.width as usize;
        let h = view.intrinsics.height as usize;
        let mut buf = Buffers::new(w, h);
        let bins = ScreenBins::new(&self.boxes, view);
        self.render_rows(
            view,
            bins.as_ref(),
            0,
            &mut buf.rgb,
            &mut buf.depth,
            &mut buf.object,
            &mut buf.lot,
            &mut buf.class,
        );
        buf.finish(w, h)
    }

    /// Renders one view with its rows spread over the rayon pool (same bytes
    /// as [`Renderer::render`]).
    pub fn render_parallel(&self, view: &CameraView) -> RenderOutput {
        let w = view.intrinsics.width as usize;
        let h = view.intrinsics.height as usize;
        let mut buf = Buffers::new(w, h);
        let bins = ScreenBins::new(&self.boxes, view);
        if w > 0 {
            buf.rgb
                .par_chunks_mut(w * 3)
                .zip(buf.depth.par_chunks_mut(w))
                .zip(buf.object.par_chunks_mut(w))
                .zip(buf.lot.par_chunks_mut(w))
                .zip(buf.class.par_chunks_mut(w))
                .enumerate()
                .for_each(|(row, ((((rgb, depth), object), lot), class))| {
                    self.render_rows(view, bins.as_ref(), row, rgb, depth, object, lot, class);
                });
        }
        buf.finish(w, h)
    }

    /// Renders several views, in parallel across views (rayon, all cores);
    /// the outputs are in the order of `views`.
    pub fn render_many(&self, views: &[CameraView]) -> Vec<RenderOutput> {
        views.par_iter().map(|v| self.render(v)).collect()
    }

    /// Casts a ray against everything, the ground plane `z = 0` included;
    /// `dir` need not be unit. `None` if nothing is hit within `max_dist` or
    /// the direction is zero or not finite.
    pub fn cast_ray(&self, origin: Vec3, dir: Vec3, max_dist: f32) -> Option<RayHit> {
        let len = dir.length();
        let usable = len > 0.0 && len.is_finite() && origin.is_finite() && max_dist > 0.0;
        if !usable {
            return None;
        }
        let d = dir / len;
        let hit = self.trace(origin, d, max_dist)?;
        let r = self.resolve(origin, d, hit);
        Some(RayHit {
            distance: r.t,
            point: r.p,
            normal: r.n,
            surface: r.surface,
        })
    }

    /// Distance from `p` to the nearest solid primitive (the ground is not
    /// counted), 0 inside one; `max_dist` if none is nearer than that. Drone
    /// collision checks compare it with the vehicle radius.
    pub fn distance_to_nearest(&self, p: Vec3, max_dist: f32) -> f32 {
        if !p.is_finite() || max_dist.is_nan() || max_dist <= 0.0 {
            return max_dist.max(0.0);
        }
        self.nearest_primitive(p, max_dist)
            .map_or(max_dist, |(_, d)| d.min(max_dist))
    }

    /// The solid primitive nearest `p` within `max_dist` and its distance,
    /// through the BVH (nodes visited nearest first).
    fn nearest_primitive(&self, p: Vec3, max_dist: f32) -> Option<(u32, f32)> {
        self.bvh.find_best(
            max_dist,
            |node, _| {
                let gap = (node.mins() - p).max(p - node.maxs()).max(Vec3::ZERO);
                gap.length()
            },
            |i, best| {
                let d = self.prims[i as usize].distance(p);
                (d < best).then_some(d)
            },
        )
    }

    /// The object of the solid primitive nearest `p` (the ground is not
    /// counted) and its distance, when one is nearer than `max_dist`: what a
    /// drone at `p` touches when [`Renderer::distance_to_nearest`] is under
    /// its radius, whichever way the surface faces.
    pub fn nearest_object(&self, p: Vec3, max_dist: f32) -> Option<(ObjectId, f32)> {
        if !p.is_finite() || max_dist.is_nan() || max_dist <= 0.0 {
            return None;
        }
        let (i, d) = self.nearest_primitive(p, max_dist)?;
        let surface = self.surfaces.get(i as usize)?;
        Some((surface.object, d))
    }

    /// Reference version of [`Renderer::cast_ray`] that tests every primitive
    /// (no BVH): for tests of the fast path.
    pub fn cast_ray_brute_force(&self, origin: Vec3, dir: Vec3, max_dist: f32) -> Option<RayHit> {
        let len = dir.length();
        if !(len > 0.0 && len.is_finite()) {
            return None;
        }
        let d = dir / len;
        let mut best: Option<Hit> = ground_t(origin, d, max_dist).map(|t| Hit::Ground { t });
        let mut best_t = ground_t(origin, d, max_dist).unwrap_or(max_dist);
        for i in 0..self.prims.len() {
            if let Some(t) = self.hit_prim(i, origin, d, best_t) {
                best_t = t;
                best = Some(Hit::Prim { i: i as u32, t });
            }
        }
        let r = self.resolve(origin, d, best?);
        Some(RayHit {
            distance: r.t,
            point: r.p,
            normal: r.n,
            surface: r.surface,
        })
    }

    /// Reference version of [`Renderer::distance_to_nearest`] (no BVH).
    pub fn distance_to_nearest_brute_force(&self, p: Vec3, max_dist: f32) -> f32 {
        self.prims
            .iter()
            .map(|c| c.distance(p))
            .fold(max_dist, f32::min)
    }

    /// Nearest hit along a unit ray: the parry3d BVH for the primitives,
    /// analytically for the ground plane.
    #[inline]
    fn trace(&self, o: Vec3, d: Vec3, max_dist: f32) -> Option<Hit> {
        let tg = ground_t(o, d, max_dist);
        let limit = tg.unwrap_or(max_dist);
        let ray = Ray::new(o, d);
        let hit = self
            .bvh
            .cast_ray(&ray, limit, |i, best| self.hit_prim(i as usize, o, d, best));
        match (hit, tg) {
            (Some((i, t)), _) => Some(Hit::Prim { i, t }),
            (None, Some(t)) => Some(Hit::Ground { t }),
            (None, None) => None,
        }
    }

    /// [`Renderer::trace`] for the camera ray of pixel `(u, v)` of the view
    /// `bins` was made for (unbounded): the same hit, from the pixel's
    /// screen-space candidates instead of the BVH.
    #[inline]
    fn trace_primary(
        &self,
        bins: &ScreenBins,
        u: usize,
        v: usize,
        o: Vec3,
        d: Vec3,
    ) -> Option<Hit> {
        let tg = ground_t(o, d, f32::INFINITY);
        let limit = tg.unwrap_or(f32::INFINITY);
        let (pu, pv) = (u as u32, v as u32);
        let mut best = limit;
        let mut best_i = None;
        let mut tie = false;
        for c in bins.tile(u, v) {
            if c.near > best {
                break;
            }
            if !c.covers(pu, pv) {
                continue;
            }
            if let Some(t) = self.hit_prim(c.prim as usize, o, d, limit) {
                if t < best {
                    best = t;
                    best_i = Some(c.prim);
                    tie = false;
                } else if t == best {
                    tie = true;
                }
            }
        }
        if tie {
            // Equal distances: which one wins depends on the BVH's order.
            return self.trace(o, d, f32::INFINITY);
        }
        match (best_i, tg) {
            (Some(i), _) => Some(Hit::Prim { i, t: best }),
            (None, Some(t)) => Some(Hit::Ground { t }),
            (None, None) => None,
        }
    }

    /// First crossing of primitive `i` by the ray within `(eps, t_max)`.
    /// Foliage ellipsoids get a ragged silhouette: a ray that only grazes
    /// the canopy (short chord) passes through where a noise says "gap", so
    /// the outline breaks into lobes (labels follow, as they use the same ray).
    #[inline]
    fn hit_prim(&self, i: usize, o: Vec3, d: Vec3, t_max: f32) -> Option<f32> {
        let c = &self.prims[i];
        if !self.foliage[i] {
            return c.intersect(o, d, T_EPSILON_M, t_max);
        }
        let (tn, tf) = c.span(o, d)?;
        let t = if tn > T_EPSILON_M { tn } else { tf };
        if !(t > T_EPSILON_M && t < t_max) {
            return None;
        }
        // Only rays entering from outside are thinned (from inside, the exit).
        if let (true, Compiled::Ellipsoid { radii, .. }) = (tn > T_EPSILON_M, c) {
            let depth = (tf - tn) / (2.0 * radii.min_element());
            let q = o + d * tn;
            let n = noise::value3(
                q * CANOPY_EDGE_FREQ_PER_M,
                self.surfaces[i].material.seed ^ 0x0ed9_e5a1,
            );
            if depth < CANOPY_EDGE_DEPTH * n {
                return None;
            }
        }
        Some(t)
    }

    /// Point, facing normal, surface and texture frame of a hit.
    #[inline]
    fn resolve(&self, o: Vec3, d: Vec3, hit: Hit) -> Resolved {
        match hit {
            Hit::Prim { i, t } => {
                let c = &self.prims[i as usize];
                let p = o + d * t;
                let mut n = c.normal_at(p);
                if n.dot(d) > 0.0 {
                    n = -n;
                }
                let frame = match *c {
                    Compiled::Cuboid {
                        center,
                        half,
                        cos,
                        sin,
                    } => {
                        let r = p - center;
                        TexFrame::Box {
                            q: Vec3::new(cos * r.x + sin * r.y, -sin * r.x + cos * r.y, r.z),
                            half,
                        }
                    }
                    _ => TexFrame::World,
                };
                Resolved {
                    t,
                    p,
                    n,
                    surface: self.surfaces[i as usize],
                    frame,
                }
            }
            Hit::Ground { t } => {
                let mut p = o + d * t;
                p.z = 0.0;
                let n = if o.z >= 0.0 { Vec3::Z } else { -Vec3::Z };
                let xy = p.truncate();
                let (surface, frame) = match self.ground.lookup(xy) {
                    Some(k) => (
                        self.geometry.ground[k].surface,
                        TexFrame::Patch {
                            uv: self.ground.patch(k).frame_uv(xy),
                        },
                    ),
                    None => (self.geometry.base_ground, TexFrame::World),
                };
                Resolved {
                    t,
                    p,
                    n,
                    surface,
                    frame,
                }
            }
        }
    }

    /// Fraction of the sun visible from `p` (0 or 1; foliage lets light
    /// through its gaps, so canopy shadows are dappled).
    #[inline]
    fn sun_visibility(&self, p: Vec3) -> f32 {
        if !self.light.sun_up {
            return 0.0;
        }
        let s = self.light.to_sun;
        if let (Some(grid), true) = (&self.sun_grid, p.z >= 0.0) {
            let blocked = grid
                .candidates(p)
                .iter()
                .any(|&i| self.blocks_sun(i as usize, p, s));
            return if blocked { 0.0 } else { 1.0 };
        }
        self.sun_visibility_bvh(p)
    }

    /// [`Renderer::sun_visibility`] through the BVH (any point).
    fn sun_visibility_bvh(&self, p: Vec3) -> f32 {
        if !self.light.sun_up {
            return 0.0;
        }
        let s = self.light.to_sun;
        let ray = Ray::new(p, s);
        let blocked = self.bvh.cast_ray(&ray, f32::MAX, |i, _| {
            self.blocks_sun(i as usize, p, s)
                .then_some(f32::NEG_INFINITY)
        });
        if blocked.is_some() { 0.0 } else { 1.0 }
    }

    /// Whether primitive `i` blocks the unit ray `o + t s`, `t > 0`.
    #[inline]
    fn blocks_sun(&self, i: usize, o: Vec3, s: Vec3) -> bool {
        let c = &self.prims[i];
        let Some((tn, tf)) = c.span(o, s) else {
            return false;
        };
        if tf <= T_EPSILON_M {
            return false;
        }
        let surf = &self.surfaces[i];
        if self.foliage[i] {
            let entry = tn.max(0.0);
            let chord = tf - entry;
            let q = o + s * entry;
            let gap = noise::value3(q * CANOPY_GAP_FREQ_PER_M, surf.material.seed ^ 0x00ca_0e11);
            let thr = CANOPY_GAP_THRESHOLD
                + (CANOPY_GAP_THRESHOLD_MAX - CANOPY_GAP_THRESHOLD)
                    * (chord / CANOPY_OPAQUE_CHORD_M).min(1.0);
            return gap < thr;
        }
        true
    }

    /// Shades a resolved hit seen along unit direction `d`, with `fx` the
    /// focal length (px) for the texture footprint.
    #[inline]
    fn shade(&self, d: Vec3, r: &Resolved, fx: f32) -> [u8; 3] {
        let cos = (-d.dot(r.n)).max(MIN_FOOTPRINT_COS);
        let sp = ShadePoint {
            p: r.p,
            n: r.n,
            to_eye: -d,
            footprint_m: r.t / fx / cos,
            material: r.surface.material,
            frame: r.frame,
        };
        let look = shade::look(&sp);
        let vis = if r.n.dot(self.light.to_sun) > 0.0 {
            self.sun_visibility(r.p + r.n * SHADOW_BIAS_M)
        } else {
            0.0
        };
        light::encode(self.light.radiance(&look, -d, vis))
    }

    /// Renders consecutive rows starting at `row0` into the given slices
    /// (their length decides how many rows).
    #[allow(clippy::too_many_arguments)]
    fn render_rows(
        &self,
        view: &CameraView,
        bins: Option<&ScreenBins>,
        row0: usize,
        rgb: &mut [u8],
        depth: &mut [f32],
        object: &mut [u32],
        lot: &mut [u32],
        class: &mut [u8],
    ) {
        let intr = &view.intrinsics;
        let w = intr.width as usize;
        if w == 0 {
            return;
        }
        let o = view.t_world_cam.translation;
        let rot = view.t_world_cam.rotation;
        let fx = intr.fx.abs().max(1e-6);
        let rows = depth.len() / w;
        for rv in 0..rows {
            let v = row0 + rv;
            for u in 0..w {
                let k = rv * w + u;
                let dc = intr.ray(u as f32 + 0.5, v as f32 + 0.5);
                let d = rot * dc;
                let hit = match bins {
                    Some(b) => self.trace_primary(b, u, v, o, d),
                    None => self.trace(o, d, f32::INFINITY),
                };
                match hit {
                    Some(hit) => {
                        let r = self.resolve(o, d, hit);
                        let c = self.shade(d, &r, fx);
                        rgb[3 * k..3 * k + 3].copy_from_slice(&c);
                        depth[k] = r.t * dc.z;
                        object[k] = r.surface.object;
                        lot[k] = self
                            .geometry
                            .objects
                            .get(r.surface.object as usize)
                            .and_then(|info| info.lot)
                            .unwrap_or(NO_LOT);
                        class[k] = r.surface.class.index();
                    }
                    None => {
                        let c = light::encode(self.light.sky_radiance(d));
                        rgb[3 * k..3 * k + 3].copy_from_slice(&c);
                        depth[k] = f32::INFINITY;
                        object[k] = NO_OBJECT;
                        lot[k] = NO_LOT;
                        class[k] = SKY_CLASS.index();
                    }
                }
            }
        }
    }
}

/// Distance along a unit ray to the plane `z = 0`, if within `(eps, max)`.
#[inline]
fn ground_t(o: Vec3, d: Vec3, max_dist: f32) -> Option<f32> {
    if d.z.abs() < 1e-12 {
        return None;
    }
    let t = -o.z / d.z;
    (t > T_EPSILON_M && t < max_dist).then_some(t)
}

#[cfg(test)]
mod tests;
