//! Reads a delivery's log back: its channels with their message counts
//! ([`channels`]), and a picture drawn from the file alone ([`picture`]):
//! the arrival's segmentation, the flown and planned paths over the voxel
//! map from above, and the mission's phases along the time axis.

use super::{frames, topics};
use crate::pictures::{MapFrame, draw_path, ramp, side_by_side};
use anyhow::{Context, Result, anyhow, bail};
use doorstep_core::{Vec2, Vec3};
use foxglove::schemas::{CompressedImage, FrameTransforms, Log, PointCloud, PosesInFrame};
use image::{Rgb, RgbImage};
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::collections::BTreeMap;

/// One channel of a log.
#[derive(Debug, Clone, PartialEq)]
pub struct ChannelInfo {
    /// The topic.
    pub topic: String,
    /// Its schema's name (`foxglove.CompressedImage`), empty if it has none.
    pub schema: String,
    /// Its messages' encoding (`protobuf`).
    pub encoding: String,
    /// How many messages it holds.
    pub messages: usize,
    /// Log time of its first and last message (simulated s).
    pub span_s: (f64, f64),
}

fn seconds(nanos: u64) -> f64 {
    nanos as f64 * 1e-9
}

/// Every channel of the MCAP file `bytes`, by topic.
pub fn channels(bytes: &[u8]) -> Result<Vec<ChannelInfo>> {
    let mut out: BTreeMap<String, ChannelInfo> = BTreeMap::new();
    for m in mcap::MessageStream::new(bytes).context("not an MCAP file")? {
        let m = m.context("not an MCAP file, or a damaged one")?;
        let t = seconds(m.log_time);
        let c = out
            .entry(m.channel.topic.clone())
            .or_insert_with(|| ChannelInfo {
                topic: m.channel.topic.clone(),
                schema: m
                    .channel
                    .schema
                    .as_ref()
                    .map(|s| s.name.clone())
                    .unwrap_or_default(),
                encoding: m.channel.message_encoding.clone(),
                messages: 0,
                span_s: (t, t),
            });
        c.messages += 1;
        c.span_s = (c.span_s.0.min(t), c.span_s.1.max(t));
    }
    Ok(out.into_values().collect())
}

/// The file's metadata record `name` (`doorstep`: the episode's scene,
/// seed, target, method and perception, and the data attribution an OSM
/// scene needs); empty when there is none.
pub fn metadata(bytes: &[u8], name: &str) -> Result<BTreeMap<String, String>> {
    for record in mcap::read::LinearReader::new(bytes).context("not an MCAP file")? {
        if let mcap::records::Record::Metadata(m) =
            record.context("a damaged record in the MCAP file")?
            && m.name == name
        {
            return Ok(m.metadata);
        }
    }
    Ok(BTreeMap::new())
}

/// Every message of `topic` decoded as `T`, with its log time (s).
pub fn decode_all<T: prost::Message + Default>(bytes: &[u8], topic: &str) -> Result<Vec<(f64, T)>> {
    let mut out = Vec::new();
    for m in mcap::MessageStream::new(bytes).context("not an MCAP file")? {
        let m = m.context("not an MCAP file, or a damaged one")?;
        if m.channel.topic == topic {
            let msg = T::decode(&m.data[..])
                .with_context(|| format!("a message on {topic} does not decode"))?;
            out.push((seconds(m.log_time), msg));
        }
    }
    Ok(out)
}

/// The mission's phases from the log: (entered at, phase name), from the
/// `phase A -> B` lines (the first phase from the first line's `A`, at 0).
pub fn phases(bytes: &[u8]) -> Result<Vec<(f64, String)>> {
    let mut out: Vec<(f64, String)> = Vec::new();
    for (t, log) in decode_all::<Log>(bytes, topics::LOG)? {
        let Some(rest) = log.message.strip_prefix("phase ") else {
            continue;
        };
        let Some((from, to)) = rest.split_once(" -> ") else {
            continue;
        };
        if out.is_empty() {
            out.push((0.0, from.to_string()));
        }
        out.push((t, to.to_string()));
    }
    Ok(out)
}

/// The positions of `child` in `world` from the `/tf` messages.
fn positions(tf: &[(f64, FrameTransforms)], child: &str) -> Vec<Vec3> {
    tf.iter()
        .flat_map(|(_, m)| m.transforms.iter())
        .filter(|t| t.child_frame_id == child && t.parent_frame_id == frames::WORLD)
        .filter_map(|t| t.translation.as_ref())
        .map(|v| Vec3::new(v.x as f32, v.y as f32, v.z as f32))
        .collect()
}

fn path_points(p: &PosesInFrame) -> Vec<Vec3> {
    p.poses
        .iter()
        .filter_map(|q| q.position.as_ref())
        .map(|v| Vec3::new(v.x as f32, v.y as f32, v.z as f32))
        .collect()
}

