//! Field-level validation shared by every part that checks user input (scenario files,
//! topologies, extraction settings): a [`FieldError`] naming the field, and range
//! checks. A leaf: it imports nothing from the crate, so `scenario`, `topology` and
//! `extract` can all use it without importing each other.

/// A field-level problem found during validation, before the file and domain are attached.
#[derive(Debug)]
pub struct FieldError {
    pub field: String,
    pub msg: String,
}

impl FieldError {
    pub fn new(field: impl Into<String>, msg: impl Into<String>) -> Self {
        FieldError { field: field.into(), msg: msg.into() }
    }
}

/// Checks `lo <= v <= hi` (and finiteness), naming the field.
pub fn check_range(field: &str, v: f64, lo: f64, hi: f64) -> Result<(), FieldError> {
    if !v.is_finite() || v < lo || v > hi {
        return Err(FieldError::new(field, format!("must be in [{lo}, {hi}], got {v}")));
    }
    Ok(())
}
