//! Is a door seen from 2 m the recipient's front door?
//!
//! Two checks on a door's fused pose (its point and outward normal, world),
//! against what the aerial image said about the house:
//!
//! * **the recipient's**: the door's point lies on or within
//!   [`DoorCheckConfig::max_distance_m`] of the chosen roof's outline. A
//!   neighbour's door is on another roof, metres away across the side yard;
//!   the recipient's stands under its own eaves (inside the outline seen from
//!   above) or just outside it (a porch, a segmentation edge).
//! * **the front door**: its horizontal normal points with the estimated
//!   front of the house (the street side): `normal . front >=`
//!   [`DoorCheckConfig::min_front_dot`]. A door that faces away from the
//!   street is on the back half (a back or patio door).
//!
//! A garage door is told apart by the detector's kind, not here.

use super::footprint::RoofFootprint;
use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// The thresholds of [`check_front_door`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DoorCheckConfig {
    /// Farthest a door's point may lie outside the roof's outline (m): a
    /// deep porch or a recessed door under a roof the segmentation cut short.
    pub max_distance_m: f32,
    /// Smallest dot product of the door's horizontal normal with the front
    /// direction. 0: a door facing anywhere into the street's half-plane is a
    /// front door, one facing away is not.
    pub min_front_dot: f32,
}

impl Default for DoorCheckConfig {
    fn default() -> Self {
        Self {
            max_distance_m: 1.5,
            min_front_dot: 0.0,
        }
    }
}

/// Why a seen door is not the one to deliver to.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum DoorRejection {
    /// The door is on another house.
    #[error(
        "the door at ({:.1}, {:.1}) is {distance_m:.1} m from the recipient's roof outline \
         (at most {max_m} m): not the recipient's (a neighbour's?); keep searching",
        point.x, point.y
    )]
    NotRecipients {
        /// The door's point, world (x, y).
        point: Vec2,
        /// Its distance to the roof's outline (m; 0 inside).
        distance_m: f32,
        /// The threshold (m).
        max_m: f32,
    },
    /// The door faces away from the street.
    #[error(
        "the door faces {:.2}, {:.2} against the house's front {:.2}, {:.2} (dot {dot:.2} < \
         {min_dot}): not the front door (a back door?); keep searching",
        normal.x, normal.y, front.x, front.y
    )]
    NotFrontDoor {
        /// The door's horizontal unit normal.
        normal: Vec2,
        /// The front direction used (unit).
        front: Vec2,
        /// Their dot product.
        dot: f32,
        /// The threshold.
        min_dot: f32,
    },
    /// The normal has no horizontal direction (or the inputs are not finite).
    #[error("the door's normal {0} is not horizontal enough to tell which way it faces")]
    NoFacing(Vec3),
}

/// Checks a door's point and outward normal (world) against the recipient's
/// footprint and, when known, the house's front direction (world x, y, from
/// the house toward the street). See the module docs.
pub fn check_front_door(
    door_point: Vec3,
    door_normal: Vec3,
    footprint: &RoofFootprint,
    front: Option<Vec2>,
    config: &DoorCheckConfig,
) -> Result<(), DoorRejection> {
    let normal = door_normal.truncate();
    if !(door_point.is_finite() && normal.is_finite()) || normal.length() < 1e-3 {
        return Err(DoorRejection::NoFacing(door_normal));
    }
    let normal = normal.normalize();
    let point = door_point.truncate();
    let distance_m = footprint.outline.distance(point);
    if distance_m > config.max_distance_m {
        return Err(DoorRejection::NotRecipients {
            point,
            distance_m,
            max_m: config.max_distance_m,
        });
    }
    if let Some(front) = front.filter(|f| f.is_finite() && f.length() > 1e-6) {
        let front = front.normalize();
        let dot = normal.dot(front);
        if dot < config.min_front_dot {
            return Err(DoorRejection::NotFrontDoor {
                normal,
                front,
                dot,
                min_dot: config.min_front_dot,
            });
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::route::config::RouteConfig;
    use crate::route::footprint::footprint_from_roof_mask;
    use crate::route::test_scenes::{roof_mask, scene};

    #[test]
    fn front_back_and_neighbours_doors() {
        let (labels, aerial) = scene(0.0);
        let f = footprint_from_roof_mask(&aerial, &roof_mask(&labels), &RouteConfig::default())
            .unwrap();
        let c = DoorCheckConfig::default();
        let south = Some(-Vec2::Y);
        // The front door on the south wall, facing the street.
        assert_eq!(
            check_front_door(Vec3::new(9.0, 0.0, 1.0), -Vec3::Y, &f, south, &c),
            Ok(())
        );
        // Recessed 0.8 m under the roof, facing south-east: still the front.
        let n = Vec3::new(0.6, -0.8, 0.05);
        assert_eq!(
            check_front_door(Vec3::new(3.0, 0.8, 1.0), n, &f, south, &c),
            Ok(())
        );
        // A back door on the north wing's north wall.
        let e = check_front_door(Vec3::new(3.0, 12.0, 1.0), Vec3::Y, &f, south, &c).unwrap_err();
        assert!(
            matches!(e, DoorRejection::NotFrontDoor { dot, .. } if dot < -0.9),
            "{e}"
        );
        assert!(e.to_string().contains("not the front door"));
        // A neighbour's door 6 m east of the house.
        let e = check_front_door(Vec3::new(18.0, 0.0, 1.0), -Vec3::Y, &f, south, &c).unwrap_err();
        assert!(
            matches!(e, DoorRejection::NotRecipients { distance_m, .. } if distance_m > 5.5),
            "{e}"
        );
        assert!(e.to_string().contains("not the recipient's"));
        // Without a front estimate only the footprint is checked.
        assert_eq!(
            check_front_door(Vec3::new(3.0, 12.0, 1.0), Vec3::Y, &f, None, &c),
            Ok(())
        );
        assert!(matches!(
            check_front_door(Vec3::new(3.0, 12.0, 1.0), Vec3::Z, &f, south, &c),
            Err(DoorRejection::NoFacing(_))
        ));
    }
}
