"""The process-wide tuning of a short ``robodiag`` command (robodiag.cli.entry).

A command composes a few configs and exits within seconds; :func:`tune_for_command` makes
that start-up cheaper by changing how Hydra, OmegaConf and the interpreter's garbage collector
work for the rest of the process. The composed configs are the same (tests/test_node_copy.py,
tests/test_yaml_reading.py, tests/test_core_composition.py and
tests/test_hydra_runtime_tuning.py compare them with and without).

Only the command line applies it: importing robodiag or calling it as a library
(``robodiag.run``, ``robodiag.testing.compose``) changes none of this in the host process
(tests/test_hydra_runtime_tuning.py).
"""

from __future__ import annotations

import gc

_tuned = False


def tune_for_command() -> None:
    """From now on in this process (once; nothing to restore):

    - config files are read by libyaml's parser (robodiag.yaml_reading);
    - OmegaConf and Hydra's ConfigStore copy config nodes with robodiag.node_copy;
    - a copy of Hydra's ConfigStore is the store itself, and Hydra builds a config's map of
      known choices only when a default is an interpolation (robodiag.hydra_runtime);
    - a job's saved configs are written by libyaml where it writes alike
      (robodiag.config_yaml);
    - the objects alive now, and again those alive once robodiag's configs are registered,
      are left out of every later garbage collection (:func:`freeze_long_lived`).
    """
    global _tuned
    if _tuned:
        return
    from robodiag import hydra_runtime
    from robodiag.config_yaml import save_job_configs_with_libyaml
    from robodiag.node_copy import copy_nodes_with_deep_copy
    from robodiag.yaml_reading import read_configs_with_libyaml

    _tuned = True
    read_configs_with_libyaml()
    copy_nodes_with_deep_copy()
    hydra_runtime.share_config_store()
    hydra_runtime.lazy_interpolation_map()
    save_job_configs_with_libyaml()
    freeze_long_lived()  # the modules imported so far, before the plugins load
    hydra_runtime.after_registering(freeze_long_lived)  # the plugins and the ConfigStore


def freeze_long_lived() -> None:
    """Leave the objects made so far (the imported modules, the plugins' registrations, the
    ConfigStore) out of every later garbage collection of this process (``gc.freeze``): in a
    short command they live as long as the process.

    A full collection walks every tracked object; the first one would come while the plugins
    load (about 30 ms, charged to whichever module is being imported then), and each later
    one would walk these again. Frozen objects are still freed by reference counting.
    """
    gc.freeze()
