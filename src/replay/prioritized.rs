//! Prioritized replay (Schaul et al. 2016) over a u8 frame store with n-step targets.
//!
//! Layout: `lanes` contiguous rings of rows; a row holds one observation
//! frame (+ goal features) and, once the next observation of its episode has
//! arrived, the action taken there, its reward and whether the episode ended
//! after it. A row with an action is a *transition* and is sampleable; the
//! final row of an episode and the newest row of a running one are not.
//! Stacks and n-step windows are rebuilt from row indices at sampling time.

use rand::Rng;

use super::config::{ReplayConfig, MAX_STACK};
use super::frame_store::FrameStore;
use super::nstep::{n_step_target, NStepTarget, StepRecord};
use super::sum_tree::SumTree;
use crate::error::{Error, Result};

/// Row flag: first observation of an episode (stacks repeat it backwards).
pub(crate) const START: u8 = 1;
/// Row flag: an action was taken here and the next row is its successor.
pub(crate) const HAS_ACTION: u8 = 2;
/// Row flag: the episode terminated after this row's action.
pub(crate) const TERMINATED: u8 = 4;
/// Row flag: the episode was truncated after this row's action.
pub(crate) const TRUNCATED: u8 = 8;
/// Row flag: the row is in the sum tree (a transition whose stack is complete).
pub(crate) const ELIGIBLE: u8 = 16;

/// Write position of one lane.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub(crate) struct Lane {
    /// Lane-local position the next row is written to.
    pub head: usize,
    /// Rows written and not yet overwritten (≤ lane capacity).
    pub len: usize,
    /// Lane-local position of the current state's row (valid while `open`).
    pub last: usize,
    /// An episode is running in this lane: `push_step` is allowed.
    pub open: bool,
}

/// A sampled minibatch. Allocate once with [`SampledBatch::default`] and pass
/// it to every [`PrioritizedReplay::sample`]: the vectors are resized in place,
/// so after the first call sampling allocates nothing.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SampledBatch {
    /// Batch size B of the last sample.
    pub batch: usize,
    /// `[B]` replay slots, to pass back to [`PrioritizedReplay::update_priorities`].
    pub indices: Vec<usize>,
    /// `[B]` generation of each slot when sampled (stale updates are ignored).
    pub generations: Vec<u32>,
    /// `[B, stack, H, W]` state s_t, channel 0 the oldest frame, normalised depth.
    pub obs: Vec<f32>,
    /// `[B, goal_features]` goal features of s_t.
    pub goals: Vec<f32>,
    /// `[B]` action a_t.
    pub actions: Vec<usize>,
    /// `[B]` n-step return `Σ_{i<k} γ^i r_{t+i}`.
    pub returns: Vec<f32>,
    /// `[B]` bootstrap factor `γ^k` (k ≤ n steps), 0 when the window terminated.
    pub discounts: Vec<f32>,
    /// `[B, stack, H, W]` state s_{t+k} to bootstrap from.
    pub next_obs: Vec<f32>,
    /// `[B, goal_features]` goal features of s_{t+k}.
    pub next_goals: Vec<f32>,
    /// `[B]` importance weights `(N·P(i))^-β / max_batch`, in (0, 1].
    pub weights: Vec<f32>,
}

/// One transition as the buffer sees it (for inspection and tests).
#[derive(Debug, Clone, PartialEq)]
pub struct TransitionView {
    /// Slot index.
    pub index: usize,
    /// Action a_t.
    pub action: usize,
    /// n-step target assembled from the recorded steps.
    pub target: NStepTarget,
    /// Rows of the stack of s_t, oldest first.
    pub stack_rows: Vec<usize>,
    /// Rows of the stack of s_{t+k}, oldest first.
    pub next_stack_rows: Vec<usize>,
    /// Current generation of the slot.
    pub generation: u32,
}

