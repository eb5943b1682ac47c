//! The backward pass: through the heads, the streams, the flatten and the three convolutions,
//! with or without the big layers' weight gradients (which Adam may take straight from the GEMM).

use super::*;

impl QNet {
    /// Backward pass from `dout` (same shape as `acts.out`) through the forward that filled
    /// `acts`; every gradient in `grads` (layout order) is overwritten.
    #[allow(clippy::too_many_arguments)]
    pub fn backward<T: Real>(
        &self,
        par: Par,
        params: &[T],
        noise: Option<&[T]>,
        acts: &Activations<T>,
        dout: &[T],
        grads: &mut [T],
        ws: &mut BackwardScratch<T>,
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
        acts: &Activations<T>,
        dout: &[T],
        grads: &mut [T],
        ws: &mut BackwardScratch<T>,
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
        acts: &Activations<T>,
        ws: &BackwardScratch<T>,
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
    pub(super) fn backward_impl<T: Real>(
        &self,
        par: Par,
        params: &[T],
        noise: Option<&[T]>,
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
