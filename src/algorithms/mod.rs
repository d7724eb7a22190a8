//! The `Algorithm` trait and the registry of predictors (CTSDG, ERM, baselines).
