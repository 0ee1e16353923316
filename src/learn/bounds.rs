//! The bounds of the training options: what [`TrainOptions::check`] refuses, so that bad
//! input fails at once naming its field instead of running for ever or producing
//! non-finite weights. `POST /train` answers 422 with the same field names.

use super::error::LearnError;
use super::options::{TrainOptions, Validation};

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
        match &self.validation {
            Some(v) => v.check(),
            None => Ok(()),
        }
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
        ];
        for (field, len, max) in lengths {
            if len > max {
                return Err(invalid(field, format!("{len} values, more than {max}")));
            }
        }
        Ok(())
    }
}
