//! The forward pass: conv1 (plain or space-to-depth), conv2, conv3, flatten with the goal
//! features, the two streams and the dueling head (log-softmax over atoms for Rainbow).

use super::*;

/// The weights a pass runs with.
#[derive(Clone, Copy, Debug)]
pub struct NetWeights<'a, T> {
    /// The flat parameter buffer, in layout order.
    pub params: &'a [T],
    /// The noise buffer of a noisy pass (Rainbow); `None` runs on μ only (evaluation; always
    /// the case for D3QN).
    pub noise: Option<&'a [T]>,
    /// A caller's name for this version of `params`: when it equals the version of the last
    /// forward into the same activations, the convolution weights permuted and packed then are
    /// reused (acting between learner steps). `None` always prepares them.
    pub version: Option<u64>,
}

impl<'a, T> NetWeights<'a, T> {
    /// `params` with `noise`, unversioned.
    pub fn new(params: &'a [T], noise: Option<&'a [T]>) -> Self {
        NetWeights { params, noise, version: None }
    }
}

impl QNet {
    /// Layer `i` of [`QNet::fc`] in `weights`.
    pub(super) fn dense<'a, T: Real>(&self, i: usize, weights: NetWeights<'a, T>) -> DenseParams<'a, T> {
        let f = &self.fc[i];
        let params = weights.params;
        let noise = match (f.sigma_ranges(), weights.noise) {
            (Some((sw, sb)), Some(nz)) => {
                let (eps_in, eps_out) = f.eps(nz);
                Some(NoisyParams { sigma_w: &params[sw], sigma_b: &params[sb], eps_in, eps_out })
            }
            _ => None,
        };
        DenseParams { w: &params[f.w_range()], b: &params[f.b_range()], noise }
    }

    /// Forward pass on `batch` samples: `obs [B, C, H, W]`, `goals [B, G]`.
    ///
    /// The result — `Q [B, A]` (D3QN) or `log p [B, A, N]` (Rainbow) — is `acts.out`; `acts`
    /// keeps what the backward pass needs.
    pub fn forward<T: Real>(&self, par: Par, weights: NetWeights<T>, obs: &[T], goals: &[T], batch: usize, acts: &mut Activations<T>) {
        self.forward_input(par, weights, NetInput::Obs { obs, goals }, batch, acts)
    }

    /// Whether conv1 runs in space-to-depth form, so that [`NetInput::Pair`] and
    /// [`NetInput::SpaceToDepth`] inputs are accepted.
    pub fn has_space_to_depth(&self) -> bool {
        self.conv1_s2d.is_some()
    }

    /// [`QNet::forward`] on any [`NetInput`]; `batch` is B (a pair runs 2B samples, the first
    /// B from `obs[0]`). Per sample the bits are those of [`QNet::forward`] on that sample's batch.
    pub fn forward_input<T: Real>(&self, par: Par, weights: NetWeights<T>, input: NetInput<T>, batch: usize, acts: &mut Activations<T>) {
        let params = weights.params;
        assert_eq!(params.len(), self.layout.total, "forward: parameter buffer length");
        let (obs_len, g) = (self.obs_len(), self.cfg.goal_features);
        let (obs_in, goals_in): (&[&[T]], [&[T]; 2]) = match &input {
            NetInput::Obs { obs, goals } => (std::slice::from_ref(obs), [goals, goals]),
            NetInput::Pair { obs, goals } => (&obs[..], *goals),
            NetInput::SpaceToDepth { goals, .. } => (&[], [goals, goals]),
        };
        for o in obs_in {
            assert!(o.len() >= batch * obs_len, "forward: obs too short");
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
        // Convolution i's weight (OIHW) and bias.
        let conv_params = |i: usize| {
            let (w, b) = self.conv_offsets[i];
            let s = &self.convs[i];
            (&params[w..w + s.cout * s.window()], &params[b..b + s.cout])
        };
        // The convolution weights in their input layout's window order, packed for the kernel.
        let (w1, b1) = conv_params(0);
        if weights.version.is_none() || a.weights_version != weights.version {
            // conv3 on one thread, conv2 and conv1 on the other (~37 k and ~41 k weights): the
            // first act after every learner step waits for this.
            let [p1, p2, p3] = &mut a.conv_w_packed;
            let [m2, m3] = &mut a.conv_w_ohwi;
            // (conv, its permuted weights, its packed weights)
            let jobs = [Mutex::new((2, m3, p3)), Mutex::new((1, m2, p2)), Mutex::new((0, &mut a.conv1_w_s2d, p1))];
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
                            weight_to_ohwi(s, conv_params(i).0, perm);
                            pack_conv_weights(s, perm, pack);
                        }
                    }
                }
            });
        }
        a.weights_version = weights.version;
        let packed = |i: usize, layout: Layout, bias| PackedConv { layout, weight: &a.conv_w_packed[i], bias };
        let conv1_nhwc = packed(0, Layout::Nhwc, b1);
        // conv1: NCHW input, OIHW weights in (c, ky, kx) window order. conv_out[0] [B, P1, 32] NHWC
        match (&self.conv1_s2d, &input) {
            (Some(t), NetInput::SpaceToDepth { s2d, .. }) => {
                assert!(s2d.len() >= batch * t.in_len(), "forward: space-to-depth input too short");
                conv_relu_forward_packed(par, t, &conv1_nhwc, s2d, batch, None, &mut a.conv_out[0]);
            }
            (Some(t), _) => {
                // One or two inputs of B samples each, one after the other.
                for (o, dst) in obs_in.iter().zip(a.obs_s2d.chunks_exact_mut(per_input * t.in_len())) {
                    space_to_depth(par, c1, o, per_input, dst);
                }
                // NHWC layers keep no im2row matrix: their backward reads the input itself.
                conv_relu_forward_packed(par, t, &conv1_nhwc, &a.obs_s2d, batch, None, &mut a.conv_out[0]);
            }
            (None, NetInput::Obs { obs, .. }) => {
                let rows = keep.then_some(&mut a.conv1_rows[..]);
                conv_relu_forward_packed(par, c1, &packed(0, Layout::Nchw, b1), obs, batch, rows, &mut a.conv_out[0])
            }
            (None, _) => panic!("forward: pair and space-to-depth inputs need conv1's space-to-depth form"),
        }
        // conv2, conv3: NHWC input, OHWI weights.
        for (i, s) in [(1, c2), (2, c3)] {
            let (prev, rest) = a.conv_out.split_at_mut(i);
            conv_relu_forward_packed(par, s, &packed(i, Layout::Nhwc, conv_params(i).1), &prev[i - 1], batch, None, &mut rest[0]);
        }
        // flatten to PyTorch's (c, h, w) order, then the goal features: flat [B, F + G]
        let (p3, ch, fin) = (c3.positions(), c3.cout, self.fc_in);
        for b in 0..batch {
            let src = &a.conv_out[2][b * p3 * ch..(b + 1) * p3 * ch];
            let dst = &mut a.flat[b * fin..(b + 1) * fin];
            for p in 0..p3 {
                for c in 0..ch {
                    dst[c * p3 + p] = src[p * ch + c];
                }
            }
            dst[self.features..].copy_from_slice(goals_of(b));
        }
        // value.0 / advantage.0 + ReLU: hidden [B, hidden]
        for (i, hi) in [(VALUE_HIDDEN, 0), (ADVANTAGE_HIDDEN, 1)] {
            let scratch = NoisyScratch { x_eps_in: &mut a.x_eps_in[i], sigma_x: &mut a.sigma_x[i] };
            dense_forward(par, &self.fc[i].shape(batch), &a.flat, self.dense(i, weights), true, &mut a.hidden[hi], scratch);
        }
        // value.2 / advantage.2: the streams' outputs.
        for (i, hi) in [(VALUE_OUT, 0), (ADVANTAGE_OUT, 1)] {
            let y = if i == VALUE_OUT { &mut a.value } else { &mut a.advantage };
            let scratch = NoisyScratch { x_eps_in: &mut a.x_eps_in[i], sigma_x: &mut a.sigma_x[i] };
            dense_forward(par, &self.fc[i].shape(batch), &a.hidden[hi], self.dense(i, weights), false, y, scratch);
        }
        let n = self.cfg.atoms_out();
        match self.cfg.algo {
            Algo::D3qn => dueling_forward(&a.value, &a.advantage, batch, self.cfg.actions, 1, &mut a.out),
            Algo::Rainbow => {
                dueling_forward(&a.value, &a.advantage, batch, self.cfg.actions, n, &mut a.logits);
                let len = batch * self.out_len();
                log_softmax(&a.logits[..len], n, &mut a.out[..len]);
            }
        }
        a.batch = batch;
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
    /// [`Activations::space_to_depth`]).
    SpaceToDepth {
        /// The space-to-depth input.
        s2d: &'a [T],
        /// Goal features.
        goals: &'a [T],
    },
}
