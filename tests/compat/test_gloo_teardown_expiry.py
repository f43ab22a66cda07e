"""Expiry of ``lerobot_matt/compat/gloo_teardown.py``: a structural check, not a reproduction.

The deadlock is a race of a few milliseconds between a gloo worker thread that needs the GIL and the
main thread joining it in ``~ProcessGroupGloo`` (seen about once in 13 ``accelerate launch`` runs). A
scenario that decides the race from Python was not found: with one rank the collectives complete on
the calling thread, and with two ranks the process group outlives the ``Reducer`` while a worker is busy
(both tried with torch 2.11.0). So this checks the preconditions the wrapper was written for: the torch
release it was measured with, and DDP holding the group in its C++ ``Reducer`` (the path whose destructor
joins the workers with the GIL held).
"""

from __future__ import annotations

from pathlib import Path

import torch
import torch.distributed as dist
from torch.nn.parallel import DistributedDataParallel

FILE = "lerobot_matt/compat/gloo_teardown.py"
# The releases whose teardown was seen to deadlock (py-spy stacks of stalled ranks, 2026-12).
SEEN_WITH = ("2.11",)


def test_the_installed_torch_is_a_release_the_deadlock_was_seen_with() -> None:
    release = ".".join(torch.__version__.split("+")[0].split(".")[:2])
    assert release in SEEN_WITH, (
        f"torch {torch.__version__} is not a release the gloo teardown deadlock was seen with "
        f"{SEEN_WITH}: run tests/policies/matt_diff/test_accelerate_launch.py about 20 times with "
        f"{FILE}'s apply() left out of lerobot_matt.compat.install(); if no rank stalls, upstream fixed "
        f"the deadlock (pytorch/pytorch#56297): delete {FILE}; else add {release} to SEEN_WITH"
    )


def test_ddp_still_holds_the_group_in_its_cpp_reducer(tmp_path: Path) -> None:
    dist.init_process_group("gloo", store=dist.FileStore(str(tmp_path / "store"), 1), rank=0, world_size=1)
    try:
        model = DistributedDataParallel(torch.nn.Linear(2, 2))
        reducer = getattr(model, "reducer", None)
        assert isinstance(reducer, torch._C._distributed_c10d.Reducer), (
            f"upstream changed the teardown path: DDP's reducer is {type(reducer)!r}, not the C++ Reducer "
            f"whose destructor drops the last reference to the group; check whether the gloo teardown can "
            f"still deadlock and, if not, delete {FILE}"
        )
        del model, reducer
    finally:
        dist.destroy_process_group()
