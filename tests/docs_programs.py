"""What a documented command line does in the test process: run it, or only check it against the CLI.

``run_call`` executes ``lerobot-matt`` / ``lerobot-train`` / ``lerobot-eval`` / ``python`` through their
own entry points. ``parse_call`` checks a line without executing it: every flag must exist and every
value parse with the program's own parser (argparse for ``lerobot-matt``, draccus through LeRobot's
``parser.wrap`` for ``lerobot-train`` / ``lerobot-eval``, accelerate's launch parser), plus the cheap
validation the CLI does before any work (``BuildConfig``, ``EvaluateConfig`` with its checkpoint
checks). Some programs are never executed here, only checked (``NEVER_RUN``).
"""

from __future__ import annotations

import argparse
import contextlib
import importlib.util
import io
import logging
import re
import runpy
import subprocess
import sys
import tarfile
import tomllib
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from .docs_blocks import ROOT
from .docs_shell import Call

NEVER_RUN = {
    "make": "its targets install packages or run the demo / the whole suite (tests/test_makefile.py)",
    "pip": "installs packages from the network",
    "git": "git archive only reads the checkout's history (it does stream the tree into the pipe)",
    "accelerate": "starts several processes or GPUs (tests/policies/matt_diff/test_accelerate_launch.py "
    "runs the documented 2-process launch)",
    "pytest": "it is this test suite",
}


class CommandFailed(AssertionError):
    """A documented line that its program rejects (the message names the line and the reason)."""


class _Parsed(Exception):
    """Raised right after a script's argparse parse succeeded, to stop it before it does any work."""


@contextlib.contextmanager
def _argv(argv: list[str]) -> Iterator[None]:
    saved = sys.argv
    sys.argv = argv
    try:
        yield
    finally:
        sys.argv = saved


@contextlib.contextmanager
def _root_logging() -> Iterator[None]:
    # lerobot-train / lerobot-eval replace the root logger's handlers (init_logging): put pytest's back.
    root = logging.getLogger()
    handlers, level = root.handlers[:], root.level
    try:
        yield
    finally:
        root.handlers[:] = handlers
        root.setLevel(level)


@contextlib.contextmanager
def _stop_after_argparse() -> Iterator[list[bool]]:
    parsed: list[bool] = []
    original = argparse.ArgumentParser.parse_args

    def parse_then_stop(self: argparse.ArgumentParser, *args: Any, **kwargs: Any) -> Any:
        original(self, *args, **kwargs)
        parsed.append(True)
        raise _Parsed

    argparse.ArgumentParser.parse_args = parse_then_stop  # type: ignore[method-assign]
    try:
        yield parsed
    except _Parsed:
        pass
    finally:
        argparse.ArgumentParser.parse_args = original  # type: ignore[method-assign]


_DOCSTRINGS: dict[tuple[type, str], Any] = {}


@contextlib.contextmanager
def _draccus_help_cached() -> Iterator[None]:
    """Memoise draccus' field docstrings: it re-reads every config class's source for the help text on
    each parse (about 2 s per lerobot-train line here); they depend on the source alone."""
    from draccus.wrappers import docstring

    original = docstring.get_attribute_docstring

    def cached(some_dataclass: type, field_name: str) -> Any:
        key = (some_dataclass, field_name)
        if key not in _DOCSTRINGS:
            _DOCSTRINGS[key] = original(some_dataclass, field_name)
        return _DOCSTRINGS[key]

    docstring.get_attribute_docstring = cached
    try:
        yield
    finally:
        docstring.get_attribute_docstring = original