/// Prioritized n-step replay buffer storing each depth frame once as u8.
///
/// Use: per lane (environment) call [`start_episode`](Self::start_episode)
/// with the first observation after a reset, then
/// [`push_step`](Self::push_step) after every env step with the action, its
/// reward, the new observation and the terminated/truncated flags. Sample
/// with [`sample`](Self::sample), learn, then feed the per-sample losses to
/// [`update_priorities`](Self::update_priorities).
///
/// ```
/// use navrl::replay::{PrioritizedReplay, ReplayConfig, SampledBatch, StepRecord};
/// use rand::SeedableRng;
/// let mut cfg = ReplayConfig::new(64, 2, 3, 3);
/// cfg.gamma = 0.5;
/// let mut replay = PrioritizedReplay::new(cfg).unwrap();
/// replay.start_episode(0, &[0.0; 6], &[]).unwrap();
/// for t in 0..5 {
///     replay.push_step(0, 1, StepRecord { reward: 1.0, terminated: false, truncated: t == 4 }, &[0.5; 6], &[]).unwrap();
/// }
/// assert_eq!(replay.len(), 5);
/// let mut batch = SampledBatch::default();
/// let mut rng = rand_pcg::Pcg64::seed_from_u64(0);
/// replay.sample(8, 0.4, &mut rng, &mut batch).unwrap();
/// assert!(batch.returns.iter().all(|&g| g == 1.75 || g == 1.5 || g == 1.0));
/// ```
#[derive(Debug, Clone, PartialEq)]
pub struct PrioritizedReplay {
    pub(crate) cfg: ReplayConfig,
    pub(crate) lane_cap: usize,
    pub(crate) store: FrameStore,
    pub(crate) flags: Vec<u8>,
    pub(crate) actions: Vec<u32>,
    pub(crate) rewards: Vec<f32>,
    pub(crate) generations: Vec<u32>,
    pub(crate) tree: SumTree,
    /// Largest tree value (priority^α) seen; new transitions enter with it.
    pub(crate) max_priority: f64,
    /// Number of sampleable transitions (the N of the IS weights).
    pub(crate) eligible: usize,
    pub(crate) lanes: Vec<Lane>,
}

impl PrioritizedReplay {
    /// An empty buffer; fails if `cfg` does not validate.
    pub fn new(cfg: ReplayConfig) -> Result<PrioritizedReplay> {
        cfg.validate()?;
        let rows = cfg.capacity;
        Ok(PrioritizedReplay {
            lane_cap: cfg.lane_capacity(),
            store: FrameStore::new(rows, cfg.frame_len(), cfg.goal_features),
            flags: vec![0; rows],
            actions: vec![0; rows],
            rewards: vec![0.0; rows],
            generations: vec![0; rows],
            tree: SumTree::new(rows),
            max_priority: 1.0,
            eligible: 0,
            lanes: vec![Lane::default(); cfg.lanes],
            cfg,
        })
    }

    /// The configuration.
    pub fn config(&self) -> &ReplayConfig {
        &self.cfg
    }

    /// Sampleable transitions currently stored (N of the IS weights).
    pub fn len(&self) -> usize {
        self.eligible
    }

    /// No transition can be sampled yet.
    pub fn is_empty(&self) -> bool {
        self.eligible == 0
    }

    /// Heap bytes of frames, goals, per-row metadata and the sum tree.
    pub fn memory_bytes(&self) -> usize {
        let rows = self.cfg.capacity;
        self.store.memory_bytes() + rows * (1 + 4 + 4 + 4) + 2 * rows.next_power_of_two() * 8
    }

    /// Current tree value (priority^α) of slot `index`; 0 for non-sampleable slots.
    pub fn priority(&self, index: usize) -> f64 {
        self.tree.get(index)
    }

    /// Largest tree value seen so far: the value a new transition enters with.
    pub fn max_priority(&self) -> f64 {
        self.max_priority
    }

    /// Sum of all tree values.
    pub fn total_priority(&self) -> f64 {
        self.tree.total()
    }

    /// Generation of slot `index`: bumped every time the slot is rewritten.
    pub fn generation(&self, index: usize) -> u32 {
        self.generations[index]
    }

    /// Begins an episode in `lane` with its first observation.
    ///
    /// `frame` is the newest normalised depth frame `[H, W]`; `goal` has
    /// `goal_features` values (empty for obstacle avoidance). If the lane's
    /// previous episode was never ended, its last transitions are treated as
    /// truncated there (they bootstrap from its last observation).
    pub fn start_episode(&mut self, lane: usize, frame: &[f32], goal: &[f32]) -> Result<()> {
        self.check_inputs("start_episode", lane, frame, goal)?;
        let pos = self.write_row(lane, frame, goal, START);
        let l = &mut self.lanes[lane];
        l.last = pos;
        l.open = true;
        Ok(())
    }

