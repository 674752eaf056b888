//! The aerial occupancy grid (paper Sec. V, "Aerial Occupancy Map").
//!
//! One cell per label pixel (or per `factor x factor` block after
//! [`AerialOccupancyGrid::coarsened`]), on the ground plane under the camera.
//! A cell's world position is where the ray through its centre meets the ground
//! `height_m` below the camera: for the level down camera this is exactly the
//! paper's Eq. 7 back-projection, `U = h (u - O_x) / f_x`, `V = h (v - O_y) / f_y`,
//! composed with the estimated `T_world_cam`. The grid inherits the odometry's
//! error: it is a map in the drone's estimated world frame.

use doorstep_core::{AerialClass, Intrinsics, LabelMap, Transform};
use glam::{Vec2, Vec3};
use serde::{Deserialize, Serialize};

/// What a cell holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Occupancy {
    /// Paved area or grass: open ground.
    Free,
    /// Roof or an obstacle class.
    Occupied,
}

impl Occupancy {
    /// The paper's rule: roof and obstacles occupied, paved and grass free.
    pub fn of_class(class: AerialClass) -> Self {
        if class.is_obstacle() {
            Occupancy::Occupied
        } else {
            Occupancy::Free
        }
    }
}

/// A grid cell by column `i` (along image `u`) and row `j` (along image `v`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
pub struct Cell {
    /// Column.
    pub i: u32,
    /// Row.
    pub j: u32,
}

impl Cell {
    /// The cell at column `i`, row `j`.
    pub fn new(i: u32, j: u32) -> Self {
        Self { i, j }
    }
}

/// Why a grid could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MappingError {
    /// The label map has no pixels.
    #[error("the label map is {width}x{height}: an occupancy grid needs at least one pixel")]
    EmptyMap {
        /// Width (pixels).
        width: usize,
        /// Height (pixels).
        height: usize,
    },
    /// The height is not a positive finite number.
    #[error("the capture height is {0} m: it must be a finite number > 0 (no range reading?)")]
    BadHeight(f32),
    /// The intrinsics are unusable.
    #[error("the intrinsics are not usable ({0}); check the camera calibration")]
    BadIntrinsics(String),
    /// The pixels are not square, so cells would not be square.
    #[error(
        "fx = {fx} and fy = {fy} differ by more than 1%: square grid cells need square \
         pixels; resample the label map first"
    )]
    NonSquarePixels {
        /// Focal length along x (pixels).
        fx: f32,
        /// Focal length along y (pixels).
        fy: f32,
    },
    /// The camera does not look down.
    #[error(
        "the camera's optical axis points {axis_world:?} in the world: the aerial grid needs \
         a downward-looking camera (use the down camera's T_world_cam)"
    )]
    NotLookingDown {
        /// The optical axis in the world frame.
        axis_world: Vec3,
    },
    /// A coarsening factor of zero.
    #[error("the coarsening factor must be at least 1")]
    ZeroFactor,
}

/// Largest relative difference between `fx` and `fy` for square cells.
const SQUARE_PIXEL_TOLERANCE: f32 = 0.01;
/// The optical axis must point at least this much downward (cosine to -z).
const MIN_DOWNWARD_COS: f32 = 0.9;

/// The aerial occupancy grid.
#[derive(Debug, Clone, PartialEq)]
pub struct AerialOccupancyGrid {
    width: usize,
    height: usize,
    cells: Vec<Occupancy>,
    /// Label pixels per cell side.
    factor: u32,
    intrinsics: Intrinsics,
    t_world_cam: Transform,
    ground_z_m: f32,
    resolution_m: f32,
}

