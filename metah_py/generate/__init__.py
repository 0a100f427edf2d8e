"""Generators: diagrams (Graphviz), schedule timelines (Gantt SVG, Chrome trace JSON) and
the HTML report.

Every generator renders to strings (``dict[path, text]``); only the commands write, through
:func:`metah_py.output.write_outputs` (all files or none). Templates are found
through :func:`metah_py.resources.template_dir`.
"""
