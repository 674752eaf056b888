//! Adam, the optimiser of the training loop.

use super::{Param, TrainNet};

/// Adam (Kingma & Ba, 2015) with burn's defaults: `beta1 = 0.9`,
/// `beta2 = 0.999`, `epsilon = 1e-5`, no weight decay.
#[derive(Debug, Clone)]
pub struct Adam {
    beta1: f32,
    beta2: f32,
    epsilon: f32,
    t: i32,
}

impl Default for Adam {
    fn default() -> Self {
        Self {
            beta1: 0.9,
            beta2: 0.999,
            epsilon: 1e-5,
            t: 0,
        }
    }
}

impl Adam {
    /// Moves every parameter against its gradient: `p -= lr m_hat / (sqrt(v_hat) + eps)`.
    pub fn step(&mut self, net: &mut TrainNet, lr: f64) {
        self.step_params(net.params_mut(), lr);
    }

    /// [`Self::step`] for any network's parameters, given in the same order
    /// at every step (the moments live in each [`Param`]).
    pub fn step_params(&mut self, params: Vec<&mut Param>, lr: f64) {
        self.t += 1;
        let (b1, b2, eps) = (self.beta1, self.beta2, self.epsilon);
        let c1 = 1.0 - b1.powi(self.t);
        let c2 = 1.0 - b2.powi(self.t);
        let lr = lr as f32;
        for p in params {
            for (((x, &g), m), v) in p.value.iter_mut().zip(&p.grad).zip(&mut p.m).zip(&mut p.v) {
                *m = b1 * *m + (1.0 - b1) * g;
                *v = b2 * *v + (1.0 - b2) * g * g;
                *x -= lr * (*m / c1) / ((*v / c2).sqrt() + eps);
            }
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::super::{ConvBnLayer, Dense1x1};
    use super::*;

    #[test]
    fn adam_takes_a_learning_rate_sized_first_step() {
        // With bias correction the first step is lr * sign(g) (up to epsilon).
        let layer = Dense1x1 {
            c_in: 1,
            c_out: 1,
            weight: Param::new(vec![1.0]),
            bias: Param::new(vec![0.0]),
            relu: false,
        };
        let conv = ConvBnLayer {
            c_in: 1,
            c_out: 1,
            stride: 1,
            weight: Param::new(vec![0.0; 9]),
            gamma: Param::new(vec![1.0]),
            beta: Param::new(vec![0.0]),
            running_mean: vec![0.0],
            running_var: vec![1.0],
            epsilon: 1e-5,
            momentum: 0.1,
        };
        let mut net = TrainNet {
            full: None,
            body: std::array::from_fn(|_| conv.clone()),
            head: [layer.clone(), layer],
        };
        net.head[0].weight.grad = vec![4.0];
        net.head[1].weight.grad = vec![-0.01];
        let mut adam = Adam::default();
        adam.step(&mut net, 0.1);
        assert!((net.head[0].weight.value[0] - 0.9).abs() < 1e-4);
        assert!((net.head[1].weight.value[0] - 1.1).abs() < 2e-4);
        assert_eq!(
            net.body[0].weight.value,
            vec![0.0; 9],
            "zero gradient, no move"
        );
    }
}
