//! Primary-ray candidates by screen-space tiles.
//!
//! Every camera ray of a render starts at the same point, so instead of
//! walking the BVH once per pixel, a render projects each primitive's
//! bounding box into the image once and lists it in the tiles its (padded)
//! projected rectangle touches, sorted by a lower bound on the distance at
//! which any ray can meet it. A pixel then tests only the candidates of its
//! tile whose rectangle contains it, nearest bound first, and stops as soon
//! as the bound passes the best hit so far. The lists are conservative (a
//! primitive a pixel's ray can hit is always among its candidates), so the
//! nearest hit is the same as the BVH's; the caller resolves exact ties the
//! BVH's way.

use crate::render::CameraView;
use glam::{Mat3, Vec3};

/// Tile edge (pixels).
const TILE_PX: usize = 8;
/// Padding of projected rectangles (pixels), for rounding in the ray set-up.
const PAD_PX: f32 = 1.5;
/// Corners nearer the camera plane than this (camera z, m) make a box cover
/// the whole image (its projection is unbounded or unreliable).
const MIN_CAM_Z_M: f32 = 1e-3;
/// Slack subtracted from the distance lower bounds (m).
const BOUND_SLACK_M: f32 = 1e-3;

/// One candidate of a tile.
#[derive(Debug, Clone, Copy)]
pub struct Candidate {
    /// No ray of the view meets the primitive nearer than this (m).
    pub near: f32,
    /// Primitive index.
    pub prim: u32,
    /// Inclusive pixel rectangle outside which no pixel's ray meets it.
    pub u0: u32,
    /// See `u0`.
    pub v0: u32,
    /// See `u0`.
    pub u1: u32,
    /// See `u0`.
    pub v1: u32,
}

impl Candidate {
    /// Whether pixel `(u, v)` lies in the candidate's rectangle.
    #[inline(always)]
    pub fn covers(&self, u: u32, v: u32) -> bool {
        u >= self.u0 && u <= self.u1 && v >= self.v0 && v <= self.v1
    }
}

/// The per-view candidate tiles.
#[derive(Debug, Clone)]
pub struct ScreenBins {
    tiles_x: usize,
    offsets: Vec<u32>,
    items: Vec<Candidate>,
}

