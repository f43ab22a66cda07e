"""Run a documented bash block for real, with the project's programs answered by this test process.

bash runs the block as written (variables, loops, globs, brace expansion, ``$(...)``, pipes, heredocs),
in a folder of its own, with ``PATH`` starting at a folder of shims named after the programs in
``SHIMMED``. A shim hands its argument vector, its working directory and its stdin/stdout/stderr (as
file descriptors, over a Unix socket) to this process, which runs the call in-process with those
descriptors as its standard streams and returns the exit code. So a pipe into ``tee`` or a heredoc into
``python -`` behaves as in a terminal, while the commands share this process's imports (a fresh
``lerobot-matt`` process costs seconds of imports) and its monkeypatches (the Hub is intercepted here).
Every other program (``seq``, ``which``, ``tar``, ``mkdir``...) is the system's own.
"""

from __future__ import annotations

import contextlib
import io
import json
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
import traceback
from collections.abc import Callable, Iterator
from dataclasses import dataclass, field
from pathlib import Path

SHIMMED: tuple[str, ...] = ("lerobot-matt", "lerobot-train", "lerobot-eval", "accelerate", "python")
SHIMMED += ("python3", "make", "pip", "git")
_HEADER = 16  # bytes: the length of the JSON message that follows, in ASCII digits

_SHIM = """#!{python} -S
import json, os, socket, sys
s = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
s.connect(os.environ["DOCS_SHELL_SOCKET"])
msg = json.dumps({{"argv": [os.path.basename(sys.argv[0]), *sys.argv[1:]], "cwd": os.getcwd()}}).encode()
socket.send_fds(s, [b"%16d" % len(msg)], [0, 1, 2])
s.sendall(msg)
reply = b""
while not reply.endswith(b"\\n"):
    chunk = s.recv(64)
    if not chunk:
        sys.exit(70)
    reply += chunk
sys.exit(int(reply))
"""


@dataclass(frozen=True)
class Call:
    program: str  # the name it was called by: "lerobot-matt", "python", ...
    args: tuple[str, ...]
    cwd: Path

    @property
    def line(self) -> str:
        return " ".join((self.program, *self.args))


@dataclass
class Completed:
    returncode: int
    output: str  # bash's stdout and stderr, with what the in-process calls wrote to them
    calls: list[tuple[Call, int]] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)  # tracebacks of calls that raised


Handler = Callable[[Call], int]


def _recv_exact(conn: socket.socket, n: int) -> bytes:
    data = b""
    while len(data) < n:
        chunk = conn.recv(n - len(data))
        if not chunk:
            raise ConnectionError("the shim closed the connection mid-message")
        data += chunk
    return data


@contextlib.contextmanager
def _streams(fds: list[int], cwd: Path) -> Iterator[None]:
    """The call's stdin/stdout/stderr as this process's (file descriptors and sys.std*), in its cwd."""
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    saved_fds = [os.dup(i) for i in (0, 1, 2)]
    saved_sys = (sys.stdin, sys.stdout, sys.stderr)
    saved_cwd = os.getcwd()
    for fd, target in zip(fds, (0, 1, 2), strict=True):
        os.dup2(fd, target)
    # Python-level writes must follow too: pytest's capture replaces sys.stdout with its own file.
    sys.stdin = io.TextIOWrapper(io.FileIO(0, "r", closefd=False))
    sys.stdout = io.TextIOWrapper(io.FileIO(1, "w", closefd=False), line_buffering=True)
    sys.stderr = io.TextIOWrapper(io.FileIO(2, "w", closefd=False), line_buffering=True)
    os.chdir(cwd)
    try:
        yield
    finally:
        os.chdir(saved_cwd)
        for stream in (sys.stdout, sys.stderr):
            with contextlib.suppress(ValueError, OSError):
                stream.flush()
        sys.stdin, sys.stdout, sys.stderr = saved_sys
        for fd, target in zip(saved_fds, (0, 1, 2), strict=True):
            os.dup2(fd, target)
            os.close(fd)


def _serve(conn: socket.socket, handler: Handler, done: Completed) -> None:
    header, fds, _, _ = socket.recv_fds(conn, _HEADER, 3)
    header += _recv_exact(conn, _HEADER - len(header))
    message = json.loads(_recv_exact(conn, int(header)))
    call = Call(message["argv"][0], tuple(message["argv"][1:]), Path(message["cwd"]))
    code = 1
    try:
        with _streams(fds, call.cwd):
            try:
                code = handler(call)
            except SystemExit as exc:  # argparse errors, sys.exit() in scripts
                if exc.code is None or isinstance(exc.code, int):
                    code = exc.code or 0
                else:
                    print(exc.code, file=sys.stderr)
            except BaseException:
                text = traceback.format_exc()
                done.errors.append(f"{call.line}\n{text}")
                print(text, file=sys.stderr)
    finally:
        for fd in fds:
            os.close(fd)
    done.calls.append((call, code))
    conn.sendall(f"{code}\n".encode())


def write_shims(folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    for name in SHIMMED:
        path = folder / name
        path.write_text(_SHIM.format(python=sys.executable))
        path.chmod(0o755)


def run_bash(
    script: str, cwd: Path, handler: Handler, env: dict[str, str] | None = None, timeout: float = 600
) -> Completed:
    """Run ``script`` with ``bash -e -o pipefail`` in ``cwd``; shimmed programs go to ``handler``."""
    # AF_UNIX paths are limited to about 100 bytes: the socket lives in a short folder of its own.
    with tempfile.TemporaryDirectory(prefix="docsh") as short:
        shims = Path(short) / "bin"
        write_shims(shims)
        venv_bin = cwd / ".venv" / "bin"  # the docs call .venv/bin/python from the checkout
        venv_bin.parent.mkdir(exist_ok=True)
        if venv_bin.is_symlink():  # left by an earlier block in this folder, its shims are gone
            venv_bin.unlink()
        venv_bin.symlink_to(shims)
        address = str(Path(short) / "s")
        server = socket.socket(socket.AF_UNIX, socket.SOCK_STREAM)
        server.bind(address)
        server.listen(1)
        server.settimeout(0.1)
        log_path = Path(short) / "log"
        full_env = {**os.environ, **(env or {})}
        full_env["PATH"] = f"{shims}{os.pathsep}{full_env.get('PATH', '')}"
        full_env["DOCS_SHELL_SOCKET"] = address
        done = Completed(returncode=-1, output="")
        with open(log_path, "w") as log:
            proc = subprocess.Popen(
                ["bash", "-e", "-o", "pipefail", "-c", script],
                cwd=cwd,
                env=full_env,
                stdin=subprocess.DEVNULL,
                stdout=log,
                stderr=subprocess.STDOUT,
                start_new_session=True,
            )
            deadline = time.monotonic() + timeout
            try:
                while proc.poll() is None:
                    if time.monotonic() > deadline:
                        os.killpg(proc.pid, signal.SIGKILL)
                        proc.wait()
                        raise TimeoutError(f"the block ran past {timeout} s:\n{log_path.read_text()[-4000:]}")
                    try:
                        conn, _ = server.accept()
                    except TimeoutError:
                        continue
                    with conn:
                        conn.settimeout(None)
                        _serve(conn, handler, done)
            finally:
                server.close()
        done.returncode = proc.returncode
        done.output = log_path.read_text(errors="replace")
        return done