/// The points of a cloud with float32 `x`, `y`, `z` fields.
fn cloud_points(c: &PointCloud) -> Vec<Vec3> {
    let offset = |name: &str| {
        c.fields
            .iter()
            .find(|f| f.name == name)
            .map(|f| f.offset as usize)
    };
    let (Some(ox), Some(oy), Some(oz)) = (offset("x"), offset("y"), offset("z")) else {
        return Vec::new();
    };
    let stride = c.point_stride as usize;
    if stride == 0 {
        return Vec::new();
    }
    let read = |p: &[u8], o: usize| {
        p.get(o..o + 4)
            .and_then(|b| b.try_into().ok())
            .map(f32::from_le_bytes)
    };
    c.data
        .chunks_exact(stride)
        .filter_map(|p| Some(Vec3::new(read(p, ox)?, read(p, oy)?, read(p, oz)?)))
        .collect()
}

/// Side of the square pictures of the top row (px).
const PANEL_PX: u32 = 480;
/// Height of the phase timeline with its caption (px).
const TIMELINE_PX: u32 = 160;
/// About how wide one character of the timeline's names is (px): a name
/// that would run past the end is drawn ending there instead.
const CHAR_PX: f64 = 7.5;
/// Margin round the flown path in the top-down view (m).
const MAP_MARGIN_M: f32 = 4.0;
/// Voxel heights shown from blue (the lowest) to red (this much higher, m).
const VOXEL_SPAN_M: f32 = 6.0;

/// The top-down view: the voxel map's points by height, the planned paths
/// (cyan), the estimated (grey) and true (purple) flown paths, the start
/// (red) and the end (orange).
fn top_down(truth: &[Vec3], est: &[Vec3], planned: &[Vec<Vec3>], voxels: &[Vec3]) -> RgbImage {
    let (lo, hi) = truth
        .iter()
        .chain(est)
        .chain(planned.iter().flatten())
        .fold(
            (Vec2::splat(f32::INFINITY), Vec2::splat(f32::NEG_INFINITY)),
            |(lo, hi), p| (lo.min(p.truncate()), hi.max(p.truncate())),
        );
    let (center, span) = if lo.x.is_finite() && hi.x.is_finite() {
        (
            0.5 * (lo + hi),
            (hi - lo).max_element() + 2.0 * MAP_MARGIN_M,
        )
    } else {
        (Vec2::ZERO, 20.0)
    };
    let frame = MapFrame {
        center,
        metres_per_px: span.max(1.0) / PANEL_PX as f32,
        size_px: PANEL_PX,
    };
    let mut img = RgbImage::from_pixel(PANEL_PX, PANEL_PX, Rgb([30, 30, 34]));
    let z0 = voxels.iter().map(|p| p.z).fold(f32::INFINITY, f32::min);
    for p in voxels {
        let (u, v) = frame.to_px(p.truncate());
        if u >= 0.0
            && v >= 0.0
            && let Some(px) = img.get_pixel_mut_checked(u as u32, v as u32)
        {
            *px = Rgb(ramp((p.z - z0) / VOXEL_SPAN_M));
        }
    }
    draw_path(&mut img, &frame, est, [170, 170, 170]);
    draw_path(&mut img, &frame, truth, [190, 80, 240]);
    // The plans last: the estimate flies along them and would hide them.
    for p in planned {
        draw_path(&mut img, &frame, p, [40, 220, 240]);
    }
    if let Some(s) = truth.first() {
        crate::draw::filled_circle(&mut img, frame.to_px(s.truncate()), 5, [230, 30, 30]);
    }
    if let Some(e) = truth.last() {
        crate::draw::filled_circle(&mut img, frame.to_px(e.truncate()), 5, [255, 140, 0]);
    }
    img
}

/// A phase's colour in the timeline.
fn phase_color(i: usize) -> RGBColor {
    const PALETTE: [(u8, u8, u8); 10] = [
        (31, 119, 180),
        (255, 127, 14),
        (44, 160, 44),
        (214, 39, 40),
        (148, 103, 189),
        (140, 86, 75),
        (227, 119, 194),
        (127, 127, 127),
        (188, 189, 34),
        (23, 190, 207),
    ];
    let (r, g, b) = PALETTE[i % PALETTE.len()];
    RGBColor(r, g, b)
}

