//! The weights file (`segmenter.safetensors`): the network's tensors by
//! name, read and written with the `safetensors` crate.
//!
//! The names and shapes are PyTorch-style and were first written by burn's
//! store, so files written by either load here: `NAME.conv.weight`
//! `[c_out, c_in, 3, 3]` and `NAME.bn.{gamma,beta,running_mean,running_var}`
//! `[c_out]` for each 3x3 layer ([`super::shape::BODY_LAYERS`] and
//! [`super::shape::FULL_LAYER`]), `NAME.weight` `[c_out, c_in, 1, 1]` and
//! `NAME.bias` `[c_out]` for the head's 1x1s. Every tensor is `f32`,
//! little-endian, row-major. The sidecar is also stored in the file's
//! metadata under [`SPEC_METADATA_KEY`].

use super::backprop::TrainNet;
use super::shape::{BODY_LAYERS, FULL_LAYER, HEAD_LAYERS};
use super::spec::ModelSpec;
use super::{SPEC_FILE, WEIGHTS_FILE};
use crate::PerceptionError;
use safetensors::{Dtype, SafeTensors, tensor::TensorView};
use std::path::Path;

/// Metadata key under which the sidecar's JSON rides in the weights file.
pub const SPEC_METADATA_KEY: &str = "doorstep_model_spec";

/// One named tensor of a network: its shape and its values.
struct Named<'a> {
    name: String,
    shape: Vec<usize>,
    values: &'a mut Vec<f32>,
}

/// Every stored tensor of `net`, named as in the file.
fn named(net: &mut TrainNet) -> Vec<Named<'_>> {
    let mut out = Vec::new();
    let convs = net
        .full
        .iter_mut()
        .map(|l| (FULL_LAYER, l))
        .chain(BODY_LAYERS.into_iter().zip(net.body.iter_mut()));
    for (name, l) in convs {
        let (c_in, c_out) = (l.c_in, l.c_out);
        out.push(Named {
            name: format!("{name}.conv.weight"),
            shape: vec![c_out, c_in, 3, 3],
            values: &mut l.weight.value,
        });
        for (what, values) in [
            ("gamma", &mut l.gamma.value),
            ("beta", &mut l.beta.value),
            ("running_mean", &mut l.running_mean),
            ("running_var", &mut l.running_var),
        ] {
            out.push(Named {
                name: format!("{name}.bn.{what}"),
                shape: vec![c_out],
                values,
            });
        }
    }
    for (name, d) in HEAD_LAYERS.into_iter().zip(net.head.iter_mut()) {
        let (c_in, c_out) = (d.c_in, d.c_out);
        out.push(Named {
            name: format!("{name}.weight"),
            shape: vec![c_out, c_in, 1, 1],
            values: &mut d.weight.value,
        });
        out.push(Named {
            name: format!("{name}.bias"),
            shape: vec![c_out],
            values: &mut d.bias.value,
        });
    }
    out
}

/// Reads the network that `spec` describes from safetensors bytes. Every
/// mismatch (a tensor missing, of another shape or type, or not part of the
/// network) is a [`PerceptionError::WeightsMismatch`] naming the tensors.
pub fn load_net(
    spec: &ModelSpec,
    weights: &[u8],
    source_name: &str,
) -> Result<TrainNet, PerceptionError> {
    let mismatch = |message: String| PerceptionError::WeightsMismatch {
        source_name: source_name.to_string(),
        message,
    };
    let file = SafeTensors::deserialize(weights)
        .map_err(|e| mismatch(format!("not a safetensors file: {e}")))?;
    let mut net = TrainNet::zeroed(spec.shape());
    let mut problems = Vec::new();
    let mut expected = Vec::new();
    for t in named(&mut net) {
        expected.push(t.name.clone());
        let view = match file.tensor(&t.name) {
            Ok(v) => v,
            Err(_) => {
                problems.push(format!("tensor '{}' is missing", t.name));
                continue;
            }
        };
        if view.dtype() != Dtype::F32 || view.shape() != t.shape.as_slice() {
            problems.push(format!(
                "Shape mismatch for '{}': the file has {:?} {:?}, the network needs F32 {:?}",
                t.name,
                view.dtype(),
                view.shape(),
                t.shape
            ));
            continue;
        }
        *t.values = view
            .data()
            .chunks_exact(4)
            .map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]]))
            .collect();
    }
    let mut unused: Vec<&str> = file
        .names()
        .into_iter()
        .filter(|n| !expected.iter().any(|e| e == n))
        .collect();
    unused.sort_unstable();
    problems.extend(
        unused
            .into_iter()
            .map(|n| format!("tensor '{n}' is not part of the network")),
    );
    if problems.is_empty() {
        Ok(net)
    } else {
        Err(mismatch(problems.join("; ")))
    }
}

