"""Recording validation and save/load; bundle artifacts without pickles."""

from __future__ import annotations

import numpy as np
import pytest

from robodiag import artifacts
from robodiag.errors import DataError
from robodiag.recording import ChannelSpec, Recording, make_labels


def recording(cycles: int = 3, samples: int = 50) -> Recording:
    rng = np.random.default_rng(0)
    channels = (ChannelSpec("q_fb_1", "q_fb", 1, "rad"),
                ChannelSpec("tau_fb_1", "tau_fb", 1, "N*m"))
    truth = np.zeros((cycles, samples, 1), bool)
    truth[1, 10:20, 0] = True
    return Recording(
        data=rng.normal(size=(cycles, samples, 2)), channels=channels, sample_time=0.006,
        labels=make_labels(cycles, "friction", "friction_j1", 2.0), truth=truth,
        truth_components=("J1",), meta={"robot": "toy", "source": "test"},
    ).validate()


def test_roundtrip_keeps_everything(tmp_path):
    rec = recording()
    loaded = Recording.load(rec.save(tmp_path / "r.rec.npz"))
    np.testing.assert_array_equal(loaded.data, rec.data)
    assert loaded.channels == rec.channels and loaded.sample_time == rec.sample_time
    assert list(loaded.labels["fault"]) == ["friction_j1"] * 3
    np.testing.assert_array_equal(loaded.truth, rec.truth)
    assert loaded.meta["robot"] == "toy"
    assert not list(tmp_path.glob(".*tmp"))


def test_validation_names_channel_and_position():
    rec = recording()
    rec.data[2, 7, 1] = np.nan
    message = r"'tau_fb_1' has 1 NaN/inf values \(first at cycle 2, sample 7\)"
    with pytest.raises(DataError, match=message):
        rec.validate()
    rec = recording()
    with pytest.raises(DataError, match="channel 'acc_z' is missing.*q_fb_1, tau_fb_1"):
        rec.channel("acc_z")
    bad = Recording(np.zeros((2, 5, 1)), (ChannelSpec("x", "bogus"),), 0.01, make_labels(2))
    with pytest.raises(DataError, match="unknown kind 'bogus'"):
        bad.validate()
    with pytest.raises(DataError, match="label 'fault' has 3 values for 2 cycles"):
        Recording(np.zeros((2, 5, 1)), (ChannelSpec("x", "other"),), 0.01,
                  {**make_labels(2), "fault": np.array(["a", "b", "c"])}).validate()


def test_corrupt_and_wrong_version_files(tmp_path):
    path = tmp_path / "bad.rec.npz"
    path.write_bytes(b"not a zip")
    with pytest.raises(DataError, match="corrupt"):
        Recording.load(path)
    with pytest.raises(DataError, match="does not exist"):
        Recording.load(tmp_path / "missing.rec.npz")


def test_concat_and_select():
    a, b = recording(2), recording(3)
    both = Recording.concat([a, b])
    assert both.n_cycles == 5 and both.truth.shape == (5, 50, 1)
    assert both.select_cycles([0, 4]).n_cycles == 2
    assert both.select_channels(["tau_fb_1"]).channel_names == ("tau_fb_1",)


def test_bundle_roundtrip_and_type_check(tmp_path):
    value = {"limits": np.arange(6.0).reshape(2, 3), "names": ["a", "b"],
             "nested": {"k": 3, "arr": np.array([True, False]), "none": None}, "x": 1.5}
    path = artifacts.save(value, "spc_baseline", tmp_path, "baseline")
    back = artifacts.load(path, "spc_baseline")
    np.testing.assert_array_equal(back["limits"], value["limits"])
    assert back["names"] == ["a", "b"] and back["nested"]["k"] == 3 and back["x"] == 1.5
    np.testing.assert_array_equal(back["nested"]["arr"], [True, False])
    with pytest.raises(DataError, match="is a 'spc_baseline', expected 'fpde_bounds'"):
        artifacts.load(path, "fpde_bounds")
    with pytest.raises(TypeError, match="unsupported type"):
        artifacts.save({"f": object()}, "t", tmp_path, "bad")
    assert not (tmp_path / "bad.npz").exists()
