//! The buffers a pass needs: activations (with the packed-weight cache of the convolutions,
//! keyed by weight version) and the backward workspace, each sized once for a batch capacity.

use super::*;

/// Activations of one forward pass (kept for the backward), sized for a batch capacity.
#[derive(Debug, Default)]
pub struct Activations<T> {
    pub(super) cap: usize,
    /// Batch of the last forward.
    pub batch: usize,
    /// Keep what a backward pass needs beyond the activations, conv1's im2row matrix on
    /// the NCHW path (true by default; inference-only activations set it to false).
    pub keep_rows: bool,
    /// conv1's im2row matrix, kept only on the NCHW path (no space-to-depth form): the NHWC
    /// layers' backward reads their input instead.
    pub(super) conv1_rows: Vec<T>,
    /// The three convolutions' outputs after their ReLU, `[B, H, W, C]`.
    pub(super) conv_out: [Vec<T>; 3],
    /// conv2's and conv3's weights in OHWI order (their NHWC input's window order).
    pub(super) conv_w_ohwi: [Vec<T>; 2],
    /// The three convolutions' weights packed for the kernel.
    pub(super) conv_w_packed: [Vec<T>; 3],
    /// The [`NetWeights::version`] they were prepared for.
    pub(super) weights_version: Option<u64>,
    /// The input in conv1's space-to-depth form (when conv1 has one).
    pub(super) obs_s2d: Vec<T>,
    /// conv1's weight in its space-to-depth form.
    pub(super) conv1_w_s2d: Vec<T>,
    /// conv3's output flattened in PyTorch's (c, h, w) order, then the goal features: `[B, F + G]`.
    pub(super) flat: Vec<T>,
    /// The value and advantage streams' hidden layers after their ReLU.
    pub(super) hidden: [Vec<T>; 2],
    /// Per layer of [`QNet::fc`], the noisy forward's scratch `x ⊙ ε_in` `[B, in]`.
    pub(super) x_eps_in: [Vec<T>; 4],
    /// Per layer, the noisy forward's scratch `(x ⊙ ε_in)·σ_wᵀ` `[B, out]`.
    pub(super) sigma_x: [Vec<T>; 4],
    /// The value stream's output `[B, N]`.
    pub(super) value: Vec<T>,
    /// The advantage stream's output `[B, A·N]`.
    pub(super) advantage: Vec<T>,
    /// Rainbow: the dueling combination before the log-softmax `[B, A, N]`.
    pub(super) logits: Vec<T>,
    /// The network output of the last forward: `Q [B, A]` or `log p [B, A, N]`.
    pub out: Vec<T>,
}

impl<T: Real> Activations<T> {
    /// Empty buffers (they grow on first use).
    pub fn new() -> Self {
        Activations { cap: 0, batch: 0, keep_rows: true, ..Default::default() }
    }

    /// Buffers for inference only: the im2row matrices are never stored (no backward).
    pub fn inference() -> Self {
        Activations { keep_rows: false, ..Activations::new() }
    }

    /// The space-to-depth input of samples `samples` of the last forward that built one (empty
    /// when conv1 runs on NCHW input; a forward on a [`NetInput::SpaceToDepth`] writes none).
    pub fn space_to_depth(&self, net: &QNet, samples: std::ops::Range<usize>) -> &[T] {
        match &net.conv1_s2d {
            Some(t) => &self.obs_s2d[samples.start * t.in_len()..samples.end * t.in_len()],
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
            grow(&mut self.conv1_rows, batch * c1.positions() * c1.window());
        }
        for (i, s) in net.convs.iter().enumerate() {
            grow(&mut self.conv_out[i], batch * s.out_len());
        }
        for i in 0..2 {
            let s = &net.convs[i + 1];
            grow(&mut self.conv_w_ohwi[i], s.cout * s.window());
            grow(&mut self.conv_w_packed[i + 1], packed_b_len(s.window(), s.cout));
        }
        let c1 = net.conv1_s2d.as_ref().unwrap_or(&net.convs[0]);
        grow(&mut self.conv_w_packed[0], packed_b_len(c1.window(), c1.cout));
        if net.conv1_s2d.is_some() {
            let c1 = &net.convs[0];
            grow(&mut self.obs_s2d, batch * c1.in_len());
            grow(&mut self.conv1_w_s2d, c1.cout * c1.window());
        }
        grow(&mut self.flat, batch * net.fc_in);
        for h in &mut self.hidden {
            grow(h, batch * net.cfg.hidden);
        }
        for (i, f) in net.fc.iter().enumerate() {
            grow(&mut self.x_eps_in[i], batch * f.inp);
            grow(&mut self.sigma_x[i], batch * f.out);
        }
        grow(&mut self.value, batch * net.fc[VALUE_OUT].out);
        grow(&mut self.advantage, batch * net.fc[ADVANTAGE_OUT].out);
        grow(&mut self.logits, batch * net.out_len());
        grow(&mut self.out, batch * net.out_len());
        self.cap = batch;
    }
}

/// Scratch of the backward pass.
#[derive(Debug, Default)]
pub struct BackwardScratch<T> {
    pub(super) cap: usize,
    /// The gradient at the dueling combination (Rainbow: before the log-softmax).
    pub(super) dlogits: Vec<T>,
    /// At the value stream's output.
    pub(super) dvalue: Vec<T>,
    /// At the advantage stream's output.
    pub(super) dadvantage: Vec<T>,
    /// At the streams' hidden layers.
    pub(super) dhidden: [Vec<T>; 2],
    /// At the flattened features.
    pub(super) dflat: Vec<T>,
    /// At the three convolutions' outputs before their ReLU (the ReLU's mask applied).
    pub(super) dconv_out: [Vec<T>; 3],
    /// A convolution's weight gradient in its input's window order, before it is permuted to OIHW.
    pub(super) dconv_w: Vec<T>,
    /// A noisy layer's `dy ⊙ ε_out` (see [`InputGrad`]).
    pub(super) dy_eps_out: Vec<T>,
    /// A noisy layer's `(dy ⊙ ε_out)·σ_w` (see [`InputGrad`]).
    pub(super) sigma_dx: Vec<T>,
}

impl<T: Real> BackwardScratch<T> {
    /// Empty buffers (they grow on first use).
    pub fn new() -> Self {
        BackwardScratch::default()
    }

    /// Grows the buffers to hold `batch` samples.
    pub fn ensure(&mut self, net: &QNet, batch: usize) {
        if batch <= self.cap {
            return;
        }
        grow(&mut self.dlogits, batch * net.out_len());
        grow(&mut self.dvalue, batch * net.fc[VALUE_OUT].out);
        grow(&mut self.dadvantage, batch * net.fc[ADVANTAGE_OUT].out);
        for d in &mut self.dhidden {
            grow(d, batch * net.cfg.hidden);
        }
        grow(&mut self.dflat, batch * net.fc_in);
        for (i, s) in net.convs.iter().enumerate() {
            grow(&mut self.dconv_out[i], batch * s.out_len());
        }
        grow(&mut self.dconv_w, net.convs.iter().map(|s| s.cout * s.window()).max().unwrap_or(0));
        grow(&mut self.dy_eps_out, batch * net.fc.iter().map(|f| f.out).max().unwrap_or(0));
        grow(&mut self.sigma_dx, batch * net.fc.iter().map(|f| f.inp).max().unwrap_or(0));
        self.cap = batch;
    }
}
