//! Global planning on the 8-connected cost grid: Dijkstra and A*.
//!
//! The edge cost follows ROS's `global_planner` (turtlebot_navigation
//! `global_planner_params.yaml`: neutral_cost 50, cost_factor 3.0, lethal_cost
//! 253): entering a cell of costmap cost c costs
//! `step · min(50 + 3·c, 252)`, with step = 1 for a side move and √2 for a
//! diagonal one, and cells of cost ≥ [`INSCRIBED`] are not entered. A
//! diagonal move is allowed only when both side cells it passes between are
//! enterable, so paths never cut an obstacle's corner.
//!
//! A* uses the octile distance × the neutral cost as heuristic: every step
//! costs at least 50 × its length, so it is admissible and consistent, and A*
//! returns a path of the same (optimal) cost as Dijkstra.

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use super::grid::{Cell, INSCRIBED, LETHAL};

/// Cost of entering a free cell of cost 0 (ROS `neutral_cost`).
pub const NEUTRAL_COST: f64 = 50.0;
/// Multiplier of the costmap cost (ROS `cost_factor`).
pub const COST_FACTOR: f64 = 3.0;
/// Cap of a cell's traversal cost (ROS `lethal_cost − 1`).
pub const MAX_TRAVERSAL: f64 = 252.0;

/// The cost of entering a cell of costmap cost `c`, or `None` if it cannot be entered.
pub fn traversal_cost(c: u8) -> Option<f64> {
    (c < INSCRIBED).then(|| (NEUTRAL_COST + COST_FACTOR * c as f64).min(MAX_TRAVERSAL))
}

/// A read-only view of a cost grid: `costs` row-major `[height, width]`.
#[derive(Debug, Clone, Copy)]
pub struct CostView<'a> {
    /// Columns.
    pub width: usize,
    /// Rows.
    pub height: usize,
    /// Costmap costs (0–254).
    pub costs: &'a [u8],
}

/// Which search to run.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Algorithm {
    /// Uniform-cost search (ROS `use_dijkstra: true`).
    Dijkstra,
    /// A* with the octile heuristic.
    AStar,
}

/// A planned path on the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct GridPath {
    /// Cells from start to goal, both included.
    pub cells: Vec<Cell>,
    /// Total edge cost (see the module doc).
    pub cost: f64,
    /// Cells taken off the open list (a measure of the search's work).
    pub expanded: usize,
}

#[derive(Clone, Copy, PartialEq)]
struct Node {
    f: f64,
    index: u32,
}

impl Eq for Node {}

impl Ord for Node {
    // Min-heap on f, ties broken by index for determinism.
    fn cmp(&self, other: &Self) -> Ordering {
        other.f.total_cmp(&self.f).then_with(|| other.index.cmp(&self.index))
    }
}

impl PartialOrd for Node {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

const NEIGHBOURS: [(i32, i32); 8] = [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)];

/// The in-grid 8-neighbours of cell `i` of a `w`×`h` grid, shared by the path
/// search and the distance field: (index into [`NEIGHBOURS`], column, row, cell).
/// Indices below 4 are the straight moves.
fn neighbours(i: usize, w: usize, h: usize) -> impl Iterator<Item = (usize, i32, i32, usize)> {
    let (c, r) = ((i % w) as i32, (i / w) as i32);
    NEIGHBOURS.iter().enumerate().filter_map(move |(k, &(dc, dr))| {
        let (nc, nr) = (c + dc, r + dr);
        (nc >= 0 && nr >= 0 && nc < w as i32 && nr < h as i32).then(|| (k, nc, nr, nr as usize * w + nc as usize))
    })
}

/// Reusable search buffers: after the first search on a grid size, planning allocates
/// only the returned path.
#[derive(Debug, Default)]
pub struct Search {
    g: Vec<f64>,
    parent: Vec<u32>,
    stamp: Vec<u32>,
    closed: Vec<u32>,
    generation: u32,
    heap: BinaryHeap<Node>,
}

