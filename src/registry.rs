//! The models this binary serves, by GUID: fmi2Instantiate picks one.

use crate::model::Model;
use crate::variables::{airfoil_section, dynamic_stall};

/// A new model instance for `guid`, or None if no model of this binary has it.
pub fn create(guid: &str) -> Option<Box<dyn Model>> {
    if guid == dynamic_stall::GUID {
        return Some(Box::new(crate::slave::DynamicStall::new()));
    }
    if guid == airfoil_section::GUID {
        return Some(Box::new(crate::section::AirfoilSection::new()));
    }
    None
}

/// The GUIDs this binary knows, for the message when none matches.
pub fn known_guids() -> Vec<String> {
    vec![
        format!("{} {}", dynamic_stall::MODEL_IDENTIFIER, dynamic_stall::GUID),
        format!("{} {}", airfoil_section::MODEL_IDENTIFIER, airfoil_section::GUID),
    ]
}
