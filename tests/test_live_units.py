"""Several units of one robot type in one monitor, each judged against its own baseline:
three units side by side on one stream, one of them faulty; a unit whose draw differs from
the others is normal against its own baseline (and would alarm against another's)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from robodiag_spc.monitor import channel_specs, cycle_verdict, unit_verdicts
from robodiag_spc.settings import parse_settings
from robodiag_spc.units import unit_list
from spc_support import config, run_baseline

from robodiag.context import StageContext
from robodiag.errors import ConfigError
from robodiag.recording import Recording
from robodiag.registry import create, create_from_config
from robodiag.testing import synthetic_recording

SAMPLES = 300  # short cycles: the test takes a second
RIPPLE = 1.0  # the drive-train ripple of unit cell3-arm02's own draw


def _unit(seed: int, cycles: int, ripple: float = 0.0, fault: str = "none") -> Recording:
    """A unit's cycles: its own draw (seed); `ripple`: an 11 Hz ripple of its own drive train,
    healthy for this unit (labelled normal), that the other units do not have."""
    if fault != "none":
        return synthetic_recording(cycles, fault, 3.0, seed=seed, n_samples=SAMPLES)
    if not ripple:
        return synthetic_recording(cycles, seed=seed, n_samples=SAMPLES)
    rec = synthetic_recording(cycles, "belt", ripple, seed=seed, n_samples=SAMPLES)
    labels = {**rec.labels, "fault": np.full(cycles, "none"),
              "condition": np.full(cycles, "normal")}
    return Recording(rec.data, rec.channels, rec.sample_time, labels, rec.meta)


@pytest.fixture(scope="module")
def fleet(tmp_path_factory):
    from threadpoolctl import threadpool_limits

    tmp = tmp_path_factory.mktemp("units")
    cfg = config(**{"spc.judge": "xbar_r", "spc.plot_cycles": 0})
    draws = {"cell3-arm01": (1, 0.0), "cell3-arm02": (2, RIPPLE), "cell3-arm03": (3, 0.0)}
    with threadpool_limits(1):  # no BLAS threads fighting over a busy machine's cores
        baselines = {u: run_baseline(_unit(seed, 20, ripple), cfg, tmp / u)
                     for u, (seed, ripple) in draws.items()}
    feeds = {"cell3-arm01": _unit(11, 6, 0.0),
             "cell3-arm02": _unit(12, 6, RIPPLE),
             "cell3-arm03": Recording.concat([_unit(13, 2, 0.0),
                                              _unit(14, 4, 0.0, fault="friction")])}
    return cfg, baselines, feeds


def _judge_parts(cfg, rec):
    rules = create_from_config("rules", dict(cfg.rules), "rules")
    settings = parse_settings(cfg.get("spc"))
    return rules, settings, channel_specs(list(rec.channel_names), rec)


def test_three_units_on_one_stream_each_against_its_own_baseline(fleet, tmp_path):
    cfg, baselines, feeds = fleet
    first = feeds["cell3-arm01"]
    rules, settings, specs = _judge_parts(cfg, first)
    verdict = unit_verdicts(baselines, rules, settings, specs, "delta_drv90l")
    units = tuple(baselines)
    session = create("session", "resident", live={"name": "twin", "batch": 100},
                     monitor={"quiet": True}, robot="delta_drv90l",
                     channels=first.channel_names, n_samples=SAMPLES,
                     sample_time=first.sample_time, feed=feeds, units=units)
    ctx = StageContext(stage="monitor", plugin="test", run_dir=tmp_path, quiet=True)
    out = session.run(verdict, lambda v: None, ctx)["summary"]
    lines = [json.loads(x) for x in (tmp_path / "verdicts.jsonl").read_text().splitlines()]
    by_unit = {u: [(v["cycle"], v["verdict"]) for v in lines if v.get("unit") == u]
               for u in units}
    assert by_unit["cell3-arm01"] == [(c, "normal") for c in range(6)]
    assert by_unit["cell3-arm02"] == [(c, "normal") for c in range(6)]
    # the faulty unit alarms from its first faulty cycle on
    assert by_unit["cell3-arm03"] == [(0, "normal"), (1, "normal")] + [
        (c, "alarm") for c in range(2, 6)]
    assert out["alarmed_units"] == ["cell3-arm03"]
    assert out["units"]["cell3-arm03"] == {"cycles_judged": 6, "alarmed_cycles": 4,
                                           "first_alarm_cycle": 2}
    assert out["cycles_judged"] == 18 and out["stream_events"] == 0
    assert all(v["published"] for v in lines if v["verdict"] == "alarm")
    # its own baseline is what keeps arm02 (its own ripple) normal: against arm01's it alarms
    foreign = cycle_verdict(_model(baselines["cell3-arm01"]), rules, settings, specs,
                            "delta_drv90l")
    from robodiag_live.assembler import Complete

    rec = feeds["cell3-arm02"]
    judged = [foreign(Complete("cell3-arm02", c, rec.data[c], 0.0, 0.0))["verdict"]
              for c in range(rec.n_cycles)]
    assert judged.count("alarm") == rec.n_cycles


def _model(bundle):
    from robodiag_spc.model import from_bundle

    return from_bundle(bundle)


def test_unit_lists_are_plain_names_without_repeats():
    assert unit_list(None) == [] and unit_list("a1") == ["a1"]
    assert unit_list(["cell3-arm01", "cell3-arm02"]) == ["cell3-arm01", "cell3-arm02"]
    with pytest.raises(ConfigError, match="not a plain unit name"):
        unit_list(["../etc"])
    with pytest.raises(ConfigError, match="listed twice"):
        unit_list(["a1", "a1"])


@pytest.mark.slow  # three twin baselines, a small fleet model and three feeds: minutes
def test_three_twin_units_through_one_monitor_over_mqtt(tmp_path):
    """Twin units twin-01, twin-02 (healthy) and twin-04 (joint-2 friction from cycle 10),
    each with the baseline its own +stage=baseline stored, published as their unit ids on
    one broker and watched by one monitor process: twin-04 alone alarms, on its own topic."""
    import subprocess
    import sys
    import time

    import paho.mqtt.client as mqtt
    from live_support import MOSQUITTO, Broker, free_port

    import robodiag

    if MOSQUITTO is None:
        pytest.skip("mosquitto is not installed (apt-get install -y mosquitto)")
    broker = Broker(tmp_path, free_port())
    broker.start()
    units = ["twin-01", "twin-02", "twin-04"]
    common = ["+robot=delta_drv90l", "fleet=small", "acquire.diagnostic.current=2",
              f"tracking.path={tmp_path / 'mlflow.db'}",
              f"tracking.artifacts={tmp_path / 'art'}"]
    alarms: list[tuple[str, dict]] = []
    listener = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2, client_id="test-plc")
    listener.on_message = lambda _c, _u, msg: alarms.append(
        (msg.topic, json.loads(msg.payload)))
    listener.on_connect = lambda c, *_: c.subscribe("robodiag/+/alarms", qos=1)
    listener.connect("127.0.0.1", broker.port)
    listener.loop_start()
    monitor = None
    try:
        for unit in units:  # its baseline, and its feed (that +stage=publish reuses)
            for stage in ("baseline", "feed"):
                robodiag.run([*common, f"+twin_unit={unit}", f"+stage={stage}",
                              f"hydra.run.dir={tmp_path / stage / unit}"])
        run_dir = tmp_path / "monitor"
        monitor = subprocess.Popen(
            [sys.executable, "-m", "robodiag", *common, "+twin_unit=twin-01",
             "+stage=monitor", "live=mqtt", f"live.port={broker.port}",
             f"monitor.units=[{','.join(units)}]", "monitor.idle_timeout=30",
             "monitor.quiet=true", f"hydra.run.dir={run_dir}"],
            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
        while not (run_dir / "verdicts.jsonl").exists() and monitor.poll() is None:
            time.sleep(0.5)  # it trains the small fleet model, then starts its session
        if monitor.poll() is not None:
            pytest.fail("the monitor ended before its session: "
                        + monitor.communicate()[0][-3000:])
        time.sleep(3.0)  # the session connects and subscribes
        for unit in units:  # each unit's controller, as its unit id
            robodiag.run([*common, f"+twin_unit={unit}", "+stage=publish", "live=mqtt",
                          f"live.port={broker.port}",
                          f"hydra.run.dir={tmp_path / 'publish' / unit}"])
        output, _ = monitor.communicate(timeout=300)
        assert monitor.returncode == 0, output[-3000:]
    finally:
        if monitor is not None and monitor.poll() is None:
            monitor.kill()
        listener.loop_stop()
        broker.kill()
    summary = json.loads((run_dir / "summary.json").read_text())
    lines = [json.loads(x) for x in (run_dir / "verdicts.jsonl").read_text().splitlines()]
    verdicts = [v for v in lines if "verdict" in v]
    for unit in units:
        cycles = [v["cycle"] for v in verdicts if v["unit"] == unit]
        assert cycles == list(range(14)), (unit, cycles)
    assert summary["alarmed_units"] == ["twin-04"]
    assert summary["units"]["twin-04"]["first_alarm_cycle"] == 10
    assert {v["joint"] for v in verdicts if v["verdict"] == "alarm"} == {2}
    assert alarms and {topic for topic, _ in alarms} == {"robodiag/twin-04/alarms"}
    assert all(a["unit"] == "twin-04" for _, a in alarms)