impl std::fmt::Debug for Node {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Node({}, {})", self.index, self.f)
    }
}

impl Search {
    /// Empty buffers.
    pub fn new() -> Search {
        Search::default()
    }

    fn prepare(&mut self, n: usize) {
        if self.g.len() != n {
            self.g = vec![0.0; n];
            self.parent = vec![u32::MAX; n];
            self.stamp = vec![0; n];
            self.closed = vec![0; n];
            self.generation = 0;
        }
        self.generation = self.generation.wrapping_add(1);
        if self.generation == 0 {
            self.stamp.fill(0);
            self.closed.fill(0);
            self.generation = 1;
        }
        self.heap.clear();
    }

    /// The cost-optimal path from `start` to `goal`, or `None` when the goal is
    /// unreachable. The start cell may itself be non-enterable (a robot starting
    /// inside the inflation); the goal must be enterable.
    pub fn plan(&mut self, view: CostView<'_>, start: Cell, goal: Cell, algorithm: Algorithm) -> Option<GridPath> {
        let (w, h) = (view.width, view.height);
        if start.0 >= w || start.1 >= h || goal.0 >= w || goal.1 >= h || view.costs.len() != w * h {
            return None;
        }
        traversal_cost(view.costs[goal.1 * w + goal.0])?;
        self.prepare(w * h);
        let gen = self.generation;
        let s = (start.1 * w + start.0) as u32;
        let t = goal.1 * w + goal.0;
        let heuristic = |i: usize| -> f64 {
            if algorithm == Algorithm::Dijkstra {
                return 0.0;
            }
            let dx = (i % w).abs_diff(goal.0) as f64;
            let dy = (i / w).abs_diff(goal.1) as f64;
            NEUTRAL_COST * (dx.max(dy) + (std::f64::consts::SQRT_2 - 1.0) * dx.min(dy))
        };
        self.g[s as usize] = 0.0;
        self.stamp[s as usize] = gen;
        self.parent[s as usize] = u32::MAX;
        self.heap.push(Node { f: heuristic(s as usize), index: s });
        let mut expanded = 0;
        while let Some(Node { index, .. }) = self.heap.pop() {
            let i = index as usize;
            if self.closed[i] == gen {
                continue;
            }
            self.closed[i] = gen;
            expanded += 1;
            if i == t {
                return Some(self.trace(w, i, expanded));
            }
            let (c, r) = ((i % w) as i32, (i / w) as i32);
            for (k, nc, nr, j) in neighbours(i, w, h) {
                let Some(enter) = traversal_cost(view.costs[j]) else { continue };
                let step = if k < 4 {
                    1.0
                } else {
                    // No corner cutting: both side cells must be enterable.
                    let side_a = r as usize * w + nc as usize;
                    let side_b = nr as usize * w + c as usize;
                    if view.costs[side_a] >= INSCRIBED || view.costs[side_b] >= INSCRIBED {
                        continue;
                    }
                    std::f64::consts::SQRT_2
                };
                let g = self.g[i] + step * enter;
                if self.closed[j] != gen && (self.stamp[j] != gen || g < self.g[j]) {
                    self.stamp[j] = gen;
                    self.g[j] = g;
                    self.parent[j] = index;
                    self.heap.push(Node { f: g + heuristic(j), index: j as u32 });
                }
            }
        }
        None
    }

    fn trace(&self, w: usize, goal: usize, expanded: usize) -> GridPath {
        let mut cells = Vec::new();
        let mut i = goal as u32;
        while i != u32::MAX {
            cells.push((i as usize % w, i as usize / w));
            i = self.parent[i as usize];
        }
        cells.reverse();
        GridPath { cells, cost: self.g[goal], expanded }
    }
}

