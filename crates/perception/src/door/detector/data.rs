//! The detector's images: folders in the YOLO layout (`images/` with PNG or
//! JPEG files, `labels/` with one `class cx cy w h` text file per image),
//! each image letterboxed to the network's input and its boxes mapped with it.
//!
//! Two label schemes: the simulated dataset's (`doorstep dataset doors`:
//! class 0 door, 1 garage door) and DoorDetect's or any user folder's
//! (class 0 door; every other class, such as DoorDetect's handles, cabinet
//! and refrigerator doors, is ignored: neither a door nor background).

use super::loss::TargetBox;
use crate::PerceptionError;
use crate::door::ImageBox;
use crate::door::metrics::{TrueBoxes, read_yolo_boxes};
use crate::image_ops::resize_rgb;
use doorstep_core::RgbImage;
use rayon::prelude::*;
use std::path::{Path, PathBuf};

/// The grey of the letterbox's bars (the input's zero after normalisation).
const PAD_GREY: u8 = 128;

/// How a folder's class indices read.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum LabelScheme {
    /// 0 door, 1 garage door (the simulated dataset).
    DoorAndGarage,
    /// 0 door, anything else ignored (DoorDetect, a user's photos).
    DoorOnly,
}

/// Where a frame lies in the letterboxed input: `input = frame * scale + pad`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Letterbox {
    /// Input pixels per frame pixel.
    pub scale: f32,
    /// Left bar (input px).
    pub pad_x: f32,
    /// Top bar (input px).
    pub pad_y: f32,
}

impl Letterbox {
    /// A box in the frame mapped into the input.
    pub fn to_input(&self, b: &ImageBox) -> ImageBox {
        ImageBox {
            u_min: b.u_min * self.scale + self.pad_x,
            v_min: b.v_min * self.scale + self.pad_y,
            u_max: b.u_max * self.scale + self.pad_x,
            v_max: b.v_max * self.scale + self.pad_y,
        }
    }

    /// A box in the input mapped back into the frame.
    pub fn to_frame(&self, b: &ImageBox) -> ImageBox {
        ImageBox {
            u_min: (b.u_min - self.pad_x) / self.scale,
            v_min: (b.v_min - self.pad_y) / self.scale,
            u_max: (b.u_max - self.pad_x) / self.scale,
            v_max: (b.v_max - self.pad_y) / self.scale,
        }
    }
}

/// `img` scaled to fit `width x height` with its aspect kept, centred on
/// grey bars (a 320 x 240 frame into 160 x 120 is a plain halving).
pub fn letterbox(img: &RgbImage, width: usize, height: usize) -> (RgbImage, Letterbox) {
    let (fw, fh) = (img.width().max(1) as f32, img.height().max(1) as f32);
    let scale = (width as f32 / fw).min(height as f32 / fh);
    let rw = ((fw * scale).round() as u32).clamp(1, width as u32);
    let rh = ((fh * scale).round() as u32).clamp(1, height as u32);
    let resized = resize_rgb(img, rw, rh);
    let (px, py) = ((width as u32 - rw) / 2, (height as u32 - rh) / 2);
    let out = if (rw, rh) == (width as u32, height as u32) {
        resized
    } else {
        let mut canvas =
            RgbImage::from_pixel(width as u32, height as u32, image::Rgb([PAD_GREY; 3]));
        image::imageops::replace(&mut canvas, &resized, px as i64, py as i64);
        canvas
    };
    // The scale actually applied per axis differs from `scale` by the
    // rounding of the resized size; use the horizontal one.
    let lb = Letterbox {
        scale: rw as f32 / fw,
        pad_x: px as f32,
        pad_y: py as f32,
    };
    (out, lb)
}

/// One image of a folder, letterboxed to the input.
#[derive(Debug, Clone)]
pub struct DetectorSample {
    /// The image file.
    pub path: PathBuf,
    /// The letterboxed image (input size).
    pub image: RgbImage,
    /// The boxes to learn (input px).
    pub boxes: Vec<TargetBox>,
    /// Boxes of ignored classes (input px).
    pub ignored: Vec<ImageBox>,
}

impl DetectorSample {
    /// The true boxes as the metrics read them (input px).
    pub fn truth(&self) -> TrueBoxes {
        let mut t = TrueBoxes::default();
        for b in &self.boxes {
            match b.class {
                0 => t.doors.push(b.bbox),
                _ => t.garage_doors.push(b.bbox),
            }
        }
        t
    }
}

