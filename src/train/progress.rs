//! Progress while training: rolling outcome rates, and either an indicatif
//! bar (stderr is a terminal) or a plain log line every few seconds.

use std::collections::VecDeque;
use std::io::IsTerminal;
use std::time::Instant;

use indicatif::{ProgressBar, ProgressStyle};

/// Outcomes of the last `window` episodes.
#[derive(Debug, Clone)]
pub struct Rolling {
    window: usize,
    outcomes: VecDeque<(bool, bool)>,
    returns: VecDeque<f64>,
}

impl Rolling {
    /// An empty window of `window` episodes.
    pub fn new(window: usize) -> Rolling {
        Rolling { window: window.max(1), outcomes: VecDeque::new(), returns: VecDeque::new() }
    }

    /// Restores a window from a checkpoint.
    pub fn from_parts(window: usize, outcomes: &[(bool, bool)], returns: &[f64]) -> Rolling {
        let mut r = Rolling::new(window);
        for (o, &ret) in outcomes.iter().zip(returns) {
            r.push(o.0, o.1, ret);
        }
        r
    }

    /// Adds an episode's outcome.
    pub fn push(&mut self, collided: bool, goal: bool, ret: f64) {
        if self.outcomes.len() == self.window {
            self.outcomes.pop_front();
            self.returns.pop_front();
        }
        self.outcomes.push_back((collided, goal));
        self.returns.push_back(ret);
    }

    /// Collision % over the window (0 when empty).
    pub fn collision_pct(&self) -> f64 {
        self.pct(|o| o.0)
    }

    /// Goal-reached % over the window.
    pub fn goal_pct(&self) -> f64 {
        self.pct(|o| o.1)
    }

    /// Mean return over the window.
    pub fn mean_return(&self) -> f64 {
        if self.returns.is_empty() {
            0.0
        } else {
            self.returns.iter().sum::<f64>() / self.returns.len() as f64
        }
    }

    fn pct(&self, f: impl Fn(&(bool, bool)) -> bool) -> f64 {
        if self.outcomes.is_empty() {
            return 0.0;
        }
        100.0 * self.outcomes.iter().filter(|o| f(o)).count() as f64 / self.outcomes.len() as f64
    }

    /// The window's outcomes and returns, oldest first (for checkpoints).
    pub fn parts(&self) -> (Vec<(bool, bool)>, Vec<f64>) {
        (self.outcomes.iter().copied().collect(), self.returns.iter().copied().collect())
    }
}

/// A bar on a terminal, log lines otherwise, nothing when quiet.
pub struct Progress {
    bar: Option<ProgressBar>,
    plain: bool,
    every_s: f64,
    last_log: Instant,
    start: Instant,
    start_steps: u64,
    total: u64,
    start_position: u64,
}

/// Seconds left to reach `total` at the rate from `start` to `position` over `secs`
/// (`None` before any progress).
pub fn eta_secs(total: u64, start: u64, position: u64, secs: f64) -> Option<f64> {
    let done = position.saturating_sub(start);
    (done > 0 && secs > 0.0).then(|| total.saturating_sub(position) as f64 * secs / done as f64)
}

/// `1h02m`, `4m05s` or `37s`.
pub fn format_duration(secs: f64) -> String {
    let s = secs.max(0.0).round() as u64;
    match (s / 3600, s % 3600 / 60, s % 60) {
        (0, 0, sec) => format!("{sec}s"),
        (0, m, sec) => format!("{m}m{sec:02}s"),
        (h, m, _) => format!("{h}h{m:02}m"),
    }
}

impl Progress {
    /// Progress towards `total` (episodes, or env steps when `by_steps`), starting at `done`.
    pub fn new(total: u64, done: u64, by_steps: bool, every_s: f64, quiet: bool, start_steps: u64) -> Progress {
        let terminal = std::io::stderr().is_terminal();
        let bar = (!quiet && terminal).then(|| {
            let unit = if by_steps { "steps" } else { "episodes" };
            let bar = ProgressBar::new(total);
            bar.set_style(
                ProgressStyle::with_template(&format!("{{elapsed_precise}} [{{bar:30}}] {{pos}}/{{len}} {unit} (ETA {{eta}}) {{msg}}"))
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            bar.set_position(done);
            bar
        });
        Progress {
            bar,
            plain: !quiet && !terminal,
            every_s,
            last_log: Instant::now(),
            start: Instant::now(),
            start_steps,
            total,
            start_position: done,
        }
    }

    /// Reports after an episode.
    pub fn update(&mut self, position: u64, episode: u64, env_steps: u64, rolling: &Rolling, exploration: f32) {
        let secs = self.start.elapsed().as_secs_f64().max(1e-9);
        let sps = (env_steps - self.start_steps) as f64 / secs;
        let msg = format!(
            "ep {} | {} steps | {:.0} steps/s | collision {:.0}% | goal {:.0}% | return {:.2} | explore {:.3}",
            episode + 1,
            env_steps,
            sps,
            rolling.collision_pct(),
            rolling.goal_pct(),
            rolling.mean_return(),
            exploration
        );
        if let Some(bar) = &self.bar {
            bar.set_position(position);
            bar.set_message(msg);
        } else if self.plain && self.last_log.elapsed().as_secs_f64() >= self.every_s {
            self.last_log = Instant::now();
            let eta = eta_secs(self.total, self.start_position, position, secs).map_or_else(|| "?".into(), format_duration);
            eprintln!("[{:>7.1}s] {position}/{} | ETA {eta} | {msg}", secs, self.total);
        }
    }

    /// Prints a line above the bar (or plainly).
    pub fn println(&self, line: &str) {
        match &self.bar {
            Some(bar) => bar.println(line),
            None if self.plain => eprintln!("{line}"),
            None => {}
        }
    }

    /// Removes the bar.
    pub fn finish(&self) {
        if let Some(bar) = &self.bar {
            bar.finish_and_clear();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eta_extrapolates_this_session_rate() {
        // Resumed at 100 of 1000; 50 more in 10 s: 850 left at 5 per second.
        assert_eq!(eta_secs(1000, 100, 150, 10.0), Some(170.0));
        assert_eq!(eta_secs(1000, 100, 100, 10.0), None);
        assert_eq!(eta_secs(1000, 0, 1000, 3.0), Some(0.0));
        assert_eq!(
            (format_duration(37.4), format_duration(245.0), format_duration(3720.0)),
            ("37s".into(), "4m05s".into(), "1h02m".into())
        );
    }

    #[test]
    fn rolling_window_forgets_old_episodes() {
        let mut r = Rolling::new(2);
        r.push(true, false, -10.0);
        r.push(false, true, 5.0);
        r.push(false, false, 1.0);
        assert_eq!((r.collision_pct(), r.goal_pct(), r.mean_return()), (0.0, 50.0, 3.0));
        let (o, ret) = r.parts();
        let again = Rolling::from_parts(2, &o, &ret);
        assert_eq!(again.parts(), (o, ret));
    }
}