def _lerobot_config(kind: str, args: tuple[str, ...]) -> Any:
    """The TrainPipelineConfig / EvalPipelineConfig ``args`` parse into (LeRobot's own parser)."""
    from lerobot.configs import parser
    from lerobot.configs.eval import EvalPipelineConfig
    from lerobot.configs.train import TrainPipelineConfig
    from lerobot.utils.import_utils import register_third_party_plugins

    config_class = TrainPipelineConfig if kind == "lerobot-train" else EvalPipelineConfig

    def parsed(cfg: Any) -> Any:
        return cfg

    # parser.wrap reads the config class from the annotation (a class, not a string, is needed).
    parsed.__annotations__ = {"cfg": config_class}
    register_third_party_plugins()
    with _argv([kind, *args]):
        return parser.wrap()(parsed)()


def _parse_lerobot_matt(args: tuple[str, ...]) -> None:
    from lerobot_matt.cli.main import build_parser

    namespace = build_parser().parse_args(list(args))
    if namespace.command == "build-dataset":
        from lerobot_matt.cli.build_dataset import config_from_args

        config_from_args(namespace)
    elif namespace.command == "evaluate":
        from lerobot_matt.cli.evaluate import build_config

        build_config(namespace)
    elif namespace.command == "edit-dataset":
        import draccus
        from lerobot.scripts.lerobot_edit_dataset import EditDatasetConfig

        draccus.parse(EditDatasetConfig, args=list(namespace.lerobot_args))


def _make_targets() -> set[str]:
    text = (ROOT / "Makefile").read_text()
    return set(re.findall(r"^([A-Za-z0-9_.-]+)\s*:(?!=)", text, flags=re.MULTILINE))


def _check_make(args: tuple[str, ...]) -> None:
    missing = [a for a in args if not a.startswith("-") and "=" not in a and a not in _make_targets()]
    if missing:
        raise CommandFailed(f"make: no target {missing} in the Makefile")


def _check_pip(args: tuple[str, ...]) -> None:
    extras = set(tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]["optional-dependencies"])
    for arg in args:
        match = re.fullmatch(r"\.\[([A-Za-z0-9_,-]+)\]", arg)
        if match is not None:
            unknown = sorted(set(match.group(1).split(",")) - extras)
            if unknown:
                raise CommandFailed(f"pip install {arg}: no extra {unknown} in pyproject.toml")


def _check_git(args: tuple[str, ...]) -> None:
    if args[:1] != ("archive",) or len(args) != 2:
        raise CommandFailed(f"git {' '.join(args)}: only `git archive REV` is checked here")
    shallow = subprocess.run(
        ["git", "rev-parse", "--is-shallow-repository"], cwd=ROOT, capture_output=True, text=True
    ).stdout.strip()
    found = subprocess.run(["git", "cat-file", "-e", f"{args[1]}^{{commit}}"], cwd=ROOT).returncode == 0
    if found:  # read-only: the commit's tree goes down the pipe, as in the docs
        subprocess.run(["git", "archive", args[1]], cwd=ROOT, stdout=sys.stdout.fileno(), check=True)
        return
    if shallow != "true":
        raise CommandFailed(f"git archive {args[1]}: no such commit in this checkout")
    # A shallow CI checkout lacks old commits: a one-file archive keeps the pipe into tar honest.
    with tarfile.open(fileobj=sys.stdout.buffer, mode="w|") as archive:
        info = tarfile.TarInfo("README.md")
        data = (ROOT / "README.md").read_bytes()
        info.size = len(data)
        archive.addfile(info, io.BytesIO(data))
    sys.stdout.flush()


def _python_target(args: tuple[str, ...]) -> tuple[str, str, list[str]]:
    """(kind, what, argv) of a python command line: ("c", code, ...), ("m", module, ...),
    ("stdin", "", ...) or ("script", path, ...)."""
    if not args:
        raise CommandFailed("python without arguments (an interactive prompt) is not a command")
    first, rest = args[0], list(args[1:])
    if first == "-c":
        return "c", rest[0], ["-c", *rest[1:]]
    if first == "-m":
        return "m", rest[0], [rest[0], *rest[1:]]
    if first == "-":
        return "stdin", "", ["-", *rest]
    if first.startswith("-"):
        raise CommandFailed(f"python option {first} is not handled by the docs check")
    return "script", first, [first, *rest]


