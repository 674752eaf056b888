//! The detector's files: `door-detector.json` (the sidecar: input size,
//! classes, output stride, widths, operating threshold, provenance) beside
//! `door-detector.safetensors` (the tensors by name: `NAME.conv.weight`
//! `[c_out, c_in, 3, 3]` and `NAME.bn.{gamma,beta,running_mean,running_var}`
//! for each 3x3 layer of [`CONV_LAYERS`], `head.weight` `[6, c_in, 1, 1]`
//! and `head.bias`). Loading checks the one against the other and against
//! what this build can run; every refusal names the file and what to do.

use super::net::{CONV_LAYERS, DetectorNet, HEAD_LAYER, OUTPUT_STRIDE};
use crate::PerceptionError;
use crate::segment::weights::f32_tensors_to_bytes;
use safetensors::{Dtype, SafeTensors};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// The sidecar's file name.
pub const DETECTOR_SPEC_FILE: &str = "door-detector.json";
/// The weights' file name.
pub const DETECTOR_WEIGHTS_FILE: &str = "door-detector.safetensors";
/// The sidecar's format tag.
pub const DETECTOR_FORMAT: &str = "doorstep-door-detector-v1";
/// The classes this build's heads and the mission read, in heatmap order
/// (the simulated dataset's YOLO indices).
pub const DETECTOR_CLASSES: [&str; 2] = ["door", "garage-door"];

/// What to do when the model files are wrong.
const RETRAIN_HINT: &str = "retrain with `doorstep train door-detector` (README, \"Training the \
    door detector\") or restore models/door-detector/ from the repository";

/// The sidecar: everything needed to run the weights.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DetectorSpec {
    /// [`DETECTOR_FORMAT`].
    pub format: String,
    /// Network input width (px); a frame is letterboxed to it.
    pub input_width: usize,
    /// Network input height (px).
    pub input_height: usize,
    /// Input pixels per heatmap cell ([`OUTPUT_STRIDE`]).
    pub output_stride: usize,
    /// Heatmap classes in order ([`DETECTOR_CLASSES`]).
    pub classes: Vec<String>,
    /// Widths of stem, stride 4, stride 8, stride 16 and the fused layer.
    pub channels: [usize; 5],
    /// The operating threshold on a peak's score (chosen on validation).
    pub score_threshold: f32,
    /// How the weights were made (the command line).
    #[serde(default)]
    pub provenance: String,
}

impl Default for DetectorSpec {
    /// The shipped detector's shape: the front camera's 320 x 240 halved.
    fn default() -> Self {
        Self {
            format: DETECTOR_FORMAT.to_string(),
            input_width: 160,
            input_height: 120,
            output_stride: OUTPUT_STRIDE,
            classes: DETECTOR_CLASSES.iter().map(|s| s.to_string()).collect(),
            channels: [16, 32, 64, 96, 96],
            score_threshold: 0.3,
            provenance: String::new(),
        }
    }
}

fn bad_spec(path: &Path, message: String) -> PerceptionError {
    PerceptionError::BadModelSpec {
        source_name: path.display().to_string(),
        message: format!("{message}; {RETRAIN_HINT}"),
    }
}

impl DetectorSpec {
    /// Checks that this build can run what the sidecar describes; `path`
    /// names it in the message.
    pub fn validate(&self, path: &Path) -> Result<(), PerceptionError> {
        if self.format != DETECTOR_FORMAT {
            return Err(bad_spec(
                path,
                format!(
                    "format is {:?}, this build reads {DETECTOR_FORMAT:?}",
                    self.format
                ),
            ));
        }
        if self.classes != DETECTOR_CLASSES {
            return Err(bad_spec(
                path,
                format!(
                    "classes are {:?}, this build's heads and mission need {:?} in that order",
                    self.classes, DETECTOR_CLASSES
                ),
            ));
        }
        if self.output_stride != OUTPUT_STRIDE {
            return Err(bad_spec(
                path,
                format!(
                    "output stride is {}, this build's network has {OUTPUT_STRIDE}",
                    self.output_stride
                ),
            ));
        }
        let min = 2 * OUTPUT_STRIDE;
        if self.input_width < min
            || self.input_height < min
            || self.input_width > 4096
            || self.input_height > 4096
            || !self.input_width.is_multiple_of(OUTPUT_STRIDE)
            || !self.input_height.is_multiple_of(OUTPUT_STRIDE)
        {
            return Err(bad_spec(
                path,
                format!(
                    "input {}x{} is not a multiple of the stride {OUTPUT_STRIDE} between {min} \
                     and 4096 px a side",
                    self.input_width, self.input_height
                ),
            ));
        }
        if self.channels.iter().any(|&c| c == 0 || c > 1024) {
            return Err(bad_spec(
                path,
                format!("channels {:?}: each must be 1 to 1024", self.channels),
            ));
        }
        let t = self.score_threshold;
        if t.is_nan() || t <= 0.0 || t >= 1.0 {
            return Err(bad_spec(
                path,
                format!(
                    "score_threshold {} is not between 0 and 1",
                    self.score_threshold
                ),
            ));
        }
        Ok(())
    }
}

