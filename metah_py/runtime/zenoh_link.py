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

__all__ = ["Epoch", "ZenohLink", "ZenohOptions", "key_expr", "wall_to_monotonic"]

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
    clock_skew_ns: int = 0
    """The model's ``clock_skew`` (epsilon): the bound the hosts' clocks are assumed to
    keep; the epoch agreement reports a measured offset that exceeds it."""


EPOCH_MARGIN_NS = 500_000_000
"""From the leader's proposal to the epoch (wall clock): time for every runtime to get
it."""
LEADER_ASKS = 3
"""Queries the leader makes (0.3 s each) before it proposes a new epoch: a peer that
joined the session a moment ago may not answer the first one."""
JOIN_MARGIN_NS = 100_000_000
"""A runtime that gets an epoch already past joins at its first releases this long
after it got it."""
_EPOCH = struct.Struct("<qq")  # epoch (CLOCK_REALTIME ns), the answerer's CLOCK_REALTIME now


@dataclass(frozen=True)
class Epoch:
    """The run's time 0 agreed over Zenoh (``docs/distribution.md``, "Epoch")."""

    monotonic_ns: int
    """This host's ``time.monotonic_ns()`` at the epoch."""
    wall_ns: int
    """The epoch on the shared clock (``CLOCK_REALTIME``, ns since 1970)."""
    source: str
    """``proposed`` (this runtime is the leader and nobody had one) or the answer's key."""
    offset_ns: int | None
    """Measured: the answerer's clock minus this one's (``None``: proposed here)."""
    uncertainty_ns: int | None
    """Half the query's round trip: the offset is known to within it."""


def wall_to_monotonic(wall_ns: int) -> int:
    """A ``CLOCK_REALTIME`` instant as this host's ``time.monotonic_ns()`` (the pair read
    back to back; the smaller bracket of three tries)."""
    best: tuple[int, int] | None = None
    for _ in range(3):
        m0 = time.monotonic_ns()
        w = time.time_ns()
        m1 = time.monotonic_ns()
        if best is None or m1 - m0 < best[0]:
            best = (m1 - m0, w - (m0 + m1) // 2)
    assert best is not None
    return wall_ns - best[1]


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
    rejoined: list[tuple[str, int]] = field(default_factory=list)
    """(processor, run time) of every peer whose token came back after it disappeared."""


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
        self._epoch_wall: int | None = None
        self._epoch_q: Any = None

    # --- epoch agreement ---------------------------------------------------------------

    def _serve_epoch(self, query: Any) -> None:
        if self._epoch_wall is not None:
            query.reply(f"{self.app.name}/epoch/{self.processor}",
                        _EPOCH.pack(self._epoch_wall, time.time_ns()))

    def _ask_epoch(self) -> tuple[int, int, int, str] | None:
        """(epoch, answerer's clock, round trip, key) from any runtime that has one."""
        t0 = time.time_ns()
        replies = self.session.get(f"{self.app.name}/epoch/*", timeout=0.3)
        for r in replies:
            ok = getattr(r, "ok", None)
            if ok is None:
                continue
            t1 = time.time_ns()
            epoch, their = _EPOCH.unpack(bytes(ok.payload.to_bytes()))
            return epoch, their - (t0 + t1) // 2, t1 - t0, str(ok.key_expr)
        return None

    def agree_epoch(self, leader: bool, timeout_ns: int) -> Epoch:
        """The run's epoch on the shared wall clock: the one a running peer answers (so a
        restarted runtime rejoins the run in progress), else -- only the leader, the
        application's first processor -- a new one ``EPOCH_MARGIN_NS`` ahead. Every
        runtime then answers ``<app>/epoch/*`` queries itself. ``TimeoutError`` when no
        epoch came within ``timeout_ns``."""
        end = time.monotonic_ns() + timeout_ns
        got: Epoch | None = None
        asked = 0
        while got is None:
            ans = self._ask_epoch()
            asked += 1
            if ans is not None:
                wall, off, rtt, key = ans
                got = Epoch(wall_to_monotonic(wall), wall, key, off, rtt // 2)
            elif leader and asked >= LEADER_ASKS:
                wall = time.time_ns() + EPOCH_MARGIN_NS
                got = Epoch(wall_to_monotonic(wall), wall, "proposed", None, None)
            elif time.monotonic_ns() >= end:
                raise TimeoutError("no epoch from the leader processor")
            else:
                time.sleep(0.05)
        self._announce(got.wall_ns)
        return got

    def announce_epoch(self, monotonic_ns: int) -> None:
        """Answer ``<app>/epoch/*`` queries with this epoch (given as this host's
        ``time.monotonic_ns()``: ``--epoch`` or the launcher's), so a restarted runtime
        can rejoin."""
        self._announce(monotonic_ns - wall_to_monotonic(0))

    def _announce(self, wall_ns: int) -> None:
        self._epoch_wall = wall_ns
        if self._epoch_q is None:
            self._epoch_q = self.session.declare_queryable(
                f"{self.app.name}/epoch/{self.processor}", self._serve_epoch)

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
                if any(n == name for n, _ in self.stats.departed):
                    self.stats.rejoined.append((name, time.monotonic_ns() - self.epoch_ns))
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
        for s in [*self._subs, self._live_sub, self._done_sub,
                  *([self._epoch_q] if self._epoch_q is not None else [])]:
            s.undeclare()
        self._token.undeclare()
        for p in self._pubs.values():
            p.undeclare()
        self.session.close()


def local_processes(app: ApplicationSpec, processor: str) -> Sequence[int]:
    return [i for i, p in enumerate(app.processes) if p.processor == processor]
