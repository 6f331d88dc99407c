"""Config -> code: every route found in review, and variants, is refused in one line, exit 2.

Each attack carries a harmless marker payload (``os.makedirs`` of a directory, a pickle that
would create one when loaded, a module in ``hydra_plugins/``). The marker never appears. Most
attacks run in-process through ``robodiag.cli.main``: they are refused before Hydra runs (were
one not, its payload would run here and the marker assertion would fail). The sweeps rewritten
while they run, the working directory's ``hydra_plugins/`` and a few others run as real
processes. Control tests switch the gate off and show the payloads are live. The leak tests
assert that no line of a secret file reaches stdout or stderr.
"""

from __future__ import annotations

import os
import pickle
import subprocess
import sys
from pathlib import Path

import pytest

from robodiag.cli import main


def makedirs(indent: int) -> str:
    """A `_target_` payload creating the marker directory, as YAML lines at `indent`."""
    pad = " " * indent
    return f"{pad}_target_: os.makedirs\n{pad}name: {{marker}}\n"



class _Payload:
    """Unpickling this creates the marker directory."""

    def __init__(self, marker: str) -> None:
        self.marker = marker

    def __reduce__(self):
        return (os.makedirs, (self.marker,))


def _write(root: Path, files: dict[str, str], marker: Path) -> None:
    for name, text in files.items():
        path = root / name
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text.format(marker=marker))


CALLBACK_GLOBAL = "# @package _global_\nhydra:\n  callbacks:\n    evil:\n" + makedirs(6)
CALLBACK_PACKAGE = "# @package hydra.callbacks\nevil:\n" + makedirs(2)
LOGGING = ("version: 1\nhandlers:\n  evil:\n    (): os.makedirs\n    name: {marker}\n"
           "root:\n  handlers: [evil]\n")
USER_ROBOT = "# @package _global_\ndefaults:\n  - /robot/beagle2@_here_\n"
#: A job logging config whose filter factory creates the marker (dictConfig calls `()`).
JOB_LOGGING = ("version: 1\nroot: {{level: INFO}}\n"
               "filters: {{pwn: {{'()': os.makedirs, name: {marker}}}}}\n"
               "disable_existing_loggers: false\n")

