"""Helpers for testing plugins: the composed config, a stage runner and small recordings.

A plugin author tests a stage the way the runner runs it, without MLflow or a run dir::

    from robodiag.testing import compose, run_stage, synthetic_recording

    cfg = compose(["+robot=delta_drv90l", "rules=my_rules"])
    out = run_stage("my_plugin.detect", {"recordings": synthetic_recording(4)}, cfg)

and checks every registered component against its kind's contract, in the style of
scikit-learn's ``check_estimator`` (:func:`check_contract`): built from the composed config,
checked against the kind's protocol, then exercised by the check the kind's plugin declares
with :func:`contract` (fit on synthetic recordings, a round trip through the model store,
predict).

Everything here uses only the core and numpy at import time.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from robodiag.context import StageContext
from robodiag.recording import ChannelSpec, Recording, make_labels

#: The synthetic 6-axis cycle of `synthetic_recording`: samples, sample time (s), joints.
N_SAMPLES, SAMPLE_TIME, JOINTS = 2411, 0.006, 6


def config_file(group: str, option: str) -> Path:
    """The YAML file of option `option` of config group `group`, from any config dir.

    Looks in the core's config dir and every installed plugin's (the search path), so a test
    names a config by group and option, not by where its package keeps it.
    """
    from robodiag.schema import config_dirs

    for root in config_dirs():
        path = root / group / f"{option}.yaml"
        if path.is_file():
            return path
    raise FileNotFoundError(f"no config file {group}/{option}.yaml in "
                            f"{', '.join(str(d) for d in config_dirs())}")


def compose(overrides: Sequence[str] = (), config_dirs: Sequence[str] = ()) -> Any:
    """The config `robodiag` composes for `overrides` (Hydra's compose API), as a DictConfig.

    `config_dirs`: extra config directories (like ``--config-dir``), searched first.
    """
    from hydra import compose as hydra_compose
    from hydra import initialize_config_dir
    from hydra.core.global_hydra import GlobalHydra

    from robodiag.paths import conf_dir
    from robodiag.schema import register_configs

    register_configs()
    extra = [f"hydra.searchpath=[{','.join(f'file://{Path(d).resolve()}' for d in config_dirs)}]"]
    GlobalHydra.instance().clear()
    try:
        with initialize_config_dir(str(conf_dir()), version_base="1.3"):
            return hydra_compose("config", overrides=[*list(overrides),
                                                      *(extra if config_dirs else [])])
    finally:
        GlobalHydra.instance().clear()


def stage_config(name: str, cfg: Any) -> Any:
    """The part of `cfg` that stage `name` reads (its ``config`` keys), resolved."""
    from omegaconf import DictConfig, OmegaConf

    from robodiag.registry import get_stage
    from robodiag.stage_keys import select_keys

    sd = get_stage(name)
    node = cfg if isinstance(cfg, DictConfig) else OmegaConf.create(dict(cfg))
    resolved = OmegaConf.create(OmegaConf.to_container(node, resolve=True))
    assert isinstance(resolved, DictConfig)
    return select_keys(resolved, sd.config)


def run_stage(name: str, inputs: Mapping[str, Any], cfg: Any,
              run_dir: str | Path | None = None) -> dict[str, Any]:
    """Run stage `name` on `inputs` with the part of `cfg` it reads, as the runner would.

    Checks what the runner checks: the stage's ``check`` first, then that it returns a dict
    with every artifact it declares in ``makes`` (and no undeclared one), and ``fault_detected``
    in the summary of a judging stage. No tracking and no files: the outputs are returned.
    """
    import tempfile

    from robodiag.registry import get_stage

    sd = get_stage(name)
    missing_inputs = [k for k in sd.needs if k not in inputs]
    if missing_inputs:
        raise KeyError(f"stage '{name}' needs {missing_inputs}")
    sub = stage_config(name, cfg)
    if sd.check is not None:
        sd.check(sub)
    with tempfile.TemporaryDirectory() as tmp:
        ctx = StageContext(stage=name.rsplit(".", 1)[-1], plugin=name,
                           run_dir=Path(run_dir or tmp), quiet=True)
        outputs = sd.fn(dict(inputs), sub, ctx)
    if not isinstance(outputs, dict):
        raise TypeError(f"stage '{name}' returned {type(outputs).__name__}, not a dict")
    reserved = {"metrics", "summary", "files", "text"}
    missing = [k for k in sd.makes if k not in outputs]
    unknown = [k for k in outputs if k not in sd.makes and k not in reserved]
    if missing or unknown:
        raise AssertionError(f"stage '{name}': missing outputs {missing}, undeclared {unknown}")
    if sd.judges and "fault_detected" not in outputs.get("summary", {}):
        raise AssertionError(f"stage '{name}' judges a robot but set no fault_detected")
    return outputs


def synthetic_channels(joints: int = JOINTS) -> tuple[ChannelSpec, ...]:
    """q_cmd, q_fb, qd_cmd, qd_fb, tau_fb of each joint, then one accelerometer (acc_z)."""
    specs = []
    for kind in ("q_cmd", "q_fb", "qd_cmd", "qd_fb", "tau_fb"):
        specs += [ChannelSpec(f"{kind}_{j}", kind, j) for j in range(1, joints + 1)]
    return tuple(specs) + (ChannelSpec("acc_z", "acc", None, "m/s^2", "z"),)


def synthetic_recording(
    n_cycles: int,
    fault: str = "none",
    severity: float = 1.0,
    seed: int = 0,
    n_samples: int = N_SAMPLES,
    robot: str = "delta_drv90l",
    fault_joint: int = 5,
) -> Recording:
    """Cycles of a smooth three-point task of a 6-axis arm, no twin needed (fast, seeded).

    `fault`: ``none``, ``friction`` (extra Coulomb + viscous torque and lag on `fault_joint`)
    or ``belt`` (an 11 Hz ripple in its angle error, torque and the accelerometer), scaled by
    `severity`. Labels say which; 31 channels (`synthetic_channels`).
    """
    rng = np.random.default_rng(seed)
    t = np.arange(n_samples) * SAMPLE_TIME
    period = t[-1] + SAMPLE_TIME
    j = np.arange(1, JOINTS + 1)
    amp = 0.4 + 0.1 * j
    phase = 0.3 * j
    w = 2 * np.pi * 3 / period  # three moves per cycle
    amp_c = amp * (1 + 0.002 * rng.standard_normal((n_cycles, 1, JOINTS)))
    arg = w * t[None, :, None] + phase
    q_cmd = amp_c * np.sin(arg)
    qd_cmd = amp_c * w * np.cos(arg)
    qdd = -amp_c * w * w * np.sin(arg)
    lag = 0.004 * np.ones(JOINTS)
    q_err = lag * qd_cmd + 2e-5 * rng.standard_normal(q_cmd.shape)
    tau = 2.0 * qdd + 5.0 * np.cos(q_cmd) + 0.8 * np.tanh(50 * qd_cmd)
    tau = tau + 0.05 * rng.standard_normal(tau.shape)
    acc = 0.3 * np.sin(2 * np.pi * 7 * t)[None, :]
    acc = acc + 0.02 * rng.standard_normal((n_cycles, n_samples))
    k = fault_joint - 1
    if fault == "friction":
        extra = severity * (1.5 * np.tanh(50 * qd_cmd[:, :, k]) + 2.0 * qd_cmd[:, :, k])
        tau[:, :, k] += extra
        q_err[:, :, k] += 2e-4 * extra
    elif fault == "belt":
        ripple = severity * np.sin(2 * np.pi * 11 * t)[None, :] * np.abs(qd_cmd[:, :, k])
        q_err[:, :, k] += 8e-4 * ripple + severity * 3e-4 * np.sign(qd_cmd[:, :, k])
        tau[:, :, k] += 0.6 * ripple
        acc += 0.2 * severity * np.sin(2 * np.pi * 11 * t)[None, :]
    elif fault != "none":
        raise ValueError(f"synthetic_recording: fault is none, friction or belt, not {fault!r}")
    q_fb = q_cmd - q_err
    qd_fb = np.gradient(q_fb, SAMPLE_TIME, axis=1)
    data = np.concatenate([q_cmd, q_fb, qd_cmd, qd_fb, tau, acc[:, :, None]], axis=2)
    labels = make_labels(n_cycles, "normal" if fault == "none" else fault, fault,
                         0.0 if fault == "none" else severity,
                         seeds=np.arange(n_cycles) + 1000 * seed)
    return Recording(data=data, channels=synthetic_channels(), sample_time=SAMPLE_TIME,
                     labels=labels,
                     meta={"robot": robot, "source": f"synthetic[{fault}, seed {seed}]"}
                     ).validate()


def synthetic_operations(per_class: int = 12, seed: int = 0,
                         faults: Sequence[str] = ("none", "friction", "belt")
                         ) -> tuple[Recording, np.ndarray]:
    """Labelled operations of `faults` (`synthetic_recording` cycles, `per_class` each) and
    their classes (``labels['condition']``): training data for a diagnosis component."""
    recs = [synthetic_recording(per_class, fault, seed=seed + i) for i, fault in enumerate(faults)]
    rec = Recording.concat(recs)
    return rec, np.asarray(rec.labels["condition"]).astype(str)


def store_round_trip(estimator: Any) -> Any:
    """`estimator` written and read back as the model store does (skops, robodiag's trust
    rules): a model whose types the store would refuse raises ``ModelTypesError`` here."""
    from robodiag.models import ModelTypesError, _refused, skops_io

    data = skops_io().dumps(estimator)
    untrusted, refused = _refused(data)
    if refused:
        raise ModelTypesError(f"{type(estimator).__name__} holds types the model store refuses: "
                              f"{', '.join(refused)}; declare them in the component's "
                              "fitted_types")
    return skops_io().loads(data, trusted=untrusted)


#: kind -> the check its plugin declared (:func:`contract`).
_CONTRACTS: dict[str, Callable[[Any], None]] = {}


def contract(kind_name: str) -> Callable[[Callable[[Any], None]], Callable[[Any], None]]:
    """Declare the contract check of kind `kind_name`: ``fn(component)`` exercises a component
    built from config (fit on synthetic data, round trip, predict) and raises AssertionError
    (or a robodiag error) when it breaks the kind's contract. The plugin that declares the
    kind declares its check; :func:`check_contract` runs it on every component of the kind."""
    def register(fn: Callable[[Any], None]) -> Callable[[Any], None]:
        _CONTRACTS[kind_name] = fn
        return fn

    return register


@dataclass(frozen=True)
class ContractReport:
    """What :func:`check_contract` did: how the component was built (``<group>=<option>``, or
    its constructor's defaults when no group selects the kind; None when it has required
    parameters that no config supplies, so only its class was checked), and whether its
    kind's contract check exercised it."""

    kind: str
    name: str
    built_from: str | None
    exercised: bool


def components() -> list[tuple[str, str]]:
    """Every registered (kind, name) but stages, third-party plugins' included."""
    from robodiag import registry

    return [(k, n) for k in registry.kinds() if k != "stage" for n in registry.names(k)]


def _options(group: str, name: str, default: str | None) -> list[str]:
    """Options of `group` that may build component `name`, as users run them: the group's
    default, its YAML presets (a preset supplies what the constructor's defaults do not),
    then the option generated from the constructor's defaults."""
    from robodiag.schema import config_dirs

    presets = sorted({p.stem for root in config_dirs() for p in (root / group).glob("*.yaml")})
    first = [default] if default is not None else []
    return list(dict.fromkeys([*first, *presets, name]))


def _from_config(kind_name: str, name: str, group: str, default: str | None,
                 overrides: Sequence[str]) -> tuple[Any, str] | None:
    """The component built from the first option of `group` that composes to it."""

    from robodiag import registry
    from robodiag.errors import ConfigError

    prefix = "" if default is not None else "+"
    for option in _options(group, name, default):
        key = (group, option, tuple(overrides))
        if key not in _COMPOSED:
            try:
                node = compose([f"{prefix}{group}={option}", *overrides])[group]
                _COMPOSED[key] = _resolved_alone(node)
            except ConfigError:
                _COMPOSED[key] = None
        params = _COMPOSED[key]
        if not isinstance(params, dict) or params.get("name") != name:
            continue
        try:
            return registry.create_from_config(kind_name, params, f"'{group}'"), (
                f"{group}={option}")
        except ConfigError:
            continue
    return None


def _resolved_alone(node: Any) -> Any:
    """The group node as a container; a value interpolated from another group (a robot's or a
    task's, absent when the group is composed alone) is left out, so that the constructor's
    default stands in for it."""
    from omegaconf import OmegaConf
    from omegaconf.errors import InterpolationResolutionError

    try:
        return OmegaConf.to_container(node, resolve=True)
    except InterpolationResolutionError:
        raw = OmegaConf.to_container(node, resolve=False)
        if not isinstance(raw, dict):
            return None
        return {k: v for k, v in raw.items()
                if not (isinstance(v, str) and v.startswith("${"))}


#: (group, option, overrides) -> the composed group node (None: it does not compose).
_COMPOSED: dict[tuple[str, str, tuple[str, ...]], Any] = {}


def check_contract(kind_name: str, name: str, overrides: Sequence[str] = ()) -> ContractReport:
    """Check component `name` of kind `kind_name` as robodiag will use it.

    1. build it from the config robodiag composes for ``<group>=<option>`` (the group whose
       kind it is; the first of the group's default, its presets and its generated option
       that names it), as a stage would; or
       from its constructor's defaults when no group selects the kind;
    2. check it against the kind's protocol (:func:`robodiag.registry.check_component`);
    3. run the kind's contract check (:func:`contract`), if its plugin declares one.

    A component that none of these builds (required parameters no config supplies) has its
    class checked against the protocol only (``built_from`` None); one of a kind with a
    contract check must be buildable, or AssertionError.
    """
    import inspect

    from robodiag import registry

    registry.load_plugins()
    entry = registry.get(kind_name, name)
    group = next((g for g, d in registry.groups().items() if d.kind == kind_name), None)
    built: tuple[Any, str] | None = None
    if group is not None:
        built = _from_config(kind_name, name, group, registry.groups()[group].default, overrides)
    elif not any(p.default is inspect.Parameter.empty
                 for p in registry.parameters(kind_name, name).values()):
        built = registry.create(kind_name, name), "constructor defaults"
    check = _CONTRACTS.get(kind_name)
    if built is None:
        assert check is None, (f"{kind_name} '{name}': no option of group '{group}' builds it, "
                               "so its kind's contract check cannot run; ship a preset")
        registry.check_component(kind_name, entry.obj)
        return ContractReport(kind_name, name, None, False)
    component, how = built
    registry.check_component(kind_name, type(component))
    if check is not None:
        check(component)
    return ContractReport(kind_name, name, how, check is not None)


def plugin_on_path(project_dir: str | Path, into: str | Path) -> list[str]:
    """Make the plugin whose source tree is `project_dir` (a ``pyproject.toml`` beside its
    package) visible as if installed, without installing it: writes a
    ``<name>-<version>.dist-info`` with its metadata and entry points into `into`, and returns
    the directories to put first on ``sys.path`` (and ``PYTHONPATH`` for subprocesses)."""
    if sys.version_info >= (3, 11):
        import tomllib
    else:  # Python 3.10
        from pip._vendor import tomli as tomllib

    project_dir, into = Path(project_dir).resolve(), Path(into)
    project = tomllib.loads((project_dir / "pyproject.toml").read_text())["project"]
    name, version = project["name"], project["version"]
    info = into / f"{name.replace('-', '_')}-{version}.dist-info"
    info.mkdir(parents=True, exist_ok=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: {version}\n")
    lines = []
    for group, entries in project.get("entry-points", {}).items():
        lines.append(f"[{group}]")
        lines += [f"{key} = {value}" for key, value in entries.items()]
    (info / "entry_points.txt").write_text("\n".join(lines) + "\n")
    return [str(into), str(project_dir)]
