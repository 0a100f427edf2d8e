"""``textx generate model.mh --target dot``: the architecture diagrams as a textX generator.

Registered in ``pyproject.toml`` (``[project.entry-points.textx_generators]``). textX
hands over its own model object; it is used only for the file name: the file is loaded
again through :func:`metah_py.lang.load_file` and validated, so no textX object reaches
the generators (ENGINEERING.md §1). Writes ``<app>.<mode>.architecture.dot`` (and
``.svg`` when Graphviz is installed) into ``output_path`` (default: next to the model);
existing files are kept unless ``--overwrite`` is given.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from textx import TextXError, generator

from metah_py.diagnostics import render_text

__all__ = ["dot_generator"]


class GenerationError(TextXError):  # type: ignore[misc]  # textX is untyped
    """The model has errors (the message holds the located diagnostics). A
    :class:`~textx.TextXError`, so ``textx generate`` prints it and exits 1 instead of
    showing a traceback."""


def _generate(metamodel: Any, model: Any, output_path: str | None, overwrite: bool,
                  debug: bool, **custom_args: Any) -> None:
    """Graphviz architecture diagrams (one per application and mode) of a .mh model"""
    from metah_py.analysis.system import AnalysisConfig, analyse_system
    from metah_py.generate.dot import architecture_views
    from metah_py.generate.dotgraph import dot_program, render_images
    from metah_py.output import write_outputs
    from metah_py.validate.load import load_checked

    source = getattr(model, "_tx_filename", None)
    if not source:
        raise GenerationError("the model is empty (or only comments): nothing to draw")
    loaded = load_checked(str(source))
    errors = [d for d in loaded.diagnostics if d.severity.value == "error"]
    if errors or loaded.system is None:
        raise GenerationError(render_text(loaded.diagnostics).rstrip())
    if not loaded.system.applications:
        raise GenerationError(f"{source}: the model has no application to draw")
    out_dir = Path(output_path) if output_path else Path(str(source)).parent
    report = analyse_system(loaded.system, AnalysisConfig(sensitivity=False, advice=True))
    files = render_images(architecture_views(loaded.system, report), False, dot_program())
    todo = {out_dir / name: data for name, data in sorted(files.items())
            if overwrite or not (out_dir / name).exists()}
    write_outputs(todo)
    for path in todo:
        print(f"-> {path}")


# The registered generator (textX takes the description from the docstring).
dot_generator: Any = generator("metah", "dot")(_generate)
