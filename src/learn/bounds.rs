//! The bounds of the training options and the model parameters: what
//! [`TrainOptions::check`] and [`ModelParams::check`] refuse, so that bad input fails at
//! once naming its field instead of running for ever or producing non-finite weights.
//! `routelore train` and `POST /train` both call them: the CLI prints the same words the
//! API's 422 detail gives, and the API names the same fields.

use super::error::LearnError;
use super::model::{ModelParams, StationModel};
use super::options::{TrainOptions, Validation};
use super::reference::MAX_REFERENCES;

/// The most epochs either perceptron (or a validation setting) may run.
pub const MAX_EPOCHS: usize = 100;
/// The most values of a validation grid's rates or starting rows (so a grid holds at most
/// 8 x 4 x 2 = 64 stage-1 and 8 x 8 stage-2 settings).
pub const MAX_GRID_VALUES: usize = 8;
/// The most epoch counts of a validation grid.
pub const MAX_GRID_EPOCHS: usize = 4;
/// The most pseudo-counts of a validation grid (each multiplies stage 1's grid).
pub const MAX_GRID_ALPHAS: usize = 4;
/// The largest pseudo-count validation may try (beyond it p is uniform for any real count).
pub const MAX_ALPHA: f64 = 1e6;
/// The largest iteration budget of one training TSP call.
pub const MAX_TRAIN_ITERATIONS: u64 = 100_000;
/// The largest millisecond cap of one training TSP call.
pub const MAX_TRAIN_MILLIS: u64 = 60_000;
/// The largest pseudo-count or label weight the model parameters may hold: beyond it the
/// counts are all prior (or all one label), and a larger number only risks overflow.
pub const MAX_COUNT_WEIGHT: f64 = 1_000_000.0;

fn invalid(field: &'static str, reason: impl Into<String>) -> LearnError {
    LearnError::InvalidOption {
        field,
        reason: reason.into(),
    }
}

fn check_rate(field: &'static str, rate: f64) -> Result<(), LearnError> {
    if rate.is_finite() && rate >= 0.0 {
        Ok(())
    } else {
        Err(invalid(
            field,
            format!("{rate} is not a finite non-negative number"),
        ))
    }
}

fn check_epochs(field: &'static str, epochs: usize) -> Result<(), LearnError> {
    if epochs <= MAX_EPOCHS {
        Ok(())
    } else {
        Err(invalid(
            field,
            format!("{epochs} is more than {MAX_EPOCHS}"),
        ))
    }
}

fn check_weights(field: &'static str, weights: &[f64]) -> Result<(), LearnError> {
    match weights.iter().find(|w| !w.is_finite()) {
        None => Ok(()),
        Some(w) => Err(invalid(field, format!("{w} is not a finite number"))),
    }
}

fn check_count_weight(field: &'static str, value: f64) -> Result<(), LearnError> {
    if value.is_finite() && (0.0..=MAX_COUNT_WEIGHT).contains(&value) {
        Ok(())
    } else {
        Err(invalid(
            field,
            format!("must be a number in [0, {MAX_COUNT_WEIGHT}]"),
        ))
    }
}

impl ModelParams {
    /// Checks the parameters a caller chooses (the pseudo-count, the label weights, the
    /// reference count), each error naming its field as `POST /train` names it. The
    /// straight-line share and the backoff are valid by their types. Checked parameters
    /// keep the zone model's probabilities proper: a pseudo-count >= 0 is what
    /// [`super::zone_model`] relies on.
    pub fn check(&self) -> Result<(), LearnError> {
        check_count_weight("alpha", self.zone_model.alpha)?;
        let labels = &self.zone_model.labels;
        for (field, value) in [
            ("label_weights.high", labels.high),
            ("label_weights.medium", labels.medium),
            ("label_weights.low", labels.low),
            ("label_weights.unlabeled", labels.unlabeled),
        ] {
            check_count_weight(field, value)?;
        }
        if self.reference_routes > MAX_REFERENCES {
            return Err(invalid(
                "reference_routes",
                format!("must be at most {MAX_REFERENCES} (a station keeps its latest {MAX_REFERENCES} routes as references)"),
            ));
        }
        Ok(())
    }
}

