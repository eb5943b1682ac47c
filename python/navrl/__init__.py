"""navrl from Python: its simulated Turtlebot2 depth-image worlds as Gymnasium environments.

    import gymnasium, navrl
    env = gymnasium.make("navrl/Obstacles-v0")
    obs, info = env.reset(seed=0)

The simulator is navrl's own (Rust, rapier3d); these classes move its arrays into numpy.
Documentation: docs/PYTHON.md in the navrl repository.
"""

from navrl._navrl import NavrlError, __version__, shipped_worlds
from navrl.env import DepthObservation, NavrlEnv
from navrl.registration import ENV_IDS, register_envs
from navrl.vector import NavrlVectorEnv

register_envs()

__all__ = [
    "ENV_IDS",
    "DepthObservation",
    "NavrlEnv",
    "NavrlError",
    "NavrlVectorEnv",
    "__version__",
    "register_envs",
    "shipped_worlds",
]
