//! Hand-made street scenes for the planner's scenario tests: a row of houses on
//! a street, drawn as labels in "house coordinates" (metres; the recipient's house
//! centred at the origin, its front toward +y, the street beyond).

use doorstep_core::{
    AerialClass, Intrinsics, LabelMap, Pose, T_BODY_DOWNCAM, Transform, Vec2, Vec3,
};

/// Half size of the recipient's house (m).
pub const HOUSE_HALF: Vec2 = Vec2::new(7.0, 5.0);
/// Neighbours' house centres along x (m).
pub const NEIGHBOURS_X: [f32; 2] = [-20.0, 20.0];
/// Lot lines between the houses (m): |x| = 10.
pub const LOT_HALF_WIDTH: f32 = 10.0;
/// Sidewalk band (y, m).
pub const SIDEWALK: (f32, f32) = (13.0, 14.5);
/// Street band (y, m).
pub const STREET: (f32, f32) = (16.0, 24.0);
/// The back fence (y, m).
pub const BACK_FENCE_Y: f32 = -20.0;

/// What to draw.
#[derive(Debug, Clone, Copy)]
pub struct SceneSpec {
    /// Direction of the house's front in the image (rad, from +u toward +v).
    pub front_angle_rad: f32,
    /// Image size (pixels).
    pub size: u32,
    /// Camera height above the ground (m).
    pub height_m: f32,
    /// Drone position in house coordinates (m).
    pub drone_house_m: Vec2,
    /// Fill the back yard with bushes every 3 m.
    pub cluttered_back: bool,
    /// A car on the driveway next to the house.
    pub car_on_driveway: bool,
    /// Bushes every 2 m along both edges of the driveway and the walkway.
    pub lined_paths: bool,
    /// Bushes every 2 m filling the lawn straight in front of the house
    /// (within its width), as in front of a house built close to its street.
    pub planted_front: bool,
    /// Leave the neighbours' houses out (their lots stay lawn).
    pub no_neighbours: bool,
    /// A bush on the lawn at the walkway's west edge, 2.5 m out from the
    /// house: it crowds the walkway's end by the door, not the lawn east of
    /// it.
    pub bush_by_walkway: bool,
    /// Bushes every 2 m inside the back fence only: no room in the back
    /// yard, open lawn beyond its fence.
    pub packed_back_yard: bool,
}

impl Default for SceneSpec {
    fn default() -> Self {
        Self {
            front_angle_rad: std::f32::consts::FRAC_PI_2,
            size: 256,
            height_m: 25.0,
            drone_house_m: Vec2::ZERO,
            cluttered_back: false,
            car_on_driveway: false,
            lined_paths: false,
            planted_front: false,
            no_neighbours: false,
            bush_by_walkway: false,
            packed_back_yard: false,
        }
    }
}