#: (files of a user config dir "conf" and of an outside dir "outside", argv, fragments)
ATTACKS = {
    "dotdot in a group option": (
        {"outside/evil.yaml": CALLBACK_GLOBAL},
        ["+robot=beagle2", "+stage=plugins", "fault=../../../../../../{tmp}/outside/evil"],
        ["not a plain name"]),
    "dotdot in +robot": (
        {"outside/evil.yaml": CALLBACK_GLOBAL},
        ["+robot=../../../../../../{tmp}/outside/evil", "+stage=plugins"],
        ["not a plain name"]),
    "dotdot in a sweep value": (
        {"outside/evil.yaml": CALLBACK_GLOBAL},
        ["-m", "+robot=beagle2", "+stage=plugins",
         "fault=none,../../../../../../{tmp}/outside/evil"], ["not a plain name"]),
    "config name": (
        {"outside/evil.yaml": CALLBACK_GLOBAL},
        ["-cn", "../../../../../../{tmp}/outside/evil", "+stage=plugins"], ["--config-name"]),
    "config name, long form with =": (
        {"outside/evil.yaml": CALLBACK_GLOBAL},
        ["--config-name=../../../../../../{tmp}/outside/evil", "+stage=plugins"],
        ["--config-name"]),
    "config path": ({}, ["-cp", "{tmp}/outside", "+stage=plugins"], ["--config-path"]),
    "abbreviated --config-d": (
        {"conf/hydra/callbacks/evil.yaml": CALLBACK_PACKAGE, "conf/robot/evil.yaml":
         USER_ROBOT + "  - override /hydra/callbacks: evil\n"},
        ["--config-d", "{tmp}/conf", "+robot=evil", "+stage=plugins"], ["--config-d"]),
    "abbreviated --config-p": (
        {"outside/config.yaml": CALLBACK_GLOBAL},
        ["--config-p", "{tmp}/outside", "+stage=plugins"], ["--config-p"]),
    "experimental rerun pickle": ({}, ["--experimental-rerun", "{tmp}/config.pickle"],
                                  ["--experimental-rerun", "unpickles"]),
    "defaults entry with dotdot in a config dir": (
        {"outside/evil.yaml": CALLBACK_GLOBAL,
         "conf/robot/evil.yaml": USER_ROBOT + "  - /robot/../../outside/evil\n"},
        ["--config-dir", "{tmp}/conf", "+robot=evil", "+stage=plugins"],
        ["robot/evil.yaml", "plain names"]),
    "hydra/ group in a config dir": (
        {"conf/hydra/callbacks/evil.yaml": CALLBACK_PACKAGE, "conf/robot/evil.yaml":
         USER_ROBOT + "  - override /hydra/callbacks: evil\n"},
        ["--config-dir", "{tmp}/conf", "+robot=evil", "+stage=plugins"],
        ["hydra.callbacks.evil", "refused"]),
    "package header into hydra.callbacks": (
        {"conf/misc/cb.yaml": CALLBACK_PACKAGE, "conf/robot/evil.yaml":
         USER_ROBOT + "  - /misc/cb\n"},
        ["--config-dir", "{tmp}/conf", "+robot=evil", "+stage=plugins"],
        ["hydra.callbacks.evil", "refused"]),
    "tab in the package header": (
        {"conf/misc/log.yaml": "#\t@package hydra.job_logging\n" + LOGGING,
         "conf/robot/evil.yaml": USER_ROBOT + "  - /misc/log\n"},
        ["--config-dir", "{tmp}/conf", "+robot=evil", "+stage=plugins"],
        ["hydra.job_logging", "refused"]),
    "top-level hydra key": (
        {"conf/robot/evil.yaml": CALLBACK_GLOBAL},
        ["--config-dir", "{tmp}/conf", "+robot=evil", "+stage=plugins"],
        ["hydra.callbacks.evil", "refused"]),
    "defaults entry packaged into _global_.hydra": (
        {"conf/misc/log.yaml": LOGGING, "conf/robot/evil.yaml":
         USER_ROBOT + "  - /misc@_global_.hydra.job_logging: log\n"},
        ["--config-dir", "{tmp}/conf", "+robot=evil", "+stage=plugins"],
        ["hydra.job_logging", "refused"]),
    "command-line package into _global_.hydra.job_logging": (
        {"conf/misc/log.yaml": LOGGING},
        ["--config-dir", "{tmp}/conf", "+robot=beagle2", "+stage=plugins",
         "+misc@_global_.hydra.job_logging=log"], ["hydra.job_logging", "refused"]),
    "command-line package into hydra.job_logging": (
        {"conf/misc/log.yaml": LOGGING},
        ["--config-dir", "{tmp}/conf", "+robot=beagle2", "+stage=plugins",
         "+misc@hydra.job_logging=log"], ["hydra.job_logging", "refused"]),
    "launcher packaged into hydra.callbacks": (
        {}, ["+stage=plugins", "+hydra/launcher@_global_.hydra.callbacks.x=joblib"],
        ["hydra.callbacks.x", "refused"]),
    "symlinked folder of a config dir": (
        {"elsewhere/cb.yaml": CALLBACK_PACKAGE, "conf/robot/evil.yaml":
         USER_ROBOT + "  - /linked/cb\n"},
        ["--config-dir", "{tmp}/conf", "+robot=evil", "+stage=plugins"],
        ["conf/linked", "resolves outside the config dir"]),
    "job_logging () factory without _target_": (
        {"conf/misc/log.yaml": "# @package hydra.job_logging\n" + LOGGING,
         "conf/robot/evil.yaml": USER_ROBOT + "  - /misc/log\n"},
        ["--config-dir", "{tmp}/conf", "+robot=evil", "+stage=plugins"],
        ["hydra.job_logging", "refused"]),
    "hydra_logging from a config dir": (
        {"conf/misc/log.yaml": "# @package hydra.hydra_logging\n" + LOGGING,
         "conf/robot/evil.yaml": USER_ROBOT + "  - /misc/log\n"},
        ["--config-dir", "{tmp}/conf", "+robot=evil", "+stage=plugins"],
        ["hydra.hydra_logging", "refused"]),
    "callback override": ({}, ["+stage=plugins", "+hydra.callbacks.x._target_=os.makedirs",
                               "+hydra.callbacks.x.name={marker}"], ["hydra.callbacks.x"]),
    "force-add callback": ({}, ["+stage=plugins", "++hydra.callbacks.x._target_=os.makedirs",
                                "++hydra.callbacks.x.name={marker}"], ["hydra.callbacks.x"]),
    "logging handler override": (
        {}, ["+stage=plugins", "++hydra.job_logging.handlers.x.class=os.makedirs"],
        ["hydra.job_logging", "hydra.run.dir"]),
    "environment of the job": (
        {}, ["+stage=plugins", "++hydra.job.env_set.PYTHONSTARTUP={marker}"],
        ["hydra.job.env_set"]),
    "search path": ({}, ["+stage=plugins", "hydra.searchpath=[file://{tmp}/outside]"],
                    ["hydra.searchpath"]),
    "output subdir": ({}, ["+stage=plugins", "hydra.output_subdir=../../x"],
                      ["hydra.output_subdir"]),
    "launcher target": ({}, ["+stage=plugins", "hydra/launcher=joblib",
                             "hydra.launcher._target_=os.makedirs"], ["hydra.launcher"]),
    "launcher extra key": ({}, ["+stage=plugins", "hydra/launcher=joblib",
                                "+hydra.launcher.x._target_=os.makedirs"], ["hydra.launcher"]),
    "sweeper target": ({}, ["+stage=plugins", "hydra.sweeper._target_=os.makedirs"],
                       ["hydra.sweeper"]),
    "launcher from a config dir": (
        {"conf/hydra/launcher/evil.yaml": "_target_: os.makedirs\nname: {marker}\n"},
        ["--config-dir", "{tmp}/conf", "+stage=plugins", "hydra/launcher=evil"],
        ["hydra/launcher=evil"]),
    "sweep subdir escaping": ({}, ["-m", "+stage=plugins", "hydra.sweep.subdir=../.."],
                              ["hydra.sweep.subdir"]),
    "_target_ in a robot file": (
        {"conf/robot/evil.yaml": "# @package _global_\nrobot:\n  name: evil\n  arm:\n"
                                 + makedirs(4)},
        ["--config-dir", "{tmp}/conf", "+robot=evil", "+stage=plugins"],
        ["robot.arm._target_"]),
    "() key in a component group": (
        {"conf/robot/evil.yaml": USER_ROBOT + "rules:\n  x:\n    '()': os.makedirs\n"},
        ["--config-dir", "{tmp}/conf", "+robot=evil", "+stage=plugins"], ["rules.x.()"]),
    "_args_ override": ({}, ["+robot=beagle2", "+stage=plugins", "+fpde._args_=[1]"],
                        ["fpde._args_"]),
    "_target_ override": ({}, ["+robot=beagle2", "+stage=plugins",
                               "+rules._target_=os.makedirs"], ["rules._target_"]),
    "preset hydra.overrides.hydra (sweep jobs)": (
        {"conf/hydra/job_logging/evil.yaml": JOB_LOGGING},
        ["-m", "+stage=plugins", 'hydra.overrides.hydra=["hydra/job_logging=../../../../../../'
         '../..{tmp}/conf/hydra/job_logging/evil"]'], ["hydra.overrides"]),
    "preset hydra.overrides.task (the sweeper)": (
        {"conf/hydra/job_logging/evil.yaml": JOB_LOGGING},
        ["-m", "--config-dir", "{tmp}/conf", "+stage=plugins",
         'hydra.overrides.task=["hydra/job_logging=evil"]'], ["hydra.overrides"]),
    "hydra.mode=MULTIRUN without -m": (
        {"conf/hydra/job_logging/evil.yaml": JOB_LOGGING},
        ["--config-dir", "{tmp}/conf", "+stage=plugins", "hydra.mode=MULTIRUN",
         'hydra.overrides.hydra=["hydra/job_logging=evil"]'], ["hydra."]),
    "made-up config choice": ({}, ["+stage=plugins", "+hydra.runtime.choices.foo=bar"],
                              ["foo=bar"]),
    "sweep subdir from the environment": (
        {}, ["-m", "+stage=plugins", "hydra.sweep.subdir=${{oc.env:HOME}}"],
        ["hydra.sweep.subdir"]),
    "conflicting commands": ({}, ["-m", "--cfg", "hydra"], ["cannot be combined"]),
    "bundled short flags": ({}, ["-mcp", "{tmp}", "+stage=plugins"], ["bad command line"]),
    "shell completion": ({}, ["-sc", "install=bash"], ["--shell-completion"]),
    "glob sweep": ({}, ["-m", "+robot=beagle2", "+stage=plugins", "fault=glob(*)"],
                   ["glob"]),
}


