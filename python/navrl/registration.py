"""The Gymnasium ids navrl registers: one per shipped training world, and one taking any world."""

import gymnasium

# id -> navrl world (the shipped file of that name, or ./worlds/NAME.toml where it exists).
ENV_IDS = {
    "navrl/Obstacles-v0": "obstacles",
    "navrl/ObstaclesEval-v0": "obstacles_eval",
    "navrl/Circuit-v0": "circuit",
    "navrl/Navigation-v0": "navigation",
    "navrl/NavigationSame-v0": "navigation_same",
    "navrl/NavigationEval-v0": "navigation_eval",
    "navrl/ProceduralObstacles-v0": "procedural_obstacles",
    "navrl/ProceduralNavigation-v0": "procedural_navigation",
}

# Any world by name or file: gymnasium.make("navrl/World-v0", world="my_room.toml").
ANY_WORLD_ID = "navrl/World-v0"


def register_envs():
    """Registers every id (again is harmless: an id already registered is left alone)."""
    for env_id, world in ENV_IDS.items():
        if env_id not in gymnasium.registry:
            gymnasium.register(
                id=env_id,
                entry_point="navrl.env:NavrlEnv",
                vector_entry_point="navrl.vector:NavrlVectorEnv",
                kwargs={"world": world},
            )
    if ANY_WORLD_ID not in gymnasium.registry:
        gymnasium.register(
            id=ANY_WORLD_ID,
            entry_point="navrl.env:NavrlEnv",
            vector_entry_point="navrl.vector:NavrlVectorEnv",
        )
