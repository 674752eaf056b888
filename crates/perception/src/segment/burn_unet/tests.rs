use super::super::backprop::LossConfig;
use super::super::engine::FeatureMap;
use super::*;
use burn::tensor::Gradients;
use burn::tensor::activation::{log_softmax, softmax};

/// Every trainable value of `model`, in [`TrainNet::params_mut`]'s order.
fn trainable_values(model: &Unet) -> Vec<f32> {
    let mut net = match model.to_trainable() {
        Ok(n) => n,
        Err(e) => panic!("to_trainable: {e}"),
    };
    net.params_mut()
        .into_iter()
        .flat_map(|p| p.value.clone())
        .collect()
}

#[test]
fn a_seeded_network_is_its_seeds_alone_while_other_threads_initialise_theirs() {
    let shape = UnetShape {
        in_channels: 3,
        base_channels: 4,
        full_res_channels: 2,
        full_res_scale: 1,
        classes: 8,
    };
    let device = cpu_device();
    let seeds: Vec<u64> = (0..6).map(|k| 1000 + k).collect();
    let alone: Vec<Vec<f32>> = seeds
        .iter()
        .map(|&s| trainable_values(&Unet::seeded(shape, &device, s)))
        .collect();
    // Different seeds give different networks, or the check below could
    // not fail.
    assert_ne!(alone[0], alone[1]);
    // On one thread it is what training did before the lock (seed, build,
    // convert), so a recipe's seed still gives the same weights.
    device.seed(seeds[2]);
    assert_eq!(trainable_values(&Unet::draw(shape, &device)), alone[2]);
    assert_eq!(
        trainable_values(&Unet::seeded(shape, &device, seeds[0])),
        alone[0]
    );
    // Now six threads initialise their own seeds over and over, and two
    // more draw unseeded networks (as loading weights does) in between.
    std::thread::scope(|scope| {
        for (k, &seed) in seeds.iter().enumerate() {
            let want = &alone[k];
            scope.spawn(move || {
                let device = cpu_device();
                for round in 0..12 {
                    let got = trainable_values(&Unet::seeded(shape, &device, seed));
                    assert!(
                        &got == want,
                        "seed {seed} drew other numbers in round {round}"
                    );
                }
            });
        }
        for _ in 0..2 {
            scope.spawn(move || {
                let device = cpu_device();
                for _ in 0..12 {
                    let _ = Unet::new(shape, &device);
                }
            });
        }
    });
}

/// Burn's gradient of every parameter, in [`TrainNet::params_mut`]'s order.
fn burn_grads(model: &Unet, grads: &Gradients) -> Vec<Vec<f32>> {
    let mut out = Vec::new();
    let layers = model.full.iter().chain([
        &model.stem,
        &model.enc1,
        &model.enc2a,
        &model.enc2b,
        &model.enc3a,
        &model.enc3b,
        &model.bott_a,
        &model.bott_b,
        &model.dec3,
        &model.dec2,
        &model.dec1,
    ]);
    let grad = |t: Option<Vec<f32>>| t.unwrap_or_default();
    for l in layers {
        out.push(grad(
            l.conv.weight.val().grad(grads).and_then(|g| values(g).ok()),
        ));
        out.push(grad(
            l.bn.gamma.val().grad(grads).and_then(|g| values(g).ok()),
        ));
        out.push(grad(
            l.bn.beta.val().grad(grads).and_then(|g| values(g).ok()),
        ));
    }
    for c in [&model.head_hidden, &model.head_out] {
        out.push(grad(
            c.weight.val().grad(grads).and_then(|g| values(g).ok()),
        ));
        let b = c.bias.as_ref().and_then(|b| b.val().grad(grads));
        out.push(grad(b.and_then(|g| values(g).ok())));
    }
    out
}

/// The loss that training minimised in burn before `backprop` existed:
/// weighted cross-entropy plus `dice_weight` times the soft Dice over present classes.
fn burn_loss(logits: Tensor<4>, labels: &[u8], cfg: &LossConfig, device: &Device) -> Tensor<1> {
    let [n, classes, h, w] = logits.dims();
    let area = h * w;
    let mut target = vec![0.0f32; n * classes * area];
    let mut onehot = vec![0.0f32; n * classes * area];
    let mut present = vec![0.0f32; classes];
    let mut weight_sum = 0.0f64;
    for (j, &l) in labels.iter().enumerate() {
        let (b, i) = (j / area, j % area);
        let at = (b * classes + l as usize) * area + i;
        target[at] = cfg.class_weights[l as usize] as f32;
        onehot[at] = 1.0;
        present[l as usize] = 1.0;
        weight_sum += cfg.class_weights[l as usize];
    }
    let t = Tensor::<4>::from_data(TensorData::new(target, [n, classes, h, w]), device);
    let y = Tensor::<4>::from_data(TensorData::new(onehot, [n, classes, h, w]), device);
    let ce = (log_softmax(logits.clone(), 1) * t)
        .sum()
        .neg()
        .div_scalar(weight_sum as f32);
    let n_present = present.iter().sum::<f32>();
    let mask = Tensor::<1>::from_data(TensorData::new(present, [classes]), device);
    let probs = softmax(logits, 1);
    let per_class = |t: Tensor<4>| t.sum_dim(0).sum_dim(2).sum_dim(3).flatten::<1>(0, 3);
    let inter = per_class(probs.clone() * y.clone());
    let denom = per_class(probs) + per_class(y);
    let dice = (inter.mul_scalar(2.0).add_scalar(1.0)) / denom.add_scalar(1.0);
    let dice = (dice.neg().add_scalar(1.0) * mask)
        .sum()
        .div_scalar(n_present);
    ce + dice.mul_scalar(cfg.dice_weight as f32)
}

