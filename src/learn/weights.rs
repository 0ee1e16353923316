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
    /// Stage-1 weights of the features beyond the paper, in the order of
    /// [`super::stage1::EXTRA_FEATURE_NAMES`]; 0 (the paper's model) in models written
    /// before they existed, and a shorter list from an older model reads with the later
    /// features at 0.
    #[serde(default, deserialize_with = "padded_extra")]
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

/// Reads at most [`EXTRA_FEATURES`] weights, the missing later ones 0.
fn padded_extra<'de, D: serde::Deserializer<'de>>(
    deserializer: D,
) -> Result<[f64; EXTRA_FEATURES], D::Error> {
    let given = Vec::<f64>::deserialize(deserializer)?;
    if given.len() > EXTRA_FEATURES {
        return Err(serde::de::Error::invalid_length(
            given.len(),
            &"at most the stage-1 features this build knows",
        ));
    }
    let mut w = [0.0; EXTRA_FEATURES];
    w[..given.len()].copy_from_slice(&given);
    Ok(w)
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
        assert_eq!(w.stage1_all()[..2], [0.9, 0.1]);
        assert!(w.stage1_all()[2..].iter().all(|&v| v == 0.0));
        let mut v = w;
        let all: [f64; STAGE1_FEATURES] = std::array::from_fn(|k| k as f64 + 1.0);
        v.set_stage1_all(all);
        assert_eq!(v.stage1, [1.0, 2.0]);
        assert_eq!(v.stage1_extra[..], all[2..]);
    }

    #[test]
    fn an_older_models_three_extra_weights_read_with_the_later_ones_at_zero() {
        let json = r#"{"stage1":[0.9,0.1],"stage2":[2,1,2,4,2,4,6],"stage1_extra":[0.1,0.2,0.3]}"#;
        let w: Weights = serde_json::from_str(json).unwrap();
        assert_eq!(w.stage1_extra[..3], [0.1, 0.2, 0.3]);
        assert!(w.stage1_extra[3..].iter().all(|&v| v == 0.0));
        let too_many = format!(
            r#"{{"stage1":[1,1],"stage2":[2,1,2,4,2,4,6],"stage1_extra":{:?}}}"#,
            vec![0.0; EXTRA_FEATURES + 1]
        );
        assert!(serde_json::from_str::<Weights>(&too_many).is_err());
    }
}