    /// Records one env step in `lane`: `action` taken in the current state,
    /// its outcome `step` (the reward, and whether the episode terminated —
    /// terminal state, no bootstrap — or was truncated — step limit,
    /// bootstrap) and the resulting observation (`next_frame` `[H, W]`,
    /// `next_goal`). The transition becomes sampleable at the current max
    /// priority.
    pub fn push_step(&mut self, lane: usize, action: usize, step: StepRecord, next_frame: &[f32], next_goal: &[f32]) -> Result<()> {
        let StepRecord { reward, terminated, truncated } = step;
        self.check_inputs("push_step", lane, next_frame, next_goal)?;
        if !self.lanes[lane].open {
            return Err(Error::Argument(format!(
                "replay push_step: lane {lane} has no running episode (call start_episode after a reset)"
            )));
        }
        if !reward.is_finite() {
            return Err(Error::NonFinite { what: format!("reward {reward} pushed to replay lane {lane}") });
        }
        let action32 = u32::try_from(action).map_err(|_| Error::Argument(format!("replay push_step: action {action} too large")))?;
        let t = lane * self.lane_cap + self.lanes[lane].last;
        let next = self.write_row(lane, next_frame, next_goal, 0);
        self.actions[t] = action32;
        self.rewards[t] = reward;
        let mut f = self.flags[t] | HAS_ACTION | ELIGIBLE;
        if terminated {
            f |= TERMINATED;
        } else if truncated {
            f |= TRUNCATED;
        }
        self.flags[t] = f;
        // New items enter at the max *tree* value: α is already in it.
        self.tree.set(t, self.max_priority);
        self.eligible += 1;
        let l = &mut self.lanes[lane];
        l.last = next;
        l.open = !(terminated || truncated);
        Ok(())
    }

    fn check_inputs(&self, op: &'static str, lane: usize, frame: &[f32], goal: &[f32]) -> Result<()> {
        if lane >= self.lanes.len() {
            return Err(Error::Argument(format!("replay {op}: lane {lane} out of range (lanes = {})", self.lanes.len())));
        }
        if frame.len() != self.store.frame_len() {
            return Err(Error::Shape {
                op,
                message: format!(
                    "frame has {} values, expected H*W = {}*{} = {}",
                    frame.len(),
                    self.cfg.frame_height,
                    self.cfg.frame_width,
                    self.store.frame_len()
                ),
            });
        }
        if goal.len() != self.cfg.goal_features {
            return Err(Error::Shape {
                op,
                message: format!("goal has {} values, expected goal_features = {}", goal.len(), self.cfg.goal_features),
            });
        }
        if let Some(g) = goal.iter().find(|g| !g.is_finite()) {
            return Err(Error::NonFinite { what: format!("goal feature {g} pushed to replay lane {lane}") });
        }
        Ok(())
    }

    /// Writes a row at the lane's head, dropping the oldest row when full.
    /// Returns the lane-local position written.
    fn write_row(&mut self, lane: usize, frame: &[f32], goal: &[f32], flags: u8) -> usize {
        let base = lane * self.lane_cap;
        let l = self.lanes[lane];
        let pos = l.head;
        if l.len == self.lane_cap {
            // Overwriting the oldest row: it leaves the tree, and rows just after
            // it whose stacks reached back into it are no longer complete.
            self.drop_row(base + pos);
            for j in 1..self.cfg.stack.min(l.len) {
                let r = base + (pos + j) % self.lane_cap;
                if self.flags[r] & START != 0 {
                    break;
                }
                self.drop_row(r);
            }
        } else {
            self.lanes[lane].len += 1;
        }
        let g = base + pos;
        self.store.write(g, frame, goal);
        self.flags[g] = flags;
        self.actions[g] = 0;
        self.rewards[g] = 0.0;
        self.generations[g] = self.generations[g].wrapping_add(1);
        self.lanes[lane].head = (pos + 1) % self.lane_cap;
        pos
    }

    /// Removes row `g` from sampling (keeps its data for stacks that still need it).
    fn drop_row(&mut self, g: usize) {
        if self.flags[g] & ELIGIBLE != 0 {
            self.flags[g] &= !ELIGIBLE;
            self.tree.set(g, 0.0);
            self.eligible -= 1;
        }
    }

