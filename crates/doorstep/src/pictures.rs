//! Pictures a person would rather look at than read: depth in colour, the
//! top-down map of the lots, trajectories.

use crate::draw;
use doorstep_core::{DepthImage, Vec2, Vec3};
use doorstep_sim::geometry::LotId;
use doorstep_sim::world::{DoorKind, Region, Scene};
use image::{Rgb, RgbImage};

/// A perceptual-ish colour ramp (dark blue -> cyan -> yellow -> dark red) for t in 0..1.
pub fn ramp(t: f32) -> [u8; 3] {
    const STOPS: [[f32; 3]; 6] = [
        [0.10, 0.05, 0.35],
        [0.10, 0.35, 0.85],
        [0.10, 0.80, 0.85],
        [0.75, 0.90, 0.20],
        [0.98, 0.55, 0.10],
        [0.55, 0.05, 0.05],
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        1.0
    };
    let x = t * (STOPS.len() - 1) as f32;
    let i = (x.floor() as usize).min(STOPS.len() - 2);
    let f = x - i as f32;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    [0, 1, 2].map(|k| ((a[k] * (1.0 - f) + b[k] * f) * 255.0).round() as u8)
}

/// Depth as colour, from `near` (blue) to `far` (red); sky is black.
pub fn depth_to_rgb(depth: &DepthImage) -> RgbImage {
    let finite = depth.data.iter().copied().filter(|d| d.is_finite());
    let (lo, hi) = finite.fold((f32::INFINITY, 0.0f32), |(lo, hi), d| {
        (lo.min(d), hi.max(d))
    });
    let span = (hi - lo).max(1e-3);
    RgbImage::from_fn(depth.width as u32, depth.height as u32, |u, v| match depth
        .get(u as usize, v as usize)
    {
        Some(d) if d.is_finite() => Rgb(ramp((d - lo) / span)),
        _ => Rgb([0, 0, 0]),
    })
}

/// A top-down raster of world xy: `metres_per_px` resolution, centred on `center`.
#[derive(Debug, Clone, Copy)]
pub struct MapFrame {
    /// World point at the image centre.
    pub center: Vec2,
    /// Resolution (m per pixel).
    pub metres_per_px: f32,
    /// Image size (pixels, square).
    pub size_px: u32,
}

impl MapFrame {
    /// Pixel of a world point (north up, east right).
    pub fn to_px(&self, p: Vec2) -> (f32, f32) {
        let h = self.size_px as f32 / 2.0;
        (
            h + (p.x - self.center.x) / self.metres_per_px,
            h - (p.y - self.center.y) / self.metres_per_px,
        )
    }

    /// World point at a pixel centre.
    pub fn to_world(&self, u: u32, v: u32) -> Vec2 {
        let h = self.size_px as f32 / 2.0;
        Vec2::new(
            self.center.x + (u as f32 + 0.5 - h) * self.metres_per_px,
            self.center.y - (v as f32 + 0.5 - h) * self.metres_per_px,
        )
    }
}

fn region_color(region: Region, own: bool) -> [u8; 3] {
    let c = match region {
        Region::Road => [70, 70, 75],
        Region::Sidewalk => [170, 170, 165],
        Region::FrontPaved => [205, 190, 150],
        Region::FrontYard => [120, 200, 110],
        Region::BackYard => [60, 140, 70],
        Region::SideYard => [95, 170, 95],
        Region::House => [150, 90, 80],
        Region::Other => [225, 220, 205],
    };
    if own {
        c
    } else {
        // Neighbors' lots are drawn washed out so the recipient's stands out.
        c.map(|x| ((x as u16 + 2 * 235) / 3) as u8)
    }
}