/// One stored tensor of the network: its name, shape and values.
fn named(net: &mut DetectorNet) -> Vec<(String, Vec<usize>, &mut Vec<f32>)> {
    let mut out = Vec::new();
    for (name, l) in CONV_LAYERS.into_iter().zip(net.convs.iter_mut()) {
        let (c_in, c_out) = (l.c_in, l.c_out);
        out.push((
            format!("{name}.conv.weight"),
            vec![c_out, c_in, 3, 3],
            &mut l.weight.value,
        ));
        for (what, values) in [
            ("gamma", &mut l.gamma.value),
            ("beta", &mut l.beta.value),
            ("running_mean", &mut l.running_mean),
            ("running_var", &mut l.running_var),
        ] {
            out.push((format!("{name}.bn.{what}"), vec![c_out], values));
        }
    }
    let d = &mut net.head;
    let (c_in, c_out) = (d.c_in, d.c_out);
    out.push((
        format!("{HEAD_LAYER}.weight"),
        vec![c_out, c_in, 1, 1],
        &mut d.weight.value,
    ));
    out.push((format!("{HEAD_LAYER}.bias"), vec![c_out], &mut d.bias.value));
    out
}

/// Reads the sidecar and the weights in `dir`.
pub fn load_detector(dir: &Path) -> Result<(DetectorSpec, DetectorNet), PerceptionError> {
    let spec_path = dir.join(DETECTOR_SPEC_FILE);
    let text = std::fs::read_to_string(&spec_path).map_err(|e| {
        bad_spec(
            &spec_path,
            format!(
                "cannot read it ({e}): is {} a door-detector model directory?",
                dir.display()
            ),
        )
    })?;
    let spec: DetectorSpec = serde_json::from_str(&text)
        .map_err(|e| bad_spec(&spec_path, format!("not a door-detector sidecar: {e}")))?;
    spec.validate(&spec_path)?;
    let weights_path = dir.join(DETECTOR_WEIGHTS_FILE);
    let bytes = std::fs::read(&weights_path).map_err(|e| {
        bad_spec(
            &weights_path,
            format!("cannot read the weights beside {DETECTOR_SPEC_FILE} ({e})"),
        )
    })?;
    let net = net_from_bytes(&spec, &bytes, &weights_path)?;
    Ok((spec, net))
}

/// The network `spec` describes from safetensors bytes; every tensor
/// missing, of another shape, or extra is named.
pub fn net_from_bytes(
    spec: &DetectorSpec,
    bytes: &[u8],
    path: &Path,
) -> Result<DetectorNet, PerceptionError> {
    let mismatch = |message: String| PerceptionError::WeightsMismatch {
        source_name: path.display().to_string(),
        message: format!("{message} (the sidecar {DETECTOR_SPEC_FILE} describes another network)"),
    };
    let file = SafeTensors::deserialize(bytes)
        .map_err(|e| mismatch(format!("not a safetensors file: {e}")))?;
    let mut net = DetectorNet::zeroed(spec);
    let mut problems = Vec::new();
    let mut expected = Vec::new();
    for (name, shape, values) in named(&mut net) {
        expected.push(name.clone());
        let Ok(view) = file.tensor(&name) else {
            problems.push(format!("tensor '{name}' is missing"));
            continue;
        };
        if view.dtype() != Dtype::F32 || view.shape() != shape.as_slice() {
            problems.push(format!(
                "'{name}' is {:?} {:?} in the file, the network needs F32 {shape:?}",
                view.dtype(),
                view.shape()
            ));
            continue;
        }
        *values = view
            .data()
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
    }
    let mut extra: Vec<String> = file
        .names()
        .into_iter()
        .filter(|n| !expected.iter().any(|e| e == *n))
        .map(|n| format!("tensor '{n}' is not part of the network"))
        .collect();
    extra.sort_unstable();
    problems.extend(extra);
    if problems.is_empty() {
        Ok(net)
    } else {
        Err(mismatch(problems.join("; ")))
    }
}

