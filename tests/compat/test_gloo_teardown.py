"""``lerobot_matt.compat.gloo_teardown``: destroy_process_group waits for parked gloo worker threads first.

The deadlock it prevents is a race (``tests/policies/matt_diff/test_accelerate_launch.py`` is its end-to-end
check); here: the wrapper is in place under both names and runs the wait before torch's function, the
thread name it looks for is the one the installed torch gives its gloo workers, and the idleness test
tells a running or GIL-waiting thread from a parked one.
"""

from __future__ import annotations

import threading
import time
from pathlib import Path

import pytest
import torch.distributed as dist
from torch.distributed import distributed_c10d

from lerobot_matt.compat import gloo_teardown

pytestmark = pytest.mark.skipif(not Path("/proc/self/task").is_dir(), reason="needs Linux /proc")


def test_both_names_are_wrapped_and_the_wait_comes_before_torch(monkeypatch: pytest.MonkeyPatch) -> None:
    assert gloo_teardown.is_installed()
    assert dist.destroy_process_group is not distributed_c10d.destroy_process_group  # two wrappers
    calls: list[str] = []
    monkeypatch.setattr(gloo_teardown, "wait_for_idle_gloo_workers", lambda: calls.append("wait") or True)
    for destroy in (dist.destroy_process_group, distributed_c10d.destroy_process_group):
        calls.clear()
        # No process group here: torch's own function ran (and refused), after the wait.
        with pytest.raises(AssertionError, match="Process group cannot be None"):
            destroy()
        assert calls == ["wait"]
    gloo_teardown.apply()  # idempotent: no wrapper around the wrapper
    inner = dist.destroy_process_group.__wrapped__  # type: ignore[attr-defined]
    assert inner is distributed_c10d.destroy_process_group.__wrapped__  # type: ignore[attr-defined]
    assert inner.__module__ == "torch.distributed.distributed_c10d"  # torch's own function inside


def test_the_installed_torch_names_its_gloo_workers_as_expected(tmp_path: Path) -> None:
    store = dist.FileStore(str(tmp_path / "store"), 1)
    dist.init_process_group("gloo", store=store, rank=0, world_size=1)
    try:
        dist.barrier()
        workers = gloo_teardown.gloo_worker_states()
        assert len(workers) >= 1, "no pt_gloo_runloop thread: the wait would silently do nothing"
        assert gloo_teardown.wait_for_idle_gloo_workers(max_wait_s=5.0)
    finally:
        dist.destroy_process_group()
    assert not dist.is_initialized()


def _named_thread(target: object, stop: threading.Event) -> tuple[threading.Thread, str]:
    ready = threading.Event()
    ids: list[int] = []

    def run() -> None:
        ids.append(threading.get_native_id())
        ready.set()
        target(stop)  # type: ignore[operator]

    thread = threading.Thread(target=run, daemon=True)
    thread.start()
    ready.wait()
    tid = str(ids[0])
    (Path("/proc/self/task") / tid / "comm").write_text(gloo_teardown.GLOO_WORKER_THREAD)
    return thread, tid


def test_a_running_thread_is_busy_and_a_parked_one_is_idle() -> None:
    stop = threading.Event()

    def spin(stop: threading.Event) -> None:  # runs Python, so it keeps taking the GIL back
        while not stop.is_set():
            sum(range(1000))

    thread, tid = _named_thread(spin, stop)
    try:
        assert tid in gloo_teardown.gloo_worker_states()
        assert not gloo_teardown.wait_for_idle_gloo_workers(quiet_s=0.05, max_wait_s=0.5)
    finally:
        stop.set()
        thread.join()

    park = threading.Event()
    thread, tid = _named_thread(lambda _stop: park.wait(), threading.Event())  # blocks, no timeout
    try:
        time.sleep(0.1)
        t0 = time.monotonic()
        assert gloo_teardown.wait_for_idle_gloo_workers(quiet_s=0.05, max_wait_s=5.0)
        assert time.monotonic() - t0 < 1.0
    finally:
        park.set()
        thread.join()
