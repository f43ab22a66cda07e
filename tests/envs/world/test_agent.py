from __future__ import annotations

import math

import numpy as np
import pytest

from lerobot_matt.envs.world import AgentParams, step_agent, wrap_angle


def test_paper_dynamics_p_plus_u_heading_atan2(make_box_map) -> None:
    occ = make_box_map()
    p = AgentParams(momentum=0.0, heading_smoothing=1.0)
    r = step_agent(np.array([100.0, 100.0, 2.0]), np.zeros(2), np.array([3.0, -4.0]), occ.free, p)
    np.testing.assert_allclose(r.pose, [103.0, 96.0, math.atan2(-4.0, 3.0)])
    assert not r.collided


def test_reference_momentum_and_heading_smoothing(make_box_map) -> None:
    occ = make_box_map()
    p = AgentParams(momentum=0.5, heading_smoothing=0.3)
    v_prev = np.array([2.0, 0.0])
    r = step_agent(np.array([100.0, 100.0, 0.1]), v_prev, np.array([0.0, 10.0]), occ.free, p)
    v = 0.5 * v_prev + 0.5 * np.array([0.0, 10.0])
    th = 0.1 + 0.3 * wrap_angle(math.atan2(v[1], v[0]) - 0.1)
    np.testing.assert_allclose(r.velocity, v)
    np.testing.assert_allclose(r.pose, [100.0 + v[0], 100.0 + v[1], th])


def test_action_is_clipped_and_zero_keeps_heading(make_box_map) -> None:
    occ = make_box_map()
    p = AgentParams()
    r = step_agent(np.array([100.0, 100.0, 0.5]), np.zeros(2), np.array([50.0, -50.0]), occ.free, p)
    np.testing.assert_allclose(r.pose[:2], [110.0, 90.0])
    r0 = step_agent(np.array([100.0, 100.0, 0.5]), np.zeros(2), np.zeros(2), occ.free, p)
    np.testing.assert_allclose(r0.pose, [100.0, 100.0, 0.5])


def test_heading_is_wrapped() -> None:
    for a in (-7.0, -math.pi, 0.0, 3.5, 10.0):
        w = wrap_angle(a)
        assert -math.pi <= w < math.pi and math.isclose(math.cos(w), math.cos(a), abs_tol=1e-12)


def test_collision_rejects_the_move_but_updates_momentum(make_box_map) -> None:
    occ = make_box_map(walls=((120, 0, 130, 300),))
    p = AgentParams(momentum=0.5, heading_smoothing=0.3)
    pose = np.array([115.0, 100.0, 0.0])
    r = step_agent(pose, np.array([10.0, 0.0]), np.array([10.0, 0.0]), occ.free, p)
    assert r.collided
    np.testing.assert_array_equal(r.pose, pose)
    np.testing.assert_allclose(r.velocity, [10.0, 0.0])


def test_footprint_corners_touching_a_wall_collide(make_box_map) -> None:
    occ = make_box_map(walls=((120, 0, 130, 300),))
    p = AgentParams()
    # Centre at 116: corner at 118.5 rounds to 118 (free); at 117.6 the corner 120.1 is in the wall.
    assert not step_agent(
        np.array([110.0, 100.0, 0.0]), np.zeros(2), np.array([6.0, 0.0]), occ.free, p
    ).collided
    assert step_agent(np.array([110.0, 100.0, 0.0]), np.zeros(2), np.array([7.6, 0.0]), occ.free, p).collided


def test_swept_check_prevents_tunnelling_through_a_thin_wall(make_box_map) -> None:
    occ = make_box_map(walls=((120, 0, 123, 300),))
    pose, a = np.array([115.5, 100.0, 0.0]), np.array([10.0, 0.0])
    swept = step_agent(pose, np.zeros(2), a, occ.free, AgentParams(swept_collision=True))
    end_only = step_agent(pose, np.zeros(2), a, occ.free, AgentParams(swept_collision=False))
    assert swept.collided and not end_only.collided  # the reference would jump over a 3 px wall


def test_leaving_the_map_collides(make_box_map) -> None:
    occ = make_box_map(border=0)
    r = step_agent(np.array([3.0, 100.0, 0.0]), np.zeros(2), np.array([-5.0, 0.0]), occ.free, AgentParams())
    assert r.collided


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"max_step": 0.0}, "max_step"),
        ({"momentum": 1.0}, "momentum"),
        ({"momentum": float("nan")}, "momentum"),
        ({"heading_smoothing": 0.0}, "heading_smoothing"),
        ({"footprint_px": 0}, "footprint_px"),
        ({"collision_mode": "bounce"}, "collision_mode"),
        ({"spawn_clearance": -1.0}, "spawn_clearance"),
    ],
)
def test_agent_params_validation(kwargs: dict, field: str) -> None:
    with pytest.raises(ValueError, match=field):
        AgentParams(**kwargs)
