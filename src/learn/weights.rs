//! The weights of both stages: what the perceptron learns and routing uses.

use super::stage1::{EXTRA_FEATURES, STAGE1_FEATURES};
use super::stage2::PAPER_PENALTIES;
use serde::{Deserialize, Serialize};

/// The weights of both stages.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Weights {
    /// `(w_d, w_p)`.
    pub stage1: [f64; 2],
    /// `(w0, w_same, w_next, w_next2, w_prev, w_prev2, w_far)`.
    pub stage2: [f64; 7],
    /// Stage-1 weights of the features beyond the paper, `(w_parent_p, w_same_parent,
    /// w_neighbour_id)` ([`super::stage1::EXTRA_FEATURES`]); 0 (the paper's model) in
    /// models written before they existed.
    #[serde(default)]
    pub stage1_extra: [f64; EXTRA_FEATURES],
}

impl Weights {
    /// All stage-1 weights in feature order ([`super::stage1::STAGE1_FEATURES`]).
    pub fn stage1_all(&self) -> [f64; STAGE1_FEATURES] {
        let mut w = [0.0; STAGE1_FEATURES];
        w[..2].copy_from_slice(&self.stage1);
        w[2..].copy_from_slice(&self.stage1_extra);
        w
    }

    /// Sets all stage-1 weights from feature order.
    pub fn set_stage1_all(&mut self, w: [f64; STAGE1_FEATURES]) {
        self.stage1.copy_from_slice(&w[..2]);
        self.stage1_extra.copy_from_slice(&w[2..]);
    }
}

impl Default for Weights {
    /// Uniform stage-1 weights (markov+distance) and the paper's best penalties.
    fn default() -> Self {
        Weights {
            stage1: [1.0, 1.0],
            stage2: PAPER_PENALTIES,
            stage1_extra: [0.0; EXTRA_FEATURES],
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn weights_without_the_extra_stage1_features_read_as_the_papers_model() {
        let json = r#"{"stage1":[0.9,0.1],"stage2":[2,1,2,4,2,4,6]}"#;
        let w: Weights = serde_json::from_str(json).unwrap();
        assert_eq!(w.stage1_extra, [0.0; EXTRA_FEATURES]);
        assert_eq!(w.stage1_all(), [0.9, 0.1, 0.0, 0.0, 0.0]);
        let mut v = w;
        v.set_stage1_all([1.0, 2.0, 3.0, 4.0, 5.0]);
        assert_eq!((v.stage1, v.stage1_extra), ([1.0, 2.0], [3.0, 4.0, 5.0]));
    }
}
