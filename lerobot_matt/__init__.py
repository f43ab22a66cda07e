"""MATT-Diff for LeRobot: tracking world and env, expert planners, dataset builder, policies.

Importing this package registers everything LeRobot and gymnasium need and installs the plugin's
patches to upstream code:

* the gymnasium id ``lerobot_matt/Tracking-v0``;
* the LeRobot env config ``--env.type=matt_tracking``;
* the LeRobot policies ``--policy.type=matt_diff`` and ``--policy.type=matt_bc``;
* ``lerobot_matt.compat.install()``: the loader patch, the video-probe wrapper and the gloo teardown wait
  (docs/architecture.md, "Patches to upstream").

So ``import lerobot_matt``, and with it the import of any submodule, imports lerobot's config, env,
policy-config and dataset modules, and through them torch, torchvision, diffusers, ``datasets``, pandas
and pyarrow: LeRobot's plugin discovery imports the package once, before it parses ``--policy.type`` /
``--env.type``, so the draccus choices must be registered at import, and the patches must be in place
before LeRobot builds a dataset or a process group. Nothing of this is lazy. Measured 2026-12-21 on the
2-core box under load: 8-9 s of CPU (15-20 s wall), 97 % of it in the LeRobot imports of the env and
policy config registrations; the compat patches add about 0.01 s, their LeRobot modules being loaded by
then (``python -X importtime -c "import lerobot_matt"``). The world model's modules
(``lerobot_matt.envs.world``) import neither torch nor lerobot themselves, but importing them through the
package pays the package's import.
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("lerobot_policy_matt_diff")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0+unknown"

from lerobot_matt._registration import register_all

register_all()

__all__ = ["__version__", "register_all"]
