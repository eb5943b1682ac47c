//! The paper's Q-networks: Nature-DQN body, optional goal features, dueling heads.
//!
//! `conv 4→32 8×8/4, ReLU; conv 32→64 4×4/2, ReLU; conv 64→64 3×3/1, ReLU; flatten (+ goal)`,
//! then a value stream `F→512→N` and an advantage stream `F→512→A·N`, combined by the dueling
//! mean over actions. D3QN: `N = 1`, plain linear layers, output `Q [B, A]`. Rainbow: `N = 51`
//! atoms, every linear layer noisy, output `log p [B, A, N]` (log-softmax over atoms).
//!
//! [`QNet`] holds only the structure (shapes, parameter layout, offsets); parameters, noise and
//! activations are separate buffers so the online and target nets share one `QNet` and the
//! learner allocates everything once.

use std::sync::Mutex;

use serde::{Deserialize, Serialize};

use super::dense::{
    dense_backward, dense_backward_input, dense_forward, dense_weight_grads, relu_backward, DenseGrads, DenseParams, DenseShape, InputGrad,
    NoisyParams, NoisyScratch, WeightGrads,
};
use super::head::{dueling_backward, dueling_forward, log_softmax, log_softmax_backward};
use super::params::{ParamKind, ParamLayout};
use crate::error::{Error, Result};
use crate::tensor::alloc::grow_scratch as grow;
use crate::tensor::conv::{
    conv_backward, conv_backward_nhwc, conv_input_grad_relu, conv_relu_forward_packed, pack_conv_weights, space_to_depth, weight_from_ohwi,
    weight_from_s2d, weight_to_ohwi, weight_to_s2d, ConvGrads, ConvShape, Layout, PackedConv,
};
use crate::tensor::gemm::packed_b_len;
use crate::tensor::{Par, Real, SharedMut};

mod backward;
mod buffers;
mod forward;

pub use buffers::{Activations, BackwardScratch};
pub use forward::{NetInput, NetWeights};

/// Which learner: D3QN (dueling double DQN) or Rainbow (C51 + noisy + n-step + PER).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Algo {
    /// Dueling double DQN with a Huber loss.
    D3qn,
    /// Rainbow: distributional (C51) dueling head with noisy linear layers.
    Rainbow,
}

impl Algo {
    /// The lower-case name used in files (`"d3qn"`, `"rainbow"`).
    pub fn name(self) -> &'static str {
        match self {
            Algo::D3qn => "d3qn",
            Algo::Rainbow => "rainbow",
        }
    }
}

impl std::str::FromStr for Algo {
    type Err = String;
    fn from_str(s: &str) -> std::result::Result<Self, String> {
        match s {
            "d3qn" => Ok(Algo::D3qn),
            "rainbow" => Ok(Algo::Rainbow),
            _ => Err(format!("unknown algorithm `{s}` (expected d3qn or rainbow)")),
        }
    }
}

/// Shape and head of a Q-network.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct QNetConfig {
    /// D3QN or Rainbow.
    pub algo: Algo,
    /// Stacked frames (4).
    pub in_channels: usize,
    /// Image height in pixels (64 or 128).
    pub height: usize,
    /// Image width in pixels (80 or 160).
    pub width: usize,
    /// Extra features concatenated after flatten (0, or 2 for goal navigation).
    pub goal_features: usize,
    /// Number of discrete actions (10).
    pub actions: usize,
    /// Hidden units of each dueling stream (512).
    pub hidden: usize,
    /// C51 atoms (51); ignored by D3QN.
    pub atoms: usize,
    /// Support minimum V_min; ignored by D3QN.
    pub v_min: f32,
    /// Support maximum V_max; ignored by D3QN.
    pub v_max: f32,
    /// Noisy-net initial σ0 (0.5); ignored by D3QN.
    pub sigma0: f32,
}

impl QNetConfig {
    /// The paper's defaults for `algo` on `width × height` images with `actions` actions.
    pub fn new(algo: Algo, width: usize, height: usize, goal_features: usize, actions: usize) -> Self {
        QNetConfig {
            algo,
            in_channels: 4,
            height,
            width,
            goal_features,
            actions,
            hidden: 512,
            atoms: 51,
            v_min: -10.0,
            v_max: 10.0,
            sigma0: 0.5,
        }
    }

    /// Output values per action: atoms for Rainbow, 1 for D3QN.
    pub fn atoms_out(&self) -> usize {
        match self.algo {
            Algo::D3qn => 1,
            Algo::Rainbow => self.atoms,
        }
    }

