"""Start-up cost of the ``metah`` command (issue 15: ``--version``, ``check`` and ``fmt``
of a small model, and of a 24-mode translated robot, in <= 0.3 s).

Runs each command in a fresh interpreter ``--repeat`` times and prints the best wall
time and the best CPU time (user + system of the child: what load on a shared machine
disturbs least). Each command that parses a model runs three ways in the same run:

- ``no cache``: ``METAH_NO_CACHE=1``, the textX metamodel built and the file parsed at
  every start: the baseline, what every start cost before the caches;
- ``cold``: an empty cache directory at every start (the first run after an install or
  a grammar change: builds the metamodel, parses, writes both entries);
- ``edited``: the metamodel cached, the file changed since the last run (a comment
  line appended each time): what a run after an edit costs (textX imported, the file
  parsed);
- ``warm``: both entries in place: the file unchanged since the last run (no textX).

Also the bare interpreter (``python -c pass``, the floor) and the eager parser the CLI
used to build (every command module imported), as before. The interpreter runs with
bytecode writing on (``PYTHONDONTWRITEBYTECODE`` removed, as users run): with it set,
every start compiles metah_py from source (~+0.1 s).

    .venv/bin/python bench/bench_startup.py [--repeat N] [--robot FILE.mh] [--quick]

``--robot`` defaults to ``sample-type-I-nmcRobot1`` (24 modes) translated from the
MissionLab corpus (``$METAH_MLAB_DIR`` or ``../shared/mlab``) into a temporary folder;
it is skipped when the corpus is absent.
"""

from __future__ import annotations

import argparse
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
SMALL = REPO / "models" / "goto_xy.mh"
ANALYZED = REPO / "models" / "figure8.mh"
MISSION = Path("cdl/demos/ao-fnc_demos/sample-type-I-nmc.cdl")
ROBOT = "sample-type-I-nmcRobot1.mh"


def _metah(*args: str) -> list[str]:
    return ["-c", f"import sys; from metah_py.cli import main; sys.exit(main({list(args)!r}))"]


def measure(args: list[str], repeat: int, env: dict[str, str],
            cold_dir: Path | None = None, edit: Path | None = None) -> tuple[float, float]:
    best_wall = best_cpu = float("inf")
    for i in range(repeat):
        if cold_dir is not None:
            shutil.rmtree(cold_dir, ignore_errors=True)
        if edit is not None:
            with edit.open("a", encoding="utf-8") as f:
                f.write(f"-- edit {i} {time.time_ns()}\n")
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        t0 = time.perf_counter()
        subprocess.run([sys.executable, *args], stdout=subprocess.DEVNULL,
                       stderr=subprocess.DEVNULL, env=env, check=False)
        wall = time.perf_counter() - t0
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
        cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
        best_wall, best_cpu = min(best_wall, wall), min(best_cpu, cpu)
    return best_wall, best_cpu


def translate_robot(out: Path) -> Path | None:
    mlab = Path(os.environ.get("METAH_MLAB_DIR", REPO.parent / "shared" / "mlab"))
    if not (mlab / MISSION).is_file():
        return None
    subprocess.run([sys.executable, "-c", "import sys; from metah_py.cli import mlab2mh; "
                    "sys.exit(mlab2mh(sys.argv[1:]))", "translate", str(mlab / MISSION),
                    "--library", str(mlab / "library"), "--profile",
                    str(REPO / "models" / "profiles" / "pioneer.toml"), "-o", str(out), "-q"],
                   check=True, stdout=subprocess.DEVNULL, env=_env())
    robot = out / ROBOT
    return robot if robot.is_file() else None


def _env(**extra: str) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items()
           if k not in ("PYTHONDONTWRITEBYTECODE", "METAH_NO_CACHE", "METAH_CACHE_DIR")}
    env["PYTHONPATH"] = str(REPO)
    env.update(extra)
    return env


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=10)
    ap.add_argument("--quick", action="store_true", help="3 repetitions, no analyze")
    ap.add_argument("--robot", type=Path, help="a translated robot model (.mh)")
    args = ap.parse_args(argv)
    repeat = 3 if args.quick else args.repeat
    with tempfile.TemporaryDirectory(prefix="bench-startup-") as tmp:
        base = Path(tmp)
        robot = args.robot or translate_robot(base / "robot")
        warm, cold = base / "warm", base / "cold"
        env_off = _env(METAH_NO_CACHE="1")
        env_warm = _env(METAH_CACHE_DIR=str(warm))
        env_cold = _env(METAH_CACHE_DIR=str(cold))
        # compile every module once, and fill the warm cache
        for model in (SMALL, robot):
            if model is not None:
                measure(_metah("check", str(model)), 1, env_warm)
        print(f"repeat {repeat}; best of each (seconds)")
        print(f"{'command':44} {'mode':9} {'wall':>7} {'cpu':>7}")

        def row(label: str, mode: str, wall: float, cpu: float) -> None:
            print(f"{label:44} {mode:9} {wall:7.3f} {cpu:7.3f}")

        row("python -c pass (floor)", "", *measure(["-c", "pass"], repeat, env_warm))
        row("eager parser: every command imported", "", *measure(
            ["-c", "from metah_py.cli import build_parser; build_parser()"], repeat, env_warm))
        row("metah --version", "", *measure(_metah("--version"), repeat, env_warm))
        commands: list[tuple[str, str, Path]] = []
        for model, name in ((SMALL, "goto_xy.mh"), (robot, "24-mode robot")):
            if model is None:
                print(f"(no {name}: MissionLab corpus not found; give --robot)")
                continue
            commands += [(f"metah check {name}", "check", model),
                         (f"metah fmt {name}", "fmt", model)]
        if not args.quick:
            commands.append(("metah analyze figure8.mh", "analyze", ANALYZED))
        for label, command, model in commands:
            # a copy of the model (same folder, for its imports) that "edited" may change
            copy = model.with_name(f".bench-startup-{os.getpid()}-{model.name}")
            shutil.copyfile(model, copy)
            try:
                cmd = _metah(command, str(copy))
                row(label, "no cache", *measure(cmd, repeat, env_off))
                row(label, "cold", *measure(cmd, repeat, env_cold, cold_dir=cold))
                row(label, "edited", *measure(cmd, repeat, env_warm, edit=copy))
                measure(cmd, 1, env_warm)
                row(label, "warm", *measure(cmd, repeat, env_warm))
            finally:
                copy.unlink()
    return 0


if __name__ == "__main__":
    sys.exit(main())
