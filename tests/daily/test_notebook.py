"""Analysis results in Jupyter (``_repr_html_``): the verdict and the tables, escaped."""

from __future__ import annotations

from metah_py.analysis.notebook import processor_html
from metah_py.analysis.system import AnalysisConfig, analyse_system
from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_text
from tests.conftest import ROOT
from tests.daily.test_did_you_mean import MODEL


def test_results_show_in_jupyter() -> None:
    system = load_text((ROOT / "models" / "figure8.mh").read_text(encoding="utf-8"),
                       "figure8.mh", Diagnostics())
    assert system is not None
    report = analyse_system(system, AnalysisConfig())
    page = report._repr_html_()
    assert "Verdict: INFEASIBLE" in page and "<table>" in page
    cpu = report.applications[0].modes[0].processors[0]
    for x in cpu.processes:
        assert f"<td>{x.name}</td>" in page
    assert page.count("MISS") == sum(1 for x in cpu.processes if not x.schedulable)
    assert cpu._repr_html_() in page
    assert "<script>" not in load_html_of_name("<script>")


def load_html_of_name(name: str) -> str:
    from metah_py.analysis.system import AnalysisConfig, analyse_system

    text = MODEL.replace("rate_monotonc", "rate_monotonic").replace("10 msec", "10 ms") \
        .replace("execution_tim ", "execution_time ").replace("sensr", "sensor") \
        .replace("pilto", "pilot").replace("cpuu", "cpu")
    system = load_text(text, "m.mh", Diagnostics())
    assert system is not None
    report = analyse_system(system, AnalysisConfig())
    cpu = report.applications[0].modes[0].processors[0]
    return processor_html(cpu, title=name)
