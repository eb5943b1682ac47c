//! Global search: A* returns Dijkstra's optimal cost on random grids, and both
//! paths are valid 8-connected walks whose edge costs add up to the reported cost.

use navrl::planner::grid::{INSCRIBED, LETHAL};
use navrl::planner::search::{traversal_cost, Algorithm, CostView, Search};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64;

fn path_cost(view: &CostView<'_>, cells: &[(usize, usize)]) -> f64 {
    cells
        .windows(2)
        .map(|w| {
            let (dc, dr) = (w[0].0.abs_diff(w[1].0), w[0].1.abs_diff(w[1].1));
            assert!(dc <= 1 && dr <= 1 && dc + dr > 0, "not 8-connected: {w:?}");
            let c = view.costs[w[1].1 * view.width + w[1].0];
            let step = if dc + dr == 2 { std::f64::consts::SQRT_2 } else { 1.0 };
            step * traversal_cost(c).expect("path enters a blocked cell")
        })
        .sum()
}

#[test]
fn astar_matches_dijkstra_on_random_grids() {
    let mut rng = Pcg64::seed_from_u64(7);
    let mut search = Search::new();
    let mut solved = 0;
    for trial in 0..200 {
        let (w, h) = (rng.random_range(5..40), rng.random_range(5..40));
        let block = rng.random_range(0.0..0.35);
        let costs: Vec<u8> = (0..w * h)
            .map(|_| {
                if rng.random_bool(block) {
                    if rng.random_bool(0.5) {
                        LETHAL
                    } else {
                        INSCRIBED
                    }
                } else if rng.random_bool(0.3) {
                    rng.random_range(1..INSCRIBED)
                } else {
                    0
                }
            })
            .collect();
        let view = CostView { width: w, height: h, costs: &costs };
        let start = (rng.random_range(0..w), rng.random_range(0..h));
        let goal = (rng.random_range(0..w), rng.random_range(0..h));
        let d = search.plan(view, start, goal, Algorithm::Dijkstra);
        let a = search.plan(view, start, goal, Algorithm::AStar);
        match (d, a) {
            (None, None) => {}
            (Some(d), Some(a)) => {
                solved += 1;
                assert!((d.cost - a.cost).abs() < 1e-6 * d.cost.max(1.0), "trial {trial}: {} vs {}", d.cost, a.cost);
                assert!(a.expanded <= d.expanded, "trial {trial}: A* expanded more than Dijkstra");
                for p in [&d, &a] {
                    assert_eq!(p.cells.first(), Some(&start));
                    assert_eq!(p.cells.last(), Some(&goal));
                    assert!((path_cost(&view, &p.cells) - p.cost).abs() < 1e-6 * p.cost.max(1.0));
                }
            }
            (d, a) => panic!("trial {trial}: reachability differs: dijkstra {:?} astar {:?}", d.is_some(), a.is_some()),
        }
    }
    assert!(solved > 50, "too few solvable trials ({solved}) to mean anything");
}
