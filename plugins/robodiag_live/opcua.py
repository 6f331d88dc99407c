"""OPC UA transport (asyncua): a String variable node carries each sample batch (the JSON
payload of docs/live.md), another one the alarms; a client subscribes to the first and writes
the second. ``opcua_server`` is an embedded server for ``+stage=publish``, listening on the
loopback address only when that stage runs."""

from __future__ import annotations

import json
import logging
import os
import queue
import time
from typing import Any

from robodiag.errors import ConfigError, DataError
from robodiag.registry import component
from robodiag_live.stream import PUBLISHER, Batch, StreamSpec, channel_names, decode, encode

NAMESPACE = "urn:robodiag:live"


def _quiet() -> None:
    for name in ("asyncua", "asyncua.server", "asyncua.client"):
        logging.getLogger(name).setLevel(logging.ERROR)


def ua_errors() -> type[Exception]:
    from asyncua import ua

    return ua.UaError


def _policy(security: str) -> str:
    """The policy and mode of an asyncua security string (the file names left out)."""
    return ",".join(security.split(",")[:2])


class _Handler:
    def __init__(self, sink: queue.Queue, owner: Any) -> None:
        self.sink, self.owner = sink, owner

    def datachange_notification(self, _node: Any, value: Any, _data: Any) -> None:
        if not value:
            return
        try:
            self.sink.put_nowait((value.encode() if isinstance(value, str) else value,
                                  time.perf_counter()))
        except queue.Full:
            self.owner.dropped += 1


@component("live_source", "opcua")
class OpcUaSource:
    """A controller's OPC UA server at `endpoint`: batches on node `samples_node`, alarms
    written to `alarms_node` (``{robot}``: the robot's name, or with several units each
    unit's id, one node each). `security`: an asyncua security string
    (``Basic256Sha256,SignAndEncrypt,cert.pem,key.pem``; null: none); user `username` with
    the password from the environment variable `password_env`. `timeout` seconds to
    connect; `channels`: payload key -> channel name."""

    def __init__(self, endpoint: str = "opc.tcp://127.0.0.1:4840/robodiag",
                 samples_node: str = "ns=2;s=robodiag.{robot}.samples",
                 alarms_node: str = "ns=2;s=robodiag.{robot}.alarms",
                 timeout: float = 5.0, security: str | None = None,
                 username: str | None = None, password_env: str | None = None,
                 channels: Any = None, batch: int = 100, rate: float | None = None,
                 repeat: int = 1, queue_size: int = 10000) -> None:
        self.endpoint, self.samples_node, self.alarms_node = endpoint, samples_node, alarms_node
        self.timeout, self.security = timeout, security
        self.username, self.password_env = username, password_env
        self.channels, self.batch, self.rate, self.repeat = channels, batch, rate, repeat
        self._queue: queue.Queue = queue.Queue(maxsize=queue_size)
        self._client: Any = None
        self._spec: StreamSpec | None = None
        self.dropped = 0
        self.where = f"OPC UA server {endpoint}"

    @property
    def spec(self) -> StreamSpec:
        """The stream it was opened for."""
        if self._spec is None:
            raise DataError(f"{self.where}: the source is not open")
        return self._spec

    def _node(self, template: str, robot: str) -> Any:
        from asyncua import ua

        node_id = template.format(robot=robot)
        node = self._client.get_node(node_id)
        try:
            node.read_value()
        except ua.UaStatusCodeError as exc:
            raise DataError(f"{self.where} has no node '{node_id}' ({type(exc).__name__}); "
                            "fix live.samples_node/live.alarms_node") from None
        return node

    def open(self, spec: Any, feed: Any = None) -> None:
        from asyncua.sync import Client

        _quiet()
        self._spec = spec
        self._names = channel_names(self.channels)
        self.alarm_target = f"{self.endpoint} node " + (
            self.alarms_node.format(robot=spec.robot) if not spec.units
            else self.alarms_node.format(robot="<unit>"))
        client = Client(self.endpoint, timeout=self.timeout)
        if self.username:
            password = os.environ.get(self.password_env or "")
            if password is None:
                raise ConfigError(f"live: user '{self.username}' on {self.where} needs "
                                  "live.password_env naming a set environment variable")
            client.set_user(self.username)
            client.set_password(password)
        if self.security:
            try:
                client.set_security_string(self.security)
            except (OSError, ValueError, TypeError, ua_errors()) as exc:
                raise ConfigError(f"live.security: cannot use '{_policy(self.security)}' with "
                                  f"its certificate and key ({type(exc).__name__}: "
                                  f"{str(exc)[:80]}); give 'Policy,Mode,cert.pem,key.pem'"
                                  ) from None
        try:
            client.connect()
        except (OSError, TimeoutError) as exc:
            client.tloop.stop()
            raise DataError(f"cannot reach {self.where} within live.timeout={self.timeout:g} s "
                            f"({type(exc).__name__}); start the server or fix live.endpoint"
                            ) from None
        except ua_errors() as exc:
            client.tloop.stop()
            asked = _policy(self.security) if self.security else "no security"
            raise DataError(f"{self.where} refused the connection with {asked} "
                            f"({str(exc)[:100]}); set live.security to a policy it offers, "
                            "e.g. 'Basic256Sha256,SignAndEncrypt,cert.pem,key.pem'") from None
        self._client = client
        try:
            self._samples = {r: self._node(self.samples_node, r) for r in spec.robots}
            self._alarms = {r: self._node(self.alarms_node, r) for r in spec.robots}
        except BaseException:
            self.close()
            raise
        if feed is not PUBLISHER:
            sub = client.create_subscription(0, _Handler(self._queue, self))
            for node in self._samples.values():
                sub.subscribe_data_change(node, queuesize=1000)
            self._sub = sub

    def receive(self, timeout: float) -> list[Batch]:
        try:
            payload, arrived = self._queue.get(timeout=timeout)
        except queue.Empty:
            return []
        b = decode(payload, self.spec, self._names, self.where)
        b.received = arrived
        return [b]

    def publish(self, alarm: dict) -> None:
        self._alarms[str(alarm.get("unit") or self.spec.robot)].write_value(
            json.dumps(alarm, default=str))

    def send(self, batch: Batch) -> None:
        self._samples[batch.robot].write_value(encode(batch, self.spec.channels).decode())

    def close(self) -> None:
        if self._client is not None:
            try:
                self._client.disconnect()
            except Exception:  # noqa: BLE001 - a server already gone
                self._client.tloop.stop()
            self._client = None


