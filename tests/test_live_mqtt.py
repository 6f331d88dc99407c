"""MQTT against a real broker (Debian's mosquitto, started here on a free loopback port):
a recording (a recorded ROS 2 bag, or a synthetic one) published batch by batch, the broker
killed and restarted mid-stream; every cycle is judged once, in order, and the cycles lost
while it was down are reported."""

from __future__ import annotations

import json
import threading
import time

import pytest
from live_support import MOSQUITTO, Broker, free_port
from robodiag_live.stream import PUBLISHER, StreamSpec
from robodiag_live.twin import feed_batches

from robodiag.context import StageContext
from robodiag.errors import ConfigError, DataError
from robodiag.registry import create
from robodiag.testing import synthetic_recording

pytestmark = pytest.mark.skipif(
    MOSQUITTO is None, reason="mosquitto is not installed (apt-get install -y mosquitto)")


@pytest.fixture
def broker(tmp_path):
    b = Broker(tmp_path, free_port())
    b.start()
    yield b
    b.kill()


def _session(live, rec, tmp_path, judged):
    session = create("session", "resident", live=live,
                     monitor={"quiet": True, "idle_timeout": 4.0},
                     robot="delta_drv90l", channels=rec.channel_names,
                     n_samples=rec.n_samples, sample_time=rec.sample_time)

    def judge(cycle):
        judged.append(cycle.cycle)
        return {"robot": "delta_drv90l", "cycle": cycle.cycle, "verdict": "normal",
                "joint": None}

    ctx = StageContext(stage="monitor", plugin="test", run_dir=tmp_path, quiet=True)
    return session.run(judge, lambda v: None, ctx)


def _bag_recording(tmp_path, joint_state_bag):
    """A recorded ROS 2 bag (MCAP, JointState) of continuous operation, read by the batch
    source and cut into cycles by its motion: what the publisher sends."""
    import continuous_support as cs

    from robodiag.registry import create_from_config

    log = cs.log(plan=(("normal", 14, 5),))
    bags, labels = cs.write_bags(log, tmp_path, joint_state_bag, storage="mcap")
    rec, _ = create_from_config("source", {
        "name": "ros2bag", "path": bags, "labels": labels, "channels": cs.BAG_MAP,
        "cycles": {"by": "motion", "min_length": 1.0}, "normal": ["normal"],
        "sample_time": cs.SAMPLE_TIME}, "data").read()
    return rec


def test_a_recorded_bag_through_the_broker_restarted_mid_stream(broker, tmp_path,
                                                                joint_state_bag):
    rec = _bag_recording(tmp_path, joint_state_bag)
    assert rec.n_cycles == 14  # the bag's 14 moves, cut by their motion
    _restart_mid_stream(broker, tmp_path, rec)


@pytest.mark.slow  # the same with 2411-sample cycles of 31 channels (580 messages)
def test_broker_restart_mid_stream_judges_each_cycle_once_in_order(broker, tmp_path):
    _restart_mid_stream(broker, tmp_path, synthetic_recording(12, seed=4))


def _restart_mid_stream(broker, tmp_path, rec):
    live = {"name": "mqtt", "port": broker.port, "timeout": 5.0}
    judged: list[int] = []
    result: dict = {}
    monitor = threading.Thread(target=lambda: result.update(
        _session(live, rec, tmp_path, judged)))
    monitor.start()
    time.sleep(1.0)  # the monitor subscribes
    spec = StreamSpec("delta_drv90l", rec.channel_names, rec.n_samples, rec.sample_time)
    # QoS 0 on the publisher's side: what it sends while the broker is down is lost for sure
    publisher = create("live_source", "mqtt", port=broker.port, client_id="test-publisher",
                       qos=0)
    publisher.open(spec, PUBLISHER)
    for batch in feed_batches(rec, spec, 50):
        if (batch.cycle, batch.start) == (6, 0):
            broker.kill()  # mid-stream: the broker dies while cycle 6 is sent ...
        if (batch.cycle, batch.start) == (7, 0):
            broker.start()  # ... and comes back on the same port before cycle 7
            time.sleep(2.0)  # both clients reconnect (the monitor resubscribes)
        publisher.send(batch)
        time.sleep(0.004)
    publisher.close()
    monitor.join(timeout=60)
    assert not monitor.is_alive()
    lines = [json.loads(x) for x in (tmp_path / "verdicts.jsonl").read_text().splitlines()]
    events = [x for x in lines if "event" in x]
    verdicts = [x["cycle"] for x in lines if "verdict" in x]
    print(f"judged {verdicts}; reported {[(e['event'], e['cycle']) for e in events]}")
    assert verdicts == judged
    assert verdicts == sorted(set(verdicts)), "each cycle judged once, in order"
    missing = set(range(rec.n_cycles)) - set(verdicts)
    reported = {e["cycle"] for e in events if e["event"] == "gap"}
    # every cycle not judged is one the report names (set aside, or before a reported gap)
    for cycle in missing:
        assert cycle in reported or any(
            e["event"] == "gap" and e["cycle"] > cycle for e in events), (cycle, events)
    assert missing, "the broker's restart lost samples, and the monitor must say so"
    assert verdicts[0] == 0 and verdicts[-1] == rec.n_cycles - 1
    assert result["summary"]["cycles_judged"] == len(verdicts)


def test_unreachable_broker_and_missing_credentials_are_one_line_errors(tmp_path, monkeypatch):
    spec = StreamSpec("r", ("a",), 10, 0.01)
    src = create("live_source", "mqtt", port=free_port(), timeout=0.5)
    with pytest.raises(DataError, match=r"cannot reach MQTT broker 127.0.0.1:\d+ within "
                                        r"live.timeout=0.5 s"):
        src.open(spec)
    monkeypatch.delenv("ROBODIAG_TEST_MQTT_PASSWORD", raising=False)
    src = create("live_source", "mqtt", username="plc", password_env="ROBODIAG_TEST_MQTT_PASSWORD")
    with pytest.raises(ConfigError, match="ROBODIAG_TEST_MQTT_PASSWORD"):
        src.open(spec)