impl ScreenBins {
    /// Bins the boxes `(mins, maxs)` (index = primitive) for `view`; `None`
    /// when the view's camera cannot be inverted (degenerate rotation or
    /// intrinsics) and callers should use the BVH.
    pub fn new(boxes: &[(Vec3, Vec3)], view: &CameraView) -> Option<ScreenBins> {
        let intr = &view.intrinsics;
        let (w, h) = (intr.width as usize, intr.height as usize);
        let usable = w > 0
            && h > 0
            && intr.fx.is_finite()
            && intr.fy.is_finite()
            && intr.cx.is_finite()
            && intr.cy.is_finite()
            && intr.fx != 0.0
            && intr.fy != 0.0;
        if !usable {
            return None;
        }
        // Camera -> world directions are `rot * dc`, a linear map: invert it
        // as a matrix so the projection matches the rays whatever the
        // quaternion's norm.
        let rot = view.t_world_cam.rotation;
        let m = Mat3::from_cols(rot * Vec3::X, rot * Vec3::Y, rot * Vec3::Z);
        let det = m.determinant();
        if !(det.is_finite() && det.abs() > 1e-6) {
            return None;
        }
        let to_cam = m.inverse();
        if !to_cam.is_finite() {
            return None;
        }
        let o = view.t_world_cam.translation;
        if !o.is_finite() {
            return None;
        }
        let tiles_x = w.div_ceil(TILE_PX);
        let tiles_y = h.div_ceil(TILE_PX);
        let (umax, vmax) = ((w - 1) as f32, (h - 1) as f32);
        let mut cands: Vec<Candidate> = Vec::new();
        for (i, &(lo, hi)) in boxes.iter().enumerate() {
            if !(lo.is_finite() && hi.is_finite()) {
                continue;
            }
            let mut zmin = f32::INFINITY;
            let mut zmax = f32::NEG_INFINITY;
            let mut umin = f32::INFINITY;
            let mut umx = f32::NEG_INFINITY;
            let mut vmin = f32::INFINITY;
            let mut vmx = f32::NEG_INFINITY;
            for k in 0..8u32 {
                let c = Vec3::new(
                    if k & 1 == 0 { lo.x } else { hi.x },
                    if k & 2 == 0 { lo.y } else { hi.y },
                    if k & 4 == 0 { lo.z } else { hi.z },
                );
                let q = to_cam * (c - o);
                zmin = zmin.min(q.z);
                zmax = zmax.max(q.z);
                if q.z > 0.0 {
                    let (pu, pv) = (intr.fx * q.x / q.z + intr.cx, intr.fy * q.y / q.z + intr.cy);
                    umin = umin.min(pu);
                    umx = umx.max(pu);
                    vmin = vmin.min(pv);
                    vmx = vmx.max(pv);
                }
            }
            // Entirely behind the camera: no pixel ray (camera z > 0) meets it.
            if zmax < 0.0 {
                continue;
            }
            let (u0, v0, u1, v1) = if zmin < MIN_CAM_Z_M {
                (0.0, 0.0, umax, vmax)
            } else {
                // The ray through pixel centre `u + 0.5` meets the box only
                // if that centre lies in the projected rectangle.
                (
                    (umin - 0.5 - PAD_PX).floor().max(0.0),
                    (vmin - 0.5 - PAD_PX).floor().max(0.0),
                    (umx - 0.5 + PAD_PX).ceil().min(umax),
                    (vmx - 0.5 + PAD_PX).ceil().min(vmax),
                )
            };
            // NaN-safe emptiness test.
            if !(u0 <= u1 && v0 <= v1) {
                continue;
            }
            let gap = (lo - o).max(o - hi).max(Vec3::ZERO).length();
            let near = (gap * (1.0 - 1e-5) - BOUND_SLACK_M).max(0.0);
            cands.push(Candidate {
                near,
                prim: i as u32,
                u0: u0 as u32,
                v0: v0 as u32,
                u1: u1 as u32,
                v1: v1 as u32,
            });
        }
        // Nearest bound first (index breaks ties, so the order is fixed).
        cands.sort_unstable_by(|a, b| a.near.total_cmp(&b.near).then(a.prim.cmp(&b.prim)));
        let mut counts = vec![0u32; tiles_x * tiles_y + 1];
        for c in &cands {
            for ty in c.v0 as usize / TILE_PX..=c.v1 as usize / TILE_PX {
                for tx in c.u0 as usize / TILE_PX..=c.u1 as usize / TILE_PX {
                    counts[ty * tiles_x + tx + 1] += 1;
                }
            }
        }
        for k in 1..counts.len() {
            counts[k] += counts[k - 1];
        }
        let offsets = counts;
        let mut fill: Vec<u32> = offsets[..offsets.len() - 1].to_vec();
        let total = offsets.last().copied().unwrap_or(0) as usize;
        let placeholder = Candidate {
            near: 0.0,
            prim: 0,
            u0: 1,
            v0: 1,
            u1: 0,
            v1: 0,
        };
        let mut items = vec![placeholder; total];
        for c in &cands {
            for ty in c.v0 as usize / TILE_PX..=c.v1 as usize / TILE_PX {
                for tx in c.u0 as usize / TILE_PX..=c.u1 as usize / TILE_PX {
                    let slot = &mut fill[ty * tiles_x + tx];
                    items[*slot as usize] = *c;
                    *slot += 1;
                }
            }
        }
        Some(ScreenBins {
            tiles_x,
            offsets,
            items,
        })
    }

    /// The candidates of the tile holding pixel `(u, v)`, nearest first.
    #[inline]
    pub fn tile(&self, u: usize, v: usize) -> &[Candidate] {
        let t = (v / TILE_PX) * self.tiles_x + u / TILE_PX;
        match (self.offsets.get(t), self.offsets.get(t + 1)) {
            (Some(&a), Some(&b)) => self.items.get(a as usize..b as usize).unwrap_or(&[]),
            _ => &[],
        }
    }
}