/// Writes the sidecar and the weights into `dir`, creating it.
pub fn save_detector(
    net: &DetectorNet,
    spec: &DetectorSpec,
    dir: &Path,
) -> Result<(), PerceptionError> {
    std::fs::create_dir_all(dir).map_err(|e| PerceptionError::io(dir, e))?;
    let weights_path: PathBuf = dir.join(DETECTOR_WEIGHTS_FILE);
    let mut net = net.clone();
    let tensors: Vec<(String, Vec<usize>, Vec<f32>)> = named(&mut net)
        .into_iter()
        .map(|(name, shape, v)| (name, shape, v.clone()))
        .collect();
    let bytes = f32_tensors_to_bytes(&tensors, None, &weights_path)?;
    let bad = |message: String| PerceptionError::SaveWeights {
        path: weights_path.clone(),
        message,
    };
    std::fs::write(&weights_path, bytes).map_err(|e| PerceptionError::io(&weights_path, e))?;
    let spec_path = dir.join(DETECTOR_SPEC_FILE);
    let json = serde_json::to_string_pretty(spec).map_err(|e| bad(e.to_string()))?;
    std::fs::write(&spec_path, json + "\n").map_err(|e| PerceptionError::io(spec_path, e))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn temp_dir(name: &str) -> PathBuf {
        let d =
            std::env::temp_dir().join(format!("doorstep-detector-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    #[test]
    fn a_saved_detector_loads_back_the_same() {
        let dir = temp_dir("roundtrip");
        let spec = DetectorSpec {
            channels: [4, 4, 8, 8, 8],
            ..DetectorSpec::default()
        };
        let net = DetectorNet::seeded(&spec, 3);
        save_detector(&net, &spec, &dir).unwrap();
        let (spec2, net2) = load_detector(&dir).unwrap();
        assert_eq!(spec2, spec);
        assert_eq!(net2.convs[3].weight.value, net.convs[3].weight.value);
        assert_eq!(net2.head.bias.value, net.head.bias.value);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_mismatched_sidecar_or_missing_file_is_a_clear_error() {
        let dir = temp_dir("mismatch");
        let e = load_detector(&dir).unwrap_err().to_string();
        assert!(
            e.contains(DETECTOR_SPEC_FILE) && e.contains("doorstep train door-detector"),
            "{e}"
        );
        let spec = DetectorSpec {
            channels: [4, 4, 8, 8, 8],
            ..DetectorSpec::default()
        };
        save_detector(&DetectorNet::seeded(&spec, 1), &spec, &dir).unwrap();
        let spec_path = dir.join(DETECTOR_SPEC_FILE);
        let write = |s: &DetectorSpec| {
            std::fs::write(&spec_path, serde_json::to_string(s).unwrap()).unwrap();
        };
        // Wrong classes.
        write(&DetectorSpec {
            classes: vec!["door".into(), "window".into()],
            ..spec.clone()
        });
        let e = load_detector(&dir).unwrap_err().to_string();
        assert!(e.contains("classes") && e.contains("garage-door"), "{e}");
        // Wrong shape: the weights are narrower than the sidecar says.
        write(&DetectorSpec {
            channels: [4, 4, 8, 8, 16],
            ..spec.clone()
        });
        let e = load_detector(&dir).unwrap_err().to_string();
        assert!(
            e.contains("fuse.conv.weight") && e.contains(DETECTOR_WEIGHTS_FILE),
            "{e}"
        );
        // An input size the stride does not divide.
        write(&DetectorSpec {
            input_width: 100,
            ..spec.clone()
        });
        let e = load_detector(&dir).unwrap_err().to_string();
        assert!(e.contains("100x120"), "{e}");
        // The weights gone.
        write(&spec);
        std::fs::remove_file(dir.join(DETECTOR_WEIGHTS_FILE)).unwrap();
        let e = load_detector(&dir).unwrap_err().to_string();
        assert!(e.contains(DETECTOR_WEIGHTS_FILE), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }
}
