//! Errors raised when an element is constructed with impossible parameters.

/// An element parameter outside its physical range.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{element}: {field} = {value} is invalid; it must be {requirement}")]
pub struct ElementError {
    /// Element type, e.g. "Euler-Bernoulli beam".
    pub element: &'static str,
    /// Parameter name, with its unit, e.g. "length (m)".
    pub field: &'static str,
    /// The value given.
    pub value: f64,
    /// What the value must satisfy, e.g. "finite and > 0".
    pub requirement: &'static str,
}

pub(crate) fn positive(element: &'static str, field: &'static str, value: f64) -> Result<f64, ElementError> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(ElementError { element, field, value, requirement: "finite and > 0" })
    }
}

pub(crate) fn non_negative(element: &'static str, field: &'static str, value: f64) -> Result<f64, ElementError> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(ElementError { element, field, value, requirement: "finite and >= 0" })
    }
}
