"""Bad settings, recording files and robot descriptions: one line naming the key or the file,
exit 2, no traceback, no memory blow-up, and no stage started.

Most cases run the CLI in-process (`robodiag.cli.main`); each must fail before any simulation,
shown by the run dir holding no ``stages/`` folder (no stage started). Cases that would hang
(a FIFO, /dev/zero) or grow memory (huge cycle counts, a tiny physics step) if their check
regressed run as a subprocess with a timeout and an address-space limit.
"""

from __future__ import annotations

import io
import os
import resource
import subprocess
import sys
import zipfile
from pathlib import Path

import numpy as np
import pytest

from robodiag import artifacts, npzfile
from robodiag.errors import ConfigError, DataError
from robodiag.recording import ChannelSpec, Recording, make_labels

BASE = ["+robot=beagle2", "+stage=detect", "tracking=none", "quiet=true"]
SUBPROCESS_MEMORY = 2 * 1024**3  # bytes of address space a subprocess case may map

GOOD_URDF = """<robot name="arm">
  <link name="base"/>
  <link name="a"><inertial><mass value="1.0"/>
    <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="a"/>
    <origin xyz="{xyz}"/><axis xyz="0 0 1"/></joint>
</robot>"""


def _recording(samples: int = 50, scale: float = 1.0) -> Recording:
    channels = (ChannelSpec("q_fb_1", "q_fb", 1, "rad"), ChannelSpec("tau_fb_1", "tau_fb", 1,
                                                                      "N*m"))
    data = np.linspace(0.0, 1.0, 2 * samples * 2).reshape(2, samples, 2) * scale
    return Recording(data, channels, 0.001, make_labels(2))


def _forged_header(good: Path, path: Path) -> None:
    """`good` with the 'data' member's .npy header claiming 146 TiB, its bytes unchanged."""
    with zipfile.ZipFile(good) as zin, zipfile.ZipFile(path, "w") as zout:
        for info in zin.infolist():
            body = zin.read(info)
            if info.filename == "data.npy":
                header = io.BytesIO()
                np.lib.format.write_array_header_1_0(
                    header, {"descr": "<f8", "fortran_order": False,
                             "shape": (100000, 100000, 2000)})
                body = header.getvalue() + body[128:]
            zout.writestr(info.filename, body)


