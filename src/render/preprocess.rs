//! From metric z-depth to the network's input: range profiles, noise, normalisation.

use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rand_pcg::Pcg64Mcg;
use serde::Deserialize;

/// Which sensor range the depth image imitates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum DepthProfile {
    /// What the paper's Gazebo camera gave: clip 0.05–8.0 m. The default.
    #[default]
    Gazebo,
    /// The real Asus Xtion PRO LIVE: valid 0.8–3.5 m, anything else reads 0.
    Xtion,
}

impl DepthProfile {
    /// Nearest valid z-depth, m.
    pub fn near(self) -> f32 {
        match self {
            DepthProfile::Gazebo => 0.05,
            DepthProfile::Xtion => 0.8,
        }
    }

    /// Farthest valid z-depth, m; also the normalisation divisor.
    pub fn far(self) -> f32 {
        match self {
            DepthProfile::Gazebo => 8.0,
            DepthProfile::Xtion => 3.5,
        }
    }
}

impl std::str::FromStr for DepthProfile {
    type Err = crate::Error;
    fn from_str(s: &str) -> crate::Result<Self> {
        match s {
            "gazebo" => Ok(DepthProfile::Gazebo),
            "xtion" => Ok(DepthProfile::Xtion),
            _ => Err(crate::Error::Argument(format!("depth profile `{s}`: expected `gazebo` or `xtion`"))),
        }
    }
}

impl std::fmt::Display for DepthProfile {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            DepthProfile::Gazebo => "gazebo",
            DepthProfile::Xtion => "xtion",
        })
    }
}

/// Metric z-depth → normalised [0, 1] by the profile's far clip.
///
/// A pixel reads `z / far` when `near ≤ z ≤ far`, and 0 otherwise: no return
/// (0 from the renderer), out of the profile's range, or not finite. The
/// result is never NaN, so the network never sees one.
///
/// Panics if `raw.len() != out.len()` (a programming error, not user input).
///
/// ```
/// use navrl::render::{normalise_depth, DepthProfile};
/// let mut out = [9.0f32; 4];
/// normalise_depth(DepthProfile::Xtion, &[0.0, 0.5, 1.75, f32::NAN], &mut out);
/// assert_eq!(out, [0.0, 0.0, 0.5, 0.0]);
/// ```
pub fn normalise_depth(profile: DepthProfile, raw: &[f32], out: &mut [f32]) {
    assert_eq!(raw.len(), out.len(), "normalise_depth: raw and out lengths differ");
    let (near, far) = (profile.near(), profile.far());
    let inv = 1.0 / far;
    for (o, &z) in out.iter_mut().zip(raw) {
        // `z >= near && z <= far` is false for NaN, so NaN maps to 0.
        *o = if z >= near && z <= far { z * inv } else { 0.0 };
    }
}

/// How metric depth becomes the network's input: a depth range and what a pixel
/// outside it reads. [`DepthEncoding::paper`] is [`normalise_depth`]'s.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DepthEncoding {
    /// Nearest valid z-depth, m: nearer reads 0.
    pub near: f32,
    /// Farthest valid z-depth, m, and the divisor.
    pub far: f32,
    /// Farther than `far`, and no return at all (sky, or NaN), read 1 instead of 0.
    pub no_return_far: bool,
}

impl DepthEncoding {
    /// The profile's range with "no return" read as 0, as the paper's Gazebo camera gave it.
    pub fn paper(profile: DepthProfile) -> Self {
        DepthEncoding { near: profile.near(), far: profile.far(), no_return_far: false }
    }
}

/// Metric z-depth → [0, 1] under `enc`: `z / far` inside `[near, far]`; nearer (a return
/// closer than the sensor's minimum) reads 0; farther or no return reads 0, or 1 with
/// `no_return_far` (so that open space and a point-blank obstacle stop looking alike).
///
/// ```
/// use navrl::render::{encode_depth, DepthEncoding};
/// let enc = DepthEncoding { near: 0.05, far: 4.0, no_return_far: true };
/// let mut out = [9.0f32; 4];
/// encode_depth(enc, &[0.0, 0.01, 2.0, 6.0], &mut out);
/// assert_eq!(out, [1.0, 0.0, 0.5, 1.0]);
/// ```
pub fn encode_depth(enc: DepthEncoding, raw: &[f32], out: &mut [f32]) {
    assert_eq!(raw.len(), out.len(), "encode_depth: raw and out lengths differ");
    let inv = 1.0 / enc.far;
    let beyond = if enc.no_return_far { 1.0 } else { 0.0 };
    for (o, &z) in out.iter_mut().zip(raw) {
        *o = if z >= enc.near && z <= enc.far {
            z * inv
        } else if z > 0.0 && z < enc.near {
            0.0
        } else {
            // No return (0), beyond the far clip, or not finite.
            beyond
        };
    }
}