/// The lots from above: regions in colour (the recipient's lot saturated,
/// neighbors washed out), lot boundaries, every door (front blue, garage orange,
/// back purple) and every front-door drop point (magenta cross, the
/// recipient's circled).
pub fn top_down_map(scene: &Scene, frame: &MapFrame) -> RgbImage {
    let recipient = scene.recipient();
    let n = frame.size_px;
    let mut lots: Vec<Option<LotId>> = Vec::with_capacity((n * n) as usize);
    let mut img = RgbImage::new(n, n);
    for v in 0..n {
        for u in 0..n {
            let hit = scene.region_at(frame.to_world(u, v));
            lots.push(hit.lot);
            img.put_pixel(
                u,
                v,
                Rgb(region_color(hit.region, hit.lot == Some(recipient))),
            );
        }
    }
    // Lot boundaries: where the lot id changes to the right or below.
    for v in 0..n.saturating_sub(1) {
        for u in 0..n.saturating_sub(1) {
            let i = (v * n + u) as usize;
            let here = lots.get(i).copied().flatten();
            let right = lots.get(i + 1).copied().flatten();
            let below = lots.get(i + n as usize).copied().flatten();
            if (here.is_some() || right.is_some() || below.is_some())
                && (here != right || here != below)
            {
                img.put_pixel(u, v, Rgb([30, 30, 30]));
            }
        }
    }
    for lot in 0..scene.lots.len() as LotId {
        for door in scene.doors(lot) {
            let (x, y) = frame.to_px(Vec2::new(door.center.x, door.center.y));
            let color = match door.kind {
                DoorKind::Front => [30, 80, 230],
                DoorKind::Garage => [240, 140, 20],
                DoorKind::Back => [140, 50, 170],
            };
            draw::filled_circle(&mut img, (x, y), 4, color);
        }
        if let Some(d) = scene.drop_point(lot) {
            let (x, y) = frame.to_px(Vec2::new(d.x, d.y));
            draw::cross(&mut img, (x, y), [230, 0, 200]);
            if lot == recipient {
                let r = (1.0 / frame.metres_per_px).max(3.0) as i32;
                draw::hollow_circle(&mut img, (x, y), r, [230, 0, 200]);
            }
        }
    }
    img
}

/// Draws a polyline of world points onto a map.
pub fn draw_path(img: &mut RgbImage, frame: &MapFrame, points: &[Vec3], color: [u8; 3]) {
    for w in points.windows(2) {
        if let [a, b] = w {
            let pa = frame.to_px(Vec2::new(a.x, a.y));
            let pb = frame.to_px(Vec2::new(b.x, b.y));
            draw::line(img, pa, pb, color);
        }
    }
}

/// Saves a PNG, with the path in the error.
pub fn save_png(img: &RgbImage, path: &std::path::Path) -> anyhow::Result<()> {
    use anyhow::Context;
    img.save(path)
        .with_context(|| format!("could not write {}", path.display()))
}

/// Tints the pixels of `mask` in `img` toward `color`.
fn tint(
    img: &mut RgbImage,
    mask: &doorstep_planning::descent::PixelMask,
    color: [u8; 3],
    alpha: f32,
) {
    for p in mask.pixels() {
        if let Some(px) = img.get_pixel_mut_checked(p.u, p.v) {
            px.0 =
                [0, 1, 2].map(|i| (px.0[i] as f32 * (1.0 - alpha) + color[i] as f32 * alpha) as u8);
        }
    }
}

/// Draws an arrow from `a` in direction `d` (unit), `len` pixels long.
fn arrow(img: &mut RgbImage, a: Vec2, d: Vec2, len: f32, color: [u8; 3]) {
    let b = a + d * len;
    for off in [-1.0f32, 0.0, 1.0] {
        let n = Vec2::new(-d.y, d.x) * off;
        draw::line(img, (a.x + n.x, a.y + n.y), (b.x + n.x, b.y + n.y), color);
    }
    let back = -d * (len * 0.18);
    for s in [-1.0f32, 1.0] {
        let side = Vec2::new(-d.y, d.x) * (len * 0.1 * s);
        let tip = b + back + side;
        draw::line(img, (b.x, b.y), (tip.x, tip.y), color);
    }
}

fn dot(img: &mut RgbImage, p: Vec2, r: i32, color: [u8; 3]) {
    draw::filled_circle(img, (p.x, p.y), r, color);
    draw::hollow_circle(img, (p.x, p.y), r + 1, [0, 0, 0]);
}

