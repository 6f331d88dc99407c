"""Composing a config: the shortcuts robodiag takes through Hydra's composition give exactly the
config Hydra's own code gives."""

from __future__ import annotations

from pathlib import Path

from omegaconf import OmegaConf


def _config_dir(tmp_path: Path) -> str:
    """A --config-dir whose robot config chooses an option by a defaults-list interpolation."""
    (tmp_path / "robot").mkdir()
    (tmp_path / "fault").mkdir()
    (tmp_path / "robot" / "interp.yaml").write_text(
        "# @package _global_\n"
        "defaults:\n"
        "  - /fault@acquire.diagnostic.classes.chosen: ${robot}\n"
        "  - _self_\n"
        "robot:\n"
        "  name: interp\n")
    (tmp_path / "fault" / "interp.yaml").write_text("friction_scale: 3.0\n")
    return str(tmp_path)


def test_a_defaults_list_interpolation_still_chooses_its_option(tmp_path):
    from robodiag.hydra_runtime import compose

    cfg = compose(_config_dir(tmp_path), ["+robot=interp", "+stage=plugins"])
    assert cfg.hydra.runtime.choices["fault@acquire.diagnostic.classes.chosen"] == "interp"
    assert OmegaConf.to_container(cfg.acquire.diagnostic.classes.chosen) == {
        "friction_scale": 3.0}


def test_the_lazy_map_of_known_choices_composes_what_hydra_composes(tmp_path, monkeypatch):
    from hydra._internal import defaults_list

    from robodiag.hydra_runtime import compose, lazy_interpolation_map

    lazy_interpolation_map()  # as the command line tunes itself (robodiag.command_tuning)
    lazy = defaults_list._create_interpolation_map
    assert lazy.__wrapped__ is not lazy
    config_dir = _config_dir(tmp_path)
    runs = [(None, ["+robot=delta_drv90l", "+stage=acquire", "fault=none"]),
            (config_dir, ["+robot=interp", "+stage=plugins"])]
    ours = [OmegaConf.to_yaml(compose(where, overrides)) for where, overrides in runs]
    monkeypatch.setattr(defaults_list, "_create_interpolation_map", lazy.__wrapped__)  # Hydra's
    hydras = [OmegaConf.to_yaml(compose(where, overrides)) for where, overrides in runs]
    assert ours == hydras


def test_a_recorded_choice_must_name_an_option_not_a_group_or_nothing():
    import pytest

    from robodiag.errors import ConfigError
    from robodiag.guard import judge, parse_argv

    # groups this run chooses nothing of (Hydra records its own choices over any set here)
    for made_up in ("robot=not_there", "hydra=launcher", "task=delta_pick_place"):
        group, _, option = made_up.partition("=")
        argv = ["+stage=plugins", f"+hydra.runtime.choices.{group}={option}"]
        if option == "delta_pick_place":  # a real option is kept
            judge(parse_argv(argv))
            continue
        with pytest.raises(ConfigError, match="is refused"):
            judge(parse_argv(argv))
