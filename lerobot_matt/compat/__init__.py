"""Every change this plugin makes to upstream code or its output (LeRobot, datasets, torch), one module each.

Nothing else in the package assigns to a foreign module or class. Each module's docstring says what it
changes and why, the upstream versions it was written against (lerobot 0.6.1, datasets 4.8.5, pandas
2.3.3, pyarrow 26.0.1, torch 2.11.0), the upstream issue or fix it waits for, and when it can be deleted;
``tests/compat/test_<module>_expiry.py`` runs the unpatched upstream code on the case the module exists
for and fails, naming the module to delete, once upstream no longer needs it. docs/architecture.md
("Patches to upstream") has the table.

Installed by :func:`install` (``register_all()``, i.e. ``import lerobot_matt``):

* ``loader_patch``: LeRobot's ``DatasetReader`` delta query / ``get_item`` / pickling, for our datasets only
  (speed; ``LEROBOT_MATT_LOADER_PATCH=0`` leaves it out);
* ``video_probe``: ``LeRobotDataset.__init__`` skips the torchcodec probe for a local dataset without
  video features, and LeRobot's probe warning is one line;
* ``gloo_teardown``: ``destroy_process_group`` waits for idle gloo worker threads (torch exit deadlock).

Installed when a MATT configuration module is imported:

* ``saved_config_migration``: ``PreTrainedConfig.from_pretrained`` and the decoding of ``TrainPipelineConfig``
  migrate a MATT config saved by an older version of the plugin.

Applied where they are needed, in that process:

* ``pandas_array_fix``: ``datasets``' pandas ArrayXD dtype and array (``lerobot-matt edit-dataset``,
  ``merge-datasets``);
* ``nested_stats_fix``: ``aggregate_stats`` as ``lerobot.datasets.dataset_tools`` calls it (``edit-dataset``);
* ``edit_dataset_outputs``: records what ``lerobot-edit-dataset``'s operations wrote (``edit-dataset``, for
  the duration of the call);
* ``fast_write``: three bypasses inside LeRobot's ``save_episode`` (the builder, for the duration of the
  call);
* ``episode_meta_locations``: repairs the ``meta/episodes`` location columns that LeRobot's aggregation
  writes (``edit-dataset``, ``merge-datasets``).
"""

from __future__ import annotations


def install() -> None:
    """Install the patches every process of the plugin gets (idempotent; ``ValueError`` for an unknown
    ``LEROBOT_MATT_LOADER_PATCH`` value, before anything is installed)."""
    from lerobot_matt.compat import gloo_teardown, loader_patch, video_probe

    loader_patch.install_from_env()
    video_probe.apply()
    gloo_teardown.apply()
