//! The structured perceptron update (Collins 2002) for both stages, with the averaged
//! variant: the weights used for prediction during training are the current ones; the
//! learned weights are the current or the average over all steps.

/// Which way an update moves the weights.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// Stage 1 (features are log-probabilities, a score): `w += delta (Phi(x) - Phi(x_hat))`.
    TowardsTruth,
    /// Stage 2 (features are costs): `w += delta (Phi(x_hat) - Phi(x))`.
    AwayFromPrediction,
}

/// A perceptron over N weights.
#[derive(Debug, Clone, PartialEq)]
pub struct Perceptron<const N: usize> {
    w: [f64; N],
    sum: [f64; N],
    steps: u64,
    rate: f64,
    direction: Direction,
    /// Weights never updated (stage 2's w0 sets the scale).
    fixed: [bool; N],
    /// Clamp every weight at 0 from below after each update (stage 1).
    non_negative: bool,
}

impl<const N: usize> Perceptron<N> {
    pub fn new(initial: [f64; N], rate: f64, direction: Direction) -> Self {
        Perceptron {
            w: initial,
            sum: [0.0; N],
            steps: 0,
            rate,
            direction,
            fixed: [false; N],
            non_negative: false,
        }
    }

    pub fn with_fixed(mut self, fixed: [bool; N]) -> Self {
        self.fixed = fixed;
        self
    }

    pub fn non_negative(mut self) -> Self {
        self.non_negative = true;
        self
    }

    /// The current weights (used to predict the next example).
    pub fn current(&self) -> [f64; N] {
        self.w
    }

    /// One training example: updates when the prediction differs from the truth. Returns
    /// whether it updated.
    pub fn step(&mut self, mistaken: bool, phi_true: &[f64; N], phi_pred: &[f64; N]) -> bool {
        if mistaken {
            for k in (0..N).filter(|&k| !self.fixed[k]) {
                let diff = match self.direction {
                    Direction::TowardsTruth => phi_true[k] - phi_pred[k],
                    Direction::AwayFromPrediction => phi_pred[k] - phi_true[k],
                };
                self.w[k] += self.rate * diff;
                if self.non_negative {
                    self.w[k] = self.w[k].max(0.0);
                }
            }
        }
        for k in 0..N {
            self.sum[k] += self.w[k];
        }
        self.steps += 1;
        mistaken
    }

    /// The learned weights: the average over all steps when `averaged`, else the current.
    pub fn result(&self, averaged: bool) -> [f64; N] {
        if !averaged || self.steps == 0 {
            return self.w;
        }
        let mut out = self.sum;
        for v in &mut out {
            *v /= self.steps as f64;
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stage1_step_moves_towards_the_truth_and_clamps_at_zero() {
        let mut p = Perceptron::new([1.0, 1.0], 0.1, Direction::TowardsTruth).non_negative();
        // Phi(x) - Phi(x_hat) = (-10 - -5, -3 - -8) = (-5, 5).
        assert!(p.step(true, &[-10.0, -3.0], &[-5.0, -8.0]));
        assert_eq!(p.current(), [0.5, 1.5]);
        p.step(true, &[-20.0, 0.0], &[0.0, 0.0]);
        assert_eq!(p.current(), [0.0, 1.5]);
        // No mistake, no update.
        assert!(!p.step(false, &[9.0, 9.0], &[0.0, 0.0]));
        assert_eq!(p.current(), [0.0, 1.5]);
        // Averaged over the three steps.
        let avg = p.result(true);
        assert!((avg[0] - 0.5 / 3.0).abs() < 1e-12 && (avg[1] - 1.5).abs() < 1e-12);
        assert_eq!(p.result(false), [0.0, 1.5]);
    }

    #[test]
    fn stage2_step_raises_the_cost_of_the_prediction_and_keeps_w0() {
        let mut p = Perceptron::new(
            [2.0, 1.0, 2.0, 4.0, 2.0, 4.0, 6.0],
            0.5,
            Direction::AwayFromPrediction,
        )
        .with_fixed([true, false, false, false, false, false, false]);
        // The prediction used 2 more `far` arcs and 2 fewer `same` arcs than the truth.
        let truth = [10.0, 8.0, 2.0, 0.0, 0.0, 0.0, 0.0];
        let pred = [9.0, 6.0, 2.0, 0.0, 0.0, 0.0, 2.0];
        p.step(true, &truth, &pred);
        assert_eq!(p.current(), [2.0, 0.0, 2.0, 4.0, 2.0, 4.0, 7.0]);
    }
}
