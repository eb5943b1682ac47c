//! Results tables in the paper's form (agent, collision % or goal %, average
//! steps), one per evaluation world, with the paper's numbers beside navrl's.
//!
//! Evaluations of the same agent on the same world (one per training seed)
//! are one row: the interquartile mean over seeds with a seeded 95 %
//! bootstrap interval, so that a table never rests on one lucky seed.

use super::data::Eval;
use super::stats::{bootstrap_iqm_ci, iqm};

/// One result the paper reports (Quiñones-Ramírez et al. 2023, its evaluation tables).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PaperResult {
    /// navrl world name.
    pub world: &'static str,
    /// navrl config name of the agent.
    pub agent: &'static str,
    /// The paper's label.
    pub paper_name: &'static str,
    /// Collision % (obstacle worlds) or goal-reached % (navigation worlds).
    pub pct: f64,
    /// Average steps.
    pub avg_steps: f64,
}

/// The paper's evaluation tables. "Navigation, same conditions" is
/// `navigation_same` (the training world with collisions turned off, as the paper
/// evaluated); "different initial conditions" is `navigation_eval`.
pub const PAPER: [PaperResult; 12] = [
    PaperResult { world: "obstacles_eval", agent: "simple_rainbow", paper_name: "SimpleRainbow", pct: 43.16, avg_steps: 69.0 },
    PaperResult { world: "obstacles_eval", agent: "simple_rainbow_l", paper_name: "SimpleRainbowL", pct: 41.83, avg_steps: 71.0 },
    PaperResult { world: "obstacles_eval", agent: "behaviour_rainbow", paper_name: "BehaviourRainbow", pct: 74.83, avg_steps: 45.0 },
    PaperResult { world: "obstacles_eval", agent: "behaviour_rainbow_l", paper_name: "BehaviourRainbowL", pct: 70.5, avg_steps: 47.0 },
    PaperResult { world: "circuit", agent: "simple_rainbow", paper_name: "SimpleRainbow", pct: 72.5, avg_steps: 109.0 },
    PaperResult { world: "circuit", agent: "simple_rainbow_l", paper_name: "SimpleRainbowL", pct: 48.0, avg_steps: 150.0 },
    PaperResult { world: "circuit", agent: "behaviour_rainbow", paper_name: "BehaviourRainbow", pct: 82.25, avg_steps: 115.0 },
    PaperResult { world: "circuit", agent: "behaviour_rainbow_l", paper_name: "BehaviourRainbowL", pct: 58.25, avg_steps: 146.0 },
    PaperResult { world: "navigation_same", agent: "negative_rainbow", paper_name: "NegativeRainbow", pct: 96.9, avg_steps: 79.0 },
    PaperResult { world: "navigation_same", agent: "positive_rainbow", paper_name: "PositiveRainbow", pct: 67.9, avg_steps: 173.0 },
    PaperResult { world: "navigation_eval", agent: "negative_rainbow", paper_name: "NegativeRainbow", pct: 35.5, avg_steps: 200.0 },
    PaperResult { world: "navigation_eval", agent: "positive_rainbow", paper_name: "PositiveRainbow", pct: 22.6, avg_steps: 228.0 },
];

/// The paper's result for `agent` on `world`, if it reported one.
///
/// A config derived from a paper agent by a `_suffix` (`simple_rainbow_reduced`,
/// `simple_rainbow_l_long`) is compared with that agent: the longest paper
/// name that the config starts with, followed by `_` or the end. The table
/// prints the paper's agent name beside the number, so the pairing is visible.
pub fn paper_result(world: &str, agent: &str) -> Option<&'static PaperResult> {
    PAPER
        .iter()
        .filter(|p| p.world == world)
        .filter(|p| agent.strip_prefix(p.agent).is_some_and(|rest| rest.is_empty() || rest.starts_with('_')))
        .max_by_key(|p| p.agent.len())
}

/// Which rate a world's table reports.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rate {
    /// Collision % (lower is better): obstacle-avoidance worlds.
    Collision,
    /// Goal-reached % (higher is better): navigation worlds.
    Goal,
}

