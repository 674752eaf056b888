//! Where a fixed door stands against the roof outline: its normal taken
//! from the outline's wall, its point on that wall when no plane fits the
//! depth, and whether it lies on the roof the arrival image saw.

use super::super::config::DoorConfig;
use super::{DoorStage, median_depth};
use doorstep_core::{DepthImage, Transform, Vec2, Vec3};

/// A roof outline's edge this near a door (m) may be the door's wall: the
/// eaves stand out from the wall by up to about a metre.
const WALL_SEARCH_M: f32 = 1.5;

/// [`DoorStage::arrival_footprint`]'s slack over
/// `DoorCheckConfig::max_distance_m` (m): the arrival image is higher and
/// sees the roof from its centre, the spot's image from beside it.
pub const ARRIVAL_ROOF_SLACK_M: f32 = 1.0;

impl DoorStage {
    /// Whether a door's point lies as near the arrival image's roof as the
    /// chosen footprint allows it to lie near that one (see
    /// [`Self::arrival_footprint`]); the reason when not.
    pub(super) fn near_arrival_roof(&self, point: Vec3, config: &DoorConfig) -> Result<(), String> {
        let Some(arrival) = &self.arrival_footprint else {
            return Ok(());
        };
        let max_m = config.check.max_distance_m + ARRIVAL_ROOF_SLACK_M;
        let d = arrival.outline.distance(point.truncate());
        if d <= max_m {
            return Ok(());
        }
        Err(format!(
            "the door at ({:.1}, {:.1}) lies {d:.1} m from the recipient's roof as the \
             arrival image saw it over the GPS point (at most {max_m:.1} m): a neighbour's, \
             on a roof a later view merged with the recipient's; keep searching",
            point.x, point.y
        ))
    }

    /// The door's outward normal: the roof outline's outward normal at the
    /// wall nearest the door when the fitted one is within
    /// `DoorConfig::wall_snap_deg` of it, the fitted one otherwise. A door
    /// lies in a wall and the aerial outline's edges run along the walls,
    /// so the outline knows the wall's direction better than a few hundred
    /// noisy stereo points on a door 3 m away: a 10 deg error in the normal
    /// is 0.17 m at the drop point, and the error of one frame's fit is
    /// often more.
    pub(super) fn wall_normal(&self, point: Vec3, fitted: Vec3, config: &DoorConfig) -> Vec3 {
        let n = fitted.truncate();
        if n.length() < 1e-3 {
            return fitted;
        }
        match self.outline_wall(point.truncate(), n.normalize()) {
            Some(wall) if wall.dot(n.normalize()) >= config.wall_snap_deg.to_radians().cos() => {
                wall.extend(0.0)
            }
            _ => fitted,
        }
    }

    /// The outward normal of the roof outline's edge near `p` (within
    /// [`WALL_SEARCH_M`]) that faces most along `toward`: at a corner two
    /// walls are near, and the nearest need not be the door's.
    fn outline_wall(&self, p: Vec2, toward: Vec2) -> Option<Vec2> {
        let v = self.footprint.outline.vertices();
        (0..v.len())
            .filter_map(|i| {
                let (a, b) = (v[i], v[(i + 1) % v.len()]);
                let ab = b - a;
                let len = ab.length();
                if len < 1e-3 {
                    return None;
                }
                let t = ((p - a).dot(ab) / (len * len)).clamp(0.0, 1.0);
                let d = (a + ab * t - p).length();
                // Counter-clockwise: the inside is on the left of a -> b.
                let outward = -(ab / len).perp();
                (d <= WALL_SEARCH_M).then_some(outward)
            })
            .max_by(|x, y| x.dot(toward).total_cmp(&y.dot(toward)))
    }

    /// The door's point and normal when no plane fits its depth: the box
    /// centre's ray at the box's median depth, and the outward normal of the
    /// roof outline's nearest wall (facing the camera); `None` without depth
    /// or an outline.
    pub(super) fn on_outline_wall(
        &self,
        bbox: &doorstep_perception::door::ImageBox,
        depth: &DepthImage,
        k: &doorstep_core::Intrinsics,
        t_world_cam: &Transform,
    ) -> Option<(Vec3, Vec3)> {
        let z = median_depth(depth, bbox)?;
        let c = bbox.center();
        let point = t_world_cam.transform_point(k.back_project(c.x, c.y, z));
        if !point.is_finite() {
            return None;
        }
        let to_camera = (t_world_cam.translation - point)
            .truncate()
            .normalize_or_zero();
        let wall = self.outline_wall(point.truncate(), to_camera)?;
        (wall.dot(to_camera) > 0.0).then(|| (point, wall.extend(0.0)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::mission::testing::door_context;

    #[test]
    fn a_door_far_from_the_roof_the_arrival_saw_is_a_neighbours() {
        let mut ctx = door_context();
        ctx.keep_snapshot("arrival");
        ctx.ensure_door_stage().unwrap();
        let stage = ctx.door.as_ref().unwrap();
        assert!(stage.arrival_footprint.is_some());
        let config = DoorConfig::default();
        // On the front wall, under the eaves: the recipient's.
        assert_eq!(
            stage.near_arrival_roof(Vec3::new(2.0, 4.8, 1.0), &config),
            Ok(())
        );
        // On the neighbour's front wall, 20 m east.
        let e = stage
            .near_arrival_roof(Vec3::new(20.0, 4.8, 1.0), &config)
            .unwrap_err();
        assert!(e.contains("arrival image"), "{e}");
    }
}
