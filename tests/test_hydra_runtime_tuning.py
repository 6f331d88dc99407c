"""Registering robodiag's configs changes only Hydra's ConfigStore and version base; the
process-wide tuning (robodiag.command_tuning) is the command line's alone, and each of its
Hydra and OmegaConf changes stands back under a release it was not verified on."""

from __future__ import annotations

import copy
import json
import subprocess
import sys
import threading
from pathlib import Path

import pytest
from omegaconf import OmegaConf

import robodiag
from robodiag import hydra_runtime, node_copy

#: Before robodiag is imported: what the tuning would replace, as Hydra and OmegaConf ship it.
ORIGINALS = """
import gc, json, sys
import hydra.core.config_store as config_store
import hydra.core.utils as job_utils
import omegaconf._utils as utils
import omegaconf.basecontainer as basecontainer
import omegaconf.omegaconf as omegaconf_module
from hydra._internal import defaults_list

def current():
    return {"get_yaml_loader": utils.get_yaml_loader,
            "basecontainer.copy": basecontainer.copy,
            "omegaconf.copy": omegaconf_module.copy,
            "config_store.copy": config_store.copy,
            "ConfigStore.__deepcopy__": vars(config_store.ConfigStore).get("__deepcopy__"),
            "_create_interpolation_map": defaults_list._create_interpolation_map,
            "job_utils.copy": job_utils.copy, "_save_config": job_utils._save_config}

def patched():
    return [name for name, value in current().items() if value is not ORIGINAL[name]]

ORIGINAL = current()
"""

LIBRARY_USE = ORIGINALS + """
import robodiag, robodiag.app
from robodiag.testing import compose
compose(["+robot=delta_drv90l", "+stage=detect"])
robodiag.run(["+stage=plugins", f"hydra.run.dir={sys.argv[1]}", "quiet=true"])
print(json.dumps({"file": robodiag.__file__, "frozen": gc.get_freeze_count(),
                  "patched": patched()}))
"""

COMMAND = ORIGINALS + """
import atexit
from pathlib import Path

STATE = Path(sys.argv[1])

def record():  # run by the command's exit (robodiag.cli.leave runs the exit handlers)
    from hydra.core.config_store import ConfigStore
    stored = ConfigStore.instance().repo["robodiag_hydra_only.yaml"]  # made by registering
    STATE.write_text(json.dumps({
        "frozen": gc.get_freeze_count(), "patched": patched(), "at_compose": at_compose,
        "registered_frozen": not any(o is stored for o in gc.get_objects())}))

atexit.register(record)
from robodiag import hydra_runtime
session, at_compose = hydra_runtime.hydra_session, []

def first_session(*args, **kwargs):  # what is tuned when the command first sets Hydra up
    if not at_compose:
        at_compose.append(patched())
    return session(*args, **kwargs)

hydra_runtime.hydra_session = first_session
sys.argv = ["robodiag", "+stage=plugins", f"hydra.run.dir={sys.argv[2]}", "quiet=true"]
from robodiag.cli import entry
entry()
"""

TUNED = ["get_yaml_loader", "basecontainer.copy", "omegaconf.copy", "config_store.copy",
         "ConfigStore.__deepcopy__", "_create_interpolation_map", "job_utils.copy",
         "_save_config"]


def _python(code: str, *args: str, cwd: Path) -> str:
    return subprocess.run([sys.executable, "-c", code, *args], cwd=cwd, capture_output=True,
                          text=True, check=True, timeout=120).stdout


def test_library_use_leaves_hydra_omegaconf_and_the_collector_alone(tmp_path: Path) -> None:
    out = _python(LIBRARY_USE, str(tmp_path / "run"), cwd=tmp_path)
    seen = json.loads(out.strip().splitlines()[-1])
    assert Path(seen["file"]) == Path(robodiag.__file__)  # this checkout's robodiag
    assert seen["frozen"] == 0
    assert seen["patched"] == []
    assert (tmp_path / "run" / "summary.json").is_file()  # the run did run


def test_the_command_tunes_its_own_process(tmp_path: Path) -> None:
    state = tmp_path / "state.json"
    _python(COMMAND, str(state), str(tmp_path / "run"), cwd=tmp_path)
    seen = json.loads(state.read_text())
    assert seen["frozen"] > 0
    assert seen["registered_frozen"]  # frozen again once the configs were registered
    assert seen["patched"] == TUNED
    assert seen["at_compose"] == [TUNED]  # tuned before it composed