    /// The C51 support `z_i = V_min + i ΔZ` (f64 linspace rounded to f32; empty for D3QN).
    pub fn support(&self) -> Vec<f32> {
        match self.algo {
            Algo::D3qn => Vec::new(),
            Algo::Rainbow => {
                let (lo, hi, atoms) = (self.v_min as f64, self.v_max as f64, self.atoms);
                (0..atoms).map(|i| (lo + (hi - lo) * i as f64 / (atoms - 1) as f64) as f32).collect()
            }
        }
    }

    fn validate(&self) -> Result<()> {
        let bad = |m: String| Err(Error::Argument(format!("network config: {m}")));
        if self.height < 36 || self.width < 36 {
            return bad(format!("input {}×{} is smaller than the Nature-DQN body's 36×36 minimum", self.width, self.height));
        }
        if self.in_channels == 0 || self.actions == 0 || self.hidden == 0 {
            return bad("in_channels, actions and hidden must be positive".into());
        }
        if self.algo == Algo::Rainbow {
            if self.atoms < 2 {
                return bad(format!("atoms = {} (need at least 2)", self.atoms));
            }
            if !(self.v_min < self.v_max && self.v_min.is_finite() && self.v_max.is_finite()) {
                return bad(format!("v_min = {} must be below v_max = {}", self.v_min, self.v_max));
            }
            if self.sigma0.is_nan() || self.sigma0 < 0.0 {
                return bad(format!("sigma0 = {} must be ≥ 0", self.sigma0));
            }
        }
        Ok(())
    }
}

/// A fully connected layer's shape and offsets: parameters in the flat parameter buffer,
/// noise in the flat noise buffer.
#[derive(Clone, Debug)]
pub struct Fc {
    /// Input features.
    pub inp: usize,
    /// Output features.
    pub out: usize,
    /// Of the `[out, in]` weight (μ for noisy layers).
    w_offset: usize,
    /// Of the `[out]` bias (μ).
    b_offset: usize,
    /// Of σ_w and σ_b (noisy layers).
    sigma_offsets: Option<(usize, usize)>,
    /// Of ε_in `[in]`, followed by ε_out `[out]`, in the noise buffer (noisy layers).
    noise_offset: usize,
}

impl Fc {
    /// The layer's pass over `batch` samples.
    fn shape(&self, batch: usize) -> DenseShape {
        DenseShape { inp: self.inp, out: self.out, batch }
    }

    /// Where the `[out, in]` weight (μ) lies in the parameter buffer.
    fn w_range(&self) -> std::ops::Range<usize> {
        self.w_offset..self.w_offset + self.out * self.inp
    }

    /// Where the `[out]` bias (μ) lies.
    fn b_range(&self) -> std::ops::Range<usize> {
        self.b_offset..self.b_offset + self.out
    }

    /// Where σ_w and σ_b lie (noisy layers).
    fn sigma_ranges(&self) -> Option<(std::ops::Range<usize>, std::ops::Range<usize>)> {
        self.sigma_offsets.map(|(sw, sb)| (sw..sw + self.out * self.inp, sb..sb + self.out))
    }

    /// `(ε_in, ε_out)` of this layer in the noise buffer `noise`.
    fn eps<'a, T>(&self, noise: &'a [T]) -> (&'a [T], &'a [T]) {
        let at = self.noise_offset;
        (&noise[at..at + self.inp], &noise[at + self.inp..at + self.inp + self.out])
    }
}

/// The structure of a Q-network: layer shapes and parameter layout.
#[derive(Clone, Debug)]
pub struct QNet {
    /// The configuration it was built from.
    pub cfg: QNetConfig,
    /// The three convolutions.
    pub convs: [ConvShape; 3],
    /// conv1 as a stride-1 convolution of the space-to-depth input, when the size allows.
    conv1_s2d: Option<ConvShape>,
    /// Offsets of each convolution's weight and bias in the parameter buffer.
    conv_offsets: [(usize, usize); 3],
    /// Flattened conv features F (before goal features).
    pub features: usize,
    /// Input width of the first linear layers (F + goal features).
    pub fc_in: usize,
    /// `value.0`, `value.2`, `advantage.0`, `advantage.2`.
    pub fc: [Fc; 4],
    /// Named tensors in PyTorch `state_dict` order.
    pub layout: ParamLayout,
    /// Length of the noise buffer (Σ in + out over noisy layers; 0 for D3QN).
    pub noise_len: usize,
}

/// Names of the four linear layers, as in the PyTorch module (`nn.Sequential` indices).
pub const FC_NAMES: [&str; 4] = ["value.0", "value.2", "advantage.0", "advantage.2"];
/// Index in [`QNet::fc`] of `value.0`, the value stream's hidden layer.
pub const VALUE_HIDDEN: usize = 0;
/// Index of `value.2`, the value stream's output layer.
pub const VALUE_OUT: usize = 1;
/// Index of `advantage.0`, the advantage stream's hidden layer.
pub const ADVANTAGE_HIDDEN: usize = 2;
/// Index of `advantage.2`, the advantage stream's output layer.
pub const ADVANTAGE_OUT: usize = 3;