impl Rate {
    /// The table heading.
    pub fn heading(self) -> &'static str {
        match self {
            Rate::Collision => "collision %",
            Rate::Goal => "goal reached %",
        }
    }

    /// The rate of an evaluation.
    pub fn of(self, e: &Eval) -> f64 {
        match self {
            Rate::Collision => e.collision_pct,
            Rate::Goal => e.goal_pct,
        }
    }

    /// The 95 % Wilson interval of the rate over an evaluation's episodes, if recorded.
    pub fn ci_of(self, e: &Eval) -> Option<[f64; 2]> {
        match self {
            Rate::Collision => e.collision_ci95,
            Rate::Goal => e.goal_ci95,
        }
    }

    /// The rate of a per-start row.
    pub fn of_start(self, r: &super::data::StartRow) -> f64 {
        match self {
            Rate::Collision => r.collision_pct,
            Rate::Goal => r.goal_pct,
        }
    }
}

/// The rate a world's table shows: the paper's choice for its worlds, else
/// goal % for worlds with goals (their evaluations carry an SPL), else collision %.
pub fn rate_for(world: &str, evals: &[&Eval]) -> Rate {
    match world {
        "obstacles_eval" | "circuit" | "obstacles" => Rate::Collision,
        "navigation" | "navigation_eval" | "navigation_same" => Rate::Goal,
        _ if evals.iter().any(|e| e.spl.is_some()) => Rate::Goal,
        _ => Rate::Collision,
    }
}

/// An aggregate over the seeds of one agent: IQM and, for n ≥ 2, the 95 % CI.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Aggregate {
    /// Interquartile mean (the value itself for one seed).
    pub iqm: f64,
    /// 95 % bootstrap interval.
    pub ci: Option<(f64, f64)>,
    /// Number of evaluations.
    pub n: usize,
}

impl Aggregate {
    /// IQM and bootstrap CI of `values`.
    pub fn of(values: &[f64], resamples: usize, seed: u64) -> Option<Aggregate> {
        Some(Aggregate { iqm: iqm(values)?, ci: bootstrap_iqm_ci(values, resamples, seed), n: values.len() })
    }

    /// "43.2" or "43.2 [40.1, 45.0]" with `decimals` places.
    pub fn cell(&self, decimals: usize) -> String {
        match self.ci {
            Some((lo, hi)) => format!("{:.d$} [{:.d$}, {:.d$}]", self.iqm, lo, hi, d = decimals),
            None => format!("{:.d$}", self.iqm, d = decimals),
        }
    }
}

/// One row of a results table.
#[derive(Debug, Clone)]
pub struct TableRow {
    /// Agent name (config name, or `baseline`).
    pub agent: String,
    /// Whether this is the classical baseline.
    pub baseline: bool,
    /// The world's rate over the agent's evaluations.
    pub rate: Aggregate,
    /// Average steps.
    pub steps: Aggregate,
    /// The other rate, timeout %, path length and SPL (IQM over seeds).
    pub extra: Extra,
    /// The paper's numbers.
    pub paper: Option<&'static PaperResult>,
    /// The rate on the layouts the agent trained on (`navrl eval --layouts training`), if evaluated.
    pub training: Option<Aggregate>,
}

impl TableRow {
    /// The generalisation gap: the training-layout rate minus this (unseen) rate, IQMs over seeds.
    pub fn gap(&self) -> Option<f64> {
        self.training.map(|t| t.iqm - self.rate.iqm)
    }
}

/// Metrics beside the paper's two, IQM over seeds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extra {
    /// Collision %.
    pub collision_pct: Option<f64>,
    /// Goal %.
    pub goal_pct: Option<f64>,
    /// Timeout %.
    pub timeout_pct: Option<f64>,
    /// Mean path length, m.
    pub path_m: Option<f64>,
    /// SPL.
    pub spl: Option<f64>,
}

/// A world's table.
#[derive(Debug, Clone)]
pub struct WorldTable {
    /// The world.
    pub world: String,
    /// Which rate it shows.
    pub rate: Rate,
    /// Rows, in order of first appearance of each agent.
    pub rows: Vec<TableRow>,
}

