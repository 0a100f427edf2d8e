"""Zenoh on loopback, as ``metah run --zenoh`` uses it; prints its figures.

Round trips between two OS processes (a Zenoh peer each, tcp on 127.0.0.1, the payload of
a stamped value: 40 bytes of stamps + a pickled float), half a round trip as the one-way
latency; compared in the same run with a ``multiprocessing`` pipe between the same two
kinds of process (the local transport baseline). The analysed bound to compare with is
the connection's delivery on its bus (``metah analyze``, docs/distribution.md).

    .venv/bin/python bench/bench_zenoh.py [--n 2000]
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import pickle
import struct
import time

PAYLOAD = struct.pack("<qqqqq", 1, 2, 3, 4, 5) + pickle.dumps(3.14)


def _conf(listen: str | None, connect: str | None):  # type: ignore[no-untyped-def]
    import zenoh

    c = zenoh.Config()
    c.insert_json5("mode", json.dumps("peer"))
    c.insert_json5("scouting/multicast/enabled", "false")
    if listen:
        c.insert_json5("listen/endpoints", json.dumps([listen]))
    if connect:
        c.insert_json5("connect/endpoints", json.dumps([connect]))
    return c


def _echo(n: int) -> None:
    import zenoh

    s = zenoh.open(_conf("tcp/127.0.0.1:17600", None))
    pub = s.declare_publisher("bench/pong")
    sub = s.declare_subscriber("bench/ping", zenoh.handlers.FifoChannel(1024))
    for _ in range(n + 50):
        sample = sub.recv()
        pub.put(bytes(sample.payload.to_bytes()))
    time.sleep(0.5)
    s.close()


def zenoh_rtts(n: int) -> list[int]:
    import zenoh

    proc = mp.get_context("spawn").Process(target=_echo, args=(n,))
    proc.start()
    time.sleep(1.5)
    s = zenoh.open(_conf(None, "tcp/127.0.0.1:17600"))
    pub = s.declare_publisher("bench/ping")
    sub = s.declare_subscriber("bench/pong", zenoh.handlers.FifoChannel(1024))
    time.sleep(1.0)
    out = []
    for i in range(n + 50):
        t0 = time.monotonic_ns()
        pub.put(PAYLOAD)
        sub.recv()
        if i >= 50:  # warm-up
            out.append(time.monotonic_ns() - t0)
    s.close()
    proc.join()
    return out


def _pipe_echo(conn, n: int) -> None:  # type: ignore[no-untyped-def]
    for _ in range(n):
        conn.send_bytes(conn.recv_bytes())


def pipe_rtts(n: int) -> list[int]:
    a, b = mp.Pipe()
    proc = mp.get_context("fork").Process(target=_pipe_echo, args=(b, n))
    proc.start()
    out = []
    for _ in range(n):
        t0 = time.monotonic_ns()
        a.send_bytes(PAYLOAD)
        a.recv_bytes()
        out.append(time.monotonic_ns() - t0)
    proc.join()
    return out


def _q(xs: list[int], p: int) -> int:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, len(xs) * p // 100)]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=2000)
    n = ap.parse_args().n
    z = zenoh_rtts(n)
    p = pipe_rtts(n)
    for name, xs in (("zenoh (tcp loopback)", z), ("multiprocessing pipe (baseline)", p)):
        print(f"{name}: one-way (half round trip) p50 {_q(xs, 50) // 2 / 1000:.1f} us, "
              f"p99 {_q(xs, 99) // 2 / 1000:.1f} us, max {max(xs) // 2 / 1000:.1f} us "
              f"over {len(xs)} round trips")


if __name__ == "__main__":
    main()
