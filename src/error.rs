//! Errors of the library: bad input (exit status 2 at the CLI) and failed runs (exit 1).

use thiserror::Error;

/// Everything the library can refuse or fail with.
#[derive(Debug, Error)]
pub enum SimError {
    /// A parameter is out of its allowed range; `field` is the dotted path of the scene field.
    #[error("invalid value for `{field}`: {message}")]
    InvalidParameter {
        /// Dotted path of the offending field, e.g. `materials.pa12.youngs_modulus_pa`.
        field: String,
        /// What was given and what is allowed.
        message: String,
    },
    /// The run went numerically wrong (NaN, runaway energy or overlap).
    #[error("numerical blow-up at step {step}: element {element}{}: {cause}", contact_phrase(.contact))]
    Blowup {
        /// Step index at which the watchdog fired.
        step: u64,
        /// Stable element tag.
        element: u32,
        /// The contact involved: `element T` or a wall (`the substrate`, `the roller`), if any.
        contact: Option<String>,
        /// What was detected.
        cause: String,
    },
    /// Reading or writing a file failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

impl SimError {
    /// Shorthand for [`SimError::InvalidParameter`].
    pub fn invalid(field: impl Into<String>, message: impl Into<String>) -> Self {
        SimError::InvalidParameter {
            field: field.into(),
            message: message.into(),
        }
    }

    /// True when the error is the user's input (CLI exit status 2) rather than a failed run.
    pub fn is_bad_input(&self) -> bool {
        matches!(self, SimError::InvalidParameter { .. })
    }
}

fn contact_phrase(contact: &Option<String>) -> String {
    match contact {
        Some(c) => format!(" in contact with {c}"),
        None => String::new(),
    }
}

/// Checks `lo <= value <= hi` (and finiteness), naming the field on failure.
pub fn check_range(field: &str, value: f64, lo: f64, hi: f64, unit: &str) -> Result<(), SimError> {
    if value.is_finite() && value >= lo && value <= hi {
        Ok(())
    } else {
        Err(SimError::invalid(
            field,
            format!("{value} {unit} is outside the allowed range [{lo}, {hi}] {unit}"),
        ))
    }
}

/// Checks `value > 0` (and finiteness), naming the field on failure.
pub fn check_positive(field: &str, value: f64, unit: &str) -> Result<(), SimError> {
    if value.is_finite() && value > 0.0 {
        Ok(())
    } else {
        Err(SimError::invalid(
            field,
            format!("{value} {unit} must be a finite number > 0"),
        ))
    }
}
