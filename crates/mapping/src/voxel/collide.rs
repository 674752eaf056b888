//! Collision queries on the voxel map: a sphere swept along a segment
//! (the replanner's and the approach's check of a path) and a vertical
//! column (the way down to a landing). Unknown voxels never collide.

use super::distance::{point_segment_distance, segment_box_distance};
use super::{BLOCK_SHIFT, BLOCK_SIDE, Block, VoxelMap, VoxelState};
use glam::{IVec3, Vec2, Vec3};

impl VoxelMap {
    /// Whether an occupied voxel whose centre lies between heights `z_lo`
    /// and `z_hi` (m) comes within `radius_m` of the vertical axis through
    /// `axis` (its square, seen from above): a vertical cylinder's check,
    /// for the way down to a landing, whose bottom the caller puts above the
    /// ground's noise. Unknown voxels do not collide.
    pub fn column_collides(&self, axis: Vec2, z_lo: f32, z_hi: f32, radius_m: f32) -> bool {
        if !(axis.is_finite() && z_lo.is_finite() && z_hi.is_finite() && radius_m.is_finite()) {
            return false;
        }
        let r = self.config.resolution_m;
        let half = 0.5 * r;
        let radius = radius_m.max(0.0);
        let lo = self.key((axis - Vec2::splat(radius)).extend(z_lo));
        let hi = self.key((axis + Vec2::splat(radius)).extend(z_hi));
        for z in lo.z..=hi.z {
            for y in lo.y..=hi.y {
                for x in lo.x..=hi.x {
                    let key = IVec3::new(x, y, z);
                    let c = self.voxel_center(key);
                    if c.z < z_lo || c.z > z_hi {
                        continue;
                    }
                    // The nearest point of the voxel's square to the axis.
                    let d = (axis - c.truncate()).abs() - Vec2::splat(half);
                    if d.max(Vec2::ZERO).length() <= radius
                        && self.state_at(key) == VoxelState::Occupied
                    {
                        return true;
                    }
                }
            }
        }
        false
    }

    /// Whether a sphere of `radius_m` swept from `a` to `b` touches an
    /// occupied voxel (its cube, not just its centre). Unknown voxels do not
    /// collide: a planner that must stay in observed space checks
    /// [`Self::state`] along its path as well.
    pub fn segment_collides(&self, a: Vec3, b: Vec3, radius_m: f32) -> bool {
        if !(a.is_finite() && b.is_finite() && radius_m.is_finite()) {
            return false;
        }
        let radius = radius_m.max(0.0);
        let r = self.config.resolution_m;
        let half = Vec3::splat(0.5 * r);
        let half_diagonal = half.length();
        let block_half = half * BLOCK_SIDE as f32;
        let block_half_diagonal = block_half.length();
        let lo = self.key(a.min(b) - Vec3::splat(radius)) >> BLOCK_SHIFT;
        let hi = self.key(a.max(b) + Vec3::splat(radius)) >> BLOCK_SHIFT;
        let span = (hi - lo + IVec3::ONE).as_dvec3();
        let visit_all = span.x * span.y * span.z > self.index.len() as f64;
        let check_block = |bkey: IVec3, block: &Block| -> bool {
            let origin = (bkey << BLOCK_SHIFT).as_vec3() * r;
            let centre = origin + block_half;
            if point_segment_distance(centre, a, b) > radius + block_half_diagonal {
                return false;
            }
            for (i, &l) in block.log_odds.iter().enumerate() {
                if l < self.log_threshold || !block.is_observed(i) {
                    continue;
                }
                let i = i as i32;
                let local = IVec3::new(
                    i & (BLOCK_SIDE - 1),
                    (i >> BLOCK_SHIFT) & (BLOCK_SIDE - 1),
                    i >> (2 * BLOCK_SHIFT),
                );
                let c = origin + (local.as_vec3() + Vec3::splat(0.5)) * r;
                let dc = point_segment_distance(c, a, b);
                if dc <= radius {
                    return true;
                }
                if dc <= radius + half_diagonal && segment_box_distance(a, b, c, half) <= radius {
                    return true;
                }
            }
            false
        };
        if visit_all {
            self.index.iter().any(|(&bkey, &bi)| {
                let inside = bkey.cmpge(lo).all() && bkey.cmple(hi).all();
                inside
                    && self
                        .blocks
                        .get(bi as usize)
                        .is_some_and(|block| check_block(bkey, block))
            })
        } else {
            for z in lo.z..=hi.z {
                for y in lo.y..=hi.y {
                    for x in lo.x..=hi.x {
                        let bkey = IVec3::new(x, y, z);
                        let Some(&bi) = self.index.get(&bkey) else {
                            continue;
                        };
                        if let Some(block) = self.blocks.get(bi as usize)
                            && check_block(bkey, block)
                        {
                            return true;
                        }
                    }
                }
            }
            false
        }
    }
}
