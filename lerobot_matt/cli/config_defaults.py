"""Command-line options backed by a config dataclass: the dataclass field holds the one default.

``add_field_option(p, "--max-steps", BuildConfig, "steps (default %(default)s)", type=int)`` gives the option
the default of ``BuildConfig.max_steps`` (``field_default``) and shows it in the help; ``config_kwargs``
hands the parsed values back to the dataclass.
"""

from __future__ import annotations

import argparse
import dataclasses
from typing import Any


def field_default(cls: type, name: str) -> Any:
    """The default of field ``name`` of the dataclass ``cls`` (a fresh one where it has a factory)."""
    for f in dataclasses.fields(cls):
        if f.name != name:
            continue
        if f.default is not dataclasses.MISSING:
            return f.default
        if f.default_factory is not dataclasses.MISSING:
            return f.default_factory()
        raise ValueError(f"{cls.__name__}.{name} has no default")
    raise ValueError(f"{cls.__name__} has no field {name!r}")


def config_kwargs(args: argparse.Namespace, cls: type, **overrides: Any) -> dict[str, Any]:
    """Keyword arguments of ``cls``: each parsed option whose ``dest`` is a field name, then ``overrides``."""
    values = {f.name: getattr(args, f.name) for f in dataclasses.fields(cls) if hasattr(args, f.name)}
    return {**values, **overrides}


def add_field_option(
    parser: argparse._ActionsContainer,
    flag: str,
    cls: type,
    help: str,
    *,
    field: str | None = None,
    **kwargs: Any,
) -> None:
    """``parser.add_argument(flag, ...)`` with the default of field ``field`` of ``cls`` (by default the
    flag's name: ``--max-steps`` -> ``max_steps``); ``help`` shows it with ``%(default)s``."""
    name = field or flag.removeprefix("--").replace("-", "_")
    parser.add_argument(flag, default=field_default(cls, name), help=help, **kwargs)
