"""Security of the live transports: MQTT over TLS against mosquitto (a CA made here with
openssl, a user with a password), the password read from the environment and never written
to the verdict log, the summary or the terminal; a broker whose certificate the CA did not
sign is refused in one line. OPC UA with the Basic256Sha256 policy (sign and encrypt)."""

from __future__ import annotations

import getpass
import json
import shutil
import subprocess
import time
from pathlib import Path

import pytest
from live_support import MOSQUITTO, Broker, free_port
from robodiag_live.stream import PUBLISHER, StreamSpec
from robodiag_live.twin import feed_batches

from robodiag.context import StageContext
from robodiag.errors import DataError
from robodiag.registry import create
from robodiag.testing import synthetic_recording

OPENSSL = shutil.which("openssl")
PASSWD = shutil.which("mosquitto_passwd")
PASSWORD = "s3cret-Pl4nt-pw"  # what must never appear in anything the monitor writes
needs_broker = pytest.mark.skipif(
    not (MOSQUITTO and OPENSSL and PASSWD),
    reason="needs mosquitto, mosquitto_passwd and openssl (apt-get install -y mosquitto openssl)")


def _openssl(*args: str, cwd: Path) -> None:
    subprocess.run([OPENSSL, *args], cwd=cwd, check=True, capture_output=True)


def make_ca(folder: Path, name: str) -> tuple[Path, Path, Path]:
    """A self-signed CA `name` and a server certificate it signs for 127.0.0.1."""
    folder.mkdir(parents=True, exist_ok=True)
    _openssl("req", "-x509", "-newkey", "rsa:2048", "-nodes", "-keyout", "ca.key", "-out",
             "ca.crt", "-days", "1", "-subj", f"/CN={name}", cwd=folder)
    _openssl("req", "-newkey", "rsa:2048", "-nodes", "-keyout", "server.key", "-out",
             "server.csr", "-subj", "/CN=127.0.0.1", cwd=folder)
    (folder / "san.cnf").write_text("subjectAltName=IP:127.0.0.1\n")
    _openssl("x509", "-req", "-in", "server.csr", "-CA", "ca.crt", "-CAkey", "ca.key",
             "-CAcreateserial", "-out", "server.crt", "-days", "1", "-extfile", "san.cnf",
             cwd=folder)
    return folder / "ca.crt", folder / "server.crt", folder / "server.key"


@pytest.fixture
def tls_broker(tmp_path):
    ca, cert, key = make_ca(tmp_path / "pki", "robodiag-test-ca")
    subprocess.run([PASSWD, "-b", "-c", str(tmp_path / "users"), "plc", PASSWORD], check=True,
                   capture_output=True)
    broker = Broker(tmp_path, free_port(), (
        f"allow_anonymous false\npassword_file {tmp_path / 'users'}\ncafile {ca}\n"
        f"certfile {cert}\nkeyfile {key}\n"
        # started as root, mosquitto would drop to a user that cannot read the key
        f"user {getpass.getuser()}\n"))
    broker.start()
    yield broker.port, ca
    broker.kill()


@needs_broker
def test_mqtt_over_tls_with_a_password_that_is_never_logged(tls_broker, tmp_path,
                                                             monkeypatch, capsys):
    port, ca = tls_broker
    monkeypatch.setenv("ROBODIAG_TEST_MQTT_PASSWORD", PASSWORD)
    live = {"name": "mqtt", "port": port, "tls": True, "ca_certs": str(ca), "username": "plc",
            "password_env": "ROBODIAG_TEST_MQTT_PASSWORD", "timeout": 5.0}
    rec = synthetic_recording(3, seed=5, n_samples=300)
    spec = StreamSpec("delta_drv90l", rec.channel_names, rec.n_samples, rec.sample_time)
    params = {k: v for k, v in live.items() if k != "name"}
    # the monitor's client subscribes once: the broker keeps its session (QoS 1) while it is
    # away, so what is published next waits for it
    first = create("live_source", "mqtt", **params)
    first.open(spec)
    first.close()
    publisher = create("live_source", "mqtt", client_id="test-publisher", **params)
    publisher.open(spec, PUBLISHER)
    for batch in feed_batches(rec, spec, 100):
        publisher.send(batch)
    publisher.close()
    judged: list[int] = []
    run_dir = tmp_path / "run"
    session = create("session", "resident", live=live, monitor={"cycles": 3, "idle_timeout": 5.0},
                     robot="delta_drv90l", channels=rec.channel_names,
                     n_samples=rec.n_samples, sample_time=rec.sample_time)
    ctx = StageContext(stage="monitor", plugin="test", run_dir=run_dir, quiet=True)
    result = session.run(
        lambda c: judged.append(c.cycle) or {"robot": "delta_drv90l", "cycle": c.cycle,
                                             "verdict": "alarm" if c.cycle == 2 else "normal",
                                             "joint": 5},
        lambda v: None, ctx)
    assert judged == [0, 1, 2]  # every cycle came through the encrypted, authenticated link
    assert result["summary"]["alarmed_cycles"] == 1
    written = [p.read_text() for p in run_dir.rglob("*") if p.is_file()]
    out = capsys.readouterr()
    for text in [*written, json.dumps(result, default=str), out.out, out.err]:
        assert PASSWORD not in text
    assert "ROBODIAG_TEST_MQTT_PASSWORD" not in json.dumps(result["summary"], default=str)