fn iqm_of(evals: &[&Eval], f: impl Fn(&Eval) -> Option<f64>) -> Option<f64> {
    let v: Vec<f64> = evals.iter().filter_map(|e| f(e)).collect();
    iqm(&v)
}

/// Builds one table per world, in order of first appearance.
pub fn build_tables(evals: &[Eval], resamples: usize, seed: u64) -> Vec<WorldTable> {
    let mut worlds: Vec<&str> = Vec::new();
    for e in evals {
        if !worlds.contains(&e.world.as_str()) {
            worlds.push(&e.world);
        }
    }
    worlds
        .into_iter()
        .map(|world| {
            let all: Vec<&Eval> = evals.iter().filter(|e| e.world == world).collect();
            let rate = rate_for(world, &all);
            // Evaluations on the agent's own training layouts are the gap column of its row (or a
            // row of their own, labelled so, when the agent has no evaluation on the suite).
            let label_of = |e: &Eval| {
                let unseen = all.iter().any(|u| !u.on_training_layouts() && u.label() == e.label());
                if e.on_training_layouts() && !unseen {
                    format!("{} (training layouts)", e.label())
                } else {
                    e.label()
                }
            };
            let here: Vec<&Eval> = all.iter().copied().filter(|e| !e.on_training_layouts() || label_of(e) != e.label()).collect();
            // A row per agent and act mode: greedy and noisy evaluations of one agent are different policies.
            let mut labels: Vec<String> = Vec::new();
            for e in &here {
                if !labels.contains(&label_of(e)) {
                    labels.push(label_of(e));
                }
            }
            let rows = labels
                .into_iter()
                .map(|label| {
                    let mine: Vec<&Eval> = here.iter().copied().filter(|e| label_of(e) == label).collect();
                    let seen: Vec<&Eval> = all.iter().copied().filter(|e| e.on_training_layouts() && e.label() == label).collect();
                    let mut training = Aggregate::of(&seen.iter().map(|e| rate.of(e)).collect::<Vec<_>>(), resamples, seed);
                    if let (Some(t), [one]) = (training.as_mut(), seen.as_slice()) {
                        t.ci = rate.ci_of(one).map(|c| (c[0], c[1]));
                    }
                    let agent = mine[0].agent.as_str();
                    let rates: Vec<f64> = mine.iter().map(|e| rate.of(e)).collect();
                    let steps: Vec<f64> = mine.iter().map(|e| e.avg_steps).collect();
                    let mut rate_agg = Aggregate::of(&rates, resamples, seed).expect("at least one evaluation per agent");
                    if mine.len() == 1 {
                        // One evaluation: the interval is Wilson's over its episodes.
                        rate_agg.ci = rate.ci_of(mine[0]).map(|c| (c[0], c[1]));
                    }
                    TableRow {
                        agent: label.clone(),
                        baseline: mine.iter().any(|e| e.is_baseline()),
                        rate: rate_agg,
                        steps: Aggregate::of(&steps, resamples, seed).expect("at least one evaluation per agent"),
                        extra: Extra {
                            collision_pct: iqm_of(&mine, |e| Some(e.collision_pct)),
                            goal_pct: iqm_of(&mine, |e| Some(e.goal_pct)),
                            timeout_pct: iqm_of(&mine, |e| e.timeout_pct),
                            path_m: iqm_of(&mine, |e| e.avg_path_length_m),
                            spl: iqm_of(&mine, |e| e.spl),
                        },
                        paper: paper_result(world, agent),
                        training,
                    }
                })
                .collect();
            WorldTable { world: world.to_string(), rate, rows }
        })
        .collect()
}

fn opt(v: Option<f64>, d: usize) -> String {
    v.map_or("–".into(), |v| format!("{v:.d$}"))
}

