//! The ray walk of [`super::VoxelMap`]'s insertion.

#[cfg(test)]
use super::VoxelKey;
use super::key_of;
use glam::DVec3;
#[cfg(test)]
use glam::IVec3;

/// The 3D DDA of Amanatides and Woo over the voxels a segment crosses, from
/// the origin's voxel up to but not including the end's, with OctoMap's
/// `computeRayKeys` choice of axis on ties and its stop once the ray has
/// run its length.
pub(super) struct Dda {
    /// The voxel the walk is in.
    pub(super) key: [i32; 3],
    pub(super) key_end: [i32; 3],
    pub(super) step: [i32; 3],
    pub(super) t_max: [f64; 3],
    pub(super) t_delta: [f64; 3],
    pub(super) length: f64,
}

impl Dda {
    /// The walk at the origin's voxel; `None` when both ends lie in one
    /// voxel (there is nothing to walk).
    pub(super) fn new(origin: DVec3, end: DVec3, r: f64) -> Option<Self> {
        let key = key_of(origin, r);
        let key_end = key_of(end, r);
        if key == key_end {
            return None;
        }
        let d = end - origin;
        let length = d.length();
        let dir = d / length;
        let mut step = [0i32; 3];
        let mut t_max = [f64::MAX; 3];
        let mut t_delta = [f64::MAX; 3];
        for axis in 0..3 {
            let c = dir[axis];
            if c > 0.0 {
                step[axis] = 1;
            } else if c < 0.0 {
                step[axis] = -1;
            }
            if step[axis] != 0 {
                let border = (f64::from(key[axis]) + 0.5 + 0.5 * f64::from(step[axis])) * r;
                t_max[axis] = (border - origin[axis]) / c;
                t_delta[axis] = r / c.abs();
            }
        }
        Some(Self {
            key: key.to_array(),
            key_end: key_end.to_array(),
            step,
            t_max,
            t_delta,
            length,
        })
    }

    /// Moves to the next voxel and returns the axis it stepped along;
    /// `None` at the end of the walk.
    #[cfg(test)]
    pub(super) fn advance(&mut self) -> Option<usize> {
        let t = &self.t_max;
        let axis = if t[0] < t[1] {
            if t[0] < t[2] { 0 } else { 2 }
        } else if t[1] < t[2] {
            1
        } else {
            2
        };
        self.key[axis] += self.step[axis];
        self.t_max[axis] += self.t_delta[axis];
        if self.key == self.key_end {
            return None;
        }
        // The distance travelled is the smallest `t_max` (none is NaN).
        let t = &self.t_max;
        if t[0] > self.length && t[1] > self.length && t[2] > self.length {
            None
        } else {
            Some(axis)
        }
    }
}

/// Calls `visit` for every voxel the segment from `origin` to `end` crosses,
/// in order, from the origin's voxel up to but not including the end's
/// (nothing when both lie in one voxel); see [`Dda`].
#[cfg(test)]
pub(super) fn walk_ray(origin: DVec3, end: DVec3, r: f64, mut visit: impl FnMut(VoxelKey)) {
    let Some(mut ray) = Dda::new(origin, end, r) else {
        return;
    };
    visit(IVec3::from_array(ray.key));
    while ray.advance().is_some() {
        visit(IVec3::from_array(ray.key));
    }
}
