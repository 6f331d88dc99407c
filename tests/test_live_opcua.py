"""OPC UA: the embedded server of +stage=publish (loopback, a free port) and a monitor's
client subscribed to its samples node; a node that does not exist and an unreachable server
are one-line errors."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
from live_support import free_port
from robodiag_live.assembler import CycleAssembler
from robodiag_live.stream import PUBLISHER, StreamSpec
from robodiag_live.twin import feed_batches

from robodiag.errors import DataError
from robodiag.registry import create
from robodiag.testing import synthetic_recording


@pytest.mark.slow  # the server loads the standard address space: 5-15 s
def test_batches_written_to_the_server_reach_the_subscribed_monitor():
    rec = synthetic_recording(2, seed=3)
    spec = StreamSpec("delta_drv90l", rec.channel_names, rec.n_samples, rec.sample_time)
    server = create("live_source", "opcua_server", port=free_port(), linger=0.2)
    server.open(spec, PUBLISHER)
    client = create("live_source", "opcua", endpoint=server.endpoint)
    try:
        client.open(spec)
        time.sleep(0.3)
        asm, done = CycleAssembler(spec), []
        sent = list(feed_batches(rec, spec, 400))
        for b in sent:
            server.send(b)
            time.sleep(0.02)
        deadline = time.time() + 10
        got = 0
        while got < len(sent) and time.time() < deadline:
            for b in client.receive(0.2):
                got += 1
                cycles, events = asm.add(b)
                assert events == []
                done += cycles
        assert [c.cycle for c in done] == [0, 1]
        np.testing.assert_array_equal(done[1].values, rec.data[1])
        client.publish({"cycle": 1, "verdict": "alarm"})
        time.sleep(0.2)
        assert json.loads(server._nodes["alarms"].read_value())["verdict"] == "alarm"
        with pytest.raises(DataError, match="has no node 'ns=2;s=robodiag.other.samples'"):
            create("live_source", "opcua", endpoint=server.endpoint).open(
                StreamSpec("other", ("a",), 10, 0.01))
    finally:
        client.close()
        server.close()


def test_an_unreachable_server_is_named_with_its_timeout():
    src = create("live_source", "opcua", endpoint=f"opc.tcp://127.0.0.1:{free_port()}/x",
                 timeout=0.5)
    with pytest.raises(DataError, match=r"cannot reach OPC UA server opc.tcp://127.0.0.1:\d+/x "
                                        r"within live.timeout=0.5 s"):
        src.open(StreamSpec("r", ("a",), 10, 0.01))