/// The pictures of the descent estimator (paper Fig. 3), from the mission's
/// snapshots: segmentation overlay, chosen roof with centroids and the front
/// vector, the front/back grass split, and the clearance map with the spot.
pub fn plan_pictures(trace: &doorstep_autonomy::MissionTrace) -> Vec<(String, RgbImage)> {
    let mut out = Vec::new();
    for snap in &trace.snapshots {
        let plan = &snap.plan;
        let rgb = &snap.frame.image;
        let (w, h) = (snap.labels.width(), snap.labels.height());
        // Label maps may come at the network's resolution: draw at the image's.
        let labels = resample_labels(&snap.labels, rgb.width() as usize, rgb.height() as usize);
        let same_size = (w as u32, h as u32) == rgb.dimensions();
        let scale = Vec2::new(
            rgb.width() as f32 / w.max(1) as f32,
            rgb.height() as f32 / h.max(1) as f32,
        );
        let name = snap.name;
        out.push((format!("{name}-segmentation.png"), labels.overlay(rgb, 0.5)));

        // Roof, centroids and front vector (Eqs. 1-2).
        let mut roof = labels.overlay(rgb, 0.25);
        if same_size {
            tint(&mut roof, &plan.roof.to_mask(w, h), [255, 255, 255], 0.45);
        }
        let f = &plan.front;
        let c_roof = f.roof_centroid_px * scale;
        if let Some(c1) = plan.paper_eq1_roof_centroid_px {
            dot(&mut roof, c1 * scale, 4, [255, 160, 0]);
        }
        dot(&mut roof, f.paved_anchor_px * scale, 5, [128, 64, 128]);
        arrow(&mut roof, c_roof, f.front_px, 80.0, [230, 30, 30]);
        dot(&mut roof, c_roof, 5, [255, 255, 255]);
        dot(&mut roof, plan.p_drone_px * scale, 4, [230, 30, 30]);
        out.push((format!("{name}-roof-front.png"), roof));

        // Front and back grass (Eqs. 3-5) and the descent region.
        if same_size {
            let mut yards = rgb.clone();
            tint(&mut yards, &plan.yards.front, [250, 230, 60], 0.55);
            tint(&mut yards, &plan.yards.back, [60, 120, 250], 0.55);
            tint(&mut yards, &plan.region.mask, [255, 255, 255], 0.35);
            arrow(&mut yards, c_roof, f.front_px, 80.0, [230, 30, 30]);
            if let Some(c) = plan.region.centroid_px {
                dot(&mut yards, c, 5, [255, 120, 0]);
            }
            out.push((format!("{name}-yards.png"), yards));
        }

        // Clearance map with the spot (Eq. 7 + EDT).
        if let Some(map) = &plan.clearance_map {
            let cap = 2.0 * 2.5f32;
            let mut img = RgbImage::from_fn(map.width() as u32, map.height() as u32, |u, v| {
                let d = map.get(u as usize, v as usize).unwrap_or(0.0);
                Rgb(ramp(d / cap))
            });
            for p in plan.region.mask.pixels() {
                let on_edge = [(1i64, 0i64), (-1, 0), (0, 1), (0, -1)]
                    .iter()
                    .any(|(du, dv)| {
                        let (u, v) = (p.u as i64 + du, p.v as i64 + dv);
                        u < 0 || v < 0 || !plan.region.mask.get(u as usize, v as usize)
                    });
                if on_edge && let Some(px) = img.get_pixel_mut_checked(p.u, p.v) {
                    *px = Rgb([255, 255, 255]);
                }
            }
            if let Ok(spot) = &plan.safe_spot {
                dot(&mut img, spot.center_px, 6, [255, 120, 0]);
            }
            dot(&mut img, plan.p_drone_px, 3, [230, 30, 30]);
            out.push((format!("{name}-clearance.png"), img));
        }
    }
    out
}

/// The top-down map with the true trajectory (purple, as in the paper's
/// Fig. 6), the estimated one (grey), the start (red) and the release (orange).
pub fn trajectory_map(
    scene: &Scene,
    frame: &MapFrame,
    trajectory: &[doorstep_sim::flight::TrajectorySample],
    release_xy: Option<(f32, f32)>,
) -> RgbImage {
    let mut img = top_down_map(scene, frame);
    let est: Vec<Vec3> = trajectory.iter().map(|s| s.p_est).collect();
    let truth: Vec<Vec3> = trajectory.iter().map(|s| s.p_true).collect();
    draw_path(&mut img, frame, &est, [120, 120, 120]);
    draw_path(&mut img, frame, &truth, [150, 40, 200]);
    if let Some(s) = truth.first() {
        let (x, y) = frame.to_px(Vec2::new(s.x, s.y));
        draw::filled_circle(&mut img, (x, y), 5, [230, 30, 30]);
    }
    if let Some((x, y)) = release_xy {
        let (u, v) = frame.to_px(Vec2::new(x, y));
        draw::filled_circle(&mut img, (u, v), 5, [255, 140, 0]);
        draw::hollow_circle(&mut img, (u, v), 6, [0, 0, 0]);
    }
    img
}