impl AerialOccupancyGrid {
    /// Builds the grid from a segmented down image taken `height_m` above the
    /// ground (range finder) by a camera at `t_world_cam` (estimated). The
    /// intrinsics are rescaled to the label map's size when they differ.
    pub fn from_labels(
        labels: &LabelMap,
        intrinsics: &Intrinsics,
        height_m: f32,
        t_world_cam: &Transform,
    ) -> Result<Self, MappingError> {
        let (w, h) = (labels.width(), labels.height());
        if w == 0 || h == 0 {
            return Err(MappingError::EmptyMap {
                width: w,
                height: h,
            });
        }
        if !(height_m.is_finite() && height_m > 0.0) {
            return Err(MappingError::BadHeight(height_m));
        }
        if intrinsics.width == 0 || intrinsics.height == 0 {
            return Err(MappingError::BadIntrinsics("zero image size".into()));
        }
        let k = if intrinsics.width as usize != w || intrinsics.height as usize != h {
            intrinsics.scaled_to(w as u32, h as u32)
        } else {
            *intrinsics
        };
        if !([k.fx, k.fy, k.cx, k.cy].iter().all(|x| x.is_finite()) && k.fx > 0.0 && k.fy > 0.0) {
            return Err(MappingError::BadIntrinsics(format!(
                "fx {}, fy {}, cx {}, cy {}",
                k.fx, k.fy, k.cx, k.cy
            )));
        }
        if (k.fx - k.fy).abs() > SQUARE_PIXEL_TOLERANCE * k.fx {
            return Err(MappingError::NonSquarePixels { fx: k.fx, fy: k.fy });
        }
        let axis_world = t_world_cam.transform_vector(Vec3::Z);
        let downward = axis_world.dot(-Vec3::Z) >= MIN_DOWNWARD_COS * axis_world.length();
        if !downward {
            return Err(MappingError::NotLookingDown { axis_world });
        }
        Ok(Self {
            width: w,
            height: h,
            cells: labels
                .as_slice()
                .iter()
                .map(|&c| Occupancy::of_class(c))
                .collect(),
            factor: 1,
            intrinsics: k,
            t_world_cam: *t_world_cam,
            ground_z_m: t_world_cam.translation.z - height_m,
            resolution_m: height_m / k.fx,
        })
    }

    /// Columns.
    pub fn width(&self) -> usize {
        self.width
    }

    /// Rows.
    pub fn height(&self) -> usize {
        self.height
    }

    /// Cell side on the ground (m): `factor * h / f` (Eq. 7).
    pub fn resolution_m(&self) -> f32 {
        self.resolution_m * self.factor as f32
    }

    /// World height of the ground plane the grid lies on (m).
    pub fn ground_z_m(&self) -> f32 {
        self.ground_z_m
    }

    /// The cell's occupancy, `None` outside the grid.
    pub fn occupancy(&self, cell: Cell) -> Option<Occupancy> {
        let (i, j) = (cell.i as usize, cell.j as usize);
        if i < self.width && j < self.height {
            self.cells.get(j * self.width + i).copied()
        } else {
            None
        }
    }

    /// Whether the cell is inside the grid and free.
    pub fn is_free(&self, cell: Cell) -> bool {
        self.occupancy(cell) == Some(Occupancy::Free)
    }

    /// Number of cells with the given occupancy.
    pub fn count(&self, occupancy: Occupancy) -> usize {
        self.cells.iter().filter(|&&c| c == occupancy).count()
    }

    /// The image point (label pixels) at the centre of a cell.
    fn cell_center_px(&self, cell: Cell) -> Vec2 {
        let f = self.factor as f32;
        Vec2::new((cell.i as f32 + 0.5) * f, (cell.j as f32 + 0.5) * f)
    }

    /// The ground point (world frame) at the centre of a cell: the ray through
    /// it meets the ground plane (Eq. 7 for a level camera). Cells outside the
    /// grid extrapolate.
    pub fn cell_to_world(&self, cell: Cell) -> Vec3 {
        let p = self.cell_center_px(cell);
        self.pixel_to_world(p)
    }

    fn pixel_to_world(&self, p: Vec2) -> Vec3 {
        let origin = self.t_world_cam.translation;
        let ray = self
            .t_world_cam
            .transform_vector(self.intrinsics.back_project(p.x, p.y, 1.0));
        // The camera looks down (checked at construction), so ray.z < 0.
        let t = (self.ground_z_m - origin.z) / ray.z.min(-f32::EPSILON);
        origin + ray * t
    }

