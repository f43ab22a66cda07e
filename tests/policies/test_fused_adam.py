"""The fused Adam of the matt_diff preset is LeRobot's Adam: same fields, same update as torch's loop."""

from __future__ import annotations

import torch
from lerobot.optim.optimizers import AdamConfig, OptimizerConfig

from lerobot_matt.policies.fused_adam import FusedAdamConfig
from lerobot_matt.policies.matt_diff.configuration_matt_diff import MattDiffConfig


def _net(seed: int) -> torch.nn.Module:
    torch.manual_seed(seed)
    return torch.nn.Sequential(torch.nn.Conv1d(3, 8, 3), torch.nn.Mish(), torch.nn.Conv1d(8, 2, 1))


def test_fused_step_matches_torch_loop_adam() -> None:
    cfg = FusedAdamConfig(lr=3e-3, betas=(0.95, 0.999), eps=1e-8, weight_decay=1e-6)
    fused_net, loop_net = _net(0), _net(0)
    fused = cfg.build(fused_net.parameters())
    loop = torch.optim.Adam(
        loop_net.parameters(), lr=3e-3, betas=(0.95, 0.999), eps=1e-8, weight_decay=1e-6, foreach=False
    )
    assert fused.defaults["fused"] is True
    x = torch.randn(4, 3, 16, generator=torch.Generator().manual_seed(1))
    for _ in range(5):
        for net, opt in ((fused_net, fused), (loop_net, loop)):
            net(x).square().mean().backward()
            opt.step()
            opt.zero_grad()
    moved = False
    for a, b, start in zip(fused_net.parameters(), loop_net.parameters(), _net(0).parameters(), strict=True):
        torch.testing.assert_close(a, b, rtol=1e-5, atol=1e-6)
        moved |= not torch.equal(a, start)
    assert moved  # the parameters did change: the comparison is not between two untouched copies


def test_matt_diff_preset_is_the_diffusion_adam_on_the_fused_kernel() -> None:
    cfg = MattDiffConfig()
    preset = cfg.get_optimizer_preset()
    assert isinstance(preset, FusedAdamConfig) and isinstance(preset, AdamConfig)
    assert preset.type == "adam_fused"
    assert (preset.lr, tuple(preset.betas), preset.eps, preset.weight_decay) == (
        cfg.optimizer_lr,
        tuple(cfg.optimizer_betas),
        cfg.optimizer_eps,
        cfg.optimizer_weight_decay,
    )
    # A saved train config names the choice; draccus finds it again by that name.
    assert OptimizerConfig.get_choice_class("adam_fused") is FusedAdamConfig


def test_optimizer_fused_false_gives_lerobots_adam() -> None:
    preset = MattDiffConfig(optimizer_fused=False).get_optimizer_preset()
    assert type(preset) is AdamConfig
    assert isinstance(preset.build([torch.nn.Parameter(torch.zeros(2))]), torch.optim.Adam)