/// The image files of `dir/images` (PNG, JPEG) in name order, each with its
/// label file `dir/labels/STEM.txt` (a missing label file is an image
/// with no box, as in YOLO).
pub fn list_yolo_folder(dir: &Path) -> Result<Vec<(PathBuf, PathBuf)>, PerceptionError> {
    let images = dir.join("images");
    let read = std::fs::read_dir(&images).map_err(|e| PerceptionError::Dataset {
        path: images.clone(),
        message: format!(
            "cannot list it ({e}): a YOLO folder holds images/ and labels/ (see docs/door-detector.md)"
        ),
    })?;
    let mut out = Vec::new();
    for entry in read {
        let path = entry.map_err(|e| PerceptionError::io(&images, e))?.path();
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase());
        if !matches!(ext.as_deref(), Some("png" | "jpg" | "jpeg")) {
            continue;
        }
        let Some(stem) = path.file_stem() else {
            continue;
        };
        let label = dir.join("labels").join(stem).with_extension("txt");
        out.push((path, label));
    }
    out.sort();
    if out.is_empty() {
        return Err(PerceptionError::Dataset {
            path: images,
            message: "no PNG or JPEG images in it".into(),
        });
    }
    Ok(out)
}

/// Reads one image and its labels: the image as it is, the doors (and, with
/// [`LabelScheme::DoorAndGarage`], the garage doors) and the ignored boxes in
/// its pixels.
pub fn read_labelled(
    image: &Path,
    label: &Path,
    scheme: LabelScheme,
) -> Result<(RgbImage, Vec<TargetBox>, Vec<ImageBox>), PerceptionError> {
    let img = image::open(image)
        .map_err(|e| PerceptionError::Image {
            path: image.to_path_buf(),
            message: e.to_string(),
        })?
        .to_rgb8();
    let text = match std::fs::read_to_string(label) {
        Ok(t) => t,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => String::new(),
        Err(e) => return Err(PerceptionError::io(label, e)),
    };
    let all = read_yolo_boxes(&text, img.width(), img.height()).map_err(|m| {
        PerceptionError::Dataset {
            path: label.to_path_buf(),
            message: m,
        }
    })?;
    let (mut boxes, mut ignored) = (Vec::new(), Vec::new());
    for (class, b) in all {
        match (scheme, class) {
            (_, 0) => boxes.push(TargetBox { class: 0, bbox: b }),
            (LabelScheme::DoorAndGarage, 1) => boxes.push(TargetBox { class: 1, bbox: b }),
            _ => ignored.push(b),
        }
    }
    Ok((img, boxes, ignored))
}

/// Every image of a YOLO folder, letterboxed to `width x height`, read in
/// parallel (in name order).
pub fn load_yolo_folder(
    dir: &Path,
    scheme: LabelScheme,
    width: usize,
    height: usize,
) -> Result<Vec<DetectorSample>, PerceptionError> {
    list_yolo_folder(dir)?
        .into_par_iter()
        .map(|(image, label)| {
            let (img, boxes, ignored) = read_labelled(&image, &label, scheme)?;
            let (lb_img, lb) = letterbox(&img, width, height);
            Ok(DetectorSample {
                path: image,
                image: lb_img,
                boxes: boxes
                    .into_iter()
                    .map(|b| TargetBox {
                        class: b.class,
                        bbox: lb.to_input(&b.bbox),
                    })
                    .collect(),
                ignored: ignored.iter().map(|b| lb.to_input(b)).collect(),
            })
        })
        .collect()
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn a_wide_photo_is_letterboxed_and_its_boxes_go_there_and_back() {
        let img = RgbImage::from_pixel(400, 200, image::Rgb([10, 20, 30]));
        let (out, lb) = letterbox(&img, 160, 120);
        assert_eq!((out.width(), out.height()), (160, 120));
        assert_eq!((lb.scale, lb.pad_x, lb.pad_y), (0.4, 0.0, 20.0));
        assert_eq!(out.get_pixel(80, 5).0, [PAD_GREY; 3]);
        assert_eq!(out.get_pixel(80, 60).0, [10, 20, 30]);
        let b = ImageBox {
            u_min: 100.0,
            v_min: 50.0,
            u_max: 150.0,
            v_max: 190.0,
        };
        let back = lb.to_frame(&lb.to_input(&b));
        assert!((back.u_min - b.u_min).abs() < 1e-3 && (back.v_max - b.v_max).abs() < 1e-3);
    }
}
