"""Named parameter presets of the tracking world.

* ``paper``: what the paper's text says (p + u with heading atan2(u), collisions terminate,
  (w_x, w_y) ~ U[0.8, 1.2] per episode, measurement noise r = 0.05) with the reference's estimator
  (W_hat = diag(90, 40), R_hat = 0.25 I, map-centre prior) since the paper leaves R_hat open.
* ``reference``: the authors' released evaluation: momentum 0.5, heading smoothing 0.3, collision
  freeze, fixed (0.8, 1.2), no measurement noise, end-pose-only collision check. On ``evaluation_map.png``
  with seeds 57..76 it reproduces the released spawns and target motion.
"""

from __future__ import annotations

from lerobot_matt.envs.world.params import AgentParams, TargetParams, WorldParams

PRESETS = ("paper", "reference")

# The released evaluation's episodes: seeds 57..76, 1000 steps each. The Makefile's EVAL_SEEDS and
# EVAL_STEPS repeat them (tests/test_makefile.py checks that they agree).
REFERENCE_EVAL_SEEDS = tuple(range(57, 77))
REFERENCE_EPISODE_STEPS = 1000


def make_params(preset: str = "paper") -> WorldParams:
    """The ``WorldParams`` of a preset name."""
    if preset == "paper":
        return WorldParams(
            agent=AgentParams(momentum=0.0, heading_smoothing=1.0, collision_mode="terminate"),
            targets=TargetParams(random_sigma=True, measurement_noise_std=0.05),
        )
    if preset == "reference":
        return WorldParams(
            agent=AgentParams(
                momentum=0.5, heading_smoothing=0.3, collision_mode="freeze", swept_collision=False
            ),
            targets=TargetParams(random_sigma=False, fixed_sigma=(0.8, 1.2), measurement_noise_std=0.0),
        )
    raise ValueError(f"preset must be one of {PRESETS}, got {preset!r}")