impl WorldTable {
    /// The table as Markdown: the paper's form first, then the other metrics.
    pub fn markdown(&self) -> String {
        let h = self.rate.heading();
        let gaps = self.rows.iter().any(|r| r.training.is_some());
        let (gap_head, gap_rule) =
            if gaps { (format!(" training layouts {h} | generalisation gap |"), "---:|---:|") } else { (String::new(), "") };
        let mut s = format!(
            "| agent | evaluations | navrl {h} | interval | navrl average steps | paper {h} | paper average steps |{gap_head}\n|---|---:|---:|---|---:|---:|---:|{gap_rule}\n"
        );
        for r in &self.rows {
            let name = if r.baseline { format!("{} (Dijkstra/A* + DWA)", r.agent) } else { r.agent.clone() };
            let (pp, ps) = match r.paper {
                Some(p) => (format!("{:.2} ({})", p.pct, p.paper_name), format!("{:.0}", p.avg_steps)),
                None => ("–".into(), "–".into()),
            };
            let interval = match (r.rate.n, r.rate.ci) {
                (_, None) => "–",
                (1, Some(_)) => "95 % Wilson, over episodes",
                _ => "95 % bootstrap of the IQM, over seeds",
            };
            let gap = match (gaps, r.training, r.gap()) {
                (false, ..) => String::new(),
                (true, Some(t), Some(g)) => format!(" {} | {g:+.2} |", t.cell(2)),
                (true, ..) => " – | – |".into(),
            };
            s += &format!("| {name} | {} | {} | {interval} | {} | {pp} | {ps} |{gap}\n", r.rate.n, r.rate.cell(2), r.steps.cell(1));
        }
        if gaps {
            s += "\nGeneralisation gap: the rate on the layouts the agent trained on (`navrl eval --layouts training`) \
                  minus the rate on the suite's unseen layouts, IQMs over the same seeds.\n";
        }
        s += "\n| agent | collision % | goal % | timeout % | path length (m) | SPL |\n|---|---:|---:|---:|---:|---:|\n";
        for r in &self.rows {
            let e = &r.extra;
            s += &format!(
                "| {} | {} | {} | {} | {} | {} |\n",
                r.agent,
                opt(e.collision_pct, 2),
                opt(e.goal_pct, 2),
                opt(e.timeout_pct, 2),
                opt(e.path_m, 2),
                opt(e.spl, 3)
            );
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_numbers_match_configs_and_their_variants() {
        let name = |w: &str, a: &str| paper_result(w, a).map(|p| p.paper_name);
        assert_eq!(name("obstacles_eval", "simple_rainbow"), Some("SimpleRainbow"));
        assert_eq!(name("obstacles_eval", "simple_rainbow_l"), Some("SimpleRainbowL"));
        assert_eq!(name("obstacles_eval", "simple_rainbow_reduced"), Some("SimpleRainbow"));
        assert_eq!(name("obstacles_eval", "simple_rainbow_l_reduced"), Some("SimpleRainbowL"));
        assert_eq!(name("obstacles_eval", "simple_rainbowish"), None);
        assert_eq!(name("obstacles_eval", "simple_d3qn"), None); // the paper evaluated Rainbow agents only
        assert_eq!(name("circuit", "simple_rainbow_l").map(|_| paper_result("circuit", "simple_rainbow_l").unwrap().pct), Some(48.0));
        assert_eq!(paper_result("navigation_eval", "negative_rainbow").unwrap().avg_steps, 200.0);
    }

    #[test]
    fn one_evaluation_shows_wilson_and_several_the_bootstrap() {
        let mut a: Eval = serde_json::from_str(
            r#"{"agent":"simple_rainbow","policy":"rainbow","world":"obstacles_eval","episodes":600,"collision_pct":41.83,"goal_pct":0,"avg_steps":70,"collision_ci95":[37.95,45.85],"goal_ci95":[0,0.6],"act":"greedy"}"#,
        )
        .unwrap();
        let t = &build_tables(std::slice::from_ref(&a), 200, 0)[0];
        assert_eq!(t.rows[0].rate.ci, Some((37.95, 45.85)));
        assert!(t.markdown().contains("41.83 [37.95, 45.85] | 95 % Wilson, over episodes"), "{}", t.markdown());
        let mut b = a.clone();
        b.collision_pct = 50.0;
        let t = &build_tables(&[a.clone(), b], 200, 0)[0];
        assert!(t.markdown().contains("95 % bootstrap of the IQM, over seeds"));
        // A noisy evaluation of the same agent is its own row.
        a.act = Some("noisy".into());
        let g = a.clone();
        a.act = Some("greedy".into());
        let t = &build_tables(&[a.clone(), g], 200, 0)[0];
        assert_eq!(t.rows.len(), 2);
        assert_eq!(t.rows[1].agent, "simple_rainbow (noisy)");
        assert_eq!(t.rows[1].paper.map(|p| p.paper_name), Some("SimpleRainbow"));
        // A count on a front arc (navrl eval --collision-arc-deg) is its own row too.
        let mut arc = a.clone();
        arc.collision_arc_deg = Some(180.0);
        // And so is an ensemble of checkpoints (navrl eval --checkpoint A B C).
        let mut ensemble = a.clone();
        ensemble.ensemble = vec!["b".into(), "c".into()];
        // The same checkpoints voting are another policy, so another row.
        let mut vote = ensemble.clone();
        vote.ensemble_rule = Some("vote".into());
        let t = &build_tables(&[a, arc, ensemble, vote], 200, 0)[0];
        let labels: Vec<&str> = t.rows.iter().map(|r| r.agent.as_str()).collect();
        assert_eq!(
            labels,
            [
                "simple_rainbow",
                "simple_rainbow (collisions on a 180° arc)",
                "simple_rainbow (mean Q of 3 checkpoints)",
                "simple_rainbow (vote of 3 checkpoints)"
            ]
        );
    }

    #[test]
    fn training_layout_evaluations_are_the_gap_column_of_their_agents_row() {
        let eval = |agent: &str, pct: f64, layouts: &str| -> Eval {
            serde_json::from_str(&format!(
                r#"{{"agent":"{agent}","policy":"rainbow","world":"procedural_obstacles_test","episodes":600,"collision_pct":{pct},"goal_pct":0,"avg_steps":80,"collision_ci95":[{lo},{hi}],"act":"greedy","layouts":"{layouts}"}}"#,
                lo = pct - 3.0,
                hi = pct + 3.0
            ))
            .unwrap()
        };
        let evals = [
            eval("proc", 30.0, "suite"),
            eval("proc", 26.0, "suite"),
            eval("proc", 34.0, "suite"),
            eval("proc", 20.0, "training"),
            eval("proc", 22.0, "training"),
            eval("proc", 24.0, "training"),
            eval("fixed", 40.0, "suite"),
            eval("only_seen", 10.0, "training"),
        ];
        let t = &build_tables(&evals, 200, 0)[0];
        let labels: Vec<&str> = t.rows.iter().map(|r| r.agent.as_str()).collect();
        assert_eq!(labels, ["proc", "fixed", "only_seen (training layouts)"]);
        // IQM of three is their mean: training 22, unseen 30, gap -8.
        assert_eq!(t.rows[0].rate.iqm, 30.0);
        assert_eq!(t.rows[0].training.map(|a| (a.iqm, a.n)), Some((22.0, 3)));
        assert_eq!(t.rows[0].gap(), Some(-8.0));
        assert_eq!(t.rows[1].gap(), None);
        assert_eq!(t.rows[2].rate.iqm, 10.0);
        let md = t.markdown();
        assert!(md.contains("training layouts collision % | generalisation gap |"), "{md}");
        assert!(md.contains("| -8.00 |"), "{md}");
        assert!(md.contains("| fixed | 1 | 40.00 [37.00, 43.00] |"), "{md}");
        // No training-layout evaluation: no gap columns.
        let plain = &build_tables(&evals[..3], 200, 0)[0];
        assert!(!plain.markdown().contains("generalisation gap"));
    }

    #[test]
    fn aggregate_cells() {
        let a = Aggregate::of(&[40.0, 50.0, 45.0], 2000, 0).unwrap();
        assert_eq!((a.iqm, a.n), (45.0, 3));
        assert!(a.cell(2).starts_with("45.00 ["), "{}", a.cell(2));
        assert_eq!(Aggregate::of(&[70.0], 2000, 0).unwrap().cell(2), "70.00");
    }
}
