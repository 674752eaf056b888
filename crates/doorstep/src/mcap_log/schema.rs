//! doorstep's types as Foxglove's messages: stamps, vectors, poses,
//! transforms, camera calibrations, images, the door's boxes, paths and the
//! scene's markers (a safe spot, a door), for [`super::write`].

use super::frames;
use super::recorder::{LoggedDetections, LoggedImage};
use super::sim_nanos;
use doorstep_core::{Intrinsics, Quat, Transform, Vec3};
use doorstep_perception::door::DoorKind;
use foxglove::schemas::{
    ArrowPrimitive, CameraCalibration, Color, CompressedImage, CylinderPrimitive, FrameTransform,
    ImageAnnotations, Point2, PointsAnnotation, Pose, PosesInFrame, Quaternion, SceneEntity,
    SceneUpdate, SpherePrimitive, TextAnnotation, Timestamp, Vector3, points_annotation,
};

/// Thickness of the door boxes' outline (px).
const BOX_THICKNESS_PX: f64 = 2.0;

/// The log's timestamp of a simulated time.
pub(super) fn stamp(time_s: f64) -> Option<Timestamp> {
    let nanos = sim_nanos(time_s);
    let sec = u32::try_from(nanos / 1_000_000_000).unwrap_or(u32::MAX);
    Some(Timestamp::new(sec, (nanos % 1_000_000_000) as u32))
}

pub(super) fn vector(v: Vec3) -> Option<Vector3> {
    Some(Vector3 {
        x: f64::from(v.x),
        y: f64::from(v.y),
        z: f64::from(v.z),
    })
}

pub(super) fn quaternion(q: Quat) -> Option<Quaternion> {
    Some(Quaternion {
        x: f64::from(q.x),
        y: f64::from(q.y),
        z: f64::from(q.z),
        w: f64::from(q.w),
    })
}

pub(super) fn pose(position: Vec3, rotation: Quat) -> Option<Pose> {
    Some(Pose {
        position: vector(position),
        orientation: quaternion(rotation),
    })
}

pub(super) fn color(rgb: [u8; 3], a: f64) -> Option<Color> {
    Some(Color {
        r: f64::from(rgb[0]) / 255.0,
        g: f64::from(rgb[1]) / 255.0,
        b: f64::from(rgb[2]) / 255.0,
        a,
    })
}

pub(super) fn transform(time_s: f64, parent: &str, child: &str, t: &Transform) -> FrameTransform {
    FrameTransform {
        timestamp: stamp(time_s),
        parent_frame_id: parent.into(),
        child_frame_id: child.into(),
        translation: vector(t.translation),
        rotation: quaternion(t.rotation),
    }
}

/// A pinhole camera's calibration, in Foxglove's (and ROS's) layout.
pub(super) fn calibration(time_s: f64, frame_id: &str, k: &Intrinsics) -> CameraCalibration {
    let (fx, fy, cx, cy) = (
        f64::from(k.fx),
        f64::from(k.fy),
        f64::from(k.cx),
        f64::from(k.cy),
    );
    CameraCalibration {
        timestamp: stamp(time_s),
        frame_id: frame_id.into(),
        width: k.width,
        height: k.height,
        distortion_model: "plumb_bob".into(),
        d: vec![0.0; 5],
        k: vec![fx, 0.0, cx, 0.0, fy, cy, 0.0, 0.0, 1.0],
        r: vec![1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0],
        p: vec![fx, 0.0, cx, 0.0, 0.0, fy, cy, 0.0, 0.0, 0.0, 1.0, 0.0],
    }
}

pub(super) fn jpeg(image: &LoggedImage, frame_id: &str) -> CompressedImage {
    CompressedImage {
        timestamp: stamp(image.stamp_s),
        frame_id: frame_id.into(),
        data: image.jpeg.clone().into(),
        format: "jpeg".into(),
    }
}

