"""LeRobot's ``lerobot-edit-dataset`` on our datasets: the same tool and arguments, with the fixes it needs.

Plain ``lerobot-edit-dataset`` cannot edit our datasets (LeRobot 0.6.1, datasets 4.8.5): its row selection
and concatenation go through pandas, where the Array2D/Array3D columns hit bugs in ``datasets``
(``compat.pandas_array_fix``), and ``delete_episodes`` / ``split`` cannot aggregate (4, 1, 1) statistics
of a non-image feature (``compat.nested_stats_fix``). ``lerobot-edit-dataset`` imports no plugin, so the
fixes cannot reach it from our package; :func:`edit_dataset` applies them in this process and runs
LeRobot's own ``edit_dataset`` unchanged. Afterwards every dataset the operation wrote
(``compat.edit_dataset_outputs``) gets its episode-metadata locations repaired
(``compat.episode_meta_locations``), our statistics back (``norm_stats.restore_stats``) and, when its
sources carry our provenance, ``meta/matt_build.json``, ``meta/matt_episodes.jsonl`` and the card
(``edit_provenance.carry_provenance``).
"""

from __future__ import annotations

import shlex
from collections.abc import Sequence

from lerobot_matt.compat import nested_stats_fix, pandas_array_fix
from lerobot_matt.compat.edit_dataset_outputs import EditResult, recording_outputs
from lerobot_matt.compat.episode_meta_locations import fix_episode_meta_locations
from lerobot_matt.dataset_builders.edit_provenance import carry_provenance
from lerobot_matt.dataset_builders.norm_stats import restore_stats
from lerobot_matt.dataset_builders.provenance import BUILD_META


def edit_dataset(argv: Sequence[str]) -> list[EditResult]:
    """Run ``lerobot-edit-dataset`` with ``argv`` (its own arguments) and post-process what it wrote."""
    import draccus
    from lerobot.scripts import lerobot_edit_dataset as script

    pandas_array_fix.apply()
    nested_stats_fix.apply()
    cfg = draccus.parse(script.EditDatasetConfig, args=list(argv))
    with recording_outputs(script) as written:
        script.edit_dataset(cfg)
    command = "lerobot-matt edit-dataset " + shlex.join(argv)
    for res in written:
        fix_episode_meta_locations(res.root)
        restore_stats(res.root)
        ours = [s for s in res.sources if (s / BUILD_META).is_file()]
        if ours and len(ours) != len(res.sources):
            missing = sorted(str(s) for s in res.sources if s not in ours)
            raise FileNotFoundError(f"{res.operation}: {BUILD_META} missing in {missing}")
        if ours:
            carry_provenance(res.sources, res.root, res.repo_id, res.operation, command)
    return written
