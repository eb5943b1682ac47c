"""Train Stable-Baselines3's DQN (CnnPolicy) on navrl/Obstacles-v0.

    pip install ./python stable-baselines3
    python python/examples/sb3_dqn.py --steps 100000      # a real run: a few hours on 2 cores
    python python/examples/sb3_dqn.py --steps 300         # what CI runs: it only has to work

SB3's CnnPolicy takes an image Box, so navrl.DepthObservation keeps the depth stack
([4, 64, 80] uint8, channels first; SB3 scales it to [0, 1]) and drops nothing else: the
obstacle world has no goal. The hyperparameters are DQN's Atari ones scaled to this budget,
not navrl's (its own agents are `navrl train`'s); the example shows the plumbing, not a result.
"""

import argparse

import gymnasium
from stable_baselines3 import DQN
from stable_baselines3.common.evaluation import evaluate_policy
from stable_baselines3.common.monitor import Monitor

import navrl


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=100_000, help="env steps to train (default 100000)")
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--eval-episodes", type=int, default=10)
    p.add_argument("--save", default=None, help="where to save the trained model (.zip)")
    args = p.parse_args()

    def make():
        return Monitor(navrl.DepthObservation(gymnasium.make("navrl/Obstacles-v0")))

    env = make()
    model = DQN(
        "CnnPolicy",
        env,
        learning_rate=2.5e-4,
        buffer_size=min(100_000, max(1_000, args.steps)),
        learning_starts=min(5_000, args.steps // 4),
        batch_size=32,
        train_freq=4,
        target_update_interval=min(2_000, max(100, args.steps // 10)),
        exploration_fraction=0.2,
        exploration_final_eps=0.02,
        seed=args.seed,
        verbose=1,
    )
    model.learn(total_timesteps=args.steps, progress_bar=False)
    mean, std = evaluate_policy(model, make(), n_eval_episodes=args.eval_episodes, deterministic=True)
    print(f"after {args.steps} steps: return {mean:.2f} ± {std:.2f} over {args.eval_episodes} episodes")
    if args.save:
        model.save(args.save)


if __name__ == "__main__":
    main()
