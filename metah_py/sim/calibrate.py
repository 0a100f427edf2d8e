"""Calibration: measure every node's execution time on this machine (``metah calibrate``).

RT-MLab calibrates CNL node run times on the target whenever the hardware changes. Here
the target is this machine and the robot is the simulator: a mission is driven through a
world by the virtual-time executor (:mod:`metah_py.sim.lockstep`), so every node runs on
the inputs it really gets (sonar sweeps of real overlay worlds, FSA states entered as
the mission proceeds), and every call is timed:

- CPU time of the calling thread (``time.thread_time_ns``, what the runtime measures), so
  time spent preempted by other programs is not charged to a node;
- the world is brought to the call's time *before* the timer starts, so the simulator's
  physics integration is not charged to the node that happens to read a sensor first
  (the sensor read itself -- ray casting the sonar ring -- is the node's work, standing in
  for the driver);
- the first ``warmup`` calls of each node are not kept (imports, caches, first-call
  costs), the garbage collector is disabled while timing, and the process is pinned to
  one CPU where the OS permits it.

Per node: ``samples``, ``max``, ``p99``, ``mean``, and the **budget** = max x ``margin``
(default 1.5: the measurement only saw the inputs of one drive, and a shared machine
adds cache noise), times the ``speed_factor`` of a slower target processor, rounded up to
the microsecond. For information, an extreme-value estimate (Gumbel fit to block maxima,
method of moments) of the time a block maximum exceeds with probability ``1e-9``, with a
95 % bootstrap upper confidence bound.

Per procedure (what ``mlab2mh translate --profile`` reads): the largest budget of its
nodes; all generated FSA procedures share the ``fsa`` key. Nodes a drive never ran (a
state never entered) are reported, and their procedures keep the base profile's time
when no other node measured them.
"""

from __future__ import annotations

import contextlib
import gc
import math
import os
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from metah_py.model import System
from metah_py.sim.device import RobotDevice
from metah_py.sim.lockstep import NodeFn, VirtualContext, VirtualExecutor
from metah_py.sim.world import Simulator

__all__ = ["DEFAULT_MARGIN", "NodeTiming", "budget_ns", "calibrate_model", "gumbel_pwcet",
           "gumbel_pwcet_upper", "pinned"]

DEFAULT_MARGIN = 1.5
"""Budget = measured maximum x this margin (x the speed factor)."""
PWCET_EXCEEDANCE = 1e-9
BLOCK = 20


