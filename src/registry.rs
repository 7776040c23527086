//! The models this binary serves, by GUID: fmi2Instantiate picks one.

use crate::model::Model;

/// A new model instance for `guid`, or None if no model of this binary has it.
pub fn create(guid: &str) -> Option<Box<dyn Model>> {
    if guid == crate::variables::dynamic_stall::GUID {
        return Some(Box::new(crate::slave::DynamicStall::new()));
    }
    None
}

/// The GUIDs this binary knows, for the message when none matches.
pub fn known_guids() -> Vec<String> {
    vec![format!("{} {}", crate::variables::dynamic_stall::MODEL_IDENTIFIER, crate::variables::dynamic_stall::GUID)]
}
