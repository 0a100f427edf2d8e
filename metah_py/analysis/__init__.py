"""Exact schedulability analysis on a neutral task model (see ``docs/analysis-core.md``)."""
