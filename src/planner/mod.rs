//! planner (to be written).
