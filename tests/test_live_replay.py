"""A ROS 2 bag replayed as a live stream: the cycles the monitor assembles are the runs the
batch data source reads from the same bag, sample for sample."""

from __future__ import annotations

import numpy as np
import pytest
from robodiag_live.assembler import CycleAssembler
from robodiag_live.stream import StreamSpec
from test_io_rosbag import MAP, irregular_stamps, signals

from robodiag import registry
from robodiag.errors import DataError


@pytest.mark.parametrize("rate", [None, 50.0])
def test_a_replayed_bag_streams_the_runs_the_batch_source_reads(tmp_path, joint_state_bag, rate):
    stamps = irregular_stamps(300)
    t = (stamps - stamps[0]) * 1e-9
    bag = joint_state_bag(tmp_path / "bag", stamps, *signals(t), storage="mcap")
    data = {"name": "ros2bag", "path": str(bag), "channels": MAP, "sample_time": 0.01,
            "labels": ["normal"]}
    rec, _ = registry.create_from_config("source", dict(data)).read()
    spec = StreamSpec("arm", rec.channel_names, rec.n_samples, rec.sample_time)
    replay = registry.create("live_source", "replay", data=data, batch=64, rate=rate, repeat=2)
    replay.open(spec)
    asm, done = CycleAssembler(spec), []
    try:
        while (batches := replay.receive(1.0)) is not None:
            for b in batches:
                cycles, events = asm.add(b)
                assert events == []
                done += cycles
    finally:
        replay.close()
    assert [c.cycle for c in done] == [0, 1]
    for c in done:
        np.testing.assert_array_equal(c.values, rec.data[0])


def test_replay_needs_a_data_source():
    with pytest.raises(DataError, match="live.data: name the log to replay"):
        registry.create("live_source", "replay").open(StreamSpec("a", ("x",), 2, 0.1))
