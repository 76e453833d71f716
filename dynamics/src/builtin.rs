//! Built-in models, written by us from published parameters (see `models/*.toml`, each with
//! its source in a comment).

use crate::error::ModelError;
use crate::model::Model;
use crate::toml_model;

/// Names accepted by [`builtin`].
pub const BUILTIN_NAMES: &[&str] = &["slotine-li-2link", "kelly-2link", "panda", "ur5", "ur5e"];

/// The TOML text of a built-in model.
pub fn builtin_toml(name: &str) -> Option<&'static str> {
    Some(match name {
        "slotine-li-2link" => include_str!("../models/slotine-li-2link.toml"),
        "kelly-2link" => include_str!("../models/kelly-2link.toml"),
        "panda" => include_str!("../models/panda.toml"),
        "ur5" => include_str!("../models/ur5.toml"),
        "ur5e" => include_str!("../models/ur5e.toml"),
        _ => return None,
    })
}

/// Loads a built-in model by name.
pub fn builtin(name: &str) -> Result<Model, ModelError> {
    let text = builtin_toml(name).ok_or_else(|| {
        ModelError::new(format!("built-in model '{name}'"), format!("one of {}", BUILTIN_NAMES.join(", ")))
    })?;
    toml_model::from_str(text, &format!("builtin:{name}"))
}
