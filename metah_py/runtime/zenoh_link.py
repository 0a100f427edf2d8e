"""Connections between processors over Zenoh (``docs/distribution.md``, "Deployment").

One runtime per processor (``metah run MODEL --processor NAME``): its executive runs the
processor's processes; a value a local producer publishes on an out port that feeds
another processor is *also* put on Zenoh, with its stamps; on the consumer's processor a
subscriber writes it, stamps unchanged, into the local copy of the producer's buffer
(data) or the connection's queue (event data). Consumers select by stamps (producer job,
release, visibility), never by arrival order, so the semantics are those of the local
buffers: LET values are taken at the documented instant (``release + deadline``, or
``release + D_eff`` across a bus), queues keep their capacity and overflow policy. A
value that has not arrived when the consumer needs it is flagged *stale* (and the run
fails), never replaced silently.

Key expressions: ``<app>/<processor>/<process>/<port>``: the application, the
*producer's* processor, process and out port (other Zenoh programs -- and ROS 2 through
``rmw_zenoh`` -- can listen). Payload: ``job i64, release i64, visible i64, origin i64,
sent i64`` (little endian; ``origin`` is ``-1`` for an event; ``sent``: the producer's clock
when it was put, run time) then the pickled value.

Liveliness: every runtime declares the token ``<app>/<processor>/alive`` and, when its
run is over, puts ``<app>/<processor>/done``; a processor whose token disappears without
``done`` is reported as gone (its consumers' values go stale, flagged, no hang).

Session: peer mode; ``listen`` / ``connect`` endpoints (default: nothing to listen on and
multicast scouting off, so only the endpoints given connect), or a JSON5 configuration
file (``--zenoh-config``) for a router.
"""

from __future__ import annotations

import json
import struct
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from metah_py.runtime.plan import MemoryPlan
from metah_py.runtime.spec import ApplicationSpec

__all__ = ["ZenohLink", "ZenohOptions", "key_expr"]

_HEAD = struct.Struct("<qqqqq")


@dataclass(frozen=True)
class ZenohOptions:
    listen: tuple[str, ...] = ()
    """Endpoints to listen on, e.g. ``tcp/127.0.0.1:7447``."""
    connect: tuple[str, ...] = ()
    """Endpoints of peers (or a router) to connect to."""
    config_file: str | None = None
    """A Zenoh JSON5 configuration (replaces the defaults; endpoints are added to it)."""
    wait_peers_ns: int = 5_000_000_000
    """How long to wait, before the epoch, for the processors this one exchanges data
    with to be alive."""


def key_expr(app: str, processor: str, process: str, port: str) -> str:
    """``<app>/<processor>/<process>/<port>`` (the producer's)."""
    return f"{app}/{processor}/{process}/{port}"


@dataclass
class LinkStats:
    sent: int = 0
    received: int = 0
    latencies_ns: list[int] = field(default_factory=list)
    """Per value received: when the executive took it from Zenoh's queue (before a job
    of its consumer) minus ``sent`` (one machine: one monotonic clock). The transport
    latency alone is measured by ``bench/bench_zenoh.py``."""
    departed: list[tuple[str, int]] = field(default_factory=list)
    """(processor, run time) of every peer whose liveliness token disappeared."""


