"""Buses end to end (docs/distribution.md): declarations, message responses in the
report (JSON ``buses``), delivery bounds and clock skew carried into LET ages across
processors, an overloaded bus in the verdict, and the text printed back."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from metah_py.cli import main
from metah_py.lang import load_text
from metah_py.lang.printer import format_system

US, MS = 1_000, 1_000_000
MODEL = """\
type T;
processor a is
end a;
processor b is
end b;
bus can is
  bandwidth => 500000;
  latency => 20 us;
  frame_overhead => 71;
  policy => fixed_priority;
end can;
process p is
  o : out data T { message_size => 8; };
attributes
  period => 10 ms;
  deadline => 1 ms;
  execution_time => 1 ms;
end p;
process q is
  i : in data T;
attributes
  period => 10 ms;
  offset => 1200 us;
  execution_time => 1 ms;
end q;
application app is
  processes p, q;
  clock_skew => 50 us;
  connections
    p.o -> q.i { bus => can; };
  on a (p);
  on b (q);
end app;
"""


def _json(tmp_path: Path, capsys: pytest.CaptureFixture[str], text: str
          ) -> tuple[int, dict]:  # type: ignore[type-arg]
    f = tmp_path / "m.mh"
    f.write_text(text)
    rc = main(["analyze", str(f), "--format", "json"])
    return rc, json.loads(capsys.readouterr().out)


def _conn(doc: dict) -> dict:  # type: ignore[type-arg]
    cpus = doc["applications"][0]["modes"][0]["processors"]
    return next(c for p in cpus for c in p["connections"])


def test_message_response_and_delivery(tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    rc, doc = _json(tmp_path, capsys, MODEL)
    assert rc == 0
    (bus,) = doc["applications"][0]["modes"][0]["buses"]
    (m,) = bus["messages"]
    # (71 + 8 * 8) bits at 500 kbit/s = 270 us; queued up to R_p = 1 ms after the release
    assert m["transmission_ns"] == 270 * US and m["jitter_ns"] == MS
    assert m["response_time_ns"] == MS + 270 * US
    assert m["delivery_ns"] == MS + 290 * US
    assert bus["feasible"] is True and bus["policy"] == "fixed_priority"


def test_delivery_and_skew_delay_the_let_value(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    # value of p's job j is there by r_j + 1.29 ms + 50 us = 1.34 ms > q's dispatch at
    # 1.2 ms: q reads it one period later (age 11.2 ms), deterministically
    _, doc = _json(tmp_path, capsys, MODEL)
    c = _conn(doc)
    assert c["min_age_ns"] == c["max_age_ns"] == 11_200 * US
    # without the bus and the skew the value is published at p's deadline (1 ms)
    local = MODEL.replace(" { bus => can; }", "").replace("  clock_skew => 50 us;\n", "")
    local = local.replace(" { message_size => 8; }", "")
    _, doc = _json(tmp_path, capsys, local)
    c = _conn(doc)
    assert c["min_age_ns"] == c["max_age_ns"] == 1_200 * US
    # skew alone (no bus): published at max(D, R + eps): 1.15 ms is before q's 1.2 ms
    # dispatch, 1.25 ms is after it
    for eps, age in (("150 us", 1_200 * US), ("250 us", 11_200 * US)):
        skew = local.replace("  processes p, q;\n",
                             f"  processes p, q;\n  clock_skew => {eps};\n")
        _, doc = _json(tmp_path, capsys, skew)
        assert _conn(doc)["max_age_ns"] == age


def test_overloaded_bus_fails_the_verdict(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    slow = MODEL.replace("bandwidth => 500000;", "bandwidth => 10000;")  # 13.5 ms frames
    rc, doc = _json(tmp_path, capsys, slow)
    assert rc == 3
    kinds = [r["kind"] for r in doc["verdict"]["reasons"]]
    assert kinds == ["bus_infeasible"]
    assert _conn(doc)["max_age_ns"] is None


def test_fifo_bus(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, doc = _json(tmp_path, capsys, MODEL.replace("fixed_priority", "fifo"))
    assert rc == 0
    (m,) = doc["applications"][0]["modes"][0]["buses"][0]["messages"]
    assert m["rank"] is None and m["response_time_ns"] == MS + 270 * US


def test_bus_model_prints_back() -> None:
    system = load_text(MODEL, "m.mh")
    assert system is not None
    again = load_text(format_system(system), "m.mh")
    assert again is not None
    assert again.buses == system.buses
    assert again.applications == system.applications
    assert again.processes == system.processes


def test_bus_text_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "m.mh"
    f.write_text(MODEL)
    assert main(["analyze", str(f)]) == 0
    out = capsys.readouterr().out
    assert "Bus can (fixed-priority frames, latency 20 us)" in out
    assert "p.o: frame 270 us, queued up to 1 ms" in out