impl QNet {
    /// Builds the structure; errors if the config is out of range.
    pub fn new(cfg: &QNetConfig) -> Result<QNet> {
        cfg.validate()?;
        let c1 = ConvShape { cin: cfg.in_channels, cout: 32, k: 8, stride: 4, h: cfg.height, w: cfg.width };
        let c2 = ConvShape { cin: 32, cout: 64, k: 4, stride: 2, h: c1.oh(), w: c1.ow() };
        let c3 = ConvShape { cin: 64, cout: 64, k: 3, stride: 1, h: c2.oh(), w: c2.ow() };
        let convs = [c1, c2, c3];
        let mut layout = ParamLayout::default();
        let mut conv_offsets = [(0, 0); 3];
        for (i, s) in convs.iter().enumerate() {
            let bound = 1.0 / (s.window() as f64).sqrt();
            let w = layout.push(format!("conv{}.weight", i + 1), vec![s.cout, s.cin, s.k, s.k], ParamKind::Uniform { bound });
            let b = layout.push(format!("conv{}.bias", i + 1), vec![s.cout], ParamKind::Uniform { bound });
            conv_offsets[i] = (w, b);
        }
        let features = c3.out_len();
        let fc_in = features + cfg.goal_features;
        let n = cfg.atoms_out();
        let dims = [(fc_in, cfg.hidden), (cfg.hidden, n), (fc_in, cfg.hidden), (cfg.hidden, cfg.actions * n)];
        let noisy = cfg.algo == Algo::Rainbow;
        let mut noise_len = 0;
        let fc = std::array::from_fn(|i| {
            let (inp, out) = dims[i];
            let bound = 1.0 / (inp as f64).sqrt();
            let u = ParamKind::Uniform { bound };
            let name = FC_NAMES[i];
            if noisy {
                let s = ParamKind::Sigma { value: cfg.sigma0 as f64 / (inp as f64).sqrt() };
                let w = layout.push(format!("{name}.weight_mu"), vec![out, inp], u);
                let sw = layout.push(format!("{name}.weight_sigma"), vec![out, inp], s);
                let b = layout.push(format!("{name}.bias_mu"), vec![out], u);
                let sb = layout.push(format!("{name}.bias_sigma"), vec![out], s);
                let noise_offset = noise_len;
                noise_len += inp + out;
                Fc { inp, out, w_offset: w, b_offset: b, sigma_offsets: Some((sw, sb)), noise_offset }
            } else {
                let w = layout.push(format!("{name}.weight"), vec![out, inp], u);
                let b = layout.push(format!("{name}.bias"), vec![out], u);
                Fc { inp, out, w_offset: w, b_offset: b, sigma_offsets: None, noise_offset: 0 }
            }
        });
        Ok(QNet { cfg: cfg.clone(), convs, conv1_s2d: c1.space_to_depth(), conv_offsets, features, fc_in, fc, layout, noise_len })
    }

    /// Number of parameters (μ and σ both count for Rainbow).
    pub fn num_params(&self) -> usize {
        self.layout.total
    }

    /// Forward multiply-add FLOPs per sample with plain (μ-only) weights.
    pub fn forward_flops(&self) -> usize {
        self.convs.iter().map(|c| c.flops()).sum::<usize>() + self.fc.iter().map(|f| 2 * f.inp * f.out).sum::<usize>()
    }

    /// Output values per sample: `A` (D3QN) or `A·N` (Rainbow).
    pub fn out_len(&self) -> usize {
        self.cfg.actions * self.cfg.atoms_out()
    }

    /// Observation values per sample (`C·H·W`).
    pub fn obs_len(&self) -> usize {
        self.cfg.in_channels * self.cfg.height * self.cfg.width
    }

    /// Names of the noise vectors (`<layer>.epsilon_in`, `<layer>.epsilon_out`) with offsets and lengths.
    pub fn noise_entries(&self) -> Vec<(String, usize, usize)> {
        let mut v = Vec::new();
        if self.cfg.algo == Algo::Rainbow {
            for (f, name) in self.fc.iter().zip(FC_NAMES) {
                v.push((format!("{name}.epsilon_in"), f.noise_offset, f.inp));
                v.push((format!("{name}.epsilon_out"), f.noise_offset + f.inp, f.out));
            }
        }
        v
    }

    /// Ranges of the σ tensors in the parameter buffer (for statistics).
    pub fn sigma_ranges(&self) -> Vec<std::ops::Range<usize>> {
        self.layout.entries.iter().filter(|e| matches!(e.kind, ParamKind::Sigma { .. })).map(|e| e.range()).collect()
    }
}
