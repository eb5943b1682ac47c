//! Agents: D3QN and Rainbow on top of the replay buffer and the learner.
//!
//! The RL target math lives here as pure functions ([`projection`]) and the
//! exploration/importance schedules in [`schedule`].

pub mod projection;
pub mod schedule;
