"""One place that registers the gym env, the LeRobot env config and the LeRobot policies, and installs
the patches of ``lerobot_matt.compat``."""

GYM_ID = "lerobot_matt/Tracking-v0"


def register_gym() -> None:
    import gymnasium as gym

    if GYM_ID not in gym.registry:
        gym.register(id=GYM_ID, entry_point="lerobot_matt.envs.tracking_env:TrackingEnv")


def register_all() -> None:
    """Register the gym env, import the modules whose import registers a LeRobot config, and install the
    patches of ``lerobot_matt.compat``.

    Every module is part of the package: one that is missing or fails to import is an error.
    """
    from lerobot_matt import compat

    register_gym()
    # Each import registers a draccus choice (env config, policy configs).
    import lerobot_matt.envs.lerobot_config
    import lerobot_matt.policies.matt_bc.configuration_matt_bc
    import lerobot_matt.policies.matt_diff.configuration_matt_diff  # noqa: F401

    compat.install()