@needs_broker
def test_a_broker_the_ca_did_not_sign_and_a_wrong_password_are_refused(tls_broker, tmp_path,
                                                                      monkeypatch):
    port, _ = tls_broker
    other_ca, _, _ = make_ca(tmp_path / "other", "another-ca")
    spec = StreamSpec("r", ("a",), 10, 0.01)
    monkeypatch.setenv("ROBODIAG_TEST_MQTT_PASSWORD", PASSWORD)
    src = create("live_source", "mqtt", port=port, tls=True, ca_certs=str(other_ca),
                 username="plc", password_env="ROBODIAG_TEST_MQTT_PASSWORD", timeout=2.0)
    with pytest.raises(DataError, match=r"MQTT broker 127.0.0.1:\d+.*certificate") as err:
        src.open(spec)
    assert PASSWORD not in str(err.value) and "\n" not in str(err.value)
    monkeypatch.setenv("ROBODIAG_TEST_MQTT_PASSWORD", "wrong")
    src = create("live_source", "mqtt", port=port, tls=True, ca_certs=str(_ca(tmp_path)),
                 username="plc", password_env="ROBODIAG_TEST_MQTT_PASSWORD", timeout=2.0)
    with pytest.raises(DataError, match="refused: Not authorized|refused: Bad user name"):
        src.open(spec)


def _ca(tmp_path: Path) -> Path:
    return tmp_path / "pki" / "ca.crt"


def _opcua_certificate(folder: Path, name: str, uri: str, usage: str) -> tuple[Path, Path]:
    """A self-signed application certificate (asyncua's own generator) and its key."""
    import asyncio

    from asyncua.crypto.cert_gen import setup_self_signed_certificate
    from cryptography.x509.oid import ExtendedKeyUsageOID

    folder.mkdir(parents=True, exist_ok=True)
    key, cert = folder / f"{name}-key.pem", folder / f"{name}-cert.der"
    oid = getattr(ExtendedKeyUsageOID, usage)
    asyncio.run(setup_self_signed_certificate(key, cert, uri, "127.0.0.1", [oid],
                                              {"commonName": name}))
    return cert, key


@pytest.mark.slow  # the server loads OPC UA's standard address space: 5-15 s
def test_opcua_with_the_basic256sha256_policy_signed_and_encrypted(tmp_path):
    import numpy as np
    from robodiag_live.assembler import CycleAssembler

    pki = tmp_path / "pki"
    server_cert, server_key = _opcua_certificate(pki, "server", "urn:robodiag:test:server",
                                                 "SERVER_AUTH")
    client_cert, client_key = _opcua_certificate(pki, "client", "urn:freeopcua:client",
                                                 "CLIENT_AUTH")
    rec = synthetic_recording(1, seed=3, n_samples=300)
    spec = StreamSpec("delta_drv90l", rec.channel_names, rec.n_samples, rec.sample_time)
    server = create("live_source", "opcua_server", port=free_port(), linger=0.2,
                    certificate=str(server_cert), private_key=str(server_key))
    server.open(spec, PUBLISHER)
    try:
        # the server offers no unsecured endpoint: a client without the policy is refused
        with pytest.raises(DataError, match="live.security"):
            create("live_source", "opcua", endpoint=server.endpoint, timeout=5.0).open(spec)
        security = f"Basic256Sha256,SignAndEncrypt,{client_cert},{client_key}"
        client = create("live_source", "opcua", endpoint=server.endpoint, security=security,
                        timeout=10.0)
        client.open(spec)
        try:
            assert client._client.aio_obj.security_policy.URI.endswith("#Basic256Sha256")
            time.sleep(0.3)
            sent = list(feed_batches(rec, spec, 100))
            for batch in sent:
                server.send(batch)
                time.sleep(0.02)
            asm, done, got = CycleAssembler(spec), [], 0
            deadline = time.monotonic() + 10
            while got < len(sent) and time.monotonic() < deadline:
                for b in client.receive(0.2):
                    got += 1
                    done += asm.add(b)[0]
            assert [c.cycle for c in done] == [0]
            np.testing.assert_array_equal(done[0].values, rec.data[0])
        finally:
            client.close()
    finally:
        server.close()