impl TrainOptions {
    /// Checks every option, so that bad input fails at once with the field it names
    /// instead of running for ever or producing non-finite weights.
    pub fn check(&self) -> Result<(), LearnError> {
        check_rate("stage1_rate", self.stage1_rate)?;
        check_rate("stage2_rate", self.stage2_rate)?;
        check_epochs("stage1_epochs", self.stage1_epochs)?;
        check_epochs("stage2_epochs", self.stage2_epochs)?;
        check_weights("initial.stage1", &self.initial.stage1_all())?;
        check_weights("initial.stage2", &self.initial.stage2)?;
        if self
            .budget
            .iterations
            .is_some_and(|i| i > MAX_TRAIN_ITERATIONS)
        {
            return Err(invalid(
                "budget.iterations",
                format!("more than {MAX_TRAIN_ITERATIONS}"),
            ));
        }
        if self.budget.millis.is_some_and(|m| m > MAX_TRAIN_MILLIS) {
            return Err(invalid(
                "budget.millis",
                format!("more than {MAX_TRAIN_MILLIS}"),
            ));
        }
        check_lateness_weight("lateness_weight", self.lateness_weight)?;
        match &self.validation {
            Some(v) => v.check(),
            None => Ok(()),
        }
    }
}

impl StationModel {
    /// What training chose for the station is what training may choose: its lateness
    /// weight, when it has one, passes [`check_lateness_weight`].
    pub fn check(&self) -> Result<(), LearnError> {
        match self.lateness_weight {
            Some(weight) => check_lateness_weight("lateness_weight", weight),
            None => Ok(()),
        }
    }
}

/// The largest lateness weight accepted: a second late costing a million seconds of travel
/// already puts lateness first; larger ones only risk overflow in the cost's units.
pub const MAX_LATENESS_WEIGHT: f64 = 1e6;

/// A lateness weight (seconds of travel per second late): positive and at most
/// [`MAX_LATENESS_WEIGHT`].
pub fn check_lateness_weight(field: &'static str, weight: f64) -> Result<(), LearnError> {
    if weight > 0.0 && weight <= MAX_LATENESS_WEIGHT {
        Ok(())
    } else {
        Err(invalid(
            field,
            format!("must be a number in (0, {MAX_LATENESS_WEIGHT}]"),
        ))
    }
}

impl Validation {
    pub fn check(&self) -> Result<(), LearnError> {
        if !(0.0..=1.0).contains(&self.fraction) {
            return Err(invalid("validation.fraction", "must be within 0 and 1"));
        }
        for &rate in &self.rates {
            check_rate("validation.rates", rate)?;
        }
        for &rate in &self.stage2_rates {
            check_rate("validation.stage2_rates", rate)?;
        }
        for &epochs in &self.epochs {
            check_epochs("validation.epochs", epochs)?;
        }
        for start in &self.stage2_starts {
            check_weights("validation.stage2_starts", start)?;
        }
        for &weight in &self.lateness_weights {
            check_lateness_weight("validation.lateness_weights", weight)?;
        }
        for &alpha in &self.alphas {
            if !(0.0..=MAX_ALPHA).contains(&alpha) {
                return Err(invalid(
                    "validation.alphas",
                    format!("{alpha} is not within 0 and {MAX_ALPHA}"),
                ));
            }
        }
        let lengths = [
            ("validation.rates", self.rates.len(), MAX_GRID_VALUES),
            ("validation.epochs", self.epochs.len(), MAX_GRID_EPOCHS),
            ("validation.averaged", self.averaged.len(), 2),
            (
                "validation.stage2_starts",
                self.stage2_starts.len(),
                MAX_GRID_VALUES,
            ),
            (
                "validation.stage2_rates",
                self.stage2_rates.len(),
                MAX_GRID_VALUES,
            ),
            ("validation.alphas", self.alphas.len(), MAX_GRID_ALPHAS),
            (
                "validation.lateness_weights",
                self.lateness_weights.len(),
                MAX_GRID_ALPHAS,
            ),
        ];
        for (field, len, max) in lengths {
            if len > max {
                return Err(invalid(field, format!("{len} values, more than {max}")));
            }
        }
        Ok(())
    }
}