    /// The cell containing the ground point below (or above) `p_world`, `None`
    /// outside the grid.
    pub fn world_to_cell(&self, p_world: Vec3) -> Option<Cell> {
        let on_ground = Vec3::new(p_world.x, p_world.y, self.ground_z_m);
        let p_cam = self.t_world_cam.inverse().transform_point(on_ground);
        let (u, v) = self.intrinsics.project(p_cam)?;
        let f = self.factor as f32;
        let (i, j) = ((u / f).floor(), (v / f).floor());
        if !(i.is_finite() && j.is_finite()) || i < 0.0 || j < 0.0 {
            return None;
        }
        let (i, j) = (i as usize, j as usize);
        (i < self.width && j < self.height).then(|| Cell::new(i as u32, j as u32))
    }

    /// A coarser grid of `factor x factor` blocks, occupied when any cell of
    /// the block is (conservative, for path search); edge blocks may be partial.
    pub fn coarsened(&self, factor: u32) -> Result<Self, MappingError> {
        if factor == 0 {
            return Err(MappingError::ZeroFactor);
        }
        let f = factor as usize;
        let (w, h) = (self.width.div_ceil(f), self.height.div_ceil(f));
        let mut cells = vec![Occupancy::Free; w * h];
        for j in 0..self.height {
            for i in 0..self.width {
                if self.cells.get(j * self.width + i) == Some(&Occupancy::Occupied)
                    && let Some(c) = cells.get_mut((j / f) * w + i / f)
                {
                    *c = Occupancy::Occupied;
                }
            }
        }
        Ok(Self {
            width: w,
            height: h,
            cells,
            factor: self.factor * factor,
            ..self.clone()
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use doorstep_core::{Pose, T_BODY_DOWNCAM};
    use proptest::prelude::*;

    fn labels() -> LabelMap {
        // 64x64: a roof block, a tree pixel, paved and grass halves.
        LabelMap::from_fn(64, 64, |u, v| {
            if (20..40).contains(&u) && (10..30).contains(&v) {
                AerialClass::Roof
            } else if (u, v) == (5, 50) {
                AerialClass::Tree
            } else if v >= 45 {
                AerialClass::Paved
            } else {
                AerialClass::Grass
            }
        })
    }

    fn down(x: f32, y: f32, z: f32, yaw: f32) -> Transform {
        Pose::new(Vec3::new(x, y, z), yaw)
            .to_transform()
            .compose(&T_BODY_DOWNCAM)
    }

    #[test]
    fn occupancy_follows_the_papers_classes_and_resolution_the_height() {
        let k = Intrinsics::from_hfov(64, 64, 90f32.to_radians()); // f = 32
        let g = AerialOccupancyGrid::from_labels(&labels(), &k, 16.0, &down(0.0, 0.0, 18.0, 0.0))
            .unwrap();
        assert_eq!(g.resolution_m(), 0.5);
        assert_eq!(g.ground_z_m(), 2.0);
        assert_eq!(g.occupancy(Cell::new(25, 15)), Some(Occupancy::Occupied));
        assert_eq!(g.occupancy(Cell::new(5, 50)), Some(Occupancy::Occupied));
        assert!(g.is_free(Cell::new(5, 51)) && g.is_free(Cell::new(0, 0)));
        assert_eq!(g.occupancy(Cell::new(64, 0)), None);
        assert_eq!(g.count(Occupancy::Occupied), 401);
        // Intrinsics at another resolution are rescaled.
        let k2 = Intrinsics::from_hfov(128, 128, 90f32.to_radians());
        let g2 = AerialOccupancyGrid::from_labels(&labels(), &k2, 16.0, &down(0.0, 0.0, 18.0, 0.0))
            .unwrap();
        assert_eq!(g2.resolution_m(), 0.5);
    }

    #[test]
    fn cell_centres_land_where_eq7_says() {
        let k = Intrinsics::from_hfov(64, 64, 90f32.to_radians());
        let t = down(10.0, -4.0, 20.0, 0.7);
        let g = AerialOccupancyGrid::from_labels(&labels(), &k, 20.0, &t).unwrap();
        // The cell just below-right of the principal point.
        let p = g.cell_to_world(Cell::new(32, 32));
        let want = t.transform_point(k.back_project(32.5, 32.5, 20.0));
        assert!((p - want).length() < 1e-4, "{p} vs {want}");
        assert!(p.z.abs() < 1e-4);
        // Neighbouring cells are one resolution apart.
        let q = g.cell_to_world(Cell::new(33, 32));
        assert!(((q - p).length() - g.resolution_m()).abs() < 1e-4);
        assert_eq!(g.world_to_cell(Vec3::new(1000.0, 0.0, 0.0)), None);
    }

    #[test]
    fn coarsening_is_conservative() {
        let k = Intrinsics::from_hfov(64, 64, 90f32.to_radians());
        let g = AerialOccupancyGrid::from_labels(&labels(), &k, 16.0, &down(0.0, 0.0, 16.0, 0.0))
            .unwrap();
        let c = g.coarsened(4).unwrap();
        assert_eq!((c.width(), c.height()), (16, 16));
        assert_eq!(c.resolution_m(), 2.0);
        assert_eq!(c.occupancy(Cell::new(1, 12)), Some(Occupancy::Occupied)); // the tree
        assert!(c.is_free(Cell::new(0, 12)));
        // The coarse cell's centre is the centre of its 4x4 block.
        let a = c.cell_to_world(Cell::new(1, 12));
        let b = (g.cell_to_world(Cell::new(5, 49)) + g.cell_to_world(Cell::new(6, 50))) / 2.0;
        assert!((a - b).length() < 1e-3);
        assert_eq!(
            c.world_to_cell(g.cell_to_world(Cell::new(5, 50))),
            Some(Cell::new(1, 12))
        );
        assert_eq!(g.coarsened(0), Err(MappingError::ZeroFactor));
    }

    #[test]
    fn bad_inputs_are_errors() {
        let k = Intrinsics::from_hfov(64, 64, 90f32.to_radians());
        let t = down(0.0, 0.0, 20.0, 0.0);
        let e = |r: Result<AerialOccupancyGrid, MappingError>| r.unwrap_err();
        assert!(matches!(
            e(AerialOccupancyGrid::from_labels(
                &LabelMap::filled(0, 3, AerialClass::Grass),
                &k,
                20.0,
                &t
            )),
            MappingError::EmptyMap { .. }
        ));
        assert!(matches!(
            e(AerialOccupancyGrid::from_labels(
                &labels(),
                &k,
                f32::NAN,
                &t
            )),
            MappingError::BadHeight(_)
        ));
        assert!(matches!(
            e(AerialOccupancyGrid::from_labels(&labels(), &k, -1.0, &t)),
            MappingError::BadHeight(_)
        ));
        let skew = Intrinsics {
            fy: k.fx * 1.2,
            ..k
        };
        assert!(matches!(
            e(AerialOccupancyGrid::from_labels(&labels(), &skew, 20.0, &t)),
            MappingError::NonSquarePixels { .. }
        ));
        let front = Pose::new(Vec3::new(0.0, 0.0, 2.0), 0.0)
            .to_transform()
            .compose(&doorstep_core::T_BODY_FRONTCAM);
        assert!(matches!(
            e(AerialOccupancyGrid::from_labels(&labels(), &k, 2.0, &front)),
            MappingError::NotLookingDown { .. }
        ));
        let msg = e(AerialOccupancyGrid::from_labels(&labels(), &skew, 20.0, &t)).to_string();
        assert!(msg.contains("square"), "{msg}");
    }

    proptest! {
        #[test]
        fn world_cell_round_trip(i in 0u32..64, j in 0u32..64, x in -50.0f32..50.0, y in -50.0f32..50.0,
                                 h in 5.0f32..40.0, yaw in -3.2f32..3.2) {
            let k = Intrinsics::from_hfov(64, 64, 90f32.to_radians());
            let g = AerialOccupancyGrid::from_labels(&labels(), &k, h, &down(x, y, h, yaw)).unwrap();
            let c = Cell::new(i, j);
            prop_assert_eq!(g.world_to_cell(g.cell_to_world(c)), Some(c));
        }
    }
}
