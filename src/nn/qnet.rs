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
    dense_backward, dense_backward_input, dense_forward, dense_weight_grads, relu_backward, DenseGrads, DenseParams, WeightGrads,
};
use super::head::{dueling_backward, dueling_forward, log_softmax, log_softmax_backward};
use super::params::{ParamKind, ParamLayout};
use crate::error::{Error, Result};
use crate::tensor::alloc::grow_scratch as grow;
use crate::tensor::conv::{
    conv_backward, conv_backward_nhwc, conv_input_grad_relu, conv_relu_forward_packed, pack_conv_weights, space_to_depth, weight_from_ohwi,
    weight_from_s2d, weight_to_ohwi, weight_to_s2d, ConvShape, Layout,
};
use crate::tensor::gemm::packed_b_len;
use crate::tensor::{Par, Real, SharedMut};

/// Which learner: D3QN (dueling double DQN) or Rainbow (C51 + noisy + n-step + PER).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Algo {
    /// Dueling double DQN with a Huber loss.
    D3qn,
    /// Rainbow: distributional (C51) dueling head with noisy linear layers.
    Rainbow,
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
            if !(self.v_min < self.v_max) || !self.v_min.is_finite() || !self.v_max.is_finite() {
                return bad(format!("v_min = {} must be below v_max = {}", self.v_min, self.v_max));
            }
            if !(self.sigma0 >= 0.0) {
                return bad(format!("sigma0 = {} must be ≥ 0", self.sigma0));
            }
        }
        Ok(())
    }
}

