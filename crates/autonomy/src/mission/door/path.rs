//! The path a door phase flies, and where along it the drone is.
//!
//! Every door phase that moves (the route, the flight nearer a far door,
//! the frontier's goals, the approach) holds one [`FlightPath`]: its
//! points at flight height, the first where the drone was when it was
//! planned, and the index of the next point to fly to. The drone is
//! steered through it ([`super::steer`]), its rest is checked on the voxel
//! map at every look ([`super::DoorStage::replan_rest`]), and it is done
//! once its end is reached.

use super::steer::steer;
use doorstep_core::Vec3;

/// A path being flown; see the module docs.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct FlightPath {
    points: Vec<Vec3>,
    next: usize,
}

impl FlightPath {
    /// A path flown from its first point (where the drone is): the next
    /// point is the second.
    pub fn new(points: Vec<Vec3>) -> Self {
        let next = 1.min(points.len());
        Self { points, next }
    }

    /// Its points, the first where it was planned from.
    pub fn points(&self) -> &[Vec3] {
        &self.points
    }

    /// The index of the next point to fly to (`points().len()` when done).
    pub fn next_index(&self) -> usize {
        self.next
    }

    /// The next point to fly to; `None` when done.
    pub fn next_point(&self) -> Option<Vec3> {
        self.points.get(self.next).copied()
    }

    /// Its end.
    pub fn end(&self) -> Option<Vec3> {
        self.points.last().copied()
    }

    /// Whether nothing is left to fly (the end reached, or no path).
    pub fn is_done(&self) -> bool {
        self.next >= self.points.len()
    }

    /// Whether the next point is the end.
    pub fn on_last_leg(&self) -> bool {
        self.next + 1 == self.points.len()
    }

    /// The end is reached: nothing is left.
    pub fn finish(&mut self) {
        self.next = self.points.len();
    }

    /// No path.
    pub fn clear(&mut self) {
        *self = Self::default();
    }

    /// `here` and the points still to fly.
    pub fn rest_from(&self, here: Vec3) -> Vec<Vec3> {
        let mut rest = vec![here];
        rest.extend_from_slice(self.points.get(self.next..).unwrap_or(&[]));
        rest
    }

    /// Where to send the drone at `here` ([`steer`]; it steps the next
    /// point over waypoints passed, never over the end); `None` when done.
    pub fn steer(
        &mut self,
        here: Vec3,
        lookahead_m: f32,
        clear: impl FnMut(Vec3, Vec3) -> bool,
    ) -> Option<Vec3> {
        steer(&self.points, &mut self.next, here, lookahead_m, clear)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_path_is_flown_from_its_second_point_to_its_end() {
        let p = |x: f32| Vec3::new(x, 0.0, 1.5);
        let mut path = FlightPath::new(vec![p(0.0), p(1.0), p(2.0)]);
        assert_eq!((path.next_index(), path.next_point()), (1, Some(p(1.0))));
        assert_eq!(path.rest_from(p(0.1)), vec![p(0.1), p(1.0), p(2.0)]);
        assert!(!path.on_last_leg() && !path.is_done());
        // Past the middle point, steering steps over it.
        path.steer(p(1.0), 0.6, |_, _| true);
        assert!(path.on_last_leg());
        path.finish();
        assert!(path.is_done());
        assert_eq!((path.next_point(), path.end()), (None, Some(p(2.0))));
        assert_eq!(path.rest_from(p(2.0)), vec![p(2.0)]);
        path.clear();
        assert!(path.is_done() && path.end().is_none());
        // A one-point path is done from the start.
        assert!(FlightPath::new(vec![p(0.0)]).is_done());
    }
}
