"""lerobot_matt.envs: the tracking world (pure numpy, envs/world) and the gymnasium env."""
