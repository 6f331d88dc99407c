"""MQTT transport (paho-mqtt): sample batches on ``<topic>/<robot>/samples``, alarms on
``<topic>/<robot>/alarms``; reconnects after a broker restart and resumes its session."""

from __future__ import annotations

import os
import queue
import threading
import time
from typing import Any

from robodiag.errors import ConfigError, DataError
from robodiag.registry import component
from robodiag_live.stream import PUBLISHER, Batch, StreamSpec, channel_names, decode, encode


@component("live_source", "mqtt")
class MqttSource:
    """A broker at `host`:`port` (TLS with `tls`, CA file `ca_certs`); user `username` with the
    password read from the environment variable named by `password_env` or from the file
    `password_file` (never from the config itself, which every run records).

    `topic` is the root of the topic tree; `qos` 1 (at least once: a redelivered batch is
    recognised and dropped). `timeout` seconds to connect. `batch` / `rate` / `repeat`: what
    ``+stage=publish`` sends (samples per message, x real time or null for as fast as it can,
    times over).
    `channels`: payload key -> channel name (or a data-map list; null: keys are the names).
    """

    def __init__(self, host: str = "127.0.0.1", port: int = 1883, topic: str = "robodiag",
                 qos: int = 1, timeout: float = 5.0, username: str | None = None,
                 password_env: str | None = None, password_file: str | None = None,
                 tls: bool = False, ca_certs: str | None = None, client_id: str | None = None,
                 batch: int = 100, rate: float | None = None, repeat: int = 1,
                 channels: Any = None, queue_size: int = 10000) -> None:
        self.host, self.port, self.topic = host, port, topic
        self.qos, self.timeout = qos, timeout
        self.username, self.password_env = username, password_env
        self.password_file = password_file
        self.tls, self.ca_certs, self.client_id = tls, ca_certs, client_id
        self.batch, self.rate, self.repeat, self.channels = batch, rate, repeat, channels
        self.queue_size = queue_size
        self._queue: queue.Queue = queue.Queue(maxsize=queue_size)
        self._connected = threading.Event()
        self._client: Any = None
        self._spec: StreamSpec | None = None
        self.where = f"MQTT broker {host}:{port}"
        self.reconnects = 0
        self.dropped = 0
        self._refused: str | None = None

    @property
    def spec(self) -> StreamSpec:
        """The stream it was opened for."""
        if self._spec is None:
            raise DataError(f"{self.where}: the source is not open")
        return self._spec

    def _credentials(self) -> tuple[str | None, str | None]:
        password = None
        if self.password_file:
            try:
                with open(self.password_file) as f:
                    password = f.read().strip()
            except OSError as exc:
                raise ConfigError(f"live.password_file: cannot read the {self.where} password "
                                  f"file '{self.password_file}' ({exc.strerror})") from None
        if self.password_env:
            password = os.environ.get(self.password_env)
            if password is None:
                raise ConfigError(f"live.password_env: the environment variable "
                                  f"'{self.password_env}' holding the {self.where} password is "
                                  "not set; export it")
        if self.username and password is None:
            raise ConfigError(f"live: user '{self.username}' on {self.where} has no password; "
                              "set live.password_env=<VARIABLE> or live.password_file=<path>")
        return self.username, password

    def _topics(self, robot: str) -> tuple[str, str]:
        return f"{self.topic}/{robot}/samples", f"{self.topic}/{robot}/alarms"

    def open(self, spec: Any, feed: Any = None) -> None:
        import paho.mqtt.client as mqtt

        self._spec = spec
        self.alarm_target = f"mqtt://{self.host}:{self.port}/" + (
            self._topics(spec.robot)[1] if not spec.units else f"{self.topic}/<unit>/alarms")
        self._names = channel_names(self.channels)
        user, password = self._credentials()
        samples = [(self._topics(robot)[0], self.qos) for robot in spec.robots]
        name = self.client_id or f"robodiag-{spec.robot}-{os.getpid()}"
        client = mqtt.Client(mqtt.CallbackAPIVersion.VERSION2, client_id=name,
                             clean_session=False)
        client.max_queued_messages_set(self.queue_size)
        client.max_inflight_messages_set(100)
        # fractions of a second work (paho's stubs say whole seconds)
        client.reconnect_delay_set(min_delay=0.05, max_delay=1.0)  # type: ignore[arg-type]
        if user:
            client.username_pw_set(user, password)
        if self.tls:
            client.tls_set(ca_certs=self.ca_certs)

        def on_connect(cl: Any, _u: Any, _f: Any, reason: Any, _p: Any) -> None:
            if reason.is_failure:
                self._refused = str(reason)
                answered.set()
                return
            if feed is not PUBLISHER:
                cl.subscribe(samples)
            self._connected.set()
            answered.set()

        def on_disconnect(_cl: Any, _u: Any, _f: Any, _r: Any, _p: Any) -> None:
            if self._connected.is_set():
                self.reconnects += 1
            self._connected.clear()

        def on_message(_cl: Any, _u: Any, msg: Any) -> None:
            try:
                self._queue.put_nowait((msg.payload, time.perf_counter()))
            except queue.Full:
                self.dropped += 1

        if self.tls:
            self._check_certificate()
        self._refused = None
        answered = threading.Event()  # the broker accepted or refused the connection
        client.on_connect, client.on_disconnect = on_connect, on_disconnect
        client.on_message = on_message
        try:
            client.connect_async(self.host, int(self.port), keepalive=10)
        except (OSError, ValueError) as exc:
            raise DataError(f"cannot reach {self.where} ({exc}); check live.host/live.port"
                            ) from None
        client.loop_start()
        self._client = client
        answered.wait(self.timeout)
        if self._refused:
            client.loop_stop()
            raise DataError(f"{self.where} refused the connection (refused: {self._refused}); "
                            "check live.username and the password live.password_env/"
                            "live.password_file gives")
        if not self._connected.is_set():
            client.loop_stop()
            raise DataError(f"cannot reach {self.where} within live.timeout={self.timeout:g} s"
                            "; start the broker or fix live.host/live.port")

    def _check_certificate(self) -> None:
        """DataError when the broker's TLS certificate does not verify against the CA (a
        broker that cannot be reached is left to the connection's own timeout)."""
        import socket
        import ssl

        context = ssl.create_default_context(cafile=self.ca_certs)
        try:
            with socket.create_connection((self.host, int(self.port)), self.timeout) as sock, \
                    context.wrap_socket(sock, server_hostname=self.host):
                pass
        except ssl.SSLCertVerificationError as exc:
            ca = f"live.ca_certs={self.ca_certs}" if self.ca_certs else "the system's CAs"
            raise DataError(f"TLS: the certificate of {self.where} does not verify against "
                            f"{ca} ({exc.verify_message}); give the CA that signed it") from None
        except ssl.SSLError as exc:
            raise DataError(f"TLS with {self.where} failed ({exc.reason}); is it a TLS "
                            "listener (live.port)?") from None
        except OSError:
            pass

    def receive(self, timeout: float) -> list[Batch]:
        out: list[Batch] = []
        try:
            payload, arrived = self._queue.get(timeout=timeout)
        except queue.Empty:
            return out
        while True:
            b = decode(payload, self.spec, self._names, self.where)
            b.received = arrived  # when the message arrived in this process
            out.append(b)
            try:
                payload, arrived = self._queue.get_nowait()
            except queue.Empty:
                return out

    def publish(self, alarm: dict) -> None:
        import json

        _, alarms = self._topics(str(alarm.get("unit") or self.spec.robot))
        self._client.publish(alarms, json.dumps(alarm, default=str), qos=self.qos, retain=True)

    def send(self, batch: Batch) -> None:
        samples, _ = self._topics(batch.robot)
        self._last = self._client.publish(samples, encode(batch, self.spec.channels),
                                          qos=self.qos)

    def close(self) -> None:
        if self._client is None:
            return
        last = getattr(self, "_last", None)
        if last is not None:  # let the queued batches go out (acknowledged at QoS 1)
            try:
                last.wait_for_publish(timeout=max(self.timeout, 30.0))
            except (RuntimeError, ValueError):
                pass
        self._client.disconnect()
        self._client.loop_stop()
        self._client = None