#[test]
fn hand_gradients_equal_burns_autodiff() {
    // The last case is large enough (the trunk's first level 48 pixels
    // wide, channels in fours) for the direct convolution kernels
    // (`segment::direct`) to run its stride-1 layers.
    for (full_res_channels, full_res_scale, (h, w)) in [
        (3, 1, (32, 48)),
        (0, 1, (32, 48)),
        (3, 2, (32, 48)),
        (4, 2, (64, 96)),
    ] {
        let shape = UnetShape {
            in_channels: 3,
            base_channels: 4,
            full_res_channels,
            full_res_scale,
            classes: 8,
        };
        let device = cpu_device().autodiff();
        let model = Unet::seeded(shape, &device, 7);
        let mut net = match model.to_trainable() {
            Ok(n) => n,
            Err(e) => panic!("to_trainable: {e}"),
        };
        let n = 2;
        // The network reads frames `full_res_scale` times the labels' size.
        let (hs, ws) = (full_res_scale * h, full_res_scale * w);
        let input: Vec<f32> = (0..n * 3 * hs * ws)
            .map(|i| ((i * 7919 + 13) % 101) as f32 / 50.0 - 1.0)
            .collect();
        // Blocky labels so every class shows up and regions have interiors.
        let labels: Vec<u8> = (0..n * h * w)
            .map(|j| {
                let (b, y, x) = (j / (h * w), (j / w) % h, j % w);
                ((x / 6 + 2 * (y / 8) + b) % 8) as u8
            })
            .collect();
        let cfg = LossConfig {
            class_weights: vec![0.6, 0.7, 0.3, 5.0, 1.0, 2.6, 1.8, 1.5],
            dice_weight: 0.5,
        };

        let x = Tensor::<4>::from_data(TensorData::new(input.clone(), [n, 3, hs, ws]), &device);
        let loss = burn_loss(model.forward(x), &labels, &cfg, &device);
        let burn_value: f32 = loss.clone().into_scalar();
        let grads = loss.backward();
        let expected = burn_grads(&model, &grads);

        let crops: Vec<FeatureMap> = input
            .chunks_exact(3 * hs * ws)
            .map(|c| FeatureMap {
                channels: 3,
                height: hs,
                width: ws,
                data: c.to_vec(),
            })
            .collect();
        let label_refs: Vec<&[u8]> = labels.chunks_exact(h * w).collect();
        let stats = net.forward_backward(crops, &label_refs, &cfg);
        assert!(
            (stats.loss - burn_value).abs() < 1e-4 * burn_value.abs().max(1.0),
            "loss {} vs burn {burn_value}",
            stats.loss
        );
        let got: Vec<Vec<f32>> = net
            .params_mut()
            .into_iter()
            .map(|p| p.grad.clone())
            .collect();
        assert_eq!(got.len(), expected.len());
        for (i, (g, e)) in got.iter().zip(&expected).enumerate() {
            assert_eq!(
                g.len(),
                e.len(),
                "parameter {i}: burn has no gradient or another shape"
            );
            let scale = e.iter().fold(0.0f32, |m, v| m.max(v.abs())).max(1e-6);
            let worst = g
                .iter()
                .zip(e)
                .fold(0.0f32, |m, (a, b)| m.max((a - b).abs()));
            assert!(
                worst <= 2e-3 * scale,
                "f={full_res_channels} scale {full_res_scale} parameter {i}: max difference {worst} against a scale of {scale}"
            );
        }
        // The training forward pass moved the running statistics as burn's did.
        let burn_mean = values(model.stem.bn.running_mean.value_sync()).unwrap_or_default();
        for (a, b) in net.body[0].running_mean.iter().zip(&burn_mean) {
            assert!((a - b).abs() < 1e-5, "running mean {a} vs burn {b}");
        }
        let burn_var = values(model.dec1.bn.running_var.value_sync()).unwrap_or_default();
        for (a, b) in net.body[10].running_var.iter().zip(&burn_var) {
            assert!((a - b).abs() < 1e-4, "running variance {a} vs burn {b}");
        }
        assert_eq!(burn_mean.len(), 4);
    }
}

#[test]
fn trained_values_go_back_into_the_burn_network() {
    let shape = UnetShape {
        in_channels: 3,
        base_channels: 4,
        full_res_channels: 2,
        full_res_scale: 1,
        classes: 8,
    };
    let device = cpu_device();
    let model = Unet::seeded(shape, &device, 3);
    let mut net = match model.to_trainable() {
        Ok(n) => n,
        Err(e) => panic!("to_trainable: {e}"),
    };
    for (k, p) in net.params_mut().into_iter().enumerate() {
        for (i, v) in p.value.iter_mut().enumerate() {
            *v = (k * 31 + i) as f32 * 1e-3;
        }
    }
    net.body[4].running_var[1] = 2.5;
    let back = model.with_trained(&net, &device);
    let again = match back.to_trainable() {
        Ok(n) => n,
        Err(e) => panic!("to_trainable: {e}"),
    };
    let mut a = net.clone();
    let mut b = again;
    let va: Vec<Vec<f32>> = a
        .params_mut()
        .into_iter()
        .map(|p| p.value.clone())
        .collect();
    let vb: Vec<Vec<f32>> = b
        .params_mut()
        .into_iter()
        .map(|p| p.value.clone())
        .collect();
    assert_eq!(va, vb);
    assert_eq!(b.body[4].running_var[1], 2.5);
}
