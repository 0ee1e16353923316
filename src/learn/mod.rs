//! The zone model, the two-stage router and the structured perceptron.
