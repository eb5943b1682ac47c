//! env (to be written).