/// Geodesic distance (m) to every cell from the best of `sources`, each a cell and the
/// value (m) it starts with: out(x) = min over sources s of (offset(s) + geodesic(s, x)).
/// The walk goes through cells that are not [`LETHAL`]; cells of cost ≥ [`INSCRIBED`]
/// count `inscribed_penalty` times their length, so that the field leads out of the
/// inflation but not through it. Unreachable cells get `f32::INFINITY`. `out` is
/// `[height, width]`; `heap` is scratch, reused between calls. When `labels` is given
/// (`[height, width]`), each reached cell gets the index into `sources` of the source
/// its value comes from (`u32::MAX` when unreached).
pub fn distance_field(
    view: CostView<'_>,
    resolution: f32,
    sources: &[(Cell, f32)],
    inscribed_penalty: f32,
    out: &mut [f32],
    mut labels: Option<&mut [u32]>,
    heap: &mut BinaryHeap<(std::cmp::Reverse<u64>, u32)>,
) {
    let (w, h) = (view.width, view.height);
    out.fill(f32::INFINITY);
    if let Some(l) = labels.as_deref_mut() {
        l.fill(u32::MAX);
    }
    heap.clear();
    // Distances are kept as fixed-point integers (µm) so the heap order is exact.
    let scale = 1e6_f64 * resolution as f64;
    for (k, &((c, r), offset)) in sources.iter().enumerate() {
        if c < w && r < h {
            let key = (offset.max(0.0) as f64 * 1e6).round() as u64;
            let i = r * w + c;
            let value = (key as f64 / 1e6) as f32;
            if value < out[i] {
                out[i] = value;
                if let Some(l) = labels.as_deref_mut() {
                    l[i] = k as u32;
                }
                heap.push((std::cmp::Reverse(key), i as u32));
            }
        }
    }
    while let Some((std::cmp::Reverse(d), index)) = heap.pop() {
        let i = index as usize;
        let d_m = (d as f64 / 1e6) as f32;
        if d_m > out[i] {
            continue;
        }
        for (k, _, _, j) in neighbours(i, w, h) {
            let cost = view.costs[j];
            if cost == LETHAL {
                continue;
            }
            let mut step = if k < 4 { 1.0 } else { std::f64::consts::SQRT_2 };
            if cost >= INSCRIBED {
                step *= inscribed_penalty as f64;
            }
            let nd = d + (step * scale).round() as u64;
            let nd_m = (nd as f64 / 1e6) as f32;
            if nd_m < out[j] {
                out[j] = nd_m;
                if let Some(l) = labels.as_deref_mut() {
                    l[j] = l[i];
                }
                heap.push((std::cmp::Reverse(nd), j as u32));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn view(w: usize, h: usize, costs: &[u8]) -> CostView<'_> {
        CostView { width: w, height: h, costs }
    }

    #[test]
    fn straight_and_diagonal_costs() {
        let costs = vec![0u8; 25];
        let mut s = Search::new();
        for algo in [Algorithm::Dijkstra, Algorithm::AStar] {
            let p = s.plan(view(5, 5, &costs), (0, 0), (4, 0), algo).unwrap();
            assert_eq!(p.cells.len(), 5);
            assert!((p.cost - 4.0 * NEUTRAL_COST).abs() < 1e-9);
            let p = s.plan(view(5, 5, &costs), (0, 0), (4, 4), algo).unwrap();
            assert_eq!(p.cells, (0..5).map(|i| (i, i)).collect::<Vec<_>>());
            assert!((p.cost - 4.0 * std::f64::consts::SQRT_2 * NEUTRAL_COST).abs() < 1e-9);
        }
    }

    #[test]
    fn unreachable_goal_is_none() {
        // A wall across column 2.
        let mut costs = vec![0u8; 25];
        for r in 0..5 {
            costs[r * 5 + 2] = LETHAL;
        }
        assert!(Search::new().plan(view(5, 5, &costs), (0, 2), (4, 2), Algorithm::AStar).is_none());
        assert!(Search::new().plan(view(5, 5, &costs), (0, 2), (2, 2), Algorithm::Dijkstra).is_none());
    }

    #[test]
    fn avoids_costly_cells_when_cheaper() {
        // 3 rows; the middle row's centre cell costs 100 (traversal 252 > 50·(2√2 − 2)+50).
        // Going straight through costs 50+252+50+50 = 402; detour over the top row:
        // √2·50 + 50 + √2·50 + 50 = 241.4, cheaper, so the optimal path leaves the row.
        let mut costs = vec![0u8; 15];
        costs[5 + 2] = 100;
        let p = Search::new().plan(view(5, 3, &costs), (0, 1), (4, 1), Algorithm::Dijkstra).unwrap();
        assert!(!p.cells.contains(&(2, 1)));
        assert!((p.cost - (2.0 * std::f64::consts::SQRT_2 * 50.0 + 100.0)).abs() < 1e-9, "{}", p.cost);
    }

    #[test]
    fn no_corner_cutting() {
        // Blocked cell at (1,0): the diagonal (0,0)->(1,1) is not allowed.
        let mut costs = vec![0u8; 4];
        costs[1] = LETHAL;
        let p = Search::new().plan(view(2, 2, &costs), (0, 0), (1, 1), Algorithm::Dijkstra).unwrap();
        assert_eq!(p.cells, vec![(0, 0), (0, 1), (1, 1)]);
        assert!((p.cost - 100.0).abs() < 1e-9);
    }

    #[test]
    fn maze_known_optimum() {
        // 0 = free, # = wall. The only route snakes through the gaps.
        let rows = ["..#...", "..#.#.", "....#.", "####..", "......"];
        let (w, h) = (6, rows.len());
        let mut costs = vec![0u8; w * h];
        for (r, line) in rows.iter().enumerate() {
            for (c, ch) in line.chars().enumerate() {
                if ch == '#' {
                    costs[r * w + c] = LETHAL;
                }
            }
        }
        let p = Search::new().plan(view(w, h, &costs), (0, 0), (0, 4), Algorithm::AStar).unwrap();
        let d = Search::new().plan(view(w, h, &costs), (0, 0), (0, 4), Algorithm::Dijkstra).unwrap();
        assert!((p.cost - d.cost).abs() < 1e-9);
        // By hand (cells are (column, row), row 0 is the first string): (0,0)↗(1,1), then side moves
        // (1,2) (2,2) (3,2) (3,1) (3,0) (4,0) (5,0) (5,1) (5,2) (5,3), then ↙(4,4) and four side
        // moves to (0,4). Every tempting diagonal ((1,1)→(2,2), (2,2)→(3,1), (3,1)→(4,0),
        // (4,0)→(5,1), (3,2)→(4,3)) would cut a wall corner. Total: 2 diagonals + 14 sides.
        let expected = (2.0 * std::f64::consts::SQRT_2 + 14.0) * NEUTRAL_COST;
        assert!((p.cost - expected).abs() < 1e-9, "{} vs {}", p.cost, expected);
        assert_eq!(p.cells.first(), Some(&(0, 0)));
        assert_eq!(p.cells.last(), Some(&(0, 4)));
    }

    #[test]
    fn distance_field_is_geodesic() {
        let mut costs = vec![0u8; 9];
        costs[4] = LETHAL; // centre blocked
        let mut out = vec![0.0; 9];
        let mut heap = BinaryHeap::new();
        let mut labels = vec![0; 9];
        distance_field(view(3, 3, &costs), 0.1, &[((0, 0), 0.0), ((2, 2), 5.0)], 10.0, &mut out, Some(&mut labels), &mut heap);
        assert_eq!(labels[1], 0);
        assert_eq!(labels[4], u32::MAX);
        assert_eq!(out[0], 0.0);
        assert!(out[4].is_infinite());
        assert!((out[2] - 0.2).abs() < 1e-6);
        // (2,2) around the blocked centre: (0,0)→(1,0)↗(2,1)→(2,2) = 0.1·(2 + √2).
        assert!((out[8] - 0.1 * (2.0 + std::f32::consts::SQRT_2)).abs() < 1e-5, "{}", out[8]);
    }
}
