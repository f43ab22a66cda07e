import math

import torch

from lerobot_matt.policies.matt_diff.encoders import (
    unpack_targets,
    world_to_agent_covariances,
    world_to_agent_points,
)


def test_point_ahead_of_agent_is_on_positive_x() -> None:
    # Heading pi/2 points to +y (down in image coordinates); a point 10 px below is straight ahead.
    pose = torch.tensor([[100.0, 50.0, math.pi / 2]])
    pts = torch.tensor([[[100.0, 60.0], [110.0, 50.0]]])
    q = world_to_agent_points(pts, pose)
    torch.testing.assert_close(q, torch.tensor([[[10.0, 0.0], [0.0, -10.0]]]), atol=1e-5, rtol=0)


def test_transform_preserves_distances_and_covariance_invariants() -> None:
    gen = torch.Generator().manual_seed(0)
    pose = torch.cat([torch.rand(4, 2, generator=gen) * 300, torch.rand(4, 1, generator=gen) * 6], -1)
    pts = torch.rand(4, 5, 2, generator=gen) * 300
    q = world_to_agent_points(pts, pose)
    torch.testing.assert_close(q.norm(dim=-1), (pts - pose[:, None, :2]).norm(dim=-1))
    a = torch.randn(4, 5, 2, 2, generator=gen)
    cov = a @ a.transpose(-1, -2)
    ego = world_to_agent_covariances(cov, pose[:, 2])
    torch.testing.assert_close(torch.linalg.det(ego), torch.linalg.det(cov), rtol=1e-4, atol=1e-4)
    torch.testing.assert_close(ego.diagonal(dim1=-2, dim2=-1).sum(-1), cov.diagonal(dim1=-2, dim2=-1).sum(-1))


def test_unpack_targets_builds_symmetric_covariances() -> None:
    targets = torch.tensor([[[1.0, 2.0, 9.0, 3.0, 4.0]]])
    mu, cov = unpack_targets(targets)
    assert mu.tolist() == [[[1.0, 2.0]]]
    assert cov.tolist() == [[[[9.0, 3.0], [3.0, 4.0]]]]