class ZenohLink:
    """The Zenoh side of one processor's runtime."""

    def __init__(self, app: ApplicationSpec, processor: str, plan: MemoryPlan,
                 opts: ZenohOptions) -> None:
        import zenoh

        self.app = app
        self.processor = processor
        self.epoch_ns = 0
        """The run's time 0 (``time.monotonic_ns()``), set before the first release."""
        self.stats = LinkStats()
        self._lock = threading.Lock()
        conf = zenoh.Config.from_file(opts.config_file) if opts.config_file \
            else zenoh.Config()
        if not opts.config_file:
            conf.insert_json5("mode", json.dumps("peer"))
            conf.insert_json5("scouting/multicast/enabled", "false")
        if opts.listen:
            conf.insert_json5("listen/endpoints", json.dumps(list(opts.listen)))
        if opts.connect:
            conf.insert_json5("connect/endpoints", json.dumps(list(opts.connect)))
        self.session: Any = zenoh.open(conf)
        where = {p.name: p.processor for p in app.processes}
        self._pubs: dict[tuple[str, str], Any] = {}
        self._subs: list[Any] = []
        self._writers: list[tuple[Any, Any]] = []
        self.peers: set[str] = set()
        """Processors this one sends to or receives from (waited for at the start)."""
        self.sources: set[str] = set()
        """Processors this one receives values from (a departure is reported)."""
        fed: set[tuple[str, str]] = set()
        for c in app.connections:
            src, dst = where[c.src_process], where[c.dst_process]
            if src == dst:
                continue
            key = key_expr(app.name, src, c.src_process, c.src_port)
            if src == processor and (c.src_process, c.src_port) not in self._pubs:
                self._pubs[(c.src_process, c.src_port)] = self.session.declare_publisher(key)
                self.peers.add(dst)
            elif dst == processor:
                self.peers.add(src)
                self.sources.add(src)
                if not c.is_event:
                    if (c.src_process, c.src_port) in fed:
                        continue  # one writer per local copy of a producer's buffer
                    fed.add((c.src_process, c.src_port))
                # values wait in Zenoh's own (Rust) queue until the executive drains it
                # before resolving a job (poll): no Python callback thread competes with
                # the jobs for the interpreter
                sub = self.session.declare_subscriber(key, zenoh.handlers.FifoChannel(4096))
                self._subs.append(sub)
                self._writers.append((sub, self._receiver(plan, c.src_process, c.src_port,
                                                          c.dst_process, c.dst_port,
                                                          c.is_event)))
        self._alive: set[str] = set()
        self._token: Any = self.session.liveliness().declare_token(
            f"{app.name}/{processor}/alive")
        self._live_sub = self.session.liveliness().declare_subscriber(
            f"{app.name}/*/alive", self._liveliness, history=True)
        self._finished: set[str] = set()
        self._done_sub = self.session.declare_subscriber(f"{app.name}/*/done", self._done)

    def _done(self, sample: Any) -> None:
        with self._lock:
            self._finished.add(str(sample.key_expr).split("/")[-2])

    # --- liveliness ------------------------------------------------------------------

    def _liveliness(self, sample: Any) -> None:
        import zenoh

        name = str(sample.key_expr).split("/")[-2]
        with self._lock:
            if sample.kind == zenoh.SampleKind.PUT:
                self._alive.add(name)
            else:
                self._alive.discard(name)
                if name in self.sources and name not in self._finished:
                    self.stats.departed.append((name, time.monotonic_ns() - self.epoch_ns))

    def wait_for_peers(self, timeout_ns: int) -> list[str]:
        """Block until every processor this one exchanges data with is alive (or the
        timeout); the ones still missing."""
        end = time.monotonic_ns() + timeout_ns
        while True:
            with self._lock:
                missing = sorted(self.peers - self._alive)
            if not missing or time.monotonic_ns() >= end:
                return missing
            time.sleep(0.01)

    # --- data path -------------------------------------------------------------------

    def _receiver(self, plan: MemoryPlan, producer: str, port: str, consumer: str,
                  in_port: str, event: bool) -> Any:
        pi = self.app.index(producer)
        ci = self.app.index(consumer)
        if event:
            queues = [e.queue for e in plan.event_inputs
                      if e.process == ci and e.port == in_port and e.producer == pi]
            target: Any = queues[0] if queues else None
        else:
            outs = [o.channel for o in plan.outs if o.process == pi and o.port == port]
            target = outs[0] if outs else None

        def receive(sample: Any) -> None:
            data = bytes(sample.payload.to_bytes())
            job, release, visible, origin, sent = _HEAD.unpack_from(data)
            payload = data[_HEAD.size:]
            now = time.monotonic_ns() - self.epoch_ns
            with self._lock:
                self.stats.received += 1
                if len(self.stats.latencies_ns) < 1_000_000:
                    self.stats.latencies_ns.append(now - sent)
            if target is None:
                return
            if event:
                target.push(job, release, visible, payload)
            else:
                target.publish(job, release, visible, origin, payload)

        return receive

    def poll(self) -> None:
        """Write every value received so far into the local buffers (called by the
        executive before it resolves a job's inputs)."""
        for sub, write in self._writers:
            while (sample := sub.try_recv()) is not None:
                write(sample)

    def data(self, process: str, port: str, job: int, release: int, visible: int,
             origin: int, payload: bytes) -> None:
        pub = self._pubs.get((process, port))
        if pub is not None:
            sent = time.monotonic_ns() - self.epoch_ns
            pub.put(_HEAD.pack(job, release, visible, origin, sent) + payload)
            self.stats.sent += 1

    def event(self, process: str, port: str, job: int, release: int, visible: int,
              payload: bytes) -> None:
        self.data(process, port, job, release, visible, -1, payload)

    def close(self) -> None:
        self.session.put(f"{self.app.name}/{self.processor}/done", b"")
        time.sleep(0.1)  # let "done" reach the peers before the token goes
        for s in [*self._subs, self._live_sub, self._done_sub]:
            s.undeclare()
        self._token.undeclare()
        for p in self._pubs.values():
            p.undeclare()
        self.session.close()


def local_processes(app: ApplicationSpec, processor: str) -> Sequence[int]:
    return [i for i, p in enumerate(app.processes) if p.processor == processor]
