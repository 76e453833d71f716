//! Errors of model loading and validation.

use std::fmt;

/// A model could not be built: names where (`origin`: the file or built-in, when known),
/// which element, and what was expected.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ModelError {
    /// The file (or `builtin:NAME`) the model came from, when known.
    pub origin: Option<String>,
    /// The element at fault, e.g. `joint 'elbow'` or `link 'link3' inertial`.
    pub element: String,
    /// What was expected, and what was found.
    pub message: String,
}

impl ModelError {
    /// An error about `element`.
    pub fn new(element: impl Into<String>, message: impl Into<String>) -> Self {
        Self { origin: None, element: element.into(), message: message.into() }
    }
    /// The same error, attributed to `origin` (a file path or `builtin:NAME`) unless it
    /// already names one.
    pub fn in_file(mut self, origin: impl Into<String>) -> Self {
        if self.origin.is_none() {
            self.origin = Some(origin.into());
        }
        self
    }
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match &self.origin {
            Some(o) => write!(f, "{o}: {}: {}", self.element, self.message),
            None => write!(f, "{}: {}", self.element, self.message),
        }
    }
}

impl std::error::Error for ModelError {}
