"""Gymnasium environments of pv_gait; importing this module registers them.

``gymnasium.make("pv_gait/HexapodGait-v0", n_irrelevant=6)`` gives the gait
task with 200-step episodes (``max_episode_steps`` to change it).
"""

from gymnasium.envs.registration import register, registry

from pv_gait.core.envs.hexapod_gait import HexapodGaitEnv

ENV_ID = "pv_gait/HexapodGait-v0"

if ENV_ID not in registry:
    register(id=ENV_ID, entry_point="pv_gait.core.envs.hexapod_gait:HexapodGaitEnv", max_episode_steps=200)

__all__ = ["ENV_ID", "HexapodGaitEnv"]