/// A fully connected layer's offsets: parameters in the flat parameter buffer, noise in the
/// flat noise buffer.
#[derive(Clone, Debug)]
pub struct Fc {
    /// Input features.
    pub inp: usize,
    /// Output features.
    pub out: usize,
    w: usize,
    b: usize,
    sigma: Option<(usize, usize)>,
    noise: usize,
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
    conv_p: [(usize, usize); 3],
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
        let mut conv_p = [(0, 0); 3];
        for (i, s) in convs.iter().enumerate() {
            let bound = 1.0 / (s.window() as f64).sqrt();
            let w = layout.push(format!("conv{}.weight", i + 1), vec![s.cout, s.cin, s.k, s.k], ParamKind::Uniform { bound });
            let b = layout.push(format!("conv{}.bias", i + 1), vec![s.cout], ParamKind::Uniform { bound });
            conv_p[i] = (w, b);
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
                let noise = noise_len;
                noise_len += inp + out;
                Fc { inp, out, w, b, sigma: Some((sw, sb)), noise }
            } else {
                let w = layout.push(format!("{name}.weight"), vec![out, inp], u);
                let b = layout.push(format!("{name}.bias"), vec![out], u);
                Fc { inp, out, w, b, sigma: None, noise: 0 }
            }
        });
        Ok(QNet { cfg: cfg.clone(), convs, conv1_s2d: c1.space_to_depth(), conv_p, features, fc_in, fc, layout, noise_len })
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
                v.push((format!("{name}.epsilon_in"), f.noise, f.inp));
                v.push((format!("{name}.epsilon_out"), f.noise + f.inp, f.out));
            }
        }
        v
    }

    /// Ranges of the σ tensors in the parameter buffer (for statistics).
    pub fn sigma_ranges(&self) -> Vec<std::ops::Range<usize>> {
        self.layout.entries.iter().filter(|e| matches!(e.kind, ParamKind::Sigma { .. })).map(|e| e.range()).collect()
    }

    fn dense<'a, T: Real>(&self, i: usize, params: &'a [T], noise: Option<&'a [T]>) -> DenseParams<'a, T> {
        let f = &self.fc[i];
        let noise = match (f.sigma, noise) {
            (Some((sw, sb)), Some(nz)) => Some((
                &params[sw..sw + f.out * f.inp],
                &params[sb..sb + f.out],
                &nz[f.noise..f.noise + f.inp],
                &nz[f.noise + f.inp..f.noise + f.inp + f.out],
            )),
            _ => None,
        };
        DenseParams { w: &params[f.w..f.w + f.out * f.inp], b: &params[f.b..f.b + f.out], noise }
    }

    /// Forward pass on `batch` samples: `obs [B, C, H, W]`, `goals [B, G]`.
    ///
    /// `noise = None` uses μ only (evaluation; always the case for D3QN). The result —
    /// `Q [B, A]` (D3QN) or `log p [B, A, N]` (Rainbow) — is `acts.out`; `acts` keeps what the
    /// backward pass needs.
    pub fn forward<T: Real>(&self, par: Par, params: &[T], noise: Option<&[T]>, obs: &[T], goals: &[T], batch: usize, acts: &mut Acts<T>) {
        self.forward_input(par, params, noise, NetInput::Obs { obs, goals }, batch, acts, None)
    }

    /// Whether conv1 runs in space-to-depth form, so that [`NetInput::Pair`] and
    /// [`NetInput::SpaceToDepth`] inputs are accepted.
    pub fn has_space_to_depth(&self) -> bool {
        self.conv1_s2d.is_some()
    }

    /// [`QNet::forward`] on any [`NetInput`]; `batch` is B (a pair runs 2B samples, the first
    /// B from `obs[0]`). Per sample the bits are those of [`QNet::forward`] on that sample's batch.
    ///
    /// `weights_key`: a caller's name for the version of `params`; when it equals the key of the
    /// last forward into `acts`, the convolution weights permuted and packed then are reused
    /// (acting between learner steps). `None` always prepares them.
    #[allow(clippy::too_many_arguments)]
    pub fn forward_input<T: Real>(
        &self,
        par: Par,
        params: &[T],
        noise: Option<&[T]>,
        input: NetInput<T>,
        batch: usize,
        acts: &mut Acts<T>,
        weights_key: Option<u64>,
    ) {
        assert_eq!(params.len(), self.layout.total, "forward: parameter buffer length");
        let (ol, g) = (self.obs_len(), self.cfg.goal_features);
        let (obs_in, goals_in): (&[&[T]], [&[T]; 2]) = match &input {
            NetInput::Obs { obs, goals } => (std::slice::from_ref(obs), [goals, goals]),
            NetInput::Pair { obs, goals } => (&obs[..], *goals),
            NetInput::SpaceToDepth { goals, .. } => (&[], [goals, goals]),
        };
        for o in obs_in {
            assert!(o.len() >= batch * ol, "forward: obs too short");
        }
        assert!(goals_in.iter().all(|x| x.len() >= batch * g), "forward: goals too short");
        let pair = matches!(input, NetInput::Pair { .. });
        let total = if pair { 2 * batch } else { batch };
        let goals_of = move |b: usize| match b.checked_sub(batch) {
            Some(j) if pair => &goals_in[1][j * g..(j + 1) * g],
            _ => &goals_in[0][b * g..(b + 1) * g],
        };
        acts.ensure(self, total);
        let (per_input, batch) = (batch, total);
        let keep = acts.keep_rows;
        let a = acts;
        let [c1, c2, c3] = &self.convs;
        let cw = |i: usize| {
            let (w, b) = self.conv_p[i];
            let s = &self.convs[i];
            (&params[w..w + s.cout * s.window()], &params[b..b + s.cout])
        };
        // The convolution weights in their input layout's window order, packed for the kernel.
        let (w1, b1) = cw(0);
        if weights_key.is_none() || a.weights_key != weights_key {
            // conv3 on one thread, conv2 and conv1 on the other (~37 k and ~41 k weights): the
            // first act after every learner step waits for this.
            let [p1, p2, p3] = &mut a.wpack;
            let [m2, m3] = &mut a.wperm;
            // (conv, its permuted weights, its packed weights)
            let jobs = [Mutex::new((2, m3, p3)), Mutex::new((1, m2, p2)), Mutex::new((0, &mut a.w1s, p1))];
            par.for_ranges(jobs.len(), 1, &|r| {
                for job in &jobs[r] {
                    let mut bufs = job.lock().unwrap_or_else(|e| e.into_inner());
                    let (i, perm, pack) = &mut *bufs;
                    match (*i, &self.conv1_s2d) {
                        (0, Some(t)) => {
                            weight_to_s2d(c1, w1, perm);
                            pack_conv_weights(t, perm, pack);
                        }
                        (0, None) => pack_conv_weights(c1, w1, pack),
                        (i, _) => {
                            let s = &self.convs[i];
                            weight_to_ohwi(s, cw(i).0, perm);
                            pack_conv_weights(s, perm, pack);
                        }
                    }
                }
            });
        }
        a.weights_key = weights_key;
        // conv1: NCHW input, OIHW weights in (c, ky, kx) window order. y0 [B, P1, 32] NHWC
        match (&self.conv1_s2d, &input) {
            (Some(t), NetInput::SpaceToDepth { s2d, .. }) => {
                assert!(s2d.len() >= batch * t.in_len(), "forward: space-to-depth input too short");
                conv_relu_forward_packed(par, t, Layout::Nhwc, s2d, &a.wpack[0], b1, batch, None, &mut a.y[0]);
            }
            (Some(t), _) => {
                // One or two inputs of B samples each, one after the other.
                for (o, dst) in obs_in.iter().zip(a.s2d.chunks_exact_mut(per_input * t.in_len())) {
                    space_to_depth(par, c1.cin, c1.h, c1.w, c1.stride, o, per_input, dst);
                }
                // NHWC layers keep no im2row matrix: their backward reads the input itself.
                conv_relu_forward_packed(par, t, Layout::Nhwc, &a.s2d, &a.wpack[0], b1, batch, None, &mut a.y[0]);
            }
            (None, NetInput::Obs { obs, .. }) => {
                conv_relu_forward_packed(par, c1, Layout::Nchw, obs, &a.wpack[0], b1, batch, keep.then_some(&mut a.rows1[..]), &mut a.y[0])
            }
            (None, _) => panic!("forward: pair and space-to-depth inputs need conv1's space-to-depth form"),
        }
        // conv2, conv3: NHWC input, OHWI weights.
        for (i, s) in [(1, c2), (2, c3)] {
            let (prev, rest) = a.y.split_at_mut(i);
            conv_relu_forward_packed(par, s, Layout::Nhwc, &prev[i - 1], &a.wpack[i], cw(i).1, batch, None, &mut rest[0]);
        }
        // flatten to PyTorch's (c, h, w) order, then the goal features: flat [B, F + G]
        let (p3, ch, fin) = (c3.positions(), c3.cout, self.fc_in);
        for b in 0..batch {
            let src = &a.y[2][b * p3 * ch..(b + 1) * p3 * ch];
            let dst = &mut a.flat[b * fin..(b + 1) * fin];
            for p in 0..p3 {
                for c in 0..ch {
                    dst[c * p3 + p] = src[p * ch + c];
                }
            }
            dst[self.features..].copy_from_slice(goals_of(b));
        }
        // value.0 / advantage.0 + ReLU: h [B, hidden]
        for (i, hi) in [(VALUE_HIDDEN, 0), (ADVANTAGE_HIDDEN, 1)] {
            let f = &self.fc[i];
            dense_forward(par, f.inp, f.out, batch, &a.flat, self.dense(i, params, noise), true, &mut a.h[hi], &mut a.xe[i], &mut a.t[i]);
        }
        let (vo, ao) = (VALUE_OUT, ADVANTAGE_OUT);
        let fv = &self.fc[vo];
        dense_forward(par, fv.inp, fv.out, batch, &a.h[0], self.dense(vo, params, noise), false, &mut a.v, &mut a.xe[vo], &mut a.t[vo]);
        let fa = &self.fc[ao];
        dense_forward(par, fa.inp, fa.out, batch, &a.h[1], self.dense(ao, params, noise), false, &mut a.adv, &mut a.xe[ao], &mut a.t[ao]);
        let n = self.cfg.atoms_out();
        match self.cfg.algo {
            Algo::D3qn => dueling_forward(&a.v, &a.adv, batch, self.cfg.actions, 1, &mut a.out),
            Algo::Rainbow => {
                dueling_forward(&a.v, &a.adv, batch, self.cfg.actions, n, &mut a.logits);
                let len = batch * self.out_len();
                log_softmax(&a.logits[..len], n, &mut a.out[..len]);
            }
        }
        a.batch = batch;
    }

    /// Backward pass from `dout` (same shape as `acts.out`) through the forward that filled
    /// `acts`; every gradient in `grads` (layout order) is overwritten.
    #[allow(clippy::too_many_arguments)]
    pub fn backward<T: Real>(
        &self,
        par: Par,
        params: &[T],
        noise: Option<&[T]>,
        acts: &Acts<T>,
        dout: &[T],
        grads: &mut [T],
        ws: &mut BackWs<T>,
    ) {
        self.backward_impl(par, params, noise, acts, dout, grads, ws, true);
    }

    /// [`QNet::backward`] without the weight gradients of `value.0` and `advantage.0` (and
    /// their σ): those are left untouched in `grads`, for [`QNet::fc1_weight_grads`] to hand
    /// over once the caller no longer reads `params`.
    #[allow(clippy::too_many_arguments)]
    pub fn backward_without_fc1_weights<T: Real>(
        &self,
        par: Par,
        params: &[T],
        noise: Option<&[T]>,
        acts: &Acts<T>,
        dout: &[T],
        grads: &mut [T],
        ws: &mut BackWs<T>,
    ) {
        self.backward_impl(par, params, noise, acts, dout, grads, ws, false);
    }

    /// Parameter ranges of the gradients [`QNet::fc1_weight_grads`] hands over (`value.0` and
    /// `advantage.0` weights, μ and σ contiguous for noisy layers).
    pub fn fc1_weight_ranges(&self) -> [std::ops::Range<usize>; 2] {
        [0, 2].map(|i| {
            let f = &self.fc[i];
            let end = match f.sigma {
                Some((sw, _)) => {
                    debug_assert_eq!(sw, f.w + f.out * f.inp, "σ_w follows μ_w in the layout");
                    sw + f.out * f.inp
                }
                None => f.w + f.out * f.inp,
            };
            f.w..end
        })
    }

    /// The weight gradients [`QNet::backward_without_fc1_weights`] left out, from the same
    /// forward and workspace: `sink(offset, g)` receives every element once as runs
    /// `g = ∂θ[offset..offset + g.len()]` (layout offsets), from the pool's threads.
    pub fn fc1_weight_grads<T: Real>(
        &self,
        par: Par,
        noise: Option<&[T]>,
        acts: &Acts<T>,
        ws: &BackWs<T>,
        sink: &(dyn Fn(usize, &[T]) + Sync),
    ) {
        let batch = acts.batch;
        for (i, hi) in [(0usize, 0usize), (2, 1)] {
            let f = &self.fc[i];
            let nz = match (f.sigma, noise) {
                (Some(_), Some(nz)) => Some((&nz[f.noise..f.noise + f.inp], &nz[f.noise + f.inp..f.noise + f.inp + f.out])),
                _ => None,
            };
            let base = |tensor: usize| if tensor == 0 { f.w } else { f.sigma.map_or(f.w, |(sw, _)| sw) };
            let to_layout = |tensor: usize, o: usize, i0: usize, g: &[T]| sink(base(tensor) + o * f.inp + i0, g);
            let out = WeightGrads::Sink { sigma: f.sigma.is_some(), sink: &to_layout };
            dense_weight_grads(par, f.inp, f.out, batch, &acts.flat, &ws.dh[hi], nz, out);
        }
    }

    #[allow(clippy::too_many_arguments)]
    fn backward_impl<T: Real>(
        &self,
        par: Par,
        params: &[T],
        noise: Option<&[T]>,
        acts: &Acts<T>,
        dout: &[T],
        grads: &mut [T],
        ws: &mut BackWs<T>,
        fc1_weights: bool,
    ) {
        assert_eq!(grads.len(), self.layout.total, "backward: gradient buffer length");
        let batch = acts.batch;
        assert!(acts.keep_rows, "backward: the forward did not keep its im2row matrices");
        ws.ensure(self, batch);
        let a = acts;
        let (na, n) = (self.cfg.actions, self.cfg.atoms_out());
        let len = batch * self.out_len();
        match self.cfg.algo {
            Algo::D3qn => ws.dlogits[..len].copy_from_slice(&dout[..len]),
            Algo::Rainbow => log_softmax_backward(&a.out[..len], &dout[..len], n, &mut ws.dlogits[..len]),
        }
        dueling_backward(&ws.dlogits, batch, na, n, &mut ws.dv, &mut ws.dadv);
        let g = SharedMut::new(grads);
        // SAFETY: the layout's tensors are disjoint ranges of `grads`.
        let grads_of = |i: usize| unsafe {
            let f = &self.fc[i];
            DenseGrads {
                w: g.slice(f.w..f.w + f.out * f.inp),
                b: g.slice(f.b..f.b + f.out),
                sigma: f.sigma.map(|(sw, sb)| (g.slice(sw..sw + f.out * f.inp), g.slice(sb..sb + f.out))),
            }
        };
        // value.2 and advantage.2, then the hidden ReLUs.
        for (i, hi) in [(1usize, 0usize), (3, 1)] {
            let f = &self.fc[i];
            let dy = if i == 1 { &ws.dv } else { &ws.dadv };
            let x = &a.h[hi];
            let dx = &mut ws.dh[hi];
            dense_backward(
                par,
                f.inp,
                f.out,
                batch,
                x,
                &a.xe[i],
                dy,
                self.dense(i, params, noise),
                grads_of(i),
                Some(dx),
                false,
                &mut ws.dye,
                &mut ws.t2,
            );
            relu_backward(&x[..batch * f.inp], &mut dx[..batch * f.inp]);
        }
        // value.0 writes dflat, advantage.0 adds to it.
        for (i, hi) in [(0usize, 0usize), (2, 1)] {
            let f = &self.fc[i];
            let acc = i == 2;
            let (p, g) = (self.dense(i, params, noise), grads_of(i));
            if fc1_weights {
                dense_backward(
                    par,
                    f.inp,
                    f.out,
                    batch,
                    &a.flat,
                    &a.xe[i],
                    &ws.dh[hi],
                    p,
                    g,
                    Some(&mut ws.dflat),
                    acc,
                    &mut ws.dye,
                    &mut ws.t2,
                );
            } else {
                let dsb = g.sigma.map(|(_, b)| b);
                dense_backward_input(par, f.inp, f.out, batch, &ws.dh[hi], p, g.b, dsb, Some(&mut ws.dflat), acc, &mut ws.dye, &mut ws.t2);
            }
        }
        // unflatten into conv3's NHWC gradient.
        let [c1, _, c3] = &self.convs;
        let (p3, ch, fin) = (c3.positions(), c3.cout, self.fc_in);
        // (and conv3's ReLU backward), one parallel loop over samples.
        let (dflat, y3) = (&ws.dflat, &a.y[2]);
        let dy3 = SharedMut::new(&mut ws.dy[2][..batch * p3 * ch]);
        par.for_ranges(batch, 1, &|bs| {
            for b in bs {
                let src = &dflat[b * fin..b * fin + self.features];
                // SAFETY: each sample's rows are written by one thread only.
                let dst = unsafe { dy3.slice(b * p3 * ch..(b + 1) * p3 * ch) };
                let y = &y3[b * p3 * ch..(b + 1) * p3 * ch];
                for p in 0..p3 {
                    for c in 0..ch {
                        let i = p * ch + c;
                        dst[i] = if y[i] <= T::ZERO { T::ZERO } else { src[c * p3 + p] };
                    }
                }
            }
        });
        // conv3, conv2: OHWI weight gradient, permuted back to OIHW; input gradient via row2im.
        for i in [2usize, 1] {
            let s = &self.convs[i];
            let (w, b) = self.conv_p[i];
            let (lo, hi) = ws.dy.split_at_mut(i);
            // SAFETY: disjoint tensors of the layout.
            let db = unsafe { g.slice(b..b + s.cout) };
            conv_backward_nhwc(par, s, &a.y[i - 1], &a.wperm[i - 1], &hi[0], batch, &mut ws.dwperm, db, None);
            weight_from_ohwi(s, &ws.dwperm, unsafe { g.slice(w..w + s.cout * s.window()) });
            let prev = &self.convs[i - 1];
            // dy·W straight into the input gradient (and the previous ReLU), MR positions at a time.
            conv_input_grad_relu(par, s, &a.wperm[i - 1], &hi[0], batch, Some(&a.y[i - 1][..batch * prev.out_len()]), &mut lo[i - 1]);
        }
        // conv1: no input gradient.
        let (w, b) = self.conv_p[0];
        // SAFETY: disjoint tensors of the layout.
        let (dw, db) = unsafe { (g.slice(w..w + c1.cout * c1.window()), g.slice(b..b + c1.cout)) };
        match &self.conv1_s2d {
            Some(t) => {
                conv_backward_nhwc(par, t, &a.s2d, &a.w1s, &ws.dy[0], batch, &mut ws.dwperm, db, None);
                weight_from_s2d(c1, &ws.dwperm, dw);
            }
            None => conv_backward(par, c1, &a.rows1, &params[w..w + c1.cout * c1.window()], &ws.dy[0], batch, dw, db, None),
        }
    }
}

