//! Frame store: each depth frame once, as u8, plus per-step goal features.
//!
//! A normalised depth frame `[H, W]` in [0, 1] is quantised to
//! `round(x · 255)` (1/510 worst-case error, far below the depth noise) so
//! 100 000 frames of 80×64 take 512 MB instead of 2 GB as f32, and 8× less
//! again than storing the 4-frame stacks of s and s'. Stacks are
//! rebuilt from row indices by the replay buffer; this type only stores rows.

/// Row-addressed storage of quantised frames and goal features.
#[derive(Debug, Clone, PartialEq)]
pub struct FrameStore {
    rows: usize,
    frame_len: usize,
    goal_features: usize,
    /// `[rows, frame_len]` quantised depth.
    frames: Vec<u8>,
    /// `[rows, goal_features]` goal features, stored as given (f32).
    goals: Vec<f32>,
}

/// Quantises one normalised depth value: `round(x · 255)`, saturating to
/// [0, 255]; NaN (never produced by the renderer) maps to 0 = "no return".
#[inline]
#[allow(clippy::manual_clamp)] // max then min, as the comment below says: `max` drops NaN
pub fn quantise(x: f32) -> u8 {
    // `max` drops NaN; within [0, 255] the fractional part is exact, so this is
    // exactly `round` (half away from zero) but branch-free, so the row loop
    // vectorises (no libm `roundf` call).
    // Through i32, not u32: f32 -> i32 has a SIMD instruction on every x86-64 (f32 -> u32 needs
    // AVX-512), and on [0, 255] the two conversions agree.
    let y = (x * 255.0).max(0.0).min(255.0);
    let i = y as i32;
    (i + (y - i as f32 >= 0.5) as i32) as u8
}

/// The value a quantised sample stands for: `q / 255` (as `q · (1/255)`, one
/// rounding, so it vectorises; `quantise(dequantise(q)) == q` for every q).
#[inline]
pub fn dequantise(q: u8) -> f32 {
    q as f32 * (1.0 / 255.0)
}

impl FrameStore {
    /// Storage for `rows` frames of `frame_len` pixels and `goal_features` floats each.
    ///
    /// Memory is zero-initialised lazily by the OS, so resident size grows as
    /// rows are written, not at construction.
    pub fn new(rows: usize, frame_len: usize, goal_features: usize) -> FrameStore {
        FrameStore { rows, frame_len, goal_features, frames: vec![0; rows * frame_len], goals: vec![0.0; rows * goal_features] }
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Pixels per frame (H·W).
    pub fn frame_len(&self) -> usize {
        self.frame_len
    }

    /// Goal features per row (0 for obstacle avoidance, 2 for navigation).
    pub fn goal_features(&self) -> usize {
        self.goal_features
    }

    /// Bytes held by the frames and goals.
    pub fn memory_bytes(&self) -> usize {
        self.frames.len() + self.goals.len() * std::mem::size_of::<f32>()
    }

    /// Quantises and stores `frame` (`frame_len` values) and `goal` (`goal_features` values) in `row`.
    pub fn write(&mut self, row: usize, frame: &[f32], goal: &[f32]) {
        debug_assert_eq!(frame.len(), self.frame_len);
        debug_assert_eq!(goal.len(), self.goal_features);
        let dst = &mut self.frames[row * self.frame_len..(row + 1) * self.frame_len];
        for (d, &x) in dst.iter_mut().zip(frame) {
            *d = quantise(x);
        }
        self.goals[row * self.goal_features..(row + 1) * self.goal_features].copy_from_slice(goal);
    }

    /// Dequantises frame `row` into `out` (`frame_len` values).
    #[inline]
    pub fn read_frame(&self, row: usize, out: &mut [f32]) {
        let src = &self.frames[row * self.frame_len..(row + 1) * self.frame_len];
        for (o, &q) in out.iter_mut().zip(src) {
            *o = dequantise(q);
        }
    }

    /// The quantised bytes of frame `row`.
    pub fn frame_bytes(&self, row: usize) -> &[u8] {
        &self.frames[row * self.frame_len..(row + 1) * self.frame_len]
    }

    /// Goal features of `row`.
    pub fn goal(&self, row: usize) -> &[f32] {
        &self.goals[row * self.goal_features..(row + 1) * self.goal_features]
    }

    /// All quantised frames, `[rows, frame_len]` (for checkpoints).
    pub fn raw_frames(&self) -> &[u8] {
        &self.frames
    }

    /// All goal features, `[rows, goal_features]` (for checkpoints).
    pub fn raw_goals(&self) -> &[f32] {
        &self.goals
    }

    /// Rebuilds a store from checkpointed arrays; `None` if the lengths do not fit.
    pub fn from_raw(rows: usize, frame_len: usize, goal_features: usize, frames: Vec<u8>, goals: Vec<f32>) -> Option<FrameStore> {
        (frames.len() == rows * frame_len && goals.len() == rows * goal_features).then_some(FrameStore {
            rows,
            frame_len,
            goal_features,
            frames,
            goals,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantisation_rounds_and_saturates() {
        assert_eq!(quantise(0.0), 0);
        assert_eq!(quantise(1.0), 255);
        assert_eq!(quantise(0.5), 128); // 127.5 rounds half away from zero
        assert_eq!(quantise(1.5), 255);
        assert_eq!(quantise(-0.2), 0);
        assert_eq!(quantise(f32::NAN), 0);
        for q in 0..=255u8 {
            assert_eq!(quantise(dequantise(q)), q, "round trip of {q}");
        }
        // Agrees with `round` everywhere, including just around the .5 ties.
        for k in 0..=2_000_000u32 {
            let x = k as f32 / 2_000_000.0;
            assert_eq!(quantise(x), (x * 255.0).round() as u8, "x = {x}");
            let y = f32::from_bits((k as f32 * 255.0 / 2_000_000.0 + 0.5).to_bits().wrapping_sub(1)) / 255.0;
            assert_eq!(quantise(y), (y * 255.0).round() as u8, "y = {y}");
        }
    }

    #[test]
    fn write_read_round_trip_within_half_step() {
        let mut s = FrameStore::new(3, 4, 2);
        let frame = [0.0, 0.25, 0.7, 1.0];
        s.write(1, &frame, &[0.5, -0.25]);
        let mut out = [9.0; 4];
        s.read_frame(1, &mut out);
        for (a, b) in out.iter().zip(&frame) {
            assert!((a - b).abs() <= 0.5 / 255.0 + 1e-7, "{a} vs {b}");
        }
        assert_eq!(s.goal(1), &[0.5, -0.25]);
        assert_eq!(s.frame_bytes(0), &[0, 0, 0, 0]);
    }
}
