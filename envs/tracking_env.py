"""The gymnasium env ``lerobot_matt/Tracking-v0`` over the pure-numpy tracking world."""

from __future__ import annotations

import dataclasses
import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from lerobot_matt.envs.episode_summary import PER_STEP_NAMES, EpisodeLog
from lerobot_matt.envs.presets import make_params
from lerobot_matt.envs.rendering import render_frame
from lerobot_matt.envs.world.ego_map import N_CHANNELS, build_ego_map
from lerobot_matt.envs.world.floorplan import FloorPlanParams
from lerobot_matt.envs.world.loaders import PROCEDURAL, load_map
from lerobot_matt.envs.world.map_spec import parse_map_spec
from lerobot_matt.envs.world.metrics import StepMetrics, step_metrics
from lerobot_matt.envs.world.occupancy import MAX_MAP_SIDE_PX, OccupancyMap
from lerobot_matt.envs.world.params import WorldParams
from lerobot_matt.envs.world.simulation import reset_world, step_world
from lerobot_matt.envs.world.state import WorldState

REWARD_SCALE = 0.1
_RESET_OPTIONS = frozenset({"map", "num_targets", "robot_xy", "robot_th", "targets_xy"})
_COORD_BOUND = 2.0 * MAX_MAP_SIDE_PX
_COV_BOUND = 1e12
_SEED_HIGH = 2**63 - 1
# StepMetrics field -> its key in info["metrics"]: the formula's name (``n_detected`` is a count).
_METRIC_KEYS = tuple((f.name, PER_STEP_NAMES.get(f.name, f.name)) for f in dataclasses.fields(StepMetrics))
_RMSE_KEY = PER_STEP_NAMES["rmse"]


def _obs_space(n_slots: int, ego_size: int) -> spaces.Dict:
    f32 = np.float32
    t_low = np.tile(np.array([-_COORD_BOUND, -_COORD_BOUND, 0.0, -_COV_BOUND, 0.0], dtype=f32), (n_slots, 1))
    t_high = np.tile(
        np.array([_COORD_BOUND, _COORD_BOUND, _COV_BOUND, _COV_BOUND, _COV_BOUND], dtype=f32), (n_slots, 1)
    )
    return spaces.Dict(
        {
            "agent_pos": spaces.Box(
                low=np.array([0.0, 0.0, -math.pi], dtype=f32),
                high=np.array([MAX_MAP_SIDE_PX, MAX_MAP_SIDE_PX, math.pi], dtype=f32),
                dtype=f32,
            ),
            "targets": spaces.Box(low=t_low, high=t_high, dtype=f32),
            "target_mask": spaces.Box(low=0.0, high=1.0, shape=(n_slots,), dtype=f32),
            "ego_map": spaces.Box(low=0.0, high=1.0, shape=(N_CHANNELS, ego_size, ego_size), dtype=f32),
        }
    )