@component("live_source", "opcua_server")
class OpcUaServer:
    """An embedded OPC UA server on `host`:`port` (loopback by default) holding the
    ``robodiag.<robot>.samples`` and ``.alarms`` nodes; ``send`` writes batches to it.
    For ``+stage=publish``: it listens only while that stage runs. With a `certificate` and
    its `private_key` (PEM or DER files), it offers only the Basic256Sha256 policy with
    messages signed and encrypted; without, no security (loopback only)."""

    def __init__(self, host: str = "127.0.0.1", port: int = 4840, batch: int = 100,
                 rate: float | None = None, repeat: int = 1, linger: float = 1.0,
                 certificate: str | None = None, private_key: str | None = None) -> None:
        self.host, self.port = host, port
        self.batch, self.rate, self.repeat, self.linger = batch, rate, repeat, linger
        self.certificate, self.private_key = certificate, private_key
        self._server: Any = None

    @property
    def endpoint(self) -> str:
        return f"opc.tcp://{self.host}:{self.port}/robodiag"

    def open(self, spec: Any, feed: Any = None) -> None:
        from asyncua import ua
        from asyncua.sync import Server

        _quiet()
        self._spec = spec
        server = Server()
        server.set_endpoint(self.endpoint)
        if bool(self.certificate) != bool(self.private_key):
            raise ConfigError("live.certificate and live.private_key: give both (the server's "
                              "certificate and its key) for Basic256Sha256, or neither")
        if self.certificate:
            for what, path in (("certificate", self.certificate),
                               ("private_key", self.private_key)):
                if not os.path.isfile(str(path)):
                    raise ConfigError(f"live.{what}: no file '{path}'")
            server.load_certificate(str(self.certificate))
            server.load_private_key(str(self.private_key))
            server.set_security_policy([ua.SecurityPolicyType.Basic256Sha256_SignAndEncrypt])
        else:
            server.set_security_policy([ua.SecurityPolicyType.NoSecurity])
        idx = server.register_namespace(NAMESPACE)
        folder = server.nodes.objects.add_folder(idx, "robodiag")
        nodes = {}
        for what in ("samples", "alarms"):
            node_id = ua.NodeId(ua.String(f"robodiag.{spec.robot}.{what}"), idx)
            nodes[what] = folder.add_variable(node_id, f"{spec.robot}.{what}", "",
                                              ua.VariantType.String)
            nodes[what].set_writable()
        try:
            server.start()
        except OSError as exc:
            raise DataError(f"cannot listen on {self.endpoint} ({exc.strerror}); choose "
                            "another live.port") from None
        self._server, self._nodes = server, nodes
        self.alarm_target = f"{self.endpoint} node robodiag.{spec.robot}.alarms"

    def receive(self, timeout: float) -> list[Batch]:
        raise DataError("live=opcua_server serves +stage=publish; monitor with live=opcua")

    def publish(self, alarm: dict) -> None:
        self._nodes["alarms"].write_value(json.dumps(alarm, default=str))

    def send(self, batch: Batch) -> None:
        self._nodes["samples"].write_value(encode(batch, self._spec.channels).decode())

    def close(self) -> None:
        if self._server is not None:
            time.sleep(self.linger)  # the last notifications go out
            self._server.stop()
            self._server = None