def test_two_threads_register_once(monkeypatch: pytest.MonkeyPatch) -> None:
    from robodiag import schema

    calls: list[str] = []
    both_in = threading.Event()

    def register() -> None:  # the first caller waits for a second one to come in too
        calls.append(threading.current_thread().name)
        if len(calls) == 1:
            both_in.wait(timeout=0.2)  # the window the second would come in
        else:
            both_in.set()

    monkeypatch.setattr(hydra_runtime, "_registered", False)
    monkeypatch.setattr(schema, "register_configs", register)
    threads = [threading.Thread(target=hydra_runtime.register_configs, name=f"t{n}")
               for n in range(2)]
    for thread in threads:
        thread.start()
    for thread in threads:
        thread.join()
    assert len(calls) == 1
    hydra_runtime.register_configs()
    assert len(calls) == 1


def test_after_registering_runs_once_registered(monkeypatch: pytest.MonkeyPatch) -> None:
    from robodiag import schema

    monkeypatch.setattr(hydra_runtime, "_registered", False)
    monkeypatch.setattr(schema, "register_configs", lambda: None)
    ran: list[str] = []
    hydra_runtime.after_registering(lambda: ran.append("later"))
    assert ran == []
    hydra_runtime.register_configs()
    hydra_runtime.after_registering(lambda: ran.append("now"))
    hydra_runtime.register_configs()
    assert ran == ["later", "now"]


OVERRIDES = ["+robot=delta_drv90l", "+stage=diagnose", "classifier=svm_ovo"]


def _composed() -> str:
    return OmegaConf.to_yaml(hydra_runtime.compose(None, OVERRIDES))


def test_the_store_is_copied_under_another_hydra(monkeypatch: pytest.MonkeyPatch) -> None:
    import hydra
    from hydra.core.config_store import ConfigStore

    hydra_runtime.share_config_store()
    store = ConfigStore.instance()
    assert copy.deepcopy(store) is store
    shared = _composed()
    monkeypatch.delattr(ConfigStore, "__deepcopy__")
    with monkeypatch.context() as m:  # the version only while the tuning looks at it: a
        m.setattr(hydra, "__version__", "1.4.0")  # composed config records Hydra's version
        hydra_runtime.share_config_store()
    assert "__deepcopy__" not in vars(ConfigStore)
    assert copy.deepcopy(store) is not store
    assert _composed() == shared


def test_the_map_of_choices_is_hydras_under_another_hydra(
        monkeypatch: pytest.MonkeyPatch) -> None:
    import hydra
    from hydra._internal import defaults_list

    hydra_runtime.lazy_interpolation_map()
    lazy = defaults_list._create_interpolation_map
    hydras = lazy.__wrapped__
    assert lazy is not hydras
    with_lazy = _composed()
    monkeypatch.setattr(defaults_list, "_create_interpolation_map", hydras)
    with monkeypatch.context() as m:
        m.setattr(hydra, "__version__", "1.4.0")
        hydra_runtime.lazy_interpolation_map()
    assert defaults_list._create_interpolation_map is hydras
    assert _composed() == with_lazy


def test_nodes_are_copied_by_copy_deepcopy_under_another_omegaconf(
        monkeypatch: pytest.MonkeyPatch) -> None:
    import omegaconf

    node_copy.copy_nodes_with_deep_copy()
    node = OmegaConf.create({"a": {"b": [1, {"c": "${x}"}]}, "x": 2})
    by_node = node_copy.deep_copy(node)
    assert by_node is not node and by_node == node
    composed = _composed()

    def refused(*args: object) -> None:
        raise AssertionError("deep_copy copied node by node under another OmegaConf")

    monkeypatch.setattr(omegaconf, "__version__", "2.4.0")
    monkeypatch.setattr(node_copy, "_copied", refused)
    by_copy = node_copy.deep_copy(node)
    assert by_copy is not node and by_copy == node
    assert OmegaConf.to_yaml(by_copy) == OmegaConf.to_yaml(by_node)
    assert _composed() == composed


def test_a_job_saves_its_configs_as_hydra_does_under_another_hydra(
        monkeypatch: pytest.MonkeyPatch) -> None:
    import hydra
    import hydra.core.utils as job_utils

    from robodiag.config_yaml import save_job_configs_with_libyaml, save_node

    def hydras(cfg: object, filename: str, output_dir: Path) -> None:  # stands for Hydra's own
        raise AssertionError("not called")

    monkeypatch.setattr(job_utils, "_save_config", hydras)
    monkeypatch.setattr(hydra, "__version__", "1.4.0")
    save_job_configs_with_libyaml()
    assert job_utils._save_config is hydras
    monkeypatch.setattr(hydra, "__version__", "1.3.2")
    save_job_configs_with_libyaml()
    assert job_utils._save_config is save_node
