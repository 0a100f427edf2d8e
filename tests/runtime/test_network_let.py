"""``metah run`` of a model whose network delivery outlasts the producer's deadline: the
runtime takes each value at ``release + D_eff`` (docs/distribution.md), so every value a
consumer reads is one the analysis allows -- the same stamps, whatever the load."""

from __future__ import annotations

from metah_py.runtime import RunOptions, run
from tests.runtime.helpers import spec_of

MS, US = 1_000_000, 1_000
MODEL = """\
type T;
processor a is
end a;
processor b is
end b;
bus slow is
  bandwidth => 100000;
  latency => 20 us;
  frame_overhead => 71;
end slow;
process p is
  o : out data T { message_size => 8; };
attributes
  period => 10 ms;
  deadline => 1 ms;
  execution_time => 300 us;
end p;
process q is
  i : in data T;
attributes
  period => 10 ms;
  offset => 1200 us;
  execution_time => 300 us;
end q;
application app is
  processes p, q;
  clock_skew => 50 us;
  connections
    p.o -> q.i { bus => slow; };
  on a (p);
  on b (q);
end app;
"""


def test_spec_carries_the_publication_instant() -> None:
    spec = spec_of(MODEL)
    (c,) = spec.connections
    # 135 bits at 100 kbit/s = 1.35 ms, queued up to R_p = 300 us late, + 20 us latency
    # + 50 us skew: taken from 1.72 ms after p's release, after q's dispatch at 1.2 ms
    assert c.publish_ns == 1_720 * US
    assert c.min_age_ns == c.max_age_ns == 11_200 * US
    local = spec_of(MODEL.replace(" { bus => slow; }", "").replace(
        "  clock_skew => 50 us;\n", "").replace(" { message_size => 8; }", ""))
    assert local.connections[0].publish_ns is None
    assert local.connections[0].min_age_ns == 1_200 * US


def test_run_reads_what_the_analysis_allows() -> None:
    res = run(spec_of(MODEL), options=RunOptions(duration_ns=300 * MS, synthetic="worst",
                                                 isolation="process", share_cores=True))
    (c,) = res.stats.connections
    assert c.reads > 0 and c.violations == 0
    # ages are fixed by the stamps: a read that found its value reads it one period late
    if c.stale == 0:
        assert c.min_age_ns == c.max_age_ns == 11_200 * US
