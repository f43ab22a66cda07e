"""Discovery shim: LeRobot imports the distribution name ``lerobot_policy_matt_diff``.

``register_third_party_plugins()`` calls ``importlib.import_module(<distribution Name>)``; importing
``lerobot_matt`` registers the ``matt_tracking`` env config, the gym id and the policies.
"""

import lerobot_matt  # noqa: F401
