"""``metah report`` and ``metah gen dot`` on the biggest translated missions of the shared
corpus (issue 15, "Big missions": a report of the largest robot in <= 5 s and <= 3 MB).

Translates the missions with the Pioneer profile (``mlab2mh translate``), picks the
models with the most modes (the team model of a multi-robot mission has one mode per
robot state), and times in fresh interpreters ``metah report`` (wall, CPU, size) and
``metah gen dot`` (wall, CPU, files, distinct drawings). Baseline in the same run for the
drawings: every view laid out by Graphviz one after the other, one per mode, which is
what ``gen dot`` did before drawings were shared and rendered in parallel.

    .venv/bin/python bench/bench_big_missions.py [--top 3] [--repeat 2] [--no-baseline]
"""

from __future__ import annotations

import argparse
import os
import re
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
MLAB = Path(os.environ.get("METAH_MLAB_DIR", REPO.parent / "shared" / "mlab"))
ENTRY = "import sys; from metah_py.cli import main; sys.exit(main(sys.argv[1:]))"
MODE = re.compile(r"^\s*(?:initial\s+)?mode\s+\S+\s+is\b", re.M)


REPEAT = 2


def timed(argv: list[str], entry: str = ENTRY) -> tuple[float, float, int]:
    """Best wall and CPU seconds of ``REPEAT`` runs in fresh interpreters."""
    best_wall = best_cpu = float("inf")
    rc = 0
    for _ in range(REPEAT):
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        rc = subprocess.run([sys.executable, "-c", entry, *argv], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, check=False,
                            env=dict(os.environ, PYTHONPATH=str(REPO))).returncode
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = after.ru_utime - before.ru_utime + after.ru_stime - before.ru_stime
        best_wall, best_cpu = min(best_wall, wall), min(best_cpu, cpu)
    return best_wall, best_cpu, rc


def translate_all(out: Path) -> list[Path]:
    missions = sorted((MLAB / "cdl" / "demos").rglob("*.cdl"))
    for cdl in missions:
        subprocess.run([str(Path(sys.executable).parent / "mlab2mh"), "translate", str(cdl),
                        "--library", str(MLAB / "library"), "--profile",
                        str(REPO / "models" / "profiles" / "pioneer.toml"), "-o",
                        str(out / cdl.stem), "--quiet"], check=False,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    return sorted(out.rglob("*.mh"))


BASELINE = """\
import sys, time
from metah_py.analysis.system import AnalysisConfig, analyse_system
from metah_py.diagnostics import Diagnostics
from metah_py.generate import dot as D
from metah_py.generate.dotgraph import run_dot
from metah_py.lang import load_file
from metah_py.model import Mode
system = load_file(sys.argv[1], Diagnostics())
report = analyse_system(system, AnalysisConfig(sensitivity=False, advice=True))
for app in system.applications:
    decl = {m.name: m for m in app.modes}
    for a in report.applications:
        if a.name != app.name:
            continue
        for mrep in a.modes:
            mode = decl.get(mrep.name, Mode(mrep.name, initial=True))
            text = D.render_graph(D.architecture_graph(system, app, mode, mrep),
                                  "architecture.dot.j2")
            run_dot(text, "svg")
"""


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--top", type=int, default=3, help="how many of the biggest models")
    ap.add_argument("--no-baseline", action="store_true")
    ap.add_argument("--repeat", type=int, default=REPEAT, help="best of N runs (default 2)")
    args = ap.parse_args(argv)
    globals()["REPEAT"] = max(1, args.repeat)
    if not (MLAB / "cdl").is_dir():
        print(f"no MissionLab corpus at {MLAB} (set METAH_MLAB_DIR)")
        return 0
    with tempfile.TemporaryDirectory() as tmp:
        models = translate_all(Path(tmp))
        sized = sorted(((len(MODE.findall(p.read_text(encoding="utf-8"))), p.stat().st_size, p)
                        for p in models), reverse=True)[: args.top]
        print(f"{'model':38} {'modes':>5} {'command':22} {'wall s':>7} {'cpu s':>7} "
              f"{'exit':>4}  output")
        for modes, _, path in sized:
            html = Path(tmp) / f"{path.stem}.html"
            wall, cpu, rc = timed(["report", str(path), "-o", str(html)])
            size = f"{html.stat().st_size / 1e6:.2f} MB" if html.exists() else "-"
            print(f"{path.stem[:38]:38} {modes:5} {'report':22} {wall:7.2f} {cpu:7.2f} "
                  f"{rc:4}  {size} (target <= 5 s, <= 3 MB)")
            dots = Path(tmp) / f"{path.stem}.dot"
            wall, cpu, rc = timed(["gen", "dot", str(path), "-o", str(dots)])
            svgs = list(dots.glob("*.svg")) if dots.is_dir() else []
            distinct = len({p.read_bytes() for p in svgs})
            print(f"{'':38} {'':5} {'gen dot':22} {wall:7.2f} {cpu:7.2f} {rc:4}  "
                  f"{len(svgs)} views, {distinct} distinct drawings")
            if not args.no_baseline:
                wall, cpu, rc = timed([str(path)], entry=BASELINE)
                print(f"{'':38} {'':5} {'baseline: serial dot':22} {wall:7.2f} {cpu:7.2f} "
                      f"{rc:4}  one layout per mode, one at a time")
    return 0


if __name__ == "__main__":
    sys.exit(main())
