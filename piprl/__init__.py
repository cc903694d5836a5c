"""piprl: physics-informed, program-guided reinforcement learning for wireless indoor navigation."""

__version__ = "0.1.0"


def _register_envs() -> None:
    from gymnasium.envs.registration import register, registry

    for env_id, entry in (("piprl/WinWaypoint-v0", "piprl.navigation.envs:WinWaypointEnv"),
                          ("piprl/WinOption-v0", "piprl.navigation.envs:WinOptionEnv"),
                          ("piprl/WinLowLevel-v0", "piprl.navigation.envs:WinLowLevelEnv")):
        if env_id not in registry:
            register(id=env_id, entry_point=entry)


_register_envs()
