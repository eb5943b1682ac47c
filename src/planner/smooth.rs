//! Path smoothing as a quadratic program, solved with clarabel.
//!
//! A grid path is a staircase of 0.05 m steps and 45° kinks; a robot that
//! follows it literally weaves. We keep every `stride`-th waypoint gᵢ
//! (i = 0..N−1, endpoints always kept) and solve for smoothed points pᵢ:
//!
//! ```text
//! minimise    Σ_{i=1}^{N−2} ‖p_{i−1} − 2 pᵢ + p_{i+1}‖²  +  λ Σ_i ‖pᵢ − gᵢ‖²
//! subject to  p₀ = g₀,  p_{N−1} = g_{N−1}
//!             |pᵢₓ − gᵢₓ| ≤ ρᵢ,  |pᵢᵧ − gᵢᵧ| ≤ ρᵢ          (the free corridor)
//! with        ρᵢ = min(ρ_max, max(0, dᵢ − r_inscribed) / √2)
//! ```
//!
//! dᵢ is the exact clearance at gᵢ. The clearance is 1-Lipschitz, so every
//! point of the disc of radius dᵢ − r_inscribed around gᵢ has clearance
//! ≥ r_inscribed, and the box of half side ρᵢ lies inside that disc: each
//! smoothed point is collision-free by construction. (Segments between points
//! are checked afterwards; if one dips below r_inscribed the grid waypoints are
//! returned instead.)
//!
//! In clarabel's form `min ½ zᵀPz + qᵀz s.t. Az + s = b, s ∈ K` with
//! z = [x₀..x_{N−1}, y₀..y_{N−1}]: P = 2·blockdiag(DᵀD + λI, DᵀD + λI) (D the
//! (N−2)×N second-difference matrix; only the upper triangle is passed),
//! q = −2λ·g, four equality rows (zero cone) for the endpoints and two rows per
//! interior coordinate (non-negative cone) for the box.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

use super::grid::{Cell, CostGrid};

/// Parameters of the smoothing QP.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SmoothConfig {
    /// Keep every `stride`-th grid cell as a waypoint (default 3, i.e. ~0.15 m).
    pub stride: usize,
    /// Weight λ of the deviation term (default 0.05).
    pub deviation_weight: f64,
    /// Largest shift ρ_max of a waypoint, m (default 0.3).
    pub max_shift: f32,
}

impl Default for SmoothConfig {
    fn default() -> Self {
        SmoothConfig { stride: 3, deviation_weight: 0.05, max_shift: 0.3 }
    }
}

/// The result of smoothing.
#[derive(Debug, Clone, PartialEq)]
pub struct SmoothPath {
    /// The path's points (x, y), m, from start to goal.
    pub points: Vec<[f32; 2]>,
    /// Whether these are the QP's solution (false: the waypoints, returned unchanged
    /// because the QP failed or a segment of its solution violated the clearance).
    pub smoothed: bool,
    /// Interior-point iterations clarabel took (0 when not solved).
    pub iterations: u32,
}

/// The waypoints of a grid path: every `stride`-th cell centre, with `start` and
/// `goal` (the true positions) in place of the first and last cells.
pub fn waypoints(grid: &CostGrid, cells: &[Cell], stride: usize, start: [f32; 2], goal: [f32; 2]) -> Vec<[f32; 2]> {
    let stride = stride.max(1);
    let mut out = vec![start];
    if cells.len() > 2 {
        let mut i = stride;
        while i < cells.len() - 1 {
            out.push(grid.cell_center(cells[i]));
            i += stride;
        }
    }
    out.push(goal);
    out
}