/// The door detector's boxes as outlines with their kind and score.
pub(super) fn door_boxes(found: &LoggedDetections) -> ImageAnnotations {
    let mut out = ImageAnnotations {
        timestamp: stamp(found.stamp_s),
        ..Default::default()
    };
    for d in &found.detections {
        let rgb = match d.kind {
            DoorKind::Door => [40, 220, 60],
            DoorKind::GarageDoor => [250, 150, 30],
        };
        let b = d.bbox;
        let corner = |u: f32, v: f32| Point2 {
            x: f64::from(u),
            y: f64::from(v),
        };
        out.points.push(PointsAnnotation {
            timestamp: stamp(found.stamp_s),
            r#type: points_annotation::Type::LineLoop as i32,
            points: vec![
                corner(b.u_min, b.v_min),
                corner(b.u_max, b.v_min),
                corner(b.u_max, b.v_max),
                corner(b.u_min, b.v_max),
            ],
            outline_color: color(rgb, 1.0),
            thickness: BOX_THICKNESS_PX,
            ..Default::default()
        });
        let kind = match d.kind {
            DoorKind::Door => "door",
            DoorKind::GarageDoor => "garage door",
        };
        out.texts.push(TextAnnotation {
            timestamp: stamp(found.stamp_s),
            position: Some(corner(b.u_min, (b.v_min - 2.0).max(10.0))),
            text: format!("{kind} {:.2}", d.score),
            font_size: 10.0,
            text_color: color(rgb, 1.0),
            background_color: color([0, 0, 0], 0.6),
            ..Default::default()
        });
    }
    out
}

/// Poses along `points`, each facing along the path (the last as the one before).
pub(super) fn path(time_s: f64, points: &[Vec3]) -> PosesInFrame {
    let poses = points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let ahead = points.get(i + 1).map_or_else(
                || {
                    i.checked_sub(1)
                        .and_then(|j| points.get(j))
                        .map(|q| *p - *q)
                },
                |q| Some(*q - *p),
            );
            let yaw = ahead
                .filter(|d| d.truncate().length() > 1e-6)
                .map_or(0.0, |d| d.y.atan2(d.x));
            Pose {
                position: vector(*p),
                orientation: quaternion(Quat::from_rotation_z(yaw)),
            }
        })
        .collect();
    PosesInFrame {
        timestamp: stamp(time_s),
        frame_id: frames::WORLD.into(),
        poses,
    }
}

/// A safe spot: a thin disc as wide as its clearance, and its centre.
pub(super) fn safe_spot(time_s: f64, ground: Vec3, clearance_m: f32) -> SceneUpdate {
    let d = 2.0 * f64::from(clearance_m.max(0.05));
    let entity = SceneEntity {
        timestamp: stamp(time_s),
        frame_id: frames::WORLD.into(),
        id: "safe-spot".into(),
        cylinders: vec![CylinderPrimitive {
            pose: pose(ground + Vec3::Z * 0.02, Quat::IDENTITY),
            size: Some(Vector3 {
                x: d,
                y: d,
                z: 0.04,
            }),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: color([255, 140, 0], 0.35),
        }],
        spheres: vec![sphere(ground, 0.3, [255, 140, 0])],
        ..Default::default()
    };
    SceneUpdate {
        entities: vec![entity],
        ..Default::default()
    }
}

pub(super) fn sphere(center: Vec3, diameter_m: f64, rgb: [u8; 3]) -> SpherePrimitive {
    SpherePrimitive {
        pose: pose(center, Quat::IDENTITY),
        size: Some(Vector3 {
            x: diameter_m,
            y: diameter_m,
            z: diameter_m,
        }),
        color: color(rgb, 1.0),
    }
}

/// A door's point (a sphere) and outward normal (an arrow 1 m long).
pub(super) fn door_entity(
    time_s: f64,
    id: &str,
    point: Vec3,
    normal: Vec3,
    rgb: [u8; 3],
) -> SceneEntity {
    // The arrow points along +x of its pose: turn +x onto the normal.
    let n = normal.normalize_or_zero();
    let rotation = if n == Vec3::ZERO {
        Quat::IDENTITY
    } else {
        Quat::from_rotation_arc(Vec3::X, n)
    };
    SceneEntity {
        timestamp: stamp(time_s),
        frame_id: frames::WORLD.into(),
        id: id.into(),
        arrows: vec![ArrowPrimitive {
            pose: pose(point, rotation),
            shaft_length: 0.8,
            shaft_diameter: 0.05,
            head_length: 0.2,
            head_diameter: 0.12,
            color: color(rgb, 1.0),
        }],
        spheres: vec![sphere(point, 0.15, rgb)],
        ..Default::default()
    }
}