    /// Fills `rows` (length `stack`) with the rows of the stack ending at slot `g`, oldest first.
    /// At an episode start the first row repeats; never crosses into another episode.
    fn stack_rows_into(&self, g: usize, rows: &mut [usize]) {
        let base = g - g % self.lane_cap;
        let mut cur = g - base;
        let s = rows.len();
        rows[s - 1] = g;
        for k in (0..s - 1).rev() {
            if self.flags[base + cur] & START == 0 {
                cur = (cur + self.lane_cap - 1) % self.lane_cap;
            }
            rows[k] = base + cur;
        }
    }

    /// The n-step target of slot `g` and the slot of s_{t+k}.
    fn n_step_of(&self, g: usize) -> (NStepTarget, usize) {
        let base = g - g % self.lane_cap;
        let start = g - base;
        let lane_cap = self.lane_cap;
        let steps = (0..lane_cap).map(|i| base + (start + i) % lane_cap).take_while(|&r| self.flags[r] & HAS_ACTION != 0).map(|r| {
            StepRecord { reward: self.rewards[r], terminated: self.flags[r] & TERMINATED != 0, truncated: self.flags[r] & TRUNCATED != 0 }
        });
        let target = n_step_target(steps, self.cfg.n_step, self.cfg.gamma);
        (target, base + (start + target.steps) % lane_cap)
    }

    /// Rebuilds the current observation stack of `lane` (`[stack, H, W]`,
    /// oldest first, from the quantised frames) and its goal features, so
    /// that acting can see exactly what learning will see. Fails if the lane
    /// has no running episode.
    pub fn latest_stack(&self, lane: usize, obs: &mut [f32], goal: &mut [f32]) -> Result<()> {
        let (s, hw) = (self.cfg.stack, self.store.frame_len());
        if lane >= self.lanes.len() || !self.lanes[lane].open {
            return Err(Error::Argument(format!("replay latest_stack: lane {lane} has no running episode")));
        }
        if obs.len() != s * hw || goal.len() != self.cfg.goal_features {
            return Err(Error::Shape {
                op: "replay latest_stack",
                message: format!("obs [{}] / goal [{}], expected [{}] / [{}]", obs.len(), goal.len(), s * hw, self.cfg.goal_features),
            });
        }
        let g = lane * self.lane_cap + self.lanes[lane].last;
        let mut rows = [0usize; MAX_STACK];
        self.stack_rows_into(g, &mut rows[..s]);
        for (k, &r) in rows[..s].iter().enumerate() {
            self.store.read_frame(r, &mut obs[k * hw..(k + 1) * hw]);
        }
        goal.copy_from_slice(self.store.goal(g));
        Ok(())
    }

    /// The transition stored in slot `index`, or `None` if it is not sampleable.
    pub fn transition(&self, index: usize) -> Option<TransitionView> {
        if index >= self.cfg.capacity || self.flags[index] & ELIGIBLE == 0 {
            return None;
        }
        let (target, next) = self.n_step_of(index);
        let mut stack_rows = vec![0; self.cfg.stack];
        let mut next_stack_rows = vec![0; self.cfg.stack];
        self.stack_rows_into(index, &mut stack_rows);
        self.stack_rows_into(next, &mut next_stack_rows);
        Some(TransitionView {
            index,
            action: self.actions[index] as usize,
            target,
            stack_rows,
            next_stack_rows,
            generation: self.generations[index],
        })
    }