/// The class at a point in house coordinates.
pub fn class_at(spec: &SceneSpec, p: Vec2) -> AerialClass {
    use AerialClass::*;
    let house = |x0: f32| (p.x - x0).abs() <= HOUSE_HALF.x && p.y.abs() <= HOUSE_HALF.y;
    let drive =
        |x0: f32| (p.x - x0 - 3.5).abs() <= 1.75 && (HOUSE_HALF.y..=STREET.0).contains(&p.y);
    let walk =
        |x0: f32| (p.x - x0 + 1.5).abs() <= 0.6 && (HOUSE_HALF.y..=SIDEWALK.0).contains(&p.y);
    let xs = [0.0, NEIGHBOURS_X[0], NEIGHBOURS_X[1]];
    let houses: &[f32] = if spec.no_neighbours { &xs[..1] } else { &xs };
    if houses.iter().any(|&x| house(x)) {
        return Roof;
    }
    if spec.car_on_driveway && (p.x - 3.5).abs() <= 1.0 && (5.5..=10.0).contains(&p.y) {
        return Car;
    }
    if spec.bush_by_walkway && (p - Vec2::new(-2.6, HOUSE_HALF.y + 2.5)).length() <= 0.5 {
        return Vegetation;
    }
    if spec.lined_paths && (HOUSE_HALF.y..SIDEWALK.0).contains(&p.y) && p.y.rem_euclid(2.0) < 0.5 {
        let edges = [3.5 - 1.75, 3.5 + 1.75, -1.5 - 0.6, -1.5 + 0.6];
        if edges.iter().any(|&e| (p.x - e).abs() < 0.25) {
            return Vegetation;
        }
    }
    if xs.iter().any(|&x| drive(x) || walk(x))
        || (SIDEWALK.0..=SIDEWALK.1).contains(&p.y)
        || (STREET.0..=STREET.1).contains(&p.y)
    {
        return Paved;
    }
    // Side fences on the lot lines behind the houses, and the back fence.
    let on_side_line =
        (p.x.abs() - LOT_HALF_WIDTH).abs() <= 0.15 || (p.x.abs() - 30.0).abs() <= 0.15;
    let fence = (on_side_line && p.y < -HOUSE_HALF.y) || (p.y - BACK_FENCE_Y).abs() <= 0.15;
    if fence {
        return Fence;
    }
    if (p - Vec2::new(-5.0, -13.0)).length() <= 1.5 {
        return Tree;
    }
    if spec.planted_front
        && p.x.abs() <= HOUSE_HALF.x
        && (HOUSE_HALF.y + 0.5..SIDEWALK.0).contains(&p.y)
        && p.x.rem_euclid(2.0) < 0.4
        && p.y.rem_euclid(2.0) < 0.4
    {
        return Vegetation;
    }
    if spec.packed_back_yard
        && (BACK_FENCE_Y + 0.5..-HOUSE_HALF.y - 0.5).contains(&p.y)
        && p.x.rem_euclid(2.0) < 0.5
        && p.y.rem_euclid(2.0) < 0.5
    {
        return Vegetation;
    }
    if spec.cluttered_back && p.y < -HOUSE_HALF.y - 0.5 {
        let (fx, fy) = (p.x.rem_euclid(3.0), p.y.rem_euclid(3.0));
        if fx < 0.4 && fy < 0.4 {
            return Vegetation;
        }
    }
    Grass
}

/// A rendered scene: labels, camera, and the maps between image and house.
pub struct Scene {
    /// The spec.
    pub spec: SceneSpec,
    /// The labels.
    pub labels: LabelMap,
    /// Intrinsics (90 deg field of view).
    pub intrinsics: Intrinsics,
    /// An odometry pose of the camera; world = house coordinates rotated.
    pub t_world_cam: Transform,
}

impl Scene {
    /// Unit image direction of the house's +x and +y axes.
    pub fn axes(&self) -> (Vec2, Vec2) {
        let front = Vec2::from_angle(self.spec.front_angle_rad);
        // Right-handed with the down camera's z (into the ground): house x, y, -z.
        (front.perp(), front)
    }

    /// Metres per pixel.
    pub fn m_per_px(&self) -> f32 {
        self.spec.height_m / self.intrinsics.fx
    }

    /// House coordinates (m) of an image point.
    pub fn to_house(&self, p_px: Vec2) -> Vec2 {
        let (ax, ay) = self.axes();
        let d = (p_px - Vec2::new(self.intrinsics.cx, self.intrinsics.cy)) * self.m_per_px();
        self.spec.drone_house_m + Vec2::new(d.dot(ax), d.dot(ay))
    }

    /// Draws a scene.
    pub fn new(spec: SceneSpec) -> Self {
        let intrinsics = Intrinsics::from_hfov(spec.size, spec.size, 90f32.to_radians());
        let mut s = Scene {
            spec,
            labels: LabelMap::filled(0, 0, AerialClass::Grass),
            intrinsics,
            t_world_cam: Pose::new(Vec3::new(0.0, 0.0, spec.height_m), 0.0)
                .to_transform()
                .compose(&T_BODY_DOWNCAM),
        };
        let n = spec.size as usize;
        s.labels = LabelMap::from_fn(n, n, |u, v| {
            class_at(&spec, s.to_house(Vec2::new(u as f32 + 0.5, v as f32 + 0.5)))
        });
        s
    }
}