/// The phases along the time axis, each named above its bar, under
/// `caption`.
fn timeline(width: u32, caption: &str, phases: &[(f64, String)], end_s: f64) -> Result<RgbImage> {
    let mut buf = vec![255u8; (width * TIMELINE_PX * 3) as usize];
    let plot_err = |e: &dyn std::fmt::Display| {
        anyhow!(
            "could not draw the phase timeline: {e} (plotters needs a sans-serif font: install e.g. fonts-dejavu-core)"
        )
    };
    {
        let root = BitMapBackend::with_buffer(&mut buf, (width, TIMELINE_PX)).into_drawing_area();
        let end = end_s.max(1.0);
        let mut chart = ChartBuilder::on(&root)
            .caption(caption, ("sans-serif", 14))
            .margin(10)
            .x_label_area_size(28)
            .build_cartesian_2d(0.0..end, 0.0..3.0)
            .map_err(|e| plot_err(&e))?;
        chart
            .configure_mesh()
            .disable_y_axis()
            .disable_y_mesh()
            .x_desc("simulated time (s)")
            .draw()
            .map_err(|e| plot_err(&e))?;
        let mut names: Vec<&str> = Vec::new();
        for (i, (t, name)) in phases.iter().enumerate() {
            let until = phases.get(i + 1).map_or(end, |(u, _)| *u);
            let k = match names.iter().position(|n| n == name) {
                Some(k) => k,
                None => {
                    names.push(name);
                    names.len() - 1
                }
            };
            let c = phase_color(k);
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(*t, 0.0), (until, 1.0)],
                    c.filled(),
                )))
                .map_err(|e| plot_err(&e))?;
            // Names in three staggered rows, so that short phases' names do
            // not overwrite one another.
            let row = 1.15 + 0.6 * (i % 3) as f64;
            let style = ("sans-serif", 13).into_font().color(&c);
            let name_s = name.len() as f64 * CHAR_PX * end / f64::from(width.max(1));
            let (x, style) = if *t + name_s > end {
                (end, style.pos(Pos::new(HPos::Right, VPos::Top)))
            } else {
                (*t, style)
            };
            chart
                .draw_series(std::iter::once(Text::new(
                    name.clone(),
                    (x, row + 0.55),
                    style,
                )))
                .map_err(|e| plot_err(&e))?;
        }
        root.present().map_err(|e| plot_err(&e))?;
    }
    RgbImage::from_raw(width, TIMELINE_PX, buf).context("internal: the timeline's buffer size")
}

/// A picture of the log `bytes`: the first segmentation (else the first
/// down frame) beside the top-down view of the paths and the voxel map,
/// above the phase timeline, with the scene's data attribution when it
/// has one.
pub fn picture(bytes: &[u8]) -> Result<RgbImage> {
    let tf = decode_all::<FrameTransforms>(bytes, topics::TF)?;
    if tf.is_empty() {
        bail!(
            "the log has no {} messages: is it a doorstep delivery log?",
            topics::TF
        );
    }
    let truth = positions(&tf, frames::BASE_LINK);
    let est = positions(&tf, frames::BASE_LINK_EST);
    let end_s = tf.last().map_or(0.0, |(t, _)| *t);
    let planned: Vec<Vec<Vec3>> = decode_all::<PosesInFrame>(bytes, topics::PLANNED_PATH)?
        .iter()
        .map(|(_, p)| path_points(p))
        .collect();
    let voxels = decode_all::<PointCloud>(bytes, topics::VOXELS)?
        .last()
        .map(|(_, c)| cloud_points(c))
        .unwrap_or_default();
    let mut view = decode_all::<CompressedImage>(bytes, topics::DOWN_SEGMENTATION)?;
    if view.is_empty() {
        view = decode_all::<CompressedImage>(bytes, topics::DOWN_IMAGE)?;
    }
    let down = match view.first() {
        Some((_, img)) => image::load_from_memory(&img.data)
            .context("the first down image in the log does not decode")?
            .to_rgb8(),
        None => RgbImage::from_pixel(PANEL_PX, PANEL_PX, Rgb([60, 60, 60])),
    };
    let map = top_down(&truth, &est, &planned, &voxels);
    let top = side_by_side(&[&down, &map], PANEL_PX);
    let meta = metadata(bytes, "doorstep")?;
    let verdict = decode_all::<Log>(bytes, topics::LOG)?
        .into_iter()
        .rev()
        .find(|(_, l)| l.name == "scoring")
        .map(|(_, l)| l.message)
        .unwrap_or_else(|| "not scored".into());
    let caption = format!(
        "{verdict} ({} method, {} segmenter) | map: true path purple, estimate grey, planned cyan, voxels by height",
        meta.get("method").map_or("?", String::as_str),
        meta.get("segmenter").map_or("?", String::as_str),
    );
    let line = timeline(top.width(), &caption, &phases(bytes)?, end_s)?;
    let mut out = RgbImage::from_pixel(
        top.width(),
        top.height() + 8 + line.height(),
        Rgb([255, 255, 255]),
    );
    image::imageops::replace(&mut out, &top, 0, 0);
    image::imageops::replace(&mut out, &line, 0, i64::from(top.height() + 8));
    doorstep_sim::osm::stamp_attribution(&mut out, meta.get("attribution").map(String::as_str));
    Ok(out)
}