@dataclass
class NodeTiming:
    """The measurements of one node."""

    node: str
    """Identifier in the model."""
    original: str
    """MissionLab node name (``$AN_3172``)."""
    procedure: str
    """CNL procedure, or ``"<FSA>"`` for a generated FSA procedure."""
    process: str
    samples: list[int] = field(default_factory=list)
    calls: int = 0
    warm: list[int] = field(default_factory=list)
    """Times of the warm-up calls (used only when a node ran no more than them: the
    first calls are the slowest, so this errs on the safe side)."""

    @property
    def max_ns(self) -> int | None:
        return max(self.samples) if self.samples else None

    @property
    def mean_ns(self) -> int | None:
        return sum(self.samples) // len(self.samples) if self.samples else None

    @property
    def p99_ns(self) -> int | None:
        if not self.samples:
            return None
        s = sorted(self.samples)
        return s[max(1, -(-99 * len(s) // 100)) - 1]

    def budget(self, margin: float, speed_factor: float) -> int | None:
        m = self.max_ns
        return None if m is None else budget_ns(m, margin, speed_factor)

    def pwcet(self, speed_factor: float = 1.0) -> int | None:
        est = gumbel_pwcet(self.samples)
        return None if est is None else math.ceil(est * speed_factor)

    def pwcet_upper(self, speed_factor: float = 1.0) -> int | None:
        """95 % upper confidence bound of :meth:`pwcet` (bootstrap)."""
        est = gumbel_pwcet_upper(self.samples)
        return None if est is None else math.ceil(est * speed_factor)


def budget_ns(max_ns: int, margin: float, speed_factor: float) -> int:
    """max x margin x speed factor, rounded up to the microsecond (never 0)."""
    raw = math.ceil(max_ns * margin * speed_factor)
    return max(1_000, -(-raw // 1_000) * 1_000)


def gumbel_pwcet(samples: Sequence[int], exceedance: float = PWCET_EXCEEDANCE,
                 block: int = BLOCK) -> float | None:
    """Extreme-value estimate: Gumbel distribution fitted by the method of moments to the
    maxima of blocks of ``block`` samples; the time a block maximum exceeds with
    probability ``exceedance`` (``None`` with fewer than 10 blocks). An estimate for
    information only: the budget is the measured maximum with a margin."""
    n = len(samples) // block
    if n < 10:
        return None
    maxima = [max(samples[i * block:(i + 1) * block]) for i in range(n)]
    mean = sum(maxima) / n
    var = sum((m - mean) ** 2 for m in maxima) / (n - 1)
    beta = math.sqrt(6.0 * var) / math.pi
    mu = mean - 0.5772156649 * beta
    if beta == 0.0:
        return float(max(maxima))
    return mu - beta * math.log(-math.log1p(-exceedance))


def gumbel_pwcet_upper(samples: Sequence[int], confidence: float = 0.95,
                       exceedance: float = PWCET_EXCEEDANCE, block: int = BLOCK,
                       resamples: int = 200, seed: int = 0) -> float | None:
    """A ``confidence`` upper bound of :func:`gumbel_pwcet` by a (seeded, deterministic)
    bootstrap of the block maxima: the estimate's sampling uncertainty, not a guarantee."""
    import random

    n = len(samples) // block
    if n < 10:
        return None
    maxima = [max(samples[i * block:(i + 1) * block]) for i in range(n)]
    rng = random.Random(seed)
    ests = []
    for _ in range(resamples):
        pick = [maxima[rng.randrange(n)] for _ in range(n)]
        flat = [v for m in pick for v in [m] * block]  # one maximum per block again
        e = gumbel_pwcet(flat, exceedance, block)
        if e is not None:
            ests.append(e)
    ests.sort()
    return ests[min(len(ests) - 1, math.ceil(confidence * len(ests)) - 1)] if ests else None


class pinned:
    """Pin this process to one CPU (the last one allowed) and disable the garbage
    collector while timing; both restored on exit. Pinning is skipped where the OS does
    not permit it (``self.cpu`` is then ``None``)."""

    def __init__(self) -> None:
        self.cpu: int | None = None
        self._saved: set[int] | None = None
        self._gc = False

    def __enter__(self) -> pinned:
        self._gc = gc.isenabled()
        gc.collect()
        gc.disable()
        if hasattr(os, "sched_getaffinity"):
            try:
                self._saved = os.sched_getaffinity(0)
                cpu = max(self._saved)
                os.sched_setaffinity(0, {cpu})
                self.cpu = cpu
            except OSError:
                self._saved = None
        return self

    def __exit__(self, *exc: object) -> None:
        if self._saved is not None:
            with contextlib.suppress(OSError):
                os.sched_setaffinity(0, self._saved)
        if self._gc:
            gc.enable()


def calibrate_model(system: System, node_config: Mapping[str, Mapping[str, Any]],
                    names: Mapping[str, str], sim: Simulator, duration_ns: int,
                    warmup: int = 5, seed: int = 0,
                    progress: Callable[[int, int], None] | None = None,
                    stop_when_final: bool = False) -> tuple[dict[str, NodeTiming], int]:
    """Drive ``system`` through ``sim`` for ``duration_ns`` of virtual time, timing every
    node call. ``names``: identifier -> MissionLab name. Returns the timings by node and
    the virtual time reached. Raises :class:`~metah_py.sim.lockstep.ExecutorError` when a
    node has no implementation or fails."""
    clock = [0]
    dev = RobotDevice(sim, lambda: clock[0])
    timings: dict[str, NodeTiming] = {}
    for p in system.processes:
        for n in p.nodes or ():
            cfg = node_config.get(n.name) or {}
            proc = "<FSA>" if "fsa" in cfg else str(cfg.get("procedure", n.name))
            timings[n.name] = NodeTiming(n.name, names.get(n.name, n.name), proc, p.name)
    thread_time = time.thread_time_ns

    def call(ctx: VirtualContext, fn: NodeFn) -> None:
        sim.advance_to(clock[0])  # the world's physics is not the node's work
        t0 = thread_time()
        fn(ctx)
        took = thread_time() - t0
        nt = timings[ctx.node]
        nt.calls += 1
        if nt.calls > warmup:
            nt.samples.append(took)
        else:
            nt.warm.append(took)

    ex = VirtualExecutor(system, node_config, {"robot": dev}, clock=clock, seed=seed,
                         call_node=call)
    stop = dev.finished if stop_when_final else None
    with pinned():
        res = ex.run(duration_ns, stop=stop,
                     progress=None if progress is None else (lambda t: progress(t, duration_ns)))
    for nt in timings.values():
        if not nt.samples and nt.warm:
            nt.samples = list(nt.warm)
    return timings, res.end_ns