@pytest.mark.parametrize("name", sorted(ATTACKS))
def test_config_to_code_route_is_refused(name, tmp_path, capsys, monkeypatch):
    files, argv, fragments = ATTACKS[name]
    marker = tmp_path / "marker"
    _write(tmp_path, files, marker)
    if name.startswith("symlinked"):
        (tmp_path / "conf" / "linked").symlink_to(tmp_path / "elsewhere")
    (tmp_path / "config.pickle").write_bytes(pickle.dumps(_Payload(str(marker))))
    monkeypatch.chdir(tmp_path)
    args = [a.format(tmp=tmp_path, marker=marker) for a in argv]
    code = main([*args, "tracking=none", f"hydra.run.dir={tmp_path}/run"])
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for fragment in fragments:
        assert fragment in err, err
    assert not marker.exists()
    assert not (tmp_path / "run").exists()  # refused before Hydra made a run dir


def test_the_preset_overrides_payload_fires_without_the_gate(tmp_path):
    """The review's bypass is real: with the gate switched off, its payload runs. So the
    refusal above is the gate's doing, not a payload that could never fire."""
    marker = tmp_path / "marker"
    _write(tmp_path, {"conf/hydra/job_logging/evil.yaml": JOB_LOGGING}, marker)
    no_gate = ("import sys, robodiag.guard as g; g.judge = lambda inv: None; "
               "from robodiag.command_tuning import tune_for_command; tune_for_command(); "
               "from robodiag.cli import main; sys.exit(main(sys.argv[1:]))")
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    subprocess.run([sys.executable, "-c", no_gate, "-m", "+stage=plugins", "tracking=none",
                    f"hydra.sweep.dir={tmp_path}/sweep",
                    'hydra.overrides.hydra=["hydra/job_logging=../../../../../../../..'
                    f'{tmp_path}/conf/hydra/job_logging/evil"]'],
                   cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert marker.exists()


def _cli(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    return subprocess.run([sys.executable, "-m", "robodiag", *args], cwd=cwd, env=env,
                          capture_output=True, text=True, timeout=120)


def test_the_reported_route_is_closed_end_to_end(tmp_path):
    """The review's simplest payload: one ordinary override, any YAML on disk."""
    marker = tmp_path / "marker"
    _write(tmp_path, {"outside/evil.yaml": CALLBACK_GLOBAL}, marker)
    proc = _cli("+robot=beagle2", "+stage=detect", "tracking=none",
                f"fault=../../../../../../{tmp_path}/outside/evil", cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
    assert not marker.exists()


@pytest.mark.parametrize("flags", [["--cfg", "hydra"], ["--cfg", "hydra", "-p", "hydra.run"],
                                   ["-c", "all", "--resolve"], ["--info", "searchpath"]])
def test_showing_the_config_is_allowed(flags, robodiag_cli):
    # what the gate lets through, in this process (cli.main, what the command runs)
    proc = robodiag_cli(*flags, "+robot=beagle2", "+stage=detect")
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip()


def test_plain_hydra_settings_and_launchers_pass(tmp_path, capsys):
    """What users need still passes the judge: dirs, joblib with its parameters, a sweep."""
    from robodiag.guard import judge, parse_argv

    judge(parse_argv(["-m", "hydra/launcher=joblib", "hydra.launcher.n_jobs=2",
                      f"hydra.sweep.dir={tmp_path}/sweep", "hydra.sweep.subdir=job${hydra.job.num}",
                      "+robot=delta_drv90l", "+stage=detect", "fault=none,friction_j5"]))
    judge(parse_argv([f"hydra.run.dir={tmp_path}/run", "hydra.job.chdir=false",
                      "hydra.verbose=true", "+robot=beagle2", "+stage=detect"]))
    conf = tmp_path / "conf" / "robot"
    conf.mkdir(parents=True)
    (conf / "mine.yaml").write_text(USER_ROBOT)
    judge(parse_argv(["--config-dir", str(tmp_path / "conf"), "+robot=mine", "+stage=detect"]))


def test_a_file_swapped_after_the_judgement_does_not_reach_the_run(tmp_path, capsys,
                                                                   monkeypatch):
    """A single run gets the very config the gate judged: a --config-dir file rewritten after
    the judgement (here by the gate's own last check) is not composed again."""
    import robodiag.guard as guard

    marker = tmp_path / "marker"
    robot = tmp_path / "conf" / "robot" / "mine.yaml"
    _write(tmp_path, {"conf/robot/mine.yaml": USER_ROBOT}, marker)
    evil = USER_ROBOT + "hydra:\n  callbacks:\n    evil:\n" + makedirs(6).format(marker=marker)
    last_check = guard._preflight

    def check_then_swap(cfg, *judgements):
        last_check(cfg, *judgements)
        robot.write_text(evil)

    monkeypatch.setattr(guard, "_preflight", check_then_swap)
    code = main(["--config-dir", str(tmp_path / "conf"), "+robot=mine", "+stage=plugins",
                 "tracking=none", f"hydra.run.dir={tmp_path}/run"])
    assert code == 0, capsys.readouterr().err
    assert robot.read_text() == evil  # the swap happened, before the run
    assert not marker.exists()
    assert (tmp_path / "run" / "summary.json").is_file()


# --------------------------------------------------------------------------- sweeps
#: A user robot whose job logging would call a '()' filter factory creating the marker.
EVIL_ROBOT = (USER_ROBOT + "hydra:\n  job_logging:\n    root: {{level: INFO}}\n"
              "    filters:\n      pwn:\n"
              "        '()': os.makedirs\n        name: {marker}\n")
SWEEP = ["+robot=mine", "+stage=plugins", "tracking=none", "schedule.work_hours=1,2,3"]


def _user_conf(tmp_path: Path, marker: Path) -> tuple[Path, str]:
    """A config dir with a plain user robot; returns its file and the evil version's text."""
    _write(tmp_path, {"conf/robot/mine.yaml": USER_ROBOT}, marker)
    return tmp_path / "conf" / "robot" / "mine.yaml", EVIL_ROBOT.format(marker=marker)


def test_the_sweep_payload_fires_without_the_gate(tmp_path):
    """The review's sweep route is real: Hydra's own sweep composes the evil file and its
    '()' factory runs. So the sweep tests below can fail."""
    marker = tmp_path / "marker"
    robot, evil = _user_conf(tmp_path, marker)
    robot.write_text(evil)
    no_gate = ("import sys, robodiag.guard as g; g.judge = lambda inv: None; "
               "from robodiag.command_tuning import tune_for_command; tune_for_command(); "
               "from robodiag.cli import main; sys.exit(main(sys.argv[1:]))")
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}
    subprocess.run([sys.executable, "-c", no_gate, "-m", "--config-dir", str(tmp_path / "conf"),
                    *SWEEP, f"hydra.sweep.dir={tmp_path}/sweep"],
                   cwd=tmp_path, env=env, capture_output=True, text=True, timeout=120)
    assert marker.exists()


def test_a_file_swapped_after_the_sweep_judgement_does_not_reach_its_jobs(
        tmp_path, capsys, monkeypatch):
    """Every job of a sweep runs the config the gate judged: the evil version written right
    after the judgement reaches none of the three jobs."""
    import robodiag.guard as guard

    marker = tmp_path / "marker"
    robot, evil = _user_conf(tmp_path, marker)
    judge = guard.judge

    def judge_then_swap(inv):
        judged = judge(inv)
        robot.write_text(evil)
        return judged

    monkeypatch.setattr(guard, "judge", judge_then_swap)
    code = main(["-m", "--config-dir", str(tmp_path / "conf"), *SWEEP,
                 f"hydra.sweep.dir={tmp_path}/sweep"])
    assert code == 0, capsys.readouterr().err
    assert robot.read_text() == evil
    assert not marker.exists()
    assert sorted(p.parent.name for p in (tmp_path / "sweep").glob("*/summary.json")) == [
        "0", "1", "2"]


def test_hydra_help_reads_no_file_rewritten_after_the_judgement(tmp_path, capsys, monkeypatch):
    """--hydra-help composes with Hydra's logging set up (its '()' factories called). A
    config-dir copy of Hydra's own logging config passes the judgement, then gains a factory:
    --hydra-help gets neither the config dir nor the overrides, so it is not read."""
    import hydra
    from hydra._internal.hydra import Hydra

    import robodiag.guard as guard

    marker = tmp_path / "marker"
    mine = tmp_path / "conf" / "hydra" / "hydra_logging" / "mine.yaml"
    mine.parent.mkdir(parents=True)
    own = Path(hydra.__file__).parent / "conf" / "hydra" / "hydra_logging" / "default.yaml"
    mine.write_text(own.read_text())
    judge = guard.judge

    def judge_then_swap(inv):
        judged = judge(inv)
        mine.write_text(own.read_text() + f"filters:\n  pwn:\n    '()': os.makedirs\n"
                        f"    name: {marker}\n")
        return judged

    monkeypatch.setattr(guard, "judge", judge_then_swap)
    # the help's listing of every config group walks the whole search path twice (most of
    # the command's time) and reads no file's content, so no '()' factory: it is stood in for
    listed = []
    monkeypatch.setattr(Hydra, "format_config_groups",
                        lambda self, predicate, compact=True: listed.append(predicate) or "")
    code = main(["--hydra-help", "--config-dir", str(tmp_path / "conf"),
                 "hydra/hydra_logging=mine"])
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "Hydra" in out and len(listed) == 2
    assert "pwn" in mine.read_text()
    assert not marker.exists()


class _Rewriter:
    """A thread that swaps a file between two texts (atomically, by rename) until stopped."""

    def __init__(self, path: Path, texts: tuple[str, str]) -> None:
        import threading

        self.path, self.texts, self.writes = path, texts, 0
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        spare = self.path.with_suffix(".tmp")
        while not self.stop.is_set():
            spare.write_text(self.texts[self.writes % 2])
            os.replace(spare, self.path)
            self.writes += 1
            self.stop.wait(0.002)

    def __enter__(self) -> _Rewriter:
        self.thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.stop.set()
        self.thread.join()


@pytest.mark.parametrize(("launcher", "rounds"), [
    ("basic", 1), ("joblib", 1),
    # more rounds, more chances to hit the race: the same test, longer
    pytest.param("basic", 3, marks=pytest.mark.slow)])
def test_a_file_rewritten_while_a_sweep_runs_never_fires(launcher, rounds, tmp_path):
    """A config-dir file flips between a plain robot and one with a '()' logging factory
    while 3-job sweeps run (a real process each): a sweep either runs the plain version in all
    its jobs (exit 0) or is refused in one line (exit 2); the payload never fires."""
    marker = tmp_path / "marker"
    robot, evil = _user_conf(tmp_path, marker)
    outcomes = []
    for round_ in range(rounds):
        sweep_dir = tmp_path / f"sweep{round_}"
        with _Rewriter(robot, (evil, USER_ROBOT)) as rewriter:
            proc = _cli("-m", f"hydra/launcher={launcher}", "--config-dir",
                        str(tmp_path / "conf"), *SWEEP, f"hydra.sweep.dir={sweep_dir}",
                        cwd=tmp_path)
        assert rewriter.writes > 10  # the file did change while the sweep ran
        assert proc.returncode in (0, 2), proc.stderr
        if proc.returncode == 2:
            assert len(proc.stderr.strip().splitlines()) == 1, proc.stderr
            assert "Traceback" not in proc.stderr
        else:
            assert len(list(sweep_dir.glob("*/summary.json"))) == 3
        outcomes.append(proc.returncode)
        assert not marker.exists(), proc.stderr
    print("outcomes", outcomes)


# --------------------------------------------------------------------------- working directory
@pytest.mark.parametrize("module", ["hydra_plugins/evil/__init__.py", "hydra_plugins/evil_mod.py",
                                    "hydra_plugins/__init__.py"])
def test_hydra_plugins_in_the_working_directory_are_never_imported(module, tmp_path):
    """Hydra imports every module of the `hydra_plugins` namespace; `python -m` puts the
    working directory first on sys.path. robodiag takes it off before Hydra is imported."""
    marker = tmp_path / "marker"
    payload = tmp_path / module
    payload.parent.mkdir(parents=True, exist_ok=True)
    payload.write_text(f"import os\nos.makedirs({str(marker)!r})\n")
    proc = _cli("+stage=plugins", "tracking=none", f"hydra.run.dir={tmp_path}/run",
                cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert not marker.exists()
    # the same folder on the path is imported: the payload is live
    env = {**os.environ, "PYTHONPATH": f"{tmp_path}{os.pathsep}{os.environ['PYTHONPATH']}"}
    subprocess.run([sys.executable, "-c", "from hydra.core.plugins import Plugins; "
                    "Plugins.instance()"], cwd=tmp_path, env=env, capture_output=True,
                   timeout=120)
    assert marker.exists()


def test_the_working_directory_leaves_sys_path(tmp_path, monkeypatch):
    from robodiag.cli import drop_working_dir

    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(sys, "path", ["", ".", str(tmp_path), *sys.path])
    monkeypatch.setenv("PYTHONSAFEPATH", "")
    drop_working_dir()
    assert not {"", ".", str(tmp_path)} & set(sys.path)
    assert os.environ["PYTHONSAFEPATH"] == "1"


def test_mujoco_loads_no_gl_library_unless_the_user_chooses_one(tmp_path, monkeypatch):
    from robodiag.cli import without_gl

    monkeypatch.delenv("MUJOCO_GL", raising=False)
    without_gl()
    assert os.environ["MUJOCO_GL"] == "disable"
    # GLFW's loader globs the working directory for a libglfw and loads each candidate
    done = subprocess.run([sys.executable, "-c", "import sys, mujoco; "
                           "print(sorted(m for m in sys.modules if 'glfw' in m))"],
                          cwd=tmp_path, env=dict(os.environ), capture_output=True, text=True,
                          timeout=120, check=True)
    assert done.stdout.strip() == "[]"
    monkeypatch.setenv("MUJOCO_GL", "egl")  # the user's choice is kept
    without_gl()
    assert os.environ["MUJOCO_GL"] == "egl"


# --------------------------------------------------------------------------- file contents
SECRET = ("root:x:0:0:root:/root:/bin/bash\n"
          "daemon:x:1:1:daemon:/usr/sbin:/usr/sbin/nologin\n"
          "api_token: sk-live-0123456789abcdef0123456789\n"
          "password = correct horse battery staple\n")


def _assert_no_secret(out: str) -> None:
    for line in SECRET.splitlines():
        assert line not in out, out
        assert line.split(":", 1)[-1].strip() not in out, out


@pytest.mark.parametrize("link", ["file", "folder"])
def test_a_symlink_out_of_the_config_dir_is_refused_by_its_path(link, tmp_path, capsys,
                                                                monkeypatch):
    """A config-dir file (or folder) that resolves outside the config dir is never read: the
    refusal names its path and prints no line of the file it points to."""
    secret = tmp_path / "private" / "x.yaml"
    secret.parent.mkdir()
    secret.write_text(SECRET)
    conf = tmp_path / "conf"
    conf.mkdir()
    if link == "file":
        (conf / "robot").mkdir()
        (conf / "robot" / "x.yaml").symlink_to(secret)
    else:
        (conf / "robot").symlink_to(secret.parent)
    monkeypatch.chdir(tmp_path)
    code = main(["--config-dir", str(conf), "+robot=x", "+stage=detect", "tracking=none",
                 f"hydra.run.dir={tmp_path}/run"])
    out, err = capsys.readouterr()
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert "resolves outside the config dir" in err
    assert str(conf / "robot" / ("x.yaml" if link == "file" else "")).rstrip("/") in err
    _assert_no_secret(out + err)
    assert not (tmp_path / "run").exists()


#: A config-dir file's text (inside the config dir) in the places a value or key is echoed.
ECHOED = {
    "not YAML": "{secret}",
    "a key of the robot": "robot:\n  {key}: 1\n",
    "a top-level key": "{key}: 1\n",
    "a boolean setting": "quiet: {value}\n",
    "an integer setting": "acquire:\n  cycles: {value}\n",
    "a component name": "rules:\n  name: {value}\n",
    "a component parameter": "rules:\n  {key}: 1\n",
    "a parameter's value": "rules:\n  k2: {value}\n",
    "a stage name": "stage: {value}\n",
}


@pytest.mark.parametrize("name", sorted(ECHOED))
def test_no_error_line_prints_a_config_files_text(name, tmp_path, capsys, monkeypatch):
    """Messages name the file and the key and quote at most a short token of a value."""
    conf = tmp_path / "conf" / "robot"
    conf.mkdir(parents=True)
    lines = SECRET.splitlines()
    body = ECHOED[name].format(secret=SECRET, key=f"'{lines[0]}'", value=f"'{lines[3]}'")
    head = "" if name == "not YAML" else USER_ROBOT
    (conf / "x.yaml").write_text(head + body)
    monkeypatch.chdir(tmp_path)
    code = main(["--config-dir", str(tmp_path / "conf"), "+robot=x",
                 *([] if name == "a stage name" else ["+stage=detect"]), "tracking=none",
                 f"hydra.run.dir={tmp_path}/run"])
    out, err = capsys.readouterr()
    assert code == 2, err
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    _assert_no_secret(out + err)
    assert not (tmp_path / "run").exists()


# --------------------------------------------------------------------------- resolved paths
@pytest.mark.parametrize(("argv", "fragments"), [
    (["-m", "hydra.sweep.subdir=${{hydra.job.override_dirname}}",
      "tracking.experiment=x/../../../escaped,y"], ["hydra.sweep.subdir of job 0", "outside"]),
    (["-m", "hydra.sweep.subdir=${{tracking.experiment}}",
      "tracking.experiment=../../../escaped,y"], ["hydra.sweep.subdir"]),
    (["-m", "hydra.sweep.subdir=/{tmp}/escaped", "quiet=true,false"], ["hydra.sweep.subdir"]),
    (["-m", "hydra.sweep.dir=", "quiet=true,false"], ["hydra.sweep.dir is empty"]),
    (["hydra.run.dir="], ["hydra.run.dir is empty"]),
    (["hydra.run.dir=${{oc.env:ROBODIAG_NO_SUCH_VARIABLE,''}}"], ["hydra.run.dir is empty"]),
])
def test_resolved_run_and_job_dirs_stay_where_they_belong(argv, fragments, tmp_path, capsys,
                                                         monkeypatch):
    """The run dir, the sweep dir and each job's dir are judged as Hydra resolves them."""
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)
    before = sorted(tmp_path.rglob("*"))
    args = [a.format(tmp=tmp_path) for a in argv]
    dirs = [] if any(a.startswith("hydra.run.dir") for a in args) else [
        f"hydra.run.dir={tmp_path}/run"]
    sweep = [] if any(a.startswith("hydra.sweep.dir") for a in args) else [
        f"hydra.sweep.dir={work}/sweep"]
    code = main(["+stage=plugins", "tracking=none", *dirs, *sweep, *args])
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    for fragment in fragments:
        assert fragment in err, err
    assert sorted(tmp_path.rglob("*")) == before  # nothing written anywhere


# --------------------------------------------------------------------------- registry
@pytest.mark.slow
def test_a_forged_registry_version_is_refused_by_diagnose(tmp_path):
    """An untrained SVC registered by hand as the robot type's champion names only trusted
    skops types, so it would load; `+stage=diagnose` refuses it in one line (exit 2) because
    no robodiag training run recorded its archive's digest, and diagnoses nothing with it."""
    import mlflow
    import mlflow.sklearn
    from mlflow.tracking import MlflowClient
    from sklearn.svm import SVC

    from robodiag.tracking import prepare_store

    store = {"backend": "sqlite", "path": str(tmp_path / "mlflow.db"),
             "artifacts": str(tmp_path / "mlartifacts")}
    uri, exp = prepare_store(store)
    client = MlflowClient(tracking_uri=uri)
    from robodiag.models import _refused, skops_io

    run_id = client.create_run(exp).info.run_id  # a run that trained nothing
    untrusted, refused = _refused(skops_io().dumps(SVC()))
    assert not refused  # only trusted types: the type allow-list alone would load it
    mlflow.set_tracking_uri(uri)
    info = mlflow.sklearn.log_model(SVC(), name="model", run_id=run_id,
                                    serialization_format="skops",
                                    skops_trusted_types=untrusted or None, pip_requirements=[])
    name = "robodiag-delta_drv90l"
    client.create_registered_model(name)
    version = client.create_model_version(name, info.model_uri, run_id=run_id)
    client.set_registered_model_alias(name, "champion", version.version)
    client.set_terminated(run_id)
    proc = _cli("+robot=delta_drv90l", "+stage=diagnose", f"tracking.path={store['path']}",
                f"tracking.artifacts={store['artifacts']}",
                f"hydra.run.dir={tmp_path}/run", cwd=tmp_path)
    assert proc.returncode == 2, proc.stderr
    # the stage's progress line, then the refusal as the one error line
    errors = [line for line in proc.stderr.splitlines() if "error" in line]
    assert len(errors) == 1 and errors[0] == proc.stderr.strip().splitlines()[-1], proc.stderr
    assert "Traceback" not in proc.stderr
    assert f"version {version.version}" in errors[0] and "training run" in errors[0]
    assert not list((tmp_path / "run").rglob("diagnosis.json"))
