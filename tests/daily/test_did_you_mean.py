"""'Did you mean' on misspelt names, attributes, policies and units, everywhere a name
is resolved (also in the synthesis clauses: choices, harmonic, constraints)."""

from __future__ import annotations

from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_text
from metah_py.validate import validate

MODEL = """\
processor cpu is
  scheduling => rate_monotonc;
end cpu;
process sensor is
attributes
  period => 10 msec;
  execution_tim => 1 ms;
end sensor;
process pilot is
attributes
  period => 20 ms;
  execution_time => 2 ms;
end pilot;
application robot is
  processes sensor, pilot;
  harmonic (sensr, pilot);
  constraint fast : pilto.period <= 20 ms;
  on cpuu;
end robot;
"""


def test_suggestions() -> None:
    diags = Diagnostics()
    system = load_text(MODEL, "m.mh", diags)
    if system is not None:
        diags.extend(validate(system))
    messages = [d.message for d in diags]
    for wrong, right in (("rate_monotonc", "rate_monotonic"), ("execution_tim", "execution_time"),
                         ("sensr", "sensor"), ("pilto", "pilot"), ("cpuu", "cpu")):
        assert any(f"'{wrong}'" in m and f"did you mean '{right}'" in m for m in messages), (
            wrong, messages)
    assert any("msec" in m and "'10 ms'" in m for m in messages), messages