/// The safetensors bytes of `net`, with `spec`'s JSON in the metadata.
pub fn net_to_bytes(net: &TrainNet, spec: &ModelSpec) -> Result<Vec<u8>, PerceptionError> {
    let mut net = net.clone();
    let tensors: Vec<(String, Vec<usize>, Vec<f32>)> = named(&mut net)
        .into_iter()
        .map(|t| (t.name, t.shape, t.values.to_vec()))
        .collect();
    let metadata = (SPEC_METADATA_KEY, spec.to_json_pretty());
    f32_tensors_to_bytes(&tensors, Some(metadata), Path::new(WEIGHTS_FILE))
}

/// Named `f32` tensors (name, shape, values) as safetensors bytes, little
/// endian, with one metadata entry (key, value) if given; an error names
/// `path` (where they were going).
/// Shared by the segmenter's and the door detector's stores.
pub(crate) fn f32_tensors_to_bytes(
    tensors: &[(String, Vec<usize>, Vec<f32>)],
    metadata: Option<(&str, String)>,
    path: &Path,
) -> Result<Vec<u8>, PerceptionError> {
    let bad = |message: String| PerceptionError::SaveWeights {
        path: path.to_path_buf(),
        message,
    };
    let bytes: Vec<Vec<u8>> = tensors
        .iter()
        .map(|(_, _, v)| v.iter().flat_map(|x| x.to_le_bytes()).collect())
        .collect();
    let views = tensors
        .iter()
        .zip(&bytes)
        .map(|((name, shape, _), b)| {
            TensorView::new(Dtype::F32, shape.clone(), b)
                .map(|v| (name.as_str(), v))
                .map_err(|e| bad(format!("tensor '{name}': {e}")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let metadata = metadata.map(|(k, v)| [(k.to_string(), v)].into_iter().collect());
    safetensors::serialize(views, metadata).map_err(|e| bad(e.to_string()))
}

/// Saves a network and its sidecar into `dir` ([`SPEC_FILE`], [`WEIGHTS_FILE`]),
/// creating the directory.
pub fn save_model(net: &TrainNet, spec: &ModelSpec, dir: &Path) -> Result<(), PerceptionError> {
    std::fs::create_dir_all(dir).map_err(|e| PerceptionError::io(dir, e))?;
    let weights_path = dir.join(WEIGHTS_FILE);
    let bytes = net_to_bytes(net, spec).map_err(|e| match e {
        PerceptionError::SaveWeights { message, .. } => PerceptionError::SaveWeights {
            path: weights_path.clone(),
            message,
        },
        e => e,
    })?;
    std::fs::write(&weights_path, bytes).map_err(|e| PerceptionError::io(&weights_path, e))?;
    let spec_path = dir.join(SPEC_FILE);
    std::fs::write(&spec_path, spec.to_json_pretty() + "\n")
        .map_err(|e| PerceptionError::io(spec_path, e))
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn all_values(mut net: TrainNet) -> Vec<Vec<f32>> {
        named(&mut net)
            .into_iter()
            .map(|t| t.values.clone())
            .collect()
    }

    #[test]
    fn a_network_written_and_read_back_is_the_same_bits() {
        let mut spec = ModelSpec::new(32, 32, 4, 4);
        spec.full_res_scale = 2;
        let mut net = TrainNet::seeded(spec.shape(), 11);
        net.body[3].running_var[2] = 2.5;
        net.body[3].running_mean[0] = -0.25;
        let bytes = net_to_bytes(&net, &spec).unwrap();
        let back = load_net(&spec, &bytes, "test").unwrap();
        assert_eq!(all_values(back), all_values(net.clone()));
        let file = SafeTensors::deserialize(&bytes).unwrap();
        assert_eq!(file.len(), 5 * 12 + 4);
        // The spec rides in the metadata.
        let (_, meta) = SafeTensors::read_metadata(&bytes).unwrap();
        let json = meta
            .metadata()
            .as_ref()
            .and_then(|m| m.get(SPEC_METADATA_KEY).cloned())
            .unwrap();
        assert_eq!(ModelSpec::from_json_str(&json, "meta").unwrap(), spec);
        // Another shape is refused, naming the tensors.
        let wider = ModelSpec::new(32, 32, 8, 4);
        let e = load_net(&wider, &bytes, "w.safetensors")
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("Shape mismatch for 'stem.conv.weight'") && e.contains("w.safetensors"),
            "{e}"
        );
        let no_branch = ModelSpec::new(32, 32, 4, 0);
        let e = load_net(&no_branch, &bytes, "x").unwrap_err().to_string();
        assert!(
            e.contains("'full.conv.weight' is not part of the network"),
            "{e}"
        );
        assert!(load_net(&spec, b"garbage", "x").is_err());
    }
}
