//! The forward pass: conv1 (plain or space-to-depth), conv2, conv3, flatten with the goal
//! features, the two streams and the dueling head (log-softmax over atoms for Rainbow).

use super::*;

impl QNet {
    pub(super) fn dense<'a, T: Real>(&self, i: usize, params: &'a [T], noise: Option<&'a [T]>) -> DenseParams<'a, T> {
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
    #[allow(clippy::too_many_arguments)] // the net's buffers and shapes, as forward_input
    pub fn forward<T: Real>(
        &self,
        par: Par,
        params: &[T],
        noise: Option<&[T]>,
        obs: &[T],
        goals: &[T],
        batch: usize,
        acts: &mut Activations<T>,
    ) {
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
        acts: &mut Activations<T>,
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
