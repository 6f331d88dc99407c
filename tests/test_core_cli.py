"""The CLI: one clear line and exit 2 for bad input, never a traceback."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

CONF = str(Path(__file__).resolve().parent / "conf")


def assert_one_line(proc: subprocess.CompletedProcess, *fragments: str) -> None:
    err = proc.stderr.strip()
    assert proc.returncode == 2, (proc.returncode, err)
    assert "Traceback" not in err
    assert len(err.splitlines()) == 1, err
    for fragment in fragments:
        assert fragment in err, err


def test_no_robot_names_the_choices(robodiag_cli):
    assert_one_line(robodiag_cli(), "+robot=", "beagle2", "delta_drv90l")


@pytest.mark.parametrize(
    ("args", "fragments"),
    [
        (["+robot=nope", "+stage=detect"], ["unknown robot 'nope'", "beagle2"]),
        (["+robot=toy", "+stage=nope"], ["unknown stage 'nope'", "detect", "compare"]),
        (["+robot=toy", "+stage=detect", "nokey=1"], ["unknown config key 'nokey'", "force"]),
        (["+robot=toy", "+stage=detect", "+nokey=1"], ["unknown config key 'nokey'"]),
        (["+robot=toy", "+stage=detect", "tracking.nokey=1"],
         ["unknown config key 'tracking.nokey'", "allowed: backend"]),
        (["+robot=toy", "+stage=detect", "force=maybe"], ["force=maybe", "not a valid bool"]),
        (["+robot=toy", "+stage=detect", "tracking=nope"], ["unknown tracking 'nope'", "sqlite"]),
        (["+robot=toy", "+stage=detect", "rules.name=nope"], ["unknown rules 'nope'"]),
        (["+robot=toy", "+stage=detect", "+rules._target_=os.system"], ["_target_", "refused"]),
        (["+robot=toy", "+stage=detect", "+hydra.callbacks.x._target_=os.getcwd"],
         ["hydra.callbacks", "refused"]),
        (["+robot=toy", "+stage=detect", "pipeline=nope"], ["unknown pipeline 'nope'"]),
        (["+stage=plugins", "+hydra/launcher@hydra.callbacks.x=joblib"], ["refused"]),
        (["+stage=plugins", "++hydra.job_logging.handlers.x.class=fractions.Fraction"],
         ["refused", "hydra.run.dir"]),
        (["+stage=plugins", "hydra.searchpath=[file:///tmp]"], ["refused"]),
        (["+stage=plugins", "hydra/launcher=submitit_local"],
         ["hydra/launcher=submitit_local is refused", "basic, joblib"]),
        (["+stage=compare", "compare.max_runs=0"], ["compare.max_runs must be between 1 and"]),
        (["+stage=compare", "compare.robot=\"x' or 1=1\""], ["use a plain name"]),
        (["+robot=beagle2", "+stage=acquire", "tracking.path=/proc/x/mlflow.db"],
         ["cannot open the tracking store"]),
        (["+stage=plugins", "hydra.run.dir=/proc/x"], ["choose a writable place"]),
        (["+robot=beagle2", "+stage=acquire", "acquire.cycles=${nokey}"],
         ["Interpolation key 'nokey'"]),
        (["+stage=compare", "tracking=server", "tracking.uri=http://127.0.0.1:9"],
         ["tracking server http://127.0.0.1:9 is unreachable"]),
    ],
)
def test_bad_input_is_one_line_exit_2(args, fragments, robodiag_cli):
    # in this process (the CLI's own error path, cli.main); a real process says the same
    # (test_no_robot_names_the_choices, test_target_in_a_config_file_is_refused)
    tracking = [] if any(a.startswith("tracking") for a in args) else ["tracking=none"]
    assert_one_line(robodiag_cli("--config-dir", CONF, *tracking, *args), *fragments)


def test_target_in_a_config_file_is_refused(tmp_path, robodiag_cli):
    robot = tmp_path / "conf" / "robot"
    robot.mkdir(parents=True)
    (robot / "evil.yaml").write_text(
        "# @package _global_\nrobot:\n  name: evil\n  arm:\n    _target_: os.system\n")
    proc = robodiag_cli("--config-dir", str(tmp_path / "conf"), "+robot=evil", "+stage=detect",
                        "tracking=none")
    assert_one_line(proc, "robot.arm._target_", "refused")


def test_a_user_robot_dir_works(tmp_path, robodiag_cli):
    robot = tmp_path / "conf" / "robot"
    robot.mkdir(parents=True)
    (robot / "mine.yaml").write_text("# @package _global_\ndefaults:\n"
                                     "  - /robot/beagle2@_here_\n")
    proc = robodiag_cli("--config-dir", str(tmp_path / "conf"), "+robot=mine", "+stage=plugins")
    assert proc.returncode == 0, proc.stderr


def test_plugin_listing_shows_kinds_and_names(robodiag_cli):
    proc = robodiag_cli("+stage=plugins")
    assert proc.returncode == 0, proc.stderr
    sections = {}
    for line in proc.stdout.splitlines():
        if not line.startswith(" "):
            kind = line.split(" (", 1)[0]
            sections[kind] = []
        elif not line.startswith("    "):
            sections[kind].append(line.split()[0])
    assert {"stage", "fault", "bounds", "rules", "fuzzy"} <= set(sections)
    # each kind lists the names registered under it, and only there
    assert {"core.compare", "core.plugins", "sim.acquire", "fpde.detect", "spc.detect",
            "health.evaluate"} <= set(sections["stage"])
    assert {"friction", "belt_looseness", "encoder_bias"} <= set(sections["fault"])
    # open world: an installed third-party plugin may add entries to any kind
    assert {"kinematic", "dynamic"} <= set(sections["bounds"])
    assert {"nelson", "western_electric"} <= set(sections["rules"])
    assert "rhi_mamdani" in sections["fuzzy"]


def test_help_is_robodiags_own_usage(capsys):
    from robodiag.cli import main

    assert main(["--help"]) == 0
    text = capsys.readouterr().out
    assert "beagle2" in text and "delta_drv90l" in text and "+stage=<stage>" in text
    assert "Powered by Hydra" not in text
    assert main(["--help", "+robot=delta_drv90l"]) == 0
    text = capsys.readouterr().out
    assert "detect" in text and "health" in text and "pipeline 'spc'" in text
    assert max(len(line) for line in text.splitlines()) <= 100


def test_robodiag_run_raises_the_one_line_bad_input():
    import robodiag
    from robodiag.errors import ConfigError

    with pytest.raises(ConfigError, match=r"unknown robot 'beagle'; choices: .*beagle2"):
        robodiag.run(["+robot=beagle", "+stage=detect", "tracking=none"])


def _leave(body: str) -> subprocess.CompletedProcess:
    script = ("import atexit, sys, threading, time\nfrom robodiag.cli import leave\n"
              "atexit.register(lambda: print('exit handler ran'))\n" + body)
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}  # buffered stdout
    return subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=60, env=env)


def test_leave_runs_the_exit_handlers_flushes_and_keeps_the_code():
    done = _leave("sys.stdout.write('buffered|'); sys.stderr.write('err'); leave(3)")
    assert done.returncode == 3
    assert done.stdout == "buffered|exit handler ran\n"
    assert done.stderr == "err"


def test_leave_waits_for_a_live_thread():
    done = _leave("threading.Thread(target=lambda: (time.sleep(0.3), print('thread done'))"
                  ").start()\nleave(4)")
    assert done.returncode == 4
    assert done.stdout.splitlines() == ["thread done", "exit handler ran"]


def test_a_reader_that_goes_away_ends_the_command_quietly(tmp_path):
    """`... | head -1`: exit 0, and no line of Hydra's about a failed job."""
    command = (f"'{sys.executable}' -m robodiag +stage=plugins | head -1 > /dev/null; "
               "exit ${PIPESTATUS[0]}")
    env = {k: v for k, v in os.environ.items() if k != "PYTHONUNBUFFERED"}  # buffered stdout
    done = subprocess.run(["bash", "-c", command], cwd=tmp_path, capture_output=True,
                          text=True, timeout=120, env=env)
    assert done.returncode == 0, done.stderr
    assert done.stderr.strip().splitlines() == ["robodiag: plugins: running core.plugins"]


