"""Devices: objects a run's host injects (``run(app, devices={...})``), reached by node
code through ``ctx.device(name)``.

A node gets a *proxy*; calling one of its methods calls the device's method and is
timestamped (:class:`DeviceCall`: runtime clock, process, node, job). In one interpreter
the proxy calls the object directly. With process isolation the object lives in the host
process only (one simulator, one robot) and the proxy forwards the call over a
``SOCK_SEQPACKET`` socket (one per rate group, message boundaries kept even if the group
dies mid-call); the host runs the method and sends the result (or the exception) back.
Arguments and results must pickle. A device sees the call being served through
:func:`current_call` (e.g. a simulator applies a drive command at the time the job
issued it, so a late job is a late command).
"""

from __future__ import annotations

import pickle
import socket
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

__all__ = ["DeviceCall", "DeviceError", "LocalDevice", "RemoteDevice", "current_call",
           "serve_call"]


@dataclass(frozen=True, slots=True)
class DeviceCall:
    device: str
    method: str
    time_ns: int
    """Runtime clock (ns since the run's epoch) when the node made the call."""
    process: str
    node: str
    job: int


class DeviceError(RuntimeError):
    """A device method raised in the host process (message carries its traceback)."""


_current: list[DeviceCall] = []


def current_call() -> DeviceCall | None:
    """The device call being served right now, if any (for device implementations)."""
    return _current[-1] if _current else None


def serve_call(devices: Mapping[str, object], call: DeviceCall, args: tuple[Any, ...],
               kwargs: dict[str, Any]) -> Any:
    """Run one call on the host's device object, with :func:`current_call` set."""
    obj = devices.get(call.device)
    if obj is None:
        raise KeyError(f"no device {call.device!r} (devices: {', '.join(sorted(devices))})")
    method = getattr(obj, call.method)
    _current.append(call)
    try:
        return method(*args, **kwargs)
    finally:
        _current.pop()


class _Proxy:
    __slots__ = ("_call", "_name")

    def __init__(self, name: str, call: Callable[[str, tuple[Any, ...], dict[str, Any]], Any]
                 ) -> None:
        self._name = name
        self._call = call

    def __getattr__(self, method: str) -> Callable[..., Any]:
        if method.startswith("__"):
            raise AttributeError(method)

        def bound(*args: Any, **kwargs: Any) -> Any:
            return self._call(method, args, kwargs)

        bound.__name__ = method
        return bound

    def __repr__(self) -> str:
        return f"<device {self._name}>"


class LocalDevice(_Proxy):
    """Proxy for a device in the same process."""

    __slots__ = ()

    def __init__(self, name: str, devices: Mapping[str, object],
                 stamp: Callable[[str, str], DeviceCall]) -> None:
        def call(method: str, args: tuple[Any, ...], kwargs: dict[str, Any]) -> Any:
            return serve_call(devices, stamp(name, method), args, kwargs)

        super().__init__(name, call)


class RemoteDevice(_Proxy):
    """Proxy that forwards calls to the host process; adds the wall time spent waiting
    to the calling node's execution time (suspension-oblivious, as the analysis must
    charge it)."""

    __slots__ = ()

    def __init__(self, name: str, sock: socket.socket, stamp: Callable[[str, str], DeviceCall],
                 charge: Callable[[int], None], ids: list[int]) -> None:
        def call(method: str, args: tuple[Any, ...], kwargs: dict[str, Any]) -> Any:
            ids[0] += 1
            ident = ids[0]
            t0 = time.monotonic_ns()
            sock.send(pickle.dumps(("call", ident, stamp(name, method), args, kwargs),
                                   protocol=pickle.HIGHEST_PROTOCOL))
            while True:
                kind, got, payload = pickle.loads(sock.recv(1 << 20))
                if got == ident:
                    break  # replies to a call of a previous incarnation are dropped
            charge(time.monotonic_ns() - t0)
            if kind == "error":
                raise DeviceError(payload)
            return payload

        super().__init__(name, call)