class TrackingEnv(gym.Env[dict[str, np.ndarray], np.ndarray]):
    """
    ## Description
    Active multi-target tracking (MATT-Diff, L4DC 2026): a mobile agent with a limited, occluded field of
    view (1 rad wide, 200 px range, walls occlude) moves on an indoor floor plan and has to find and
    track an unknown number (3 to 6) of targets that move as Brownian random walks. One Kalman filter
    per target slot (known data association) is predicted every step and updated when its target is
    inside the field of view. Units are pixels of the map (one grid cell = one pixel) and radians.

    ## Action Space
    `Box(-1, 1, (2,), float32)`: the commanded displacement (dx, dy) as a fraction of ``max_step``
    (10 px by default), i.e. ``action * max_step`` px per axis, clipped to [-1, 1] first. x points right
    and y down (image coordinates). NaN or inf raise ``ValueError``. (The world model works in px; the
    normalised box is what gymnasium's ``check_env`` and RL libraries expect.)

    ## Observation Space
    A `Dict` with K = ``n_slots`` target slots (default 6):

    | key | shape | dtype | meaning |
    |---|---|---|---|
    | `agent_pos` | (3,) | float32 | x, y [px], theta [rad, in [-pi, pi)], world frame |
    | `targets` | (K, 5) | float32 | per slot mu_x, mu_y, Sigma_xx, Sigma_xy, Sigma_yy [px, px^2] (1) |
    | `target_mask` | (K,) | float32 | 1 for slots in the detected set I^(D), else 0 |
    | `ego_map` | (4, 128, 128) | float32 in [0, 1] | known-free, unknown-free, visits, FoV (2) |

    (1) world frame; slots outside I^(D) hold mu = (0, 0), Sigma = Sigma_bar = 250^2 I.
    (2) 2 px per cell, centred on the agent, its heading along +column; the visit channel is
    visits / p99(visits > 0) clipped to 1, a multiple of 1/255.

    The agent cannot tell a slot without a target from an undetected one.

    ## Rewards
    `-0.1 * sum_{j in I^(D)} log det Sigma_j` (the paper's DQN reward; undetected slots contribute 0).

    ## Starting State
    Reference spawn protocol (``SeedSequence(seed).spawn(3)``): the robot on a uniformly drawn cell with
    chamfer clearance >= 8 px in the largest free region with a uniform heading, n targets on cells with
    clearance >= 6 px, >= 60 px from the robot and >= 40 px apart. All slots start at the prior
    (map centre, P0 = diag(300^2, 200^2)); the first measurement happens at the first step.
    ``reset(options=...)`` accepts ``map`` (a spec or an ``OccupancyMap``, this episode only),
    ``num_targets``, ``robot_xy``, ``robot_th`` and ``targets_xy`` ((N, 2) px).

    ## Episode End
    Terminated on a collision when ``collision_mode == "terminate"`` (the ``paper`` preset); ``block``
    rejects the move and ``freeze`` (the ``reference`` preset) stops the agent for the rest of the
    episode. Truncation is left to gymnasium's ``TimeLimit`` (``gymnasium.make(..., max_episode_steps=N)``;
    the reference evaluation uses 1000); ``TrackingEnv(max_episode_steps=N)`` constructed directly
    truncates by itself.

    **Success.** An episode is a success when every target that exists was detected at least once
    and the episode did not end in a collision (terminated by one, or frozen at a wall). Tracking has
    no goal state; finding every target comes first, and collisions are the failure mode the paper
    reports for the learned policy. How well the targets were tracked is what the NLL, entropy and
    RMSE measure.

    On the step that ends the episode as far as the env knows (a termination, or its own
    ``max_episode_steps``, which LeRobot's ``--env.type=matt_tracking`` sets), ``info["is_success"]``
    holds that verdict (it is False on every other step, so "any step succeeded", LeRobot's rule, reads
    the final one) and ``info["episode_metrics"]`` the episode's numbers: ``is_success``,
    ``nll_per_step``, ``entropy_per_step``, ``rmse_per_step_px`` (the paper's per-step formulas averaged
    over the episode, spawn state included; not the paper's Table, whose per-target terms only
    ``lerobot-matt evaluate`` computes; ``rmse_per_step_px`` None if nothing was ever detected),
    ``explored_fraction``,
    ``targets_detected`` / ``n_targets``, ``collision_terminated``, ``collision_freeze`` and ``steps``.
    Behind a ``TimeLimit`` wrapper the env does not see the truncation: read
    ``env.unwrapped.episode_metrics()`` after it.

    Every step's ``info`` also carries the per-step ``metrics`` (``rmse_per_step_px``, ``nll_per_step``,
    ``entropy_per_step``, ``n_detected``), ``collided``, ``frozen``, ``explored_fraction`` and the
    beliefs / ground truth (``mu``, ``cov``, ``detected``, ``detected_now``, ``lost_now``, ``target_pos``,
    ``target_exists``).

    ## Arguments
    ``gymnasium.make("lerobot_matt/Tracking-v0", map="procedural", preset="paper", params=None,
    num_targets=None, n_slots=None, collision_mode=None, render_mode=None,
    floor_plan=None, map_threshold=127, pixels_per_meter=20.0)``

    * ``map``: a map spec (``lerobot_matt.envs.world.map_spec``): ``"procedural"`` (a new seeded floor
      plan every episode, tight or roomy), ``"procedural-roomy"`` / ``"procedural-tight"`` /
      ``"procedural-maze"`` (one family), ``"FAMILY:SEED"`` (one fixed plan), a ``.png`` path (free iff
      grey > ``map_threshold``), a HouseExpo ``.json`` path (at ``pixels_per_meter``) or an ``OccupancyMap``.
      ``floor_plan`` (a ``FloorPlanParams``) replaces the family's generator parameters.
    * ``preset``: ``"paper"`` or ``"reference"`` (see ``lerobot_matt.envs.presets``); ``params`` (a
      ``WorldParams``) replaces the preset entirely.
    * ``num_targets``: an int or a (min, max) pair overriding the preset's 3..6; ``n_slots``: K;
      ``collision_mode``: ``"block"``, ``"freeze"`` or ``"terminate"``.
    * ``render_mode``: ``None`` or ``"rgb_array"`` (walls, explored area, FoV, agent, true targets,
      2-sigma belief ellipses).

    ## Version History
    * v0: initial version.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 10}  # noqa: RUF012  (gymnasium's attribute)
    task = "active multi-target tracking"
    task_description = (
        "Explore the floor plan to find an unknown number of moving targets and keep their position "
        "estimates accurate with a limited, occluded field of view."
    )

    def __init__(
        self,
        map: str | OccupancyMap = PROCEDURAL,
        preset: str = "paper",
        params: WorldParams | None = None,
        num_targets: int | tuple[int, int] | None = None,
        n_slots: int | None = None,
        collision_mode: str | None = None,
        max_episode_steps: int | None = None,
        render_mode: str | None = None,
        floor_plan: FloorPlanParams | None = None,
        map_threshold: int = 127,
        pixels_per_meter: float = 20.0,
    ) -> None:
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(
                f"render_mode must be None or one of {self.metadata['render_modes']}, got {render_mode!r}"
            )
        if max_episode_steps is not None and (
            isinstance(max_episode_steps, bool)
            or not isinstance(max_episode_steps, int)
            or max_episode_steps <= 0
        ):
            raise ValueError(f"max_episode_steps must be None or a positive int, got {max_episode_steps!r}")
        if params is None:
            params = make_params(preset)
        elif not isinstance(params, WorldParams):
            raise ValueError(f"params must be a WorldParams, got {params!r}")
        params = _override(params, num_targets, n_slots, collision_mode)
        if floor_plan is not None and not isinstance(floor_plan, FloorPlanParams):
            raise ValueError(f"floor_plan must be a FloorPlanParams, got {floor_plan!r}")
        self._floor_plan = floor_plan
        self._map_spec = map
        self._map_threshold = map_threshold
        self._pixels_per_meter = pixels_per_meter
        self._base_map = self._resolve_map(map, rng=None)
        self.params: WorldParams = params
        self.render_mode = render_mode
        self.max_episode_steps = max_episode_steps
        k = params.n_slots
        self.observation_space = _obs_space(k, params.ego.size)  # type: ignore[assignment]
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        sb2 = params.kalman.sigma_bar_px**2
        self._undetected = np.array([0.0, 0.0, sb2, 0.0, sb2], dtype=np.float32)
        self._state: WorldState | None = None
        self._occ: OccupancyMap | None = self._base_map
        self._terminated = False
        self._episode = EpisodeLog()

    # ------------------------------------------------------------------ public state (docs/architecture.md)
    @property
    def world_state(self) -> WorldState:
        if self._state is None:
            raise RuntimeError("TrackingEnv.world_state is available after reset()")
        return self._state

    @property
    def occupancy(self) -> OccupancyMap:
        if self._occ is None:
            raise RuntimeError("TrackingEnv.occupancy is available after reset() for map='procedural'")
        return self._occ

    # ------------------------------------------------------------------ gymnasium API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[dict[str, np.ndarray], dict[str, Any]]:
        super().reset(seed=seed)
        options = dict(options or {})
        unknown = set(options) - _RESET_OPTIONS
        if unknown:
            raise ValueError(
                f"reset options {sorted(unknown)} are not supported (allowed: {sorted(_RESET_OPTIONS)})"
            )
        episode_seed = int(seed) if seed is not None else int(self.np_random.integers(0, _SEED_HIGH))
        if "map" in options:
            occ = self._resolve_map(options["map"], rng=self._map_rng(episode_seed))
        elif self._base_map is None:
            occ = self._resolve_map(self._map_spec, rng=self._map_rng(episode_seed))
        else:
            occ = self._base_map
        assert occ is not None  # only a bare 'procedural' spec resolves to None, handled above
        num = options.get("num_targets")
        if num is not None and (isinstance(num, bool) or not isinstance(num, int | np.integer)):
            raise ValueError(f"num_targets must be an int, got {num!r}")
        state = reset_world(
            occ,
            self.params,
            episode_seed,
            num_targets=None if num is None else int(num),
            robot_xy=options.get("robot_xy"),
            robot_th=options.get("robot_th"),
            targets_xy=options.get("targets_xy"),
        )
        # Only now that everything is valid does the env change.
        self._occ, self._state, self._terminated = occ, state, False
        pos = self._target_pos()
        m = self._step_metrics(pos)
        self._episode.clear()
        self._episode.append(m)
        return self._observation(), self._info(m, pos)

    def step(self, action: np.ndarray) -> tuple[dict[str, np.ndarray], float, bool, bool, dict[str, Any]]:
        if self._state is None:
            raise RuntimeError("TrackingEnv.step() called before reset()")
        a = np.asarray(action, dtype=np.float64)
        if a.shape != (2,):
            raise ValueError(f"action must have shape (2,), got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {a.tolist()!r}")
        # The world model is in px; the action is the fraction of max_step (see Action Space).
        displacement = np.clip(a, -1.0, 1.0) * self.params.agent.max_step
        result = step_world(self._state, displacement, self.occupancy, self.params)
        self._terminated = result.terminated
        limit = self.max_episode_steps
        truncated = limit is not None and not result.terminated and self._state.step >= limit
        pos = self._target_pos()
        m = self._step_metrics(pos)
        self._episode.append(m)
        info = self._info(m, pos)
        if result.terminated or truncated:
            # The last step of the episode, as far as the env knows (see Episode End).
            info["episode_metrics"] = self.episode_metrics()
            info["is_success"] = info["episode_metrics"]["is_success"]
        return self._observation(), self._reward(), result.terminated, truncated, info

    def episode_metrics(self) -> dict[str, Any]:
        """Success and per-episode metrics of the episode so far (``envs.episode_summary``).

        The env adds them to the info of the step that ends the episode; call this after a truncation
        the env did not see (a ``TimeLimit`` wrapper above it).
        """
        return self._episode.summary(
            self.world_state, self.world_state.known_count / self.occupancy.n_free, self._terminated
        )

    def render(self) -> np.ndarray | None:  # type: ignore[override]
        if self.render_mode is None:
            return None
        return render_frame(self.world_state, self.occupancy)

    # ------------------------------------------------------------------ helpers
    def _map_rng(self, episode_seed: int) -> np.random.Generator:
        # A 4th child of the episode's SeedSequence; the first three are the reference's streams.
        return np.random.default_rng(np.random.SeedSequence(episode_seed).spawn(4)[3])

    def _resolve_map(self, spec: object, rng: np.random.Generator | None) -> OccupancyMap | None:
        if isinstance(spec, OccupancyMap):
            return spec
        if not isinstance(spec, str):
            raise ValueError(
                f"map must be a map spec string (a .png/.json path or procedural[:SEED]) or an OccupancyMap, "
                f"got {spec!r}"
            )
        if rng is None and parse_map_spec(spec).per_episode:
            return None
        return load_map(
            spec,
            rng=rng,
            floor_plan=self._floor_plan,
            threshold=self._map_threshold,
            pixels_per_meter=self._pixels_per_meter,
        )

    def _observation(self) -> dict[str, np.ndarray]:
        s = self.world_state
        targets = np.empty((s.n_slots, 5), dtype=np.float32)
        targets[:] = self._undetected
        d = s.detected
        if d.any():
            targets[d, 0:2] = s.mu[d]
            targets[d, 2] = s.cov[d, 0, 0]
            targets[d, 3] = s.cov[d, 0, 1]
            targets[d, 4] = s.cov[d, 1, 1]
        return {
            "agent_pos": s.pose.astype(np.float32),
            "targets": targets,
            "target_mask": d.astype(np.float32),
            "ego_map": build_ego_map(s, self.occupancy, self.params.ego),
        }

    def _reward(self) -> float:
        s = self.world_state
        c = s.cov[s.detected]
        if c.shape[0] == 0:
            return 0.0
        det = c[:, 0, 0] * c[:, 1, 1] - c[:, 0, 1] * c[:, 1, 0]
        return float(-REWARD_SCALE * np.log(det).sum())

    def _target_pos(self) -> np.ndarray:
        # Absent slots are 0, not NaN: check_env compares two infos and NaN != NaN would fail its
        # determinism check.
        s = self.world_state
        pos = np.zeros((s.n_slots, 2))
        pos[: s.n_targets] = s.target_pos
        return pos

    def _step_metrics(self, pos: np.ndarray) -> StepMetrics:
        s = self.world_state
        return step_metrics(pos, s.target_exists, s.mu, s.cov, s.detected, self.params.kalman.sigma_bar_px)

    def _info(self, m: StepMetrics, pos: np.ndarray) -> dict[str, Any]:
        s = self.world_state
        exists = s.target_exists
        # An undefined RMSE is None, not NaN, for the same determinism check.
        metrics = {key: getattr(m, name) for name, key in _METRIC_KEYS}  # a renamed asdict(m), faster
        if not math.isfinite(metrics[_RMSE_KEY]):
            metrics[_RMSE_KEY] = None
        return {
            "metrics": metrics,
            "step": s.step,
            "detected_now": s.detected_now.copy(),
            "detected": s.detected.copy(),
            "lost_now": s.lost_now.copy(),
            "target_pos": pos,
            "target_exists": exists,
            "mu": s.mu.copy(),
            "cov": s.cov.copy(),
            "collided": bool(s.collided),
            "frozen": bool(s.frozen),
            "explored_fraction": s.known_count / self.occupancy.n_free,
            "is_success": False,
        }


def _override(
    params: WorldParams,
    num_targets: int | tuple[int, int] | None,
    n_slots: int | None,
    collision_mode: str | None,
) -> WorldParams:
    """Apply the env's convenience keyword overrides (validated by the parameter dataclasses)."""
    targets, agent = params.targets, params.agent
    if num_targets is not None:
        if isinstance(num_targets, int | np.integer) and not isinstance(num_targets, bool):
            lo = hi = int(num_targets)
        elif isinstance(num_targets, tuple | list) and len(num_targets) == 2:
            lo, hi = num_targets
        else:
            raise ValueError(f"num_targets must be an int or a (min, max) pair, got {num_targets!r}")
        targets = dataclasses.replace(targets, min_targets=lo, max_targets=hi)
    if collision_mode is not None:
        agent = dataclasses.replace(agent, collision_mode=collision_mode)  # type: ignore[arg-type]
    k = params.n_slots if n_slots is None else n_slots
    return dataclasses.replace(params, targets=targets, agent=agent, n_slots=k)
