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
    pub(super) rows1: Vec<T>,
    pub(super) y: [Vec<T>; 3],
    pub(super) wperm: [Vec<T>; 2],
    /// The three convolutions' weights packed for the kernel.
    pub(super) wpack: [Vec<T>; 3],
    /// The `weights_key` they were prepared for.
    pub(super) weights_key: Option<u64>,
    pub(super) s2d: Vec<T>,
    pub(super) w1s: Vec<T>,
    pub(super) flat: Vec<T>,
    pub(super) h: [Vec<T>; 2],
    pub(super) xe: [Vec<T>; 4],
    pub(super) t: [Vec<T>; 4],
    pub(super) v: Vec<T>,
    pub(super) adv: Vec<T>,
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
pub struct BackwardScratch<T> {
    pub(super) cap: usize,
    pub(super) dlogits: Vec<T>,
    pub(super) dv: Vec<T>,
    pub(super) dadv: Vec<T>,
    pub(super) dh: [Vec<T>; 2],
    pub(super) dflat: Vec<T>,
    pub(super) dy: [Vec<T>; 3],
    pub(super) dwperm: Vec<T>,
    pub(super) dye: Vec<T>,
    pub(super) t2: Vec<T>,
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