/// What a forward pass reads.
#[derive(Clone, Copy, Debug)]
pub enum NetInput<'a, T> {
    /// `obs [B, C, H, W]`, `goals [B, G]`.
    Obs {
        /// Observations.
        obs: &'a [T],
        /// Goal features.
        goals: &'a [T],
    },
    /// Two batches of B samples run as one of 2B (the online net on s and s': its weights are
    /// read once, and its space-to-depth s' serves the target net).
    Pair {
        /// `[obs_a, obs_b]`.
        obs: [&'a [T]; 2],
        /// `[goals_a, goals_b]`.
        goals: [&'a [T]; 2],
    },
    /// An input already in conv1's space-to-depth form `[B, H/s, W/s, C·s²]` (see
    /// [`Acts::space_to_depth`]).
    SpaceToDepth {
        /// The space-to-depth input.
        s2d: &'a [T],
        /// Goal features.
        goals: &'a [T],
    },
}

/// Activations of one forward pass (kept for the backward), sized for a batch capacity.
#[derive(Debug, Default)]
pub struct Acts<T> {
    cap: usize,
    /// Batch of the last forward.
    pub batch: usize,
    /// Keep what a backward pass needs beyond the activations, conv1's im2row matrix on
    /// the NCHW path (true by default; inference-only activations set it to false).
    pub keep_rows: bool,
    /// conv1's im2row matrix, kept only on the NCHW path (no space-to-depth form): the NHWC
    /// layers' backward reads their input instead.
    rows1: Vec<T>,
    y: [Vec<T>; 3],
    wperm: [Vec<T>; 2],
    /// The three convolutions' weights packed for the kernel.
    wpack: [Vec<T>; 3],
    /// The `weights_key` they were prepared for.
    weights_key: Option<u64>,
    s2d: Vec<T>,
    w1s: Vec<T>,
    flat: Vec<T>,
    h: [Vec<T>; 2],
    xe: [Vec<T>; 4],
    t: [Vec<T>; 4],
    v: Vec<T>,
    adv: Vec<T>,
    logits: Vec<T>,
    /// The network output of the last forward: `Q [B, A]` or `log p [B, A, N]`.
    pub out: Vec<T>,
}

impl<T: Real> Acts<T> {
    /// Empty buffers (they grow on first use).
    pub fn new() -> Self {
        Acts { cap: 0, batch: 0, keep_rows: true, ..Default::default() }
    }

    /// Buffers for inference only: the im2row matrices are never stored (no backward).
    pub fn inference() -> Self {
        Acts { keep_rows: false, ..Acts::new() }
    }

    /// The space-to-depth input of samples `samples` of the last forward that built one (empty
    /// when conv1 runs on NCHW input; a forward on a [`NetInput::SpaceToDepth`] writes none).
    pub fn space_to_depth(&self, net: &QNet, samples: std::ops::Range<usize>) -> &[T] {
        match &net.conv1_s2d {
            Some(t) => &self.s2d[samples.start * t.in_len()..samples.end * t.in_len()],
            None => &[],
        }
    }

    /// Grows the buffers to hold `batch` samples (allocates only when the capacity grows).
    pub fn ensure(&mut self, net: &QNet, batch: usize) {
        if batch <= self.cap {
            return;
        }
        if self.keep_rows && net.conv1_s2d.is_none() {
            let c1 = &net.convs[0];
            grow(&mut self.rows1, batch * c1.positions() * c1.window());
        }
        for (i, s) in net.convs.iter().enumerate() {
            grow(&mut self.y[i], batch * s.out_len());
        }
        for i in 0..2 {
            let s = &net.convs[i + 1];
            grow(&mut self.wperm[i], s.cout * s.window());
            grow(&mut self.wpack[i + 1], packed_b_len(s.window(), s.cout));
        }
        let c1 = net.conv1_s2d.as_ref().unwrap_or(&net.convs[0]);
        grow(&mut self.wpack[0], packed_b_len(c1.window(), c1.cout));
        if net.conv1_s2d.is_some() {
            let c1 = &net.convs[0];
            grow(&mut self.s2d, batch * c1.in_len());
            grow(&mut self.w1s, c1.cout * c1.window());
        }
        grow(&mut self.flat, batch * net.fc_in);
        for h in &mut self.h {
            grow(h, batch * net.cfg.hidden);
        }
        for (i, f) in net.fc.iter().enumerate() {
            grow(&mut self.xe[i], batch * f.inp);
            grow(&mut self.t[i], batch * f.out);
        }
        grow(&mut self.v, batch * net.fc[VALUE_OUT].out);
        grow(&mut self.adv, batch * net.fc[ADVANTAGE_OUT].out);
        grow(&mut self.logits, batch * net.out_len());
        grow(&mut self.out, batch * net.out_len());
        self.cap = batch;
    }
}

/// Scratch of the backward pass.
#[derive(Debug, Default)]
pub struct BackWs<T> {
    cap: usize,
    dlogits: Vec<T>,
    dv: Vec<T>,
    dadv: Vec<T>,
    dh: [Vec<T>; 2],
    dflat: Vec<T>,
    dy: [Vec<T>; 3],
    dwperm: Vec<T>,
    dye: Vec<T>,
    t2: Vec<T>,
}

impl<T: Real> BackWs<T> {
    /// Empty buffers (they grow on first use).
    pub fn new() -> Self {
        BackWs::default()
    }

    /// Grows the buffers to hold `batch` samples.
    pub fn ensure(&mut self, net: &QNet, batch: usize) {
        if batch <= self.cap {
            return;
        }
        grow(&mut self.dlogits, batch * net.out_len());
        grow(&mut self.dv, batch * net.fc[VALUE_OUT].out);
        grow(&mut self.dadv, batch * net.fc[ADVANTAGE_OUT].out);
        for d in &mut self.dh {
            grow(d, batch * net.cfg.hidden);
        }
        grow(&mut self.dflat, batch * net.fc_in);
        for (i, s) in net.convs.iter().enumerate() {
            grow(&mut self.dy[i], batch * s.out_len());
        }
        grow(&mut self.dwperm, net.convs.iter().map(|s| s.cout * s.window()).max().unwrap_or(0));
        grow(&mut self.dye, batch * net.fc.iter().map(|f| f.out).max().unwrap_or(0));
        grow(&mut self.t2, batch * net.fc.iter().map(|f| f.inp).max().unwrap_or(0));
        self.cap = batch;
    }
}
