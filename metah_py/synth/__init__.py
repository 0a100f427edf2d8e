"""Synthesis: choose free periods, priorities, parameters and alternatives so that the
exact analysis proves the model on time (``metah synthesize``, ``docs/synthesis.md``).

Z3 proposes, :mod:`metah_py.analysis` decides: every assignment the search returns is
re-analysed by the exact analyses, and every constraint the search learns excludes only
assignments the analysis proved infeasible. Importing this package does not import Z3;
:mod:`metah_py.synth.search` does.
"""
