"""MATT-Diff for LeRobot: tracking world and env, expert planners, dataset builder, policies.

Importing this package registers everything LeRobot and gymnasium need:

* the gymnasium id ``lerobot_matt/Tracking-v0``;
* the LeRobot env config ``--env.type=matt_tracking``;
* the LeRobot policies ``--policy.type=matt_diff`` and ``--policy.type=matt_bc``.

The world model (``lerobot_matt.envs.world``) is pure numpy and imports neither torch nor lerobot;
the registrations below that need lerobot are imported lazily only if lerobot is importable.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("lerobot_policy_matt_diff")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

from lerobot_matt._registration import register_all

register_all()

__all__ = ["__version__", "register_all"]
