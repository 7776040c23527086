//! stub (lead), replaced by the aero work
