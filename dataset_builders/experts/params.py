"""Parameter dataclasses of the expert planners (one frozen, validated dataclass per component)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from lerobot_matt.envs.world import validation as check

PLANNERS = ("grid", "rrt")


@dataclass(frozen=True)
class GridParams:
    """Planning grid: free space eroded by the footprint (+ a safety margin), on coarse cells.

    Attributes:
        footprint_radius: radius [px] of a disc that contains the agent's 5x5 px footprint (corners
            rounded to pixels: half-diagonal 3.54 + rounding).
        safety_margin: clearance [px] beyond the footprint that paths keep where space allows (8).
        cell: finest planning cell [px]; a coarse cell is valid only if every pixel in it is valid.
        coarse_cell: the cell of roomy plans (connected at the full margin) and of tight plans larger
            than ``fine_max_px`` when no passage is lost on it (faster).
        keep_fraction: share of the wide-open space that must stay connected for those tests.
        fine_max_px: tight plans up to this many free pixels are planned on ``cell``.
        adaptive_margin: one grid eroded by the footprint alone, with a cost that rises as the clearance
            drops below footprint + safety_margin (the margin shrinks in narrow passages); False: fixed
            erosion levels (safety_margin, then relaxed_margins), the legacy experts.
        clearance_weight: extra cost per px at the footprint's clearance (adaptive margin).
        relaxed_margins: smaller fixed margins tried, in order, when the agent or the goal has no valid
            planning cell nearby (legacy levels only); the last one should be 0.
        snap_radius: how far [px] the start/goal may be moved to the nearest valid cell before the next
            level is tried.
        planner: ``grid`` (Dijkstra on the cost grid) or ``rrt`` (OMPL RRT*, the paper's planner).
    """

    footprint_radius: float = 4.5
    safety_margin: float = 8.0
    cell: int = 2
    coarse_cell: int = 4
    keep_fraction: float = 0.995
    fine_max_px: int = 400_000
    adaptive_margin: bool = True
    clearance_weight: float = 6.0
    relaxed_margins: tuple[float, ...] = (4.0, 0.0)
    snap_radius: float = 40.0
    planner: str = "grid"

    def __post_init__(self) -> None:
        check.positive("GridParams", "footprint_radius", self.footprint_radius)
        check.non_negative("GridParams", "safety_margin", self.safety_margin)
        check.each_field(self, check.int_at_least, "cell", "coarse_cell", minimum=1, at_most=16)
        if self.coarse_cell < self.cell:
            raise ValueError(f"GridParams.coarse_cell must be >= cell, got {self.coarse_cell!r}")
        check.in_range("GridParams", "keep_fraction", self.keep_fraction, 0.0, 1.0, low_open=True)
        if not isinstance(self.adaptive_margin, bool):
            raise ValueError(f"GridParams.adaptive_margin must be a bool, got {self.adaptive_margin!r}")
        check.non_negative("GridParams", "clearance_weight", self.clearance_weight)
        check.int_at_least("GridParams", "fine_max_px", self.fine_max_px, 0)
        for m in self.relaxed_margins:
            check.non_negative("GridParams", "relaxed_margins", m)
            if m >= self.safety_margin and self.safety_margin > 0:
                raise ValueError(
                    f"GridParams.relaxed_margins must be < safety_margin={self.safety_margin}, got {m!r}"
                )
        check.positive("GridParams", "snap_radius", self.snap_radius)
        check.one_of("GridParams", "planner", self.planner, PLANNERS)


@dataclass(frozen=True)
class RrtParams:
    """RRT* (OMPL) settings. Termination is by iteration count, never by time (reproducibility).

    Attributes:
        max_iterations: iteration budget of one query.
        retry_iterations: budget of the single retry when the first budget found no exact solution.
        range_px: RRT* steering range [px].
        goal_bias: probability of sampling the goal.
        goal_tolerance_px: radius [px] of the goal region.
        cost_ratio: stop as soon as a path no longer than ``cost_ratio`` x the straight-line distance is
            found (``inf`` = stop at the first solution).
        check_resolution_cells: motion checking step in planning cells (<= 1: no invalid cell skipped).
    """

    max_iterations: int = 1500
    retry_iterations: int = 4000
    range_px: float = 160.0
    goal_bias: float = 0.2
    goal_tolerance_px: float = 6.0
    cost_ratio: float = math.inf
    check_resolution_cells: float = 1.0

    def __post_init__(self) -> None:
        check.each_field(self, check.positive_int, "max_iterations", "retry_iterations")
        check.each_field(self, check.positive, "range_px", "goal_tolerance_px")
        check.probability("RrtParams", "goal_bias", self.goal_bias)
        check.in_range(
            "RrtParams", "check_resolution_cells", self.check_resolution_cells, 0.0, 1.0, low_open=True
        )
        if not (self.cost_ratio >= 1.0):
            raise ValueError(f"RrtParams.cost_ratio must be >= 1 (or inf), got {self.cost_ratio!r}")


@dataclass(frozen=True)
class FollowerParams:
    """Curvature-based look-ahead path follower producing the (dx, dy) action.

    Attributes:
        max_step: action bound [px] per axis (the env clips to 10) and the top speed (norm).
        min_speed: speed floor [px/step] while far from the goal (never stalls on sharp turns).
        lookahead: look-ahead distance [px] along the path in open space.
        min_lookahead: the shortest look-ahead [px]: in narrow places it is ``lookahead_gain`` x the
            clearance (a short look-ahead cuts corners less), and when the safety filter would refuse
            the step, shorter look-aheads down to this one are tried before braking.
        lookahead_gain: look-ahead per px of clearance.
        curvature_gain: speed = max_step / (1 + curvature_gain * kappa * lookahead); kappa = 2 sin(alpha)/L.
        turn_slow_radius: start slowing this far [px] before a path vertex with a sharp turn.
        clear_slow: clearance [px] below which the speed is scaled down linearly.
        clear_stop: clearance [px] at which that scale reaches ``min_clear_scale``.
        min_clear_scale: speed scale floor near walls.
        safe_clearance: minimum clearance [px] of the predicted next position (safety filter).
        arrive_radius: the goal counts as reached within this distance [px].
    """

    max_step: float = 10.0
    min_speed: float = 2.0
    lookahead: float = 24.0
    min_lookahead: float = 6.0
    lookahead_gain: float = 2.0
    curvature_gain: float = 0.6
    turn_slow_radius: float = 30.0
    clear_slow: float = 10.0
    clear_stop: float = 5.0
    min_clear_scale: float = 0.35
    safe_clearance: float = 4.5
    arrive_radius: float = 6.0

    def __post_init__(self) -> None:
        check.each_field(
            self,
            check.positive,
            "max_step",
            "min_speed",
            "lookahead",
            "min_lookahead",
            "lookahead_gain",
            "turn_slow_radius",
            "clear_slow",
            "safe_clearance",
            "arrive_radius",
        )
        check.each_field(self, check.non_negative, "curvature_gain", "clear_stop")
        if self.min_lookahead > self.lookahead:
            raise ValueError(f"FollowerParams.min_lookahead must be <= lookahead, got {self.min_lookahead!r}")
        if self.min_speed > self.max_step:
            raise ValueError(f"FollowerParams.min_speed must be <= max_step, got {self.min_speed!r}")
        if self.clear_stop >= self.clear_slow:
            raise ValueError(f"FollowerParams.clear_stop must be < clear_slow, got {self.clear_stop!r}")
        check.in_range("FollowerParams", "min_clear_scale", self.min_clear_scale, 0.0, 1.0, low_open=True)


@dataclass(frozen=True)
class NavigatorParams:
    """Replanning policy of the goal -> path -> action layer.

    Attributes:
        goal_moved_px: replan when the goal moved farther than this from the planned path's end.
        off_path_px: replan when the agent is farther than this from its path.
        failed_goal_cooldown: steps before a goal whose query failed may be planned again.
        stall_steps: a path on which the agent did not move for this many steps is given up.
    """

    goal_moved_px: float = 20.0
    off_path_px: float = 30.0
    failed_goal_cooldown: int = 10
    stall_steps: int = 6

    def __post_init__(self) -> None:
        check.each_field(self, check.positive, "goal_moved_px", "off_path_px")
        check.int_at_least("NavigatorParams", "failed_goal_cooldown", self.failed_goal_cooldown, 0)
        check.positive_int("NavigatorParams", "stall_steps", self.stall_steps)


@dataclass(frozen=True)
class FrontierParams:
    """Frontier detection, clustering and scoring S = w_dist*d + w_visit*v - w_gain*g (minimised).

    Attributes:
        detect_radius_px: a reachable planning cell is a frontier cell if the explored/unexplored
            interface lies within this distance (the frontier band of the paper, widened to where the
            agent can stand).
        interface: detect the interface itself (False: any unexplored free pixel within the radius, the
            legacy test, which also finds the unexplored corridor behind a thin wall).
        search_px: frontiers are first searched within this path length [px] (a bounded search is
            cheaper); the whole region only when none is that close.
        max_tabu: with the interface detector, a cluster whose goal is near this many tabu entries is
            skipped.
        look_steps: steps spent turning toward the interface after reaching a frontier goal.
        look_px: size [px] of those turning steps.
        min_cluster_cells: clusters with fewer planning cells are noise and ignored.
        gain_radius_px: half-size [px] of the window in which unknown free pixels count as coverage gain.
        min_gain_px: a candidate with fewer unknown free pixels in its window is not worth visiting.
        w_dist: weight per 100 px of straight-line distance.
        w_visit: weight of log(1 + mean visit count) around the candidate.
        w_gain: weight of the unknown fraction of the gain window (in [0, 1]).
        w_tabu: penalty of candidates near goals that failed or brought no gain.
        tabu_radius_px: radius of that penalty.
        reselect_every: steps between re-evaluations of the committed goal.
        switch_margin: a new goal replaces the committed one only if it scores lower by this much.
        goal_reached_px: the committed goal counts as reached within this distance.
        revisit_samples: candidate cells sampled for revisits once nothing is left to explore.
        revisit_min_px: revisit goals are at least this far from the agent (keeps it moving).
        w_revisit_dist: weight per 100 px of distance for revisits (low: "low-penalty revisits").
        w_revisit_visit: weight of log(1 + mean visits) for revisits (prefers rarely seen places).
        recent_goals: how many recent goals are remembered for the tabu / revisit penalties.
    """

    detect_radius_px: float = 16.0
    interface: bool = True
    search_px: float = 500.0
    max_tabu: int = 3
    look_steps: int = 3
    look_px: float = 0.5
    min_cluster_cells: int = 2
    gain_radius_px: float = 60.0
    min_gain_px: int = 120
    w_dist: float = 3.0
    w_visit: float = 0.3
    w_gain: float = 4.0
    w_tabu: float = 3.0
    tabu_radius_px: float = 40.0
    reselect_every: int = 10
    switch_margin: float = 0.3
    goal_reached_px: float = 12.0
    revisit_samples: int = 96
    revisit_min_px: float = 120.0
    w_revisit_dist: float = 0.15
    w_revisit_visit: float = 1.0
    recent_goals: int = 12

    def __post_init__(self) -> None:
        check.each_field(
            self,
            check.positive,
            "detect_radius_px",
            "gain_radius_px",
            "tabu_radius_px",
            "goal_reached_px",
            "revisit_min_px",
            "look_px",
            "search_px",
        )
        check.int_at_least("FrontierParams", "look_steps", self.look_steps, 0)
        check.each_field(
            self,
            check.non_negative,
            "w_dist",
            "w_visit",
            "w_gain",
            "w_tabu",
            "switch_margin",
            "w_revisit_dist",
            "w_revisit_visit",
        )
        check.each_field(
            self,
            check.positive_int,
            "max_tabu",
            "min_cluster_cells",
            "min_gain_px",
            "reselect_every",
            "revisit_samples",
            "recent_goals",
        )


@dataclass(frozen=True)
class TrackParams:
    """Viewpoint selection and holding while tracking a target belief N(mu, Sigma).

    Attributes:
        standoff_px: preferred distance [px] from the target mean (inside the FoV range).
        n_viewpoints: candidate viewpoints on the standoff circle around the mean.
        hold_radius_px: within this distance of the mean with line of sight, the agent holds position and
            turns its heading (FoV) toward the mean instead of driving.
        nudge_px: size [px] of the turning nudge (the heading follows the motion direction).
    """

    standoff_px: float = 60.0
    n_viewpoints: int = 16
    hold_radius_px: float = 110.0
    nudge_px: float = 0.05

    def __post_init__(self) -> None:
        check.each_field(self, check.positive, "standoff_px", "hold_radius_px", "nudge_px")
        check.int_at_least("TrackParams", "n_viewpoints", self.n_viewpoints, 4)
        if self.hold_radius_px < self.standoff_px:
            raise ValueError(
                f"TrackParams.hold_radius_px must be >= standoff_px, got {self.hold_radius_px!r}"
            )


@dataclass(frozen=True)
class UncertaintyParams:
    """Uncertainty-based hybrid: track argmax_j log det Sigma_j over I^(D) once it exceeds a threshold.

    Attributes:
        logdet_threshold: switch to tracking when any detected target's log det Sigma exceeds this
            (with Q = diag(90, 40) per step: ~13 is reached after about 12 steps unseen).
        logdet_release: back to exploring when the tracked target's log det Sigma is below this.
        max_track_steps: give up a tracking attempt that did not re-detect the target in this many steps.
        give_up_cooldown: steps during which a given-up target is ignored.
    """

    logdet_threshold: float = 13.0
    logdet_release: float = 4.0
    max_track_steps: int = 120
    give_up_cooldown: int = 150

    def __post_init__(self) -> None:
        if not (self.logdet_release < self.logdet_threshold):
            raise ValueError(
                f"UncertaintyParams.logdet_release must be < logdet_threshold, got {self.logdet_release!r}"
            )
        check.each_field(self, check.positive_int, "max_track_steps", "give_up_cooldown")


@dataclass(frozen=True)
class TimeParams:
    """Time-based hybrid: after a detection, track that target for a fixed interval.

    Attributes:
        track_steps: length of the tracking interval (the v1 reference used 80).
        retrack_cooldown: steps after an interval ends before the same target may trigger another one.
    """

    track_steps: int = 100
    retrack_cooldown: int = 300

    def __post_init__(self) -> None:
        check.each_field(self, check.positive_int, "track_steps", "retrack_cooldown")


@dataclass(frozen=True)
class ExpertParams:
    """All parameters of one expert; the hybrid-specific parts are ignored by the other experts."""

    grid: GridParams = field(default_factory=GridParams)
    rrt: RrtParams = field(default_factory=RrtParams)
    follower: FollowerParams = field(default_factory=FollowerParams)
    navigator: NavigatorParams = field(default_factory=NavigatorParams)
    frontier: FrontierParams = field(default_factory=FrontierParams)
    track: TrackParams = field(default_factory=TrackParams)
    uncertainty: UncertaintyParams = field(default_factory=UncertaintyParams)
    time: TimeParams = field(default_factory=TimeParams)

    def __post_init__(self) -> None:
        check.nested_dataclasses(self)