/// Seeded axial depth noise (`depth_noise = true`, with either depth profile).
///
/// Model (assumed; the paper's simulator had none): Gaussian with standard
/// deviation σ(z) = 0.0012 + 0.0019·(z − 0.4)² m, the Kinect-class axial noise
/// fit of Nguyen, Izadi and Lovell (2012). Pixels with no return stay 0. The
/// same seed gives the same noise, bit for bit.
#[derive(Debug, Clone)]
pub struct DepthNoise {
    rng: Pcg64Mcg,
}

impl DepthNoise {
    /// A noise source with its own seeded generator.
    pub fn new(seed: u64) -> Self {
        DepthNoise { rng: Pcg64Mcg::seed_from_u64(seed) }
    }

    /// σ(z) of the model, m.
    pub fn sigma(z: f32) -> f32 {
        0.0012 + 0.0019 * (z - 0.4) * (z - 0.4)
    }

    /// Adds noise in place to every pixel with a return (z > 0).
    pub fn apply(&mut self, depth: &mut [f32]) {
        for z in depth.iter_mut().filter(|z| **z > 0.0) {
            let n: f32 = StandardNormal.sample(&mut self.rng);
            // Clamp at 0 so that noise never invents a negative depth.
            *z = (*z + n * Self::sigma(*z)).max(0.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_encoding_is_normalise_depth_and_far_encoding_differs_only_off_range() {
        let raw = [0.0, 0.01, 0.05, 1.0, 7.9, 8.0, 8.5, f32::NAN, f32::INFINITY];
        let (mut a, mut b) = ([0.0f32; 9], [0.0f32; 9]);
        normalise_depth(DepthProfile::Gazebo, &raw, &mut a);
        encode_depth(DepthEncoding::paper(DepthProfile::Gazebo), &raw, &mut b);
        assert_eq!(a.map(f32::to_bits), b.map(f32::to_bits));
        let far = DepthEncoding { near: 0.05, far: 4.0, no_return_far: true };
        encode_depth(far, &raw, &mut b);
        // No return, beyond 4 m, NaN and ∞ read 1; nearer than 5 cm reads 0; inside, z / 4.
        assert_eq!(b, [1.0, 0.0, 0.0125, 0.25, 1.0, 1.0, 1.0, 1.0, 1.0]);
    }

    #[test]
    fn gazebo_clips_and_normalises() {
        let raw = [0.0, 0.04, 0.05, 4.0, 8.0, 8.01, f32::INFINITY, -1.0];
        let mut out = [f32::NAN; 8];
        normalise_depth(DepthProfile::Gazebo, &raw, &mut out);
        assert_eq!(out, [0.0, 0.0, 0.05 / 8.0, 0.5, 1.0, 0.0, 0.0, 0.0]);
    }

    #[test]
    fn noise_is_seeded_and_keeps_zeros() {
        let clean = [0.0, 1.0, 2.0, 3.0];
        let (mut a, mut b) = (clean, clean);
        DepthNoise::new(7).apply(&mut a);
        DepthNoise::new(7).apply(&mut b);
        assert_eq!(a.map(f32::to_bits), b.map(f32::to_bits));
        assert_eq!(a[0], 0.0);
        assert!(a[1] != 1.0 && (a[1] - 1.0).abs() < 10.0 * DepthNoise::sigma(1.0));
    }

    #[test]
    fn profiles_parse() {
        assert_eq!("xtion".parse::<DepthProfile>().unwrap(), DepthProfile::Xtion);
        assert!("kinect".parse::<DepthProfile>().is_err());
    }
}