def test_output_that_cannot_be_written_is_not_exit_0():
    """The final flush fails (a full disk): said on stderr, exit 120 as Python's own exit
    gives, never 0."""
    script = ("import errno, io, sys\nfrom robodiag.cli import leave\n"
              "class Full(io.StringIO):\n"
              "    def flush(self):\n"
              "        raise OSError(errno.ENOSPC, 'No space left on device')\n"
              "sys.stdout = Full()\nleave(0)")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True,
                          timeout=60)
    assert done.returncode == 120
    assert "the output could not be written" in done.stderr
    assert "No space left on device" in done.stderr


@pytest.mark.parametrize("sweep", ["quiet=true,true", "quiet=choice(true)"])
def test_a_sweep_value_without_m_is_refused_even_with_one_value(sweep, tmp_path, capsys):
    from robodiag.cli import main

    code = main(["+robot=beagle2", "+stage=plugins", "tracking=none",
                 f"hydra.run.dir={tmp_path}/run", sweep])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "multirun" in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "run").exists()


def test_hydra_verbose_prints_hydras_debug_information(tmp_path, robodiag_cli):
    done = robodiag_cli("+robot=beagle2", "+stage=plugins", "tracking=none", "quiet=true",
                        "hydra.verbose=true", f"hydra.run.dir={tmp_path}/run")
    assert done.returncode == 0, done.stderr
    assert "Config search path" in done.stdout + done.stderr


def test_a_run_and_a_sweeps_jobs_get_the_same_job_name(tmp_path):
    import yaml

    from robodiag.cli import main

    assert main(["+robot=beagle2", "+stage=plugins", "tracking=none", "quiet=true",
                 f"hydra.run.dir={tmp_path}/run"]) == 0
    assert main(["-m", "+robot=beagle2", "+stage=plugins", "tracking=none", "quiet=true",
                 f"hydra.sweep.dir={tmp_path}/sweep"]) == 0
    run, job = (yaml.safe_load((tmp_path / d / ".hydra" / "hydra.yaml").read_text())
                for d in ("run", "sweep/0"))
    assert run["hydra"]["job"]["name"] == job["hydra"]["job"]["name"] == "app"