def _check_pytest(argv: list[str]) -> None:
    paths = [a.split("::")[0] for a in argv[1:] if not a.startswith("-")]
    missing = [p for p in paths if not (ROOT / p).exists()]
    if missing:
        raise CommandFailed(f"python -m pytest: {missing} do not exist")


def _python(args: tuple[str, ...], run: bool) -> int:
    kind, what, argv = _python_target(args)
    if kind == "m" and what == "pytest":
        _check_pytest(argv)
        return 0
    if kind in ("c", "stdin"):
        code = what if kind == "c" else sys.stdin.read()
        compiled = compile(code, "<string>" if kind == "c" else "<stdin>", "exec")
        if run:
            with _argv(argv):
                exec(compiled, {"__name__": "__main__"})
        return 0
    if kind == "m" and importlib.util.find_spec(what) is None:
        raise CommandFailed(f"python -m {what}: no such module")
    if kind == "script" and not Path(what).is_file():
        raise CommandFailed(f"python {what}: no such file")
    with _argv(argv), contextlib.ExitStack() as stack:
        parsed = None if run else stack.enter_context(_stop_after_argparse())
        if kind == "m":
            runpy.run_module(what, run_name="__main__", alter_sys=True)
        else:
            runpy.run_path(what, run_name="__main__")
    if parsed is not None and not parsed:
        raise CommandFailed(f"python {' '.join(args)}: parsed no arguments (not an argparse program?)")
    return 0


def _check_accelerate(args: tuple[str, ...]) -> None:
    from accelerate.commands.launch import launch_command_parser

    if args[:1] != ("launch",):
        raise CommandFailed(f"accelerate {' '.join(args)}: only `accelerate launch` is checked here")
    launch = launch_command_parser().parse_args(list(args[1:]))
    script = Path(launch.training_script).name
    if script not in ("lerobot-train", "lerobot-eval"):
        raise CommandFailed(f"accelerate launch {launch.training_script}: not a LeRobot entry point")
    _lerobot_config(script, tuple(launch.training_script_args))


def parse_call(call: Call) -> int:
    """Check ``call`` without executing it; raises with the reason when its program rejects it."""
    with _draccus_help_cached():
        return _parse(call)


def _parse(call: Call) -> int:
    program = call.program.removesuffix("3")
    if program == "lerobot-matt":
        _parse_lerobot_matt(call.args)
    elif program in ("lerobot-train", "lerobot-eval"):
        _lerobot_config(program, call.args)
    elif program == "python":
        return _python(call.args, run=False)
    elif program == "accelerate":
        _check_accelerate(call.args)
    elif program == "make":
        _check_make(call.args)
    elif program == "pip":
        _check_pip(call.args)
    elif program == "git":
        _check_git(call.args)
    else:
        raise CommandFailed(f"no check for program {call.program!r}")
    return 0


def never_run(call: Call) -> bool:
    return call.program in NEVER_RUN or (
        call.program.startswith("python") and call.args[:2] == ("-m", "pytest")
    )


def run_call(call: Call) -> int:
    """Execute ``call`` in this process (programs in ``NEVER_RUN`` are only checked)."""
    if never_run(call):
        return parse_call(call)
    with _draccus_help_cached():
        return _run(call)


def _run(call: Call) -> int:
    program = call.program.removesuffix("3")
    if program == "lerobot-matt":
        from lerobot_matt.cli.main import main

        with _root_logging():
            return main(list(call.args))
    if program in ("lerobot-train", "lerobot-eval"):
        from lerobot.scripts import lerobot_eval, lerobot_train

        entry = lerobot_train.main if program == "lerobot-train" else lerobot_eval.main
        with _argv([program, *call.args]), _root_logging():
            entry()
        return 0
    if program == "python":
        return _python(call.args, run=True)
    raise CommandFailed(f"no way to run program {call.program!r}")
