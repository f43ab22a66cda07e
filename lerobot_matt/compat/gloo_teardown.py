"""Let a gloo process group's worker threads go idle before it is destroyed, so that the exit cannot deadlock.

What it changes: ``torch.distributed.destroy_process_group`` and
``torch.distributed.distributed_c10d.destroy_process_group`` are wrapped. Written against torch 2.11.0
(accelerate 1.16, lerobot 0.6.1).

The deadlock (PyTorch 2.11, c10d ``ProcessGroupGloo``; seen at the end of ``accelerate launch --multi_gpu``
CPU runs of ``lerobot-train``, about once in 10-20 runs on a loaded 2-core machine): the last collective
of a run is the barrier before ``destroy_process_group``. A gloo worker thread (``pt_gloo_runloop``)
marks that barrier complete, which wakes the main thread, and only then drops its own reference to
the barrier's work. When that reference is the last one, freeing the work frees a tensor whose Python
object is owned by C++, and that needs the GIL. The main thread meanwhile returns from LeRobot's
``train()``; freeing DDP's ``Reducer`` drops the last reference to the process group, and
``~ProcessGroupGloo`` joins the worker threads while the main thread holds the GIL (Python deallocation
runs with it). Neither thread can go on: the main thread waits in ``std::thread::join``, the worker in
``gil_scoped_acquire`` (py-spy stacks of a stalled rank show exactly these two frames). The rank never
exits; torch's elastic agent waits for it forever. Whether the worker gets the GIL first is a race
of a few milliseconds (the GIL switch interval against the main thread's path to the destructor),
which is why it shows up only now and then, and more on a busy machine.

The workaround: :func:`apply` (run by ``lerobot_matt.compat.install()`` when ``lerobot_matt`` is
imported, as every ``lerobot-train`` process does through LeRobot's plugin discovery) wraps
``torch.distributed.destroy_process_group`` so that, before destroying anything, it waits with the GIL
released until every gloo worker thread of this process is parked (asleep, with no context switch over
:data:`QUIET_S`); a worker that still owes a GIL-needing release then gets the GIL at once and finishes.
The wait is bounded (:data:`MAX_WAIT_S`), needs Linux's ``/proc`` (elsewhere it returns at once) and
costs one :data:`QUIET_S` interval in a process that has gloo threads, nothing in one that has none.

Waits for: pytorch/pytorch#56297 (open since 2021: destructors of pybind-bound classes that block, named
``~ProcessGroupGloo`` joining its threads with the GIL held, can deadlock); pytorch/pytorch#154976
(release the GIL in the Python ``ProcessGroup`` binding's destructor) is about the Python object, while
the stalls here come from DDP's C++ ``Reducer`` dropping the last reference. Delete this module when a
torch release no longer stalls: ``tests/compat/test_gloo_teardown_expiry.py`` is a structural check (the
race could not be decided from Python): it fails on a torch release other than the one the deadlock was
seen with, or when DDP no longer holds the group in its C++ ``Reducer``, and says how to re-check
(``tests/policies/matt_diff/test_accelerate_launch.py`` without this wrapper).
"""

from __future__ import annotations

import functools
import logging
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

logger = logging.getLogger(__name__)

# The OS name torch 2.11 gives ProcessGroupGloo's worker threads (tests/test_gloo_teardown.py checks it).
GLOO_WORKER_THREAD = "pt_gloo_runloop"
# A thread waiting for the GIL wakes every switch interval (5 ms) to ask for it, and one with work runs:
# ten intervals without a context switch while the GIL is free means parked.
QUIET_S = 0.05
# A worker still inside a collective that the other ranks never join would never park; give up then.
MAX_WAIT_S = 10.0
_TASKS = Path("/proc/self/task")
_WRAPPED_FLAG = "_lerobot_matt_waits_for_gloo_workers"
_DESTROY = "destroy_process_group"


def gloo_worker_states() -> dict[str, tuple[str, int]]:
    """Thread id -> (scheduler state letter, voluntary + involuntary context switches) of every gloo
    worker thread of this process; empty without ``/proc`` or without gloo threads."""
    states: dict[str, tuple[str, int]] = {}
    try:
        tasks = list(_TASKS.iterdir())
    except OSError:
        return states
    for task in tasks:
        try:
            if (task / "comm").read_text().strip() != GLOO_WORKER_THREAD:
                continue
            stat = (task / "stat").read_text()
            status = (task / "status").read_text().splitlines()
        except OSError:
            continue  # the thread ended meanwhile
        state = stat[stat.rindex(")") + 2]  # the field after "(comm)"; comm itself may hold spaces
        # "voluntary_ctxt_switches:" and "nonvoluntary_ctxt_switches:"
        switches = sum(
            int(value)
            for key, _, value in (line.partition(":") for line in status)
            if key.endswith("ctxt_switches")
        )
        states[task.name] = (state, switches)
    return states


def wait_for_idle_gloo_workers(quiet_s: float = QUIET_S, max_wait_s: float = MAX_WAIT_S) -> bool:
    """Sleep (GIL released) until every gloo worker thread sleeps and has not switched for ``quiet_s``.

    True when they are idle (or there are none), False after ``max_wait_s``.
    """
    previous = gloo_worker_states()
    deadline = time.monotonic() + max_wait_s
    while previous:
        time.sleep(quiet_s)
        current = gloo_worker_states()
        if current == previous and all(state == "S" for state, _ in current.values()):
            return True
        if time.monotonic() > deadline:
            logger.warning(
                "gloo worker threads still busy after %.0f s; destroying the process group anyway", max_wait_s
            )
            return False
        previous = current
    return True


def _waiting(destroy: Callable[..., Any]) -> Callable[..., Any]:
    @functools.wraps(destroy)
    def destroy_process_group(*args: Any, **kwargs: Any) -> Any:
        wait_for_idle_gloo_workers()
        return destroy(*args, **kwargs)

    setattr(destroy_process_group, _WRAPPED_FLAG, True)
    return destroy_process_group


def apply() -> bool:
    """Wrap ``destroy_process_group`` in ``torch.distributed`` and its ``distributed_c10d`` (idempotent).

    Returns whether it is installed (False where torch has no distributed support)."""
    import torch.distributed as dist

    if not dist.is_available():
        return False
    from torch.distributed import distributed_c10d

    # Both names: accelerate calls torch.distributed.destroy_process_group, other code the c10d one.
    for module in (dist, distributed_c10d):
        current = getattr(module, _DESTROY)
        if not getattr(current, _WRAPPED_FLAG, False):
            setattr(module, _DESTROY, _waiting(current))
    return True


def remove() -> None:
    """Put torch's own ``destroy_process_group`` back under both names (idempotent)."""
    import torch.distributed as dist

    if not dist.is_available():
        return
    from torch.distributed import distributed_c10d

    for module in (dist, distributed_c10d):
        current = getattr(module, _DESTROY)
        if getattr(current, _WRAPPED_FLAG, False):
            setattr(module, _DESTROY, current.__wrapped__)


def is_installed() -> bool:
    import torch.distributed as dist

    return dist.is_available() and bool(getattr(getattr(dist, _DESTROY), _WRAPPED_FLAG, False))
