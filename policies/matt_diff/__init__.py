"""MATT-Diff policy plugin for LeRobot (``--policy.type=matt_diff``).

``configuration_matt_diff`` registers the config (imported by ``lerobot_matt._registration``);
LeRobot's factory then finds ``modeling_matt_diff.MattDiffPolicy`` and
``processor_matt_diff.make_matt_diff_pre_post_processors`` by naming convention.
"""
