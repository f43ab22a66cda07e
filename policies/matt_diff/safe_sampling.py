"""Safe sampling: draw several action chunks and execute the one whose swept footprint keeps the most
clearance from the obstacles in the observation's own ego map (``--policy.safe_sampling``).

It reads nothing but the observation (the current ego map and the observed poses) and the dynamics the
training data was recorded with (``SafetyDynamics``, taken from the dataset's provenance when the policy
is built for training), so it behaves the same in ``lerobot-eval``, ``lerobot-matt evaluate`` and a
user's own loop, and never touches the env.

Geometry (see ``lerobot_matt.envs.world.ego_map``): the ego map is S x S cells of ``px_per_cell`` px,
centred on the agent and rotated so the heading points along +column; cell (r, c) has its centre at
agent-frame offsets u = c p + (p - 1) / 2 - S p / 2 (along the heading), v = r p + (p - 1) / 2 - S p / 2.
A cell is an obstacle when it is neither known-free (channel 0) nor unknown-free (channel 1); off-map
cells are obstacles too. The footprint (a ``footprint_px`` square) is bounded by its circumscribed disc.
A chunk's motion is predicted with the training data's momentum (``SafetyDynamics.momentum``) or, with
``safe_identify_momentum``, per sample with the momentum identified online from the observed poses
(``momentum_estimate.MomentumEstimate``).

Invariants: a chunk is *clear* when every swept point keeps ``required_clearance_px`` to every obstacle
cell centre; the executed chunk is clear whenever any candidate is; the fallback (brake, then creep
towards the most open direction) is used only when none is.
Among the candidates whose clearance reaches ``comfort_px`` (far from walls: all of them) the one that
keeps the agent's direction of motion is executed, so the agent does not switch between the policy's
modes from one chunk to the next; a choice among equally clear chunks is not counted as an
intervention.

Shapes: B batch, N candidates, T_a executed steps, P swept points per chunk, M obstacle cells.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch
from einops import rearrange
from torch import Tensor

from lerobot_matt.envs.world import validation as check
from lerobot_matt.policies.matt_diff.encoders.clearance import free_cells
from lerobot_matt.policies.matt_diff.encoders.egocentric import world_to_agent_points

# Swept points per step: a step is at most max_step * sqrt(2) ~ 14 px, so 8 points are <= 2 px apart.
POINTS_PER_STEP = 8
# Fallback creep: normalised command size and candidate directions (agent frame).
CREEP = 0.15
N_DIRECTIONS = 16
PROBE_RADII_PX = (4.0, 8.0, 16.0)


@dataclass(frozen=True)
class SafetyDynamics:
    """What safe sampling assumes of the agent (the dynamics the training data was recorded with).

    max_step_px: px per unit of normalised action. momentum: v = m v_prev + (1 - m) a.
    footprint_px: side of the square footprint. px_per_cell / ego_size: the ego map's geometry.
    margin_px: clearance kept beyond the footprint's circumscribed disc and the cell size.
    """

    max_step_px: float
    momentum: float
    footprint_px: float
    px_per_cell: float = 2.0
    ego_size: int = 128
    margin_px: float = 0.5

    def __post_init__(self) -> None:
        check.each_field(self, check.positive, "max_step_px", "footprint_px", "px_per_cell")
        check.in_range("SafetyDynamics", "momentum", self.momentum, 0.0, 1.0, high_open=True)
        check.non_negative("SafetyDynamics", "margin_px", self.margin_px)

    @property
    def required_clearance_px(self) -> float:
        """Disc around the footprint + half a cell (an obstacle cell's extent) + the margin."""
        return self.footprint_px / math.sqrt(2.0) + self.px_per_cell / 2.0 + self.margin_px


def obstacle_offsets(ego_map: Tensor, dyn: SafetyDynamics, reach_px: float) -> list[Tensor]:
    """ego_map (B, C, S, S) (floats in [0, 1] or uint8 codes) -> per sample the agent-frame offsets
    (M_b, 2) [px] of the obstacle cells within ``reach_px`` (a square window around the agent)."""
    free = free_cells(ego_map)  # (B, S, S)
    s, p = dyn.ego_size, dyn.px_per_cell
    centres = torch.arange(s, dtype=torch.float32, device=ego_map.device) * p + (p - 1) / 2 - s * p / 2
    half = min(s // 2, math.ceil(reach_px / p) + 1)
    lo, hi = s // 2 - half, s // 2 + half
    window = ~free[:, lo:hi, lo:hi]  # (B, 2h, 2h) obstacle cells
    u = centres[lo:hi][None, :].expand(2 * half, 2 * half)  # column -> along the heading
    v = centres[lo:hi][:, None].expand(2 * half, 2 * half)  # row -> across
    grid = torch.stack([u, v], dim=-1)  # (2h, 2h, 2)
    return [grid[window[b]] for b in range(window.shape[0])]


def swept_points(
    actions: Tensor, pose: Tensor, velocity: Tensor, dyn: SafetyDynamics, momentum: Tensor | None = None
) -> tuple[Tensor, Tensor]:
    """Predicted motion of each candidate chunk.

    actions (B, N, T_a, 2) normalised world-frame commands, pose (B, 3), velocity (B, 2) px per step,
    momentum (B,) per-sample momentum (None = ``dyn.momentum``) ->
    (points (B, N, T_a * POINTS_PER_STEP, 2) world px along the swept path, end velocity (B, N, 2)).
    """
    b, n, t_a, _ = actions.shape
    m: float | Tensor = dyn.momentum if momentum is None else momentum[:, None, None]  # (B, 1, 1)
    cmd = actions.clamp(-1.0, 1.0) * dyn.max_step_px  # the env clips each axis
    pos = pose[:, None, :2].expand(b, n, 2)
    vel = velocity[:, None, :].expand(b, n, 2)
    frac = torch.arange(1, POINTS_PER_STEP + 1, dtype=actions.dtype, device=actions.device) / POINTS_PER_STEP
    points = []
    for k in range(t_a):
        vel = m * vel + (1.0 - m) * cmd[:, :, k]
        points.append(pos[:, :, None, :] + frac[None, None, :, None] * vel[:, :, None, :])
        pos = pos + vel
    return torch.cat(points, dim=2), vel


def clearance(points: Tensor, pose: Tensor, obstacles: list[Tensor]) -> Tensor:
    """points (B, N, P, 2) world px, pose (B, 3), obstacles per sample (M_b, 2) agent-frame px ->
    (B, N) the smallest distance [px] of any swept point to any obstacle cell centre (inf if none)."""
    b, n = points.shape[:2]
    local = world_to_agent_points(rearrange(points, "b n p d -> b (n p) d"), pose)  # (B, N*P, 2)
    out = torch.full((b, n), math.inf, dtype=points.dtype, device=points.device)
    for i in range(b):
        if obstacles[i].numel() == 0:
            continue
        d = torch.cdist(local[i], obstacles[i].to(points.dtype))  # (N*P, M)
        out[i] = rearrange(d.amin(dim=1), "(n p) -> n p", n=n).amin(dim=1)
    return out


def fallback_chunk(
    pose: Tensor,
    velocity: Tensor,
    obstacles: list[Tensor],
    dyn: SafetyDynamics,
    t_a: int,
    momentum: Tensor | None = None,
) -> Tensor:
    """Stop-and-turn (B, T_a, 2) normalised world-frame commands: cancel the momentum, then creep
    towards the most open of ``N_DIRECTIONS`` directions (a creep turns the heading towards it).
    momentum (B,): per-sample momentum (None = ``dyn.momentum``)."""
    b = pose.shape[0]
    m: float | Tensor = dyn.momentum if momentum is None else momentum[:, None]  # (B, 1)
    brake = (-m / (1.0 - m) * velocity / dyn.max_step_px).clamp(-1.0, 1.0)  # (B, 2) -> v = 0
    angles = torch.arange(N_DIRECTIONS, dtype=pose.dtype, device=pose.device) * (2 * math.pi / N_DIRECTIONS)
    unit = torch.stack([torch.cos(angles), torch.sin(angles)], dim=-1)  # (D, 2) agent frame
    radii = torch.tensor(PROBE_RADII_PX, dtype=pose.dtype, device=pose.device)
    probes = rearrange(unit[:, None, :] * radii[None, :, None], "d r xy -> (d r) xy")
    out = torch.empty(b, t_a, 2, dtype=pose.dtype, device=pose.device)
    for i in range(b):
        direction = pose.new_zeros(())
        if obstacles[i].numel() > 0:
            dist = torch.cdist(probes, obstacles[i].to(pose.dtype)).amin(dim=1)  # (D * R,)
            openness = rearrange(dist, "(d r) -> d r", d=N_DIRECTIONS).amin(dim=1)  # (D,)
            direction = angles[openness.argmax()]
        th = pose[i, 2] + direction  # agent-frame direction -> world frame
        out[i, 0] = brake[i]
        out[i, 1:] = torch.stack([torch.cos(th), torch.sin(th)]) * CREEP
    return out


@dataclass
class SafetyCounters:
    """Chunks sampled, chunks where the first draw was not clear and another clear one was executed,
    and chunks that fell back to stop-and-turn."""

    chunks: int = 0
    replaced: int = 0
    fallbacks: int = 0

    @property
    def interventions(self) -> int:
        return self.replaced + self.fallbacks


def select_chunk(
    candidates: Tensor,
    pose: Tensor,
    velocity: Tensor,
    ego_map: Tensor,
    dyn: SafetyDynamics,
    comfort_px: float,
    counters: SafetyCounters | None = None,
    momentum: Tensor | None = None,
) -> Tensor:
    """candidates (B, N, T_a, 2) normalised world-frame chunks (draw order = the policy's own) ->
    the executed chunk (B, T_a, 2). momentum (B,): the momentum the motion is predicted with, per sample
    (None = ``dyn.momentum``; ``MomentumEstimate`` identifies it online).

    Clearance is capped at ``comfort_px``: all candidates at least that far from every obstacle tie. A tie
    goes to the chunk whose mean action points most along the agent's velocity (the earliest draw when
    the agent stands still), which keeps the agent from switching between the policy's modes from one
    chunk to the next. Only a chunk replaced for clearance counts as an intervention.
    """
    b, _, t_a, _ = candidates.shape
    reach = t_a * dyn.max_step_px * math.sqrt(2.0) + comfort_px + dyn.px_per_cell
    obstacles = obstacle_offsets(ego_map, dyn, reach)
    points, _ = swept_points(candidates, pose, velocity, dyn, momentum)  # (B, N, P, 2)
    clear = clearance(points, pose, obstacles)  # (B, N)
    capped = clear.clamp(max=comfort_px)
    tied = capped == capped.max(dim=1, keepdim=True).values  # (B, N) the best capped clearance
    # (B, N); 0 for every draw when the agent stands still (cosine with a zero vector).
    heading = candidates.mean(dim=2)  # (B, N, 2)
    preference = torch.nn.functional.cosine_similarity(heading, velocity[:, None, :], dim=-1)
    # argmax returns the earliest of equal maxima: the draw order breaks the remaining ties.
    best = torch.where(tied, preference, torch.full_like(preference, -torch.inf)).argmax(dim=1)  # (B,)
    chosen = candidates[torch.arange(b), best]  # (B, T_a, 2)
    ok = clear[torch.arange(b), best] >= dyn.required_clearance_px
    if not bool(ok.all()):
        chosen = torch.where(
            ok[:, None, None], chosen, fallback_chunk(pose, velocity, obstacles, dyn, t_a, momentum)
        )
    if counters is not None:
        counters.chunks += b
        counters.fallbacks += int((~ok).sum())
        counters.replaced += int((ok & ~tied[:, 0]).sum())  # the first draw lacked clearance
    return chosen