@pytest.fixture(scope="module")
def bad_files(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """One folder of bad recording files and robot descriptions."""
    root = tmp_path_factory.mktemp("bad")
    _recording().save(root / "good.npz")
    (root / "empty.npz").write_bytes(b"")
    (root / "text.npz").write_text("time,q\n0,1\n")
    _recording(samples=1).save(root / "one_sample.npz")
    _recording(samples=0).save(root / "no_samples.npz")
    _recording(scale=1e300).save(root / "scaled_1e300.npz")
    _forged_header(root / "good.npz", root / "forged_header.npz")
    os.mkfifo(root / "fifo.npz")
    (root / "no_parent.urdf").write_text(GOOD_URDF.format(xyz="0 0 0.1").replace(
        '<parent link="base"/>', ""))
    (root / "bad_xyz.urdf").write_text(GOOD_URDF.format(xyz="0 zero 0.1"))
    (root / "flat.urdf").write_text(GOOD_URDF.format(xyz="0 0 0.1").replace(
        'izz="0.01"', 'izz="0"').replace('iyy="0.01"', 'iyy="0"'))
    (root / "light.xml").write_text(
        '<mujoco model="m"><worldbody><body name="a"><joint name="j1" type="hinge"/>'
        '<inertial pos="0.1 0 0" mass="1e-12" diaginertia="1e-3 1e-3 1e-3"/></body>'
        "</worldbody></mujoco>")
    os.mkfifo(root / "fifo.urdf")
    return root


# (overrides, fragments every message must contain); `{d}` is the bad-files folder
IN_PROCESS = {
    "k_nan": (["bounds.k=nan"], ["'bounds.k'", "finite"]),
    "ee_floor_nan": (["bounds.ee_floor=nan"], ["'bounds.ee_floor'", "finite"]),
    "k_inf": (["bounds.k=inf"], ["'bounds.k'", "finite"]),
    "filter_nan": (["+filter.n_intervals=nan"], ["'filter.n_intervals'"]),
    "bandwidth_1e9": (["robot.controller.bandwidth_hz=1e9"],
                      ["robot.controller.bandwidth_hz=1e+09", "unstable", "largest stable"]),
    "empty_recording": (["acquire.path={d}/empty.npz"], ["empty.npz", "empty (0 bytes)"]),
    "forged_header": (["acquire.path={d}/forged_header.npz"],
                      ["forged_header.npz", "claims 146 TiB"]),
    "one_sample": (["acquire.path={d}/one_sample.npz"], ["one_sample.npz", ">= 2 samples"]),
    "no_samples": (["acquire.path={d}/no_samples.npz"], ["no_samples.npz", ">= 2 samples"]),
    "scaled_1e300": (["acquire.path={d}/scaled_1e300.npz"],
                     ["scaled_1e300.npz", "q_fb_1", "e+299 rad", "limit 1e+09"]),
    "text_file": (["acquire.path={d}/text.npz"], ["text.npz", "is not an NPZ Recording"]),
    "zero_inertia": (["+robot.joints.2.inertia=[0,0,0,0,0,0]"],
                     ["robot.joints[2].inertia", "[0, 0, 0]", "not all >= 1e-12"]),
    "rank_deficient_inertia": (["+robot.joints.2.inertia=[0.001,0.001,0,0,0,0]"],
                               ["robot.joints[2].inertia", "rank-deficient"]),
    "triangle_inequality": (["+robot.joints.2.inertia=[0.001,0.001,0.005,0,0,0]"],
                            ["robot.joints[2].inertia", "triangle inequality"]),
    "mass_1e-12": (["robot.joints.2.mass=1e-12"], ["robot.joints[2].mass", "1 mg"]),
    "massless_link_in_twin": (["robot.joints.2.mass=0"], ["robot.joints[2]", "no mass"]),
    "urdf_no_parent": (["+robot.file={d}/no_parent.urdf"], ["no_parent.urdf", "<parent"]),
    "urdf_bad_xyz": (["+robot.file={d}/bad_xyz.urdf"], ["bad_xyz.urdf", 'xyz="0 zero 0.1"']),
    "urdf_rank_deficient_inertia": (["+robot.file={d}/flat.urdf"],
                                    ["robot.joints[0].inertia", "rank-deficient"]),
    "mjcf_mass_1e-12": (["+robot.file={d}/light.xml"], ["robot.joints[0].mass", "1e-12 kg"]),
    "memory_limit_setting": (["acquire.max_memory_gb=-1"], ["acquire.max_memory_gb"]),
    "robot_spread_typo": (["+robot.twin.robot_spread.mas=0.1"],
                          ["robot.twin.robot_spread.mas", "'mas'"]),
    "robot_spread_negative": (["+robot.twin.robot_spread.mass=-0.1"],
                              ["robot.twin.robot_spread.mass", ">= 0", "-0.1"]),
    "drift_typo": (["+robot.twin.drift.cold=0.3"], ["robot.twin.drift.cold", "'cold'"]),
    "drift_negative": (["+robot.twin.drift.friction_cold=-1"],
                       ["robot.twin.drift.friction_cold", ">= 0"]),
    "start_min_negative": (["acquire.start_min=-5"], ["acquire.start_min", "in [0, 1e7)"]),
}

# cases that hang or blow up memory when their check is missing: subprocess, timeout, rlimit
GUARDED = {
    "fifo": (["acquire.path={d}/fifo.npz"], ["fifo.npz", "not a regular file"]),
    "dev_zero": (["acquire.path=/dev/zero"], ["/dev/zero", "not a regular file"]),
    "robot_file_fifo": (["+robot.file={d}/fifo.urdf"], ["fifo.urdf", "not a regular file"]),
    "cycles_1e9": (["acquire.cycles=1000000000"], ["acquire.cycles", "GiB", "limit"]),
    "timestep_1e-9": (["robot.twin.timestep=1e-9"], ["robot.twin.timestep=1e-09", "GiB"]),
}


def _assert_one_line(code: int, err: str, run_dir: Path, fragments: list[str]) -> None:
    assert code == 2, err
    assert "Traceback" not in err
    assert len(err.strip().splitlines()) == 1, err
    for fragment in fragments:
        assert fragment in err, err
    assert not (run_dir / "stages").exists(), "refused only after a stage started"


@pytest.mark.parametrize("case", sorted(IN_PROCESS))
def test_bad_input_is_one_line(case: str, bad_files: Path, tmp_path: Path,
                               capsys: pytest.CaptureFixture, monkeypatch) -> None:
    from robodiag import cli

    monkeypatch.setattr("robodiag.app.cli_mode", False)  # main sets it; restored afterwards
    monkeypatch.setattr(sys, "argv", ["robodiag"])
    overrides, fragments = IN_PROCESS[case]
    argv = [*BASE, *(o.format(d=bad_files) for o in overrides),
            f"hydra.run.dir={tmp_path / 'run'}"]
    capsys.readouterr()
    code = cli.main(argv)
    _assert_one_line(code, capsys.readouterr().err, tmp_path / "run", fragments)


@pytest.mark.parametrize("case", sorted(GUARDED))
def test_bad_input_that_could_hang_or_blow_up(case: str, bad_files: Path,
                                              tmp_path: Path) -> None:
    overrides, fragments = GUARDED[case]
    argv = [*BASE, *(o.format(d=bad_files) for o in overrides),
            f"hydra.run.dir={tmp_path / 'run'}"]
    env = {k: v for k, v in os.environ.items() if k != "HYDRA_FULL_ERROR"}

    def limit_memory() -> None:
        resource.setrlimit(resource.RLIMIT_AS, (SUBPROCESS_MEMORY, SUBPROCESS_MEMORY))

    # the timeout only ends a hang (a regressed check); it is not a time measurement
    proc = subprocess.run([sys.executable, "-m", "robodiag", *argv], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120, preexec_fn=limit_memory)
    _assert_one_line(proc.returncode, proc.stderr, tmp_path / "run", fragments)


# ------------------------------------------------------------------ digest-verified artifacts
def _bundle() -> dict:
    return {"mean": np.arange(4.0), "std": np.full(4, 2.0), "meta": {"n": 4}}


def _swap_members(path: Path, first: str, second: str) -> None:
    """Rewrite the NPZ at `path` with the bytes of two members exchanged (both stay valid)."""
    with zipfile.ZipFile(path) as zf:
        members = {info.filename: zf.read(info) for info in zf.infolist()}
    members[first], members[second] = members[second], members[first]
    with zipfile.ZipFile(path, "w") as zf:
        for name, body in members.items():
            zf.writestr(name, body)


def test_artifact_round_trip_is_verified(tmp_path: Path) -> None:
    path = artifacts.save(_bundle(), "stats", tmp_path, "stats")
    loaded = artifacts.load(path, "stats", expected=artifacts.digest(_bundle(), "stats"))
    np.testing.assert_array_equal(loaded["std"], np.full(4, 2.0))


def test_swapped_arrays_of_an_artifact_are_refused(tmp_path: Path) -> None:
    path = artifacts.save(_bundle(), "stats", tmp_path, "stats")
    _swap_members(path, "mean.npy", "std.npy")
    with np.load(path) as npz:  # still a valid NPZ with the arrays exchanged
        np.testing.assert_array_equal(npz["mean"], np.full(4, 2.0))
    with pytest.raises(DataError, match=r"stats\.npz' does not match its stored digest"):
        artifacts.load(path, "stats")


def test_swapped_arrays_of_a_recording_are_refused(tmp_path: Path) -> None:
    rec = _recording()
    rec.labels["severity"] = np.array([0.0, 1.0])
    rec.labels["seed"] = np.array([7, 8])
    path = artifacts.save(rec, "recording", tmp_path, "recordings")
    _swap_members(path, "label__severity.npy", "label__seed.npy")
    with pytest.raises(DataError, match=r"recordings\.rec\.npz' does not match its stored"):
        artifacts.load(path, "recording")


def test_a_valid_artifact_of_another_run_is_refused_by_its_recorded_digest(
        tmp_path: Path) -> None:
    mine = artifacts.save(_bundle(), "stats", tmp_path / "mine", "stats")
    other = {**_bundle(), "std": np.full(4, 3.0)}
    artifacts.save(other, "stats", tmp_path / "other", "stats")
    expected = artifacts.digest(_bundle(), "stats")
    os.replace(tmp_path / "other" / "stats.npz", mine)
    with pytest.raises(DataError, match=f"stats.npz' is not the one its run computed.*{expected}"):
        artifacts.load(mine, "stats", expected=expected)


def test_an_artifact_without_a_stored_digest_is_not_trusted(tmp_path: Path) -> None:
    path = artifacts.save(_bundle(), "stats", tmp_path, "stats")
    with np.load(path) as npz:
        arrays = {k: npz[k] for k in npz.files if k != npzfile.DIGEST_KEY}
    np.savez(path, **arrays)
    with pytest.raises(DataError, match="has no stored digest"):
        artifacts.load(path, "stats")


# ------------------------------------------------------------------------- smaller checks
@pytest.mark.parametrize("value", [float("nan"), float("inf"), -1.0])
def test_check_range_refuses_nan_inf_and_out_of_range(value: float) -> None:
    from robodiag_fpde.checks import check_range

    class Settings:
        k = value

    with pytest.raises(ConfigError, match=r"bounds\.k must be"):
        check_range(Settings(), ("k",), "bounds")


@pytest.mark.parametrize("umask", [0o022, 0o002])
def test_artifacts_get_the_umask_mode_not_0600(tmp_path: Path, umask: int) -> None:
    saved = os.umask(umask)
    try:
        path = artifacts.save(_bundle(), "stats", tmp_path, "stats")
        report = artifacts.write_file(tmp_path, "report.txt", "text")
    finally:
        os.umask(saved)
    for written in (path, report):
        assert written.stat().st_mode & 0o777 == 0o666 & ~umask


def test_an_unwritable_artifact_folder_is_named(tmp_path: Path) -> None:
    blocker = tmp_path / "not_a_folder"
    blocker.write_text("")
    with pytest.raises(ConfigError, match=r"cannot write '.*/not_a_folder' \(File exists\)"):
        artifacts.save(_bundle(), "stats", blocker, "stats")


def test_a_quote_in_the_robot_name_gives_a_valid_mjcf() -> None:
    import mujoco

    from robodiag.robot import load_robot

    name = 'arm "7" <left> & co\'s'
    cfg = {"name": name, "links": [{"length": 0.3, "mass": 1.0}, {"length": 0.2, "mass": 0.5}]}
    model = mujoco.MjModel.from_xml_string(load_robot(cfg).mjcf())
    assert model.names.split(b"\0")[0].decode() == name  # the model name comes first