/// Smooths `waypoints` within the corridor of `grid` (see the module doc).
pub fn smooth(grid: &CostGrid, waypoints: &[[f32; 2]], cfg: &SmoothConfig) -> SmoothPath {
    let unchanged = SmoothPath { points: waypoints.to_vec(), smoothed: false, iterations: 0 };
    let n = waypoints.len();
    if n < 3 {
        return unchanged;
    }
    let r_in = grid.config.inscribed_radius();
    let lambda = cfg.deviation_weight;
    let rho: Vec<f64> = waypoints
        .iter()
        .map(|&[x, y]| {
            let free = (grid.exact_distance(x, y) - r_in).max(0.0) / std::f32::consts::SQRT_2;
            free.min(cfg.max_shift) as f64
        })
        .collect();

    // P (upper triangle) = 2·(DᵀD + λI) per coordinate block.
    let (mut pi, mut pj, mut pv) = (Vec::new(), Vec::new(), Vec::new());
    for block in 0..2 {
        let off = block * n;
        for k in 0..n {
            pi.push(off + k);
            pj.push(off + k);
            pv.push(2.0 * lambda);
        }
        for row in 1..n - 1 {
            let taps = [(row - 1, 1.0), (row, -2.0), (row + 1, 1.0)];
            for &(a, va) in &taps {
                for &(b, vb) in &taps {
                    if a <= b {
                        pi.push(off + a);
                        pj.push(off + b);
                        pv.push(2.0 * va * vb);
                    }
                }
            }
        }
    }
    let p = CscMatrix::new_from_triplets(2 * n, 2 * n, pi, pj, pv);
    let g: Vec<f64> = (0..2).flat_map(|c| waypoints.iter().map(move |w| w[c] as f64)).collect();
    let q: Vec<f64> = g.iter().map(|v| -2.0 * lambda * v).collect();

    // Rows: 4 equalities (endpoints), then ±rows for each interior coordinate.
    let (mut ai, mut aj, mut av, mut b) = (Vec::new(), Vec::new(), Vec::new(), Vec::new());
    let mut row = 0;
    for var in [0, n - 1, n, 2 * n - 1] {
        ai.push(row);
        aj.push(var);
        av.push(1.0);
        b.push(g[var]);
        row += 1;
    }
    for var in (0..2 * n).filter(|v| v % n != 0 && v % n != n - 1) {
        let r = rho[var % n];
        ai.extend([row, row + 1]);
        aj.extend([var, var]);
        av.extend([1.0, -1.0]);
        b.extend([g[var] + r, -(g[var] - r)]);
        row += 2;
    }
    let a = CscMatrix::new_from_triplets(row, 2 * n, ai, aj, av);
    let cones = [SupportedConeT::ZeroConeT(4), SupportedConeT::NonnegativeConeT(row - 4)];
    let settings = DefaultSettings { verbose: false, ..DefaultSettings::default() };
    let Ok(mut solver) = DefaultSolver::new(&p, &q, &a, &b, &cones, settings) else { return unchanged };
    solver.solve();
    let sol = &solver.solution;
    if !matches!(sol.status, SolverStatus::Solved | SolverStatus::AlmostSolved) {
        return unchanged;
    }
    let points: Vec<[f32; 2]> = (0..n).map(|k| [sol.x[k] as f32, sol.x[n + k] as f32]).collect();
    if !segments_clear(grid, &points, r_in, waypoints) {
        return unchanged;
    }
    SmoothPath { points, smoothed: true, iterations: sol.iterations }
}

/// Whether every segment keeps clearance ≥ r_in (or no worse than its waypoints had,
/// for a path that starts or ends inside the inflation), sampled at half the resolution.
fn segments_clear(grid: &CostGrid, points: &[[f32; 2]], r_in: f32, reference: &[[f32; 2]]) -> bool {
    let step = grid.config.resolution * 0.5;
    points.windows(2).zip(reference.windows(2)).all(|(seg, refseg)| {
        let need = r_in.min(grid.exact_distance(refseg[0][0], refseg[0][1])).min(grid.exact_distance(refseg[1][0], refseg[1][1])) - 1e-3;
        let len = (seg[1][0] - seg[0][0]).hypot(seg[1][1] - seg[0][1]);
        let k = (len / step).ceil().max(1.0) as usize;
        (0..=k).all(|j| {
            let t = j as f32 / k as f32;
            let x = seg[0][0] + t * (seg[1][0] - seg[0][0]);
            let y = seg[0][1] + t * (seg[1][1] - seg[0][1]);
            grid.exact_distance(x, y) >= need
        })
    })
}

/// Σ ‖p_{i−1} − 2pᵢ + p_{i+1}‖², the roughness the QP minimises.
pub fn roughness(points: &[[f32; 2]]) -> f64 {
    points
        .windows(3)
        .map(|w| {
            let dx = (w[0][0] - 2.0 * w[1][0] + w[2][0]) as f64;
            let dy = (w[0][1] - 2.0 * w[1][1] + w[2][1]) as f64;
            dx * dx + dy * dy
        })
        .sum()
}