/// Every picture of one delivery, named as `deliver` writes them: the
/// descent estimator's steps ([`plan_pictures`]), `trajectory.png` (the
/// top-down map around the recipient's house) and `summary.png` (the arrival
/// view, its segmentation and the map). Drawing is clipped to each picture
/// ([`crate::draw`]), so this costs the pictures' size whatever the
/// trajectory's coordinates.
pub fn episode_pictures(
    scene: &Scene,
    episode: &crate::episode::Episode,
) -> Vec<(String, RgbImage)> {
    let mut out = plan_pictures(&episode.trace);
    let center = scene.house_center(scene.recipient()).unwrap_or(Vec2::ZERO);
    let frame = MapFrame {
        center,
        metres_per_px: 0.1,
        size_px: 700,
    };
    let map = trajectory_map(
        scene,
        &frame,
        &episode.trajectory,
        episode.result.release_point.map(|p| (p.x, p.y)),
    );
    if let Some(arrival) = episode.trace.snapshots.iter().find(|s| s.name == "arrival") {
        let (w, h) = arrival.frame.image.dimensions();
        let seg = resample_labels(&arrival.labels, w as usize, h as usize)
            .overlay(&arrival.frame.image, 0.5);
        let summary = side_by_side(&[&arrival.frame.image, &seg, &map], 512);
        out.push(("trajectory.png".into(), map));
        out.push(("summary.png".into(), summary));
    } else {
        out.push(("trajectory.png".into(), map));
    }
    out.extend(crate::door_pictures::door_pictures(scene, episode));
    if let Some((_, photo)) = &episode.trace.delivery_photo {
        out.push(("delivery-photo.png".into(), photo.clone()));
    }
    out
}

/// Places images side by side (tops aligned, 8 px white gaps), each scaled to `height` px.
pub fn side_by_side(images: &[&RgbImage], height: u32) -> RgbImage {
    const GAP: u32 = 8;
    let scaled: Vec<RgbImage> = images
        .iter()
        .map(|img| {
            let w = (img.width() as u64 * height as u64 / img.height().max(1) as u64).max(1) as u32;
            image::imageops::resize(*img, w, height, image::imageops::FilterType::Triangle)
        })
        .collect();
    let total =
        scaled.iter().map(|i| i.width()).sum::<u32>() + GAP * scaled.len().saturating_sub(1) as u32;
    let mut out = RgbImage::from_pixel(total.max(1), height, Rgb([255, 255, 255]));
    let mut x = 0i64;
    for img in &scaled {
        image::imageops::overlay(&mut out, img, x, 0);
        x += (img.width() + GAP) as i64;
    }
    out
}

/// The label map at another size (nearest neighbour); a clone when the size matches.
pub fn resample_labels(
    labels: &doorstep_core::LabelMap,
    width: usize,
    height: usize,
) -> doorstep_core::LabelMap {
    let (w, h) = (labels.width(), labels.height());
    if (w, h) == (width, height) {
        return labels.clone();
    }
    doorstep_core::LabelMap::from_fn(width, height, |u, v| {
        labels
            .get(u * w / width.max(1), v * h / height.max(1))
            .unwrap_or(doorstep_core::AerialClass::Other)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn map_frame_round_trips() {
        let f = MapFrame {
            center: Vec2::new(10.0, -5.0),
            metres_per_px: 0.1,
            size_px: 200,
        };
        let w = f.to_world(37, 120);
        let (u, v) = f.to_px(w);
        assert!((u - 37.5).abs() < 1e-3 && (v - 120.5).abs() < 1e-3);
        // North is up: a point north of the centre has a smaller v.
        assert!(f.to_px(Vec2::new(10.0, 0.0)).1 < 100.0);
    }

    #[test]
    fn ramp_ends_differ_and_nan_is_safe() {
        assert_ne!(ramp(0.0), ramp(1.0));
        assert_eq!(ramp(f32::NAN), ramp(1.0));
    }
}
