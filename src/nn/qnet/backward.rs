//! The backward pass: through the heads, the streams, the flatten and the three convolutions,
//! with or without the big layers' weight gradients (which Adam may take straight from the GEMM).

use super::*;

impl QNet {
    /// Backward pass from `dout` (same shape as `acts.out`) through the forward that filled
    /// `acts` with `weights`; every gradient in `grads` (layout order) is overwritten.
    pub fn backward<T: Real>(
        &self,
        par: Par,
        weights: NetWeights<T>,
        acts: &Activations<T>,
        dout: &[T],
        grads: &mut [T],
        ws: &mut BackwardScratch<T>,
    ) {
        self.backward_impl(par, weights, acts, dout, grads, ws, true);
    }

    /// [`QNet::backward`] without the weight gradients of `value.0` and `advantage.0` (and
    /// their σ): those are left untouched in `grads`, for [`QNet::fc1_weight_grads`] to hand
    /// over once the caller no longer reads the parameters.
    pub fn backward_without_fc1_weights<T: Real>(
        &self,
        par: Par,
        weights: NetWeights<T>,
        acts: &Activations<T>,
        dout: &[T],
        grads: &mut [T],
        ws: &mut BackwardScratch<T>,
    ) {
        self.backward_impl(par, weights, acts, dout, grads, ws, false);
    }

    /// Parameter ranges of the gradients [`QNet::fc1_weight_grads`] hands over (`value.0` and
    /// `advantage.0` weights, μ and σ contiguous for noisy layers).
    pub fn fc1_weight_ranges(&self) -> [std::ops::Range<usize>; 2] {
        [VALUE_HIDDEN, ADVANTAGE_HIDDEN].map(|i| {
            let f = &self.fc[i];
            let w = f.w_range();
            match f.sigma_ranges() {
                Some((sw, _)) => {
                    debug_assert_eq!(sw.start, w.end, "σ_w follows μ_w in the layout");
                    w.start..sw.end
                }
                None => w,
            }
        })
    }

    /// The weight gradients [`QNet::backward_without_fc1_weights`] left out, from the same
    /// forward and workspace: `sink(offset, g)` receives every element once as runs
    /// `g = ∂θ[offset..offset + g.len()]` (layout offsets), from the pool's threads.
    pub fn fc1_weight_grads<T: Real>(
        &self,
        par: Par,
        noise: Option<&[T]>,
        acts: &Activations<T>,
        ws: &BackwardScratch<T>,
        sink: &(dyn Fn(usize, &[T]) + Sync),
    ) {
        let batch = acts.batch;
        for (i, hi) in [(VALUE_HIDDEN, 0), (ADVANTAGE_HIDDEN, 1)] {
            let f = &self.fc[i];
            let eps = match (f.sigma_offsets, noise) {
                (Some(_), Some(nz)) => Some(f.eps(nz)),
                _ => None,
            };
            let base = |tensor: usize| if tensor == 0 { f.w_offset } else { f.sigma_offsets.map_or(f.w_offset, |(sw, _)| sw) };
            let to_layout = |tensor: usize, o: usize, i0: usize, g: &[T]| sink(base(tensor) + o * f.inp + i0, g);
            let out = WeightGrads::Sink { sigma: f.sigma_offsets.is_some(), sink: &to_layout };
            dense_weight_grads(par, &f.shape(batch), &acts.flat, &ws.dhidden[hi], eps, out);
        }
    }