    /// Draws `batch` transitions, stratified over the sum tree: the i-th is
    /// found at `(i + U[0,1)) · total / batch`, so P(i) = p_i^α / Σ p^α.
    ///
    /// IS weights `w_i = (N·P(i))^-β` use N = the current number of
    /// transitions, not the capacity, and are divided by their
    /// maximum over the batch (as dopamine and Kaixhin/Rainbow do), so they lie
    /// in (0, 1]. `beta` comes from a [`LinearBeta`](crate::agent::schedule::LinearBeta).
    pub fn sample<R: Rng + ?Sized>(&self, batch: usize, beta: f64, rng: &mut R, out: &mut SampledBatch) -> Result<()> {
        if batch == 0 {
            return Err(Error::Argument("replay sample: batch size must be at least 1".into()));
        }
        if !(beta >= 0.0 && beta.is_finite()) {
            return Err(Error::Argument(format!("replay sample: beta = {beta} must be finite and >= 0")));
        }
        let total = self.tree.total();
        if self.eligible == 0 || total.is_nan() || total <= 0.0 {
            return Err(Error::Argument("replay sample: the buffer holds no transition yet".into()));
        }
        let (s, hw, gf) = (self.cfg.stack, self.store.frame_len(), self.cfg.goal_features);
        out.batch = batch;
        out.indices.resize(batch, 0);
        out.generations.resize(batch, 0);
        out.actions.resize(batch, 0);
        out.returns.resize(batch, 0.0);
        out.discounts.resize(batch, 0.0);
        out.weights.resize(batch, 0.0);
        out.obs.resize(batch * s * hw, 0.0);
        out.next_obs.resize(batch * s * hw, 0.0);
        out.goals.resize(batch * gf, 0.0);
        out.next_goals.resize(batch * gf, 0.0);

        let segment = total / batch as f64;
        let mut max_w = 0.0f64;
        // Stacks are at most MAX_STACK frames (validated): fixed arrays, no allocation.
        let mut rows_buf = [0usize; MAX_STACK];
        let mut next_buf = [0usize; MAX_STACK];
        let (rows, next_rows) = (&mut rows_buf[..s], &mut next_buf[..s]);
        for b in 0..batch {
            let u = (b as f64 + rng.random::<f64>()) * segment;
            let g = self.tree.find(u);
            debug_assert!(self.flags[g] & ELIGIBLE != 0, "sum tree returned a non-sampleable slot {g}");
            max_w = max_w.max(self.importance_weight(g, beta));
            out.indices[b] = g;
            out.generations[b] = self.generations[g];
            out.actions[b] = self.actions[g] as usize;
            let (target, next) = self.n_step_of(g);
            out.returns[b] = target.ret as f32;
            out.discounts[b] = target.discount as f32;
            self.stack_rows_into(g, rows);
            self.stack_rows_into(next, next_rows);
            for k in 0..s {
                let o = (b * s + k) * hw;
                self.store.read_frame(rows[k], &mut out.obs[o..o + hw]);
                self.store.read_frame(next_rows[k], &mut out.next_obs[o..o + hw]);
            }
            out.goals[b * gf..(b + 1) * gf].copy_from_slice(self.store.goal(g));
            out.next_goals[b * gf..(b + 1) * gf].copy_from_slice(self.store.goal(next));
        }
        for b in 0..batch {
            out.weights[b] = (self.importance_weight(out.indices[b], beta) / max_w) as f32;
        }
        Ok(())
    }

    /// Unnormalised importance weight `(N·P(i))^-β` of slot `index`, with
    /// `P(i) = priority(i) / total` and N = [`len`](Self::len), the current
    /// number of transitions (not the capacity). [`sample`](Self::sample)
    /// divides these by their batch maximum.
    pub fn importance_weight(&self, index: usize, beta: f64) -> f64 {
        let p = self.tree.get(index) / self.tree.total();
        (self.eligible as f64 * p).powf(-beta)
    }

    /// Sets the priorities of sampled slots from per-sample losses (or TD
    /// errors): tree value = `(|loss| + eps)^α`, and the max priority follows.
    ///
    /// Slots whose generation differs from `generations` were overwritten
    /// since they were sampled, and slots no longer sampleable, are skipped
    ///. A non-finite loss is rejected with
    /// [`Error::NonFinite`] before anything changes.
    pub fn update_priorities(&mut self, indices: &[usize], generations: &[u32], losses: &[f32]) -> Result<()> {
        if indices.len() != generations.len() || indices.len() != losses.len() {
            return Err(Error::Shape {
                op: "replay update_priorities",
                message: format!(
                    "indices [{}], generations [{}] and losses [{}] must have the same length",
                    indices.len(),
                    generations.len(),
                    losses.len()
                ),
            });
        }
        for (&i, &l) in indices.iter().zip(losses) {
            if i >= self.cfg.capacity {
                return Err(Error::Argument(format!("replay update_priorities: slot {i} out of range {}", self.cfg.capacity)));
            }
            if !l.is_finite() {
                return Err(Error::NonFinite { what: format!("priority of replay slot {i} (loss {l})") });
            }
        }
        for ((&i, &gen), &l) in indices.iter().zip(generations).zip(losses) {
            if self.generations[i] != gen || self.flags[i] & ELIGIBLE == 0 {
                continue;
            }
            let p = (l.abs() as f64 + self.cfg.eps).powf(self.cfg.alpha);
            self.tree.set(i, p);
            self.max_priority = self.max_priority.max(p);
        }
        Ok(())
    }
}