    /// [`QNet::backward`], with or without the `value.0` / `advantage.0` weight gradients.
    #[allow(clippy::too_many_arguments)] // backward's arguments and which of them; private, called just above
    fn backward_impl<T: Real>(
        &self,
        par: Par,
        weights: NetWeights<T>,
        acts: &Activations<T>,
        dout: &[T],
        grads: &mut [T],
        ws: &mut BackwardScratch<T>,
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
        dueling_backward(&ws.dlogits, batch, na, n, &mut ws.dvalue, &mut ws.dadvantage);
        let g = SharedMut::new(grads);
        // SAFETY: the layout's tensors are disjoint ranges of `grads`.
        let grads_of = |i: usize| unsafe {
            let f = &self.fc[i];
            DenseGrads {
                w: g.slice(f.w_range()),
                b: g.slice(f.b_range()),
                sigma: f.sigma_ranges().map(|(sw, sb)| (g.slice(sw), g.slice(sb))),
            }
        };
        // value.2 and advantage.2, then the hidden ReLUs.
        for (i, hi) in [(VALUE_OUT, 0), (ADVANTAGE_OUT, 1)] {
            let f = &self.fc[i];
            let dy = if i == VALUE_OUT { &ws.dvalue } else { &ws.dadvantage };
            let x = &a.hidden[hi];
            let dx = &mut ws.dhidden[hi];
            let dxg = InputGrad { dx: &mut dx[..], accumulate: false, dy_eps_out: &mut ws.dy_eps_out, sigma_dx: &mut ws.sigma_dx };
            dense_backward(par, &f.shape(batch), x, dy, self.dense(i, weights), grads_of(i), Some(dxg));
            relu_backward(&x[..batch * f.inp], &mut dx[..batch * f.inp]);
        }
        // value.0 writes dflat, advantage.0 adds to it.
        for (i, hi) in [(VALUE_HIDDEN, 0), (ADVANTAGE_HIDDEN, 1)] {
            let shape = self.fc[i].shape(batch);
            let (p, g) = (self.dense(i, weights), grads_of(i));
            let accumulate = i == ADVANTAGE_HIDDEN;
            let dxg = InputGrad { dx: &mut ws.dflat, accumulate, dy_eps_out: &mut ws.dy_eps_out, sigma_dx: &mut ws.sigma_dx };
            if fc1_weights {
                dense_backward(par, &shape, &a.flat, &ws.dhidden[hi], p, g, Some(dxg));
            } else {
                let dsb = g.sigma.map(|(_, b)| b);
                dense_backward_input(par, &shape, &ws.dhidden[hi], p, g.b, dsb, Some(dxg));
            }
        }
        // unflatten into conv3's NHWC gradient.
        let [c1, _, c3] = &self.convs;
        let (p3, ch, fin) = (c3.positions(), c3.cout, self.fc_in);
        // (and conv3's ReLU backward), one parallel loop over samples.
        let (dflat, y3) = (&ws.dflat, &a.conv_out[2]);
        let dy3 = SharedMut::new(&mut ws.dconv_out[2][..batch * p3 * ch]);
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
            let (w, b) = self.conv_offsets[i];
            let (lo, hi) = ws.dconv_out.split_at_mut(i);
            // SAFETY: disjoint tensors of the layout.
            let db = unsafe { g.slice(b..b + s.cout) };
            let grads = ConvGrads { dw: &mut ws.dconv_w, db, drows: None };
            conv_backward_nhwc(par, s, &a.conv_out[i - 1], &a.conv_w_ohwi[i - 1], &hi[0], batch, grads);
            weight_from_ohwi(s, &ws.dconv_w, unsafe { g.slice(w..w + s.cout * s.window()) });
            let prev = &self.convs[i - 1];
            // dy·W straight into the input gradient (and the previous ReLU), MR positions at a time.
            let relu_out = Some(&a.conv_out[i - 1][..batch * prev.out_len()]);
            conv_input_grad_relu(par, s, &a.conv_w_ohwi[i - 1], &hi[0], batch, relu_out, &mut lo[i - 1]);
        }
        // conv1: no input gradient.
        let (w, b) = self.conv_offsets[0];
        // SAFETY: disjoint tensors of the layout.
        let (dw, db) = unsafe { (g.slice(w..w + c1.cout * c1.window()), g.slice(b..b + c1.cout)) };
        match &self.conv1_s2d {
            Some(t) => {
                let grads = ConvGrads { dw: &mut ws.dconv_w, db, drows: None };
                conv_backward_nhwc(par, t, &a.obs_s2d, &a.conv1_w_s2d, &ws.dconv_out[0], batch, grads);
                weight_from_s2d(c1, &ws.dconv_w, dw);
            }
            None => {
                let w1 = &weights.params[w..w + c1.cout * c1.window()];
                conv_backward(par, c1, &a.conv1_rows, w1, &ws.dconv_out[0], batch, ConvGrads { dw, db, drows: None })
            }
        }
    }
}
