"""A model's generated runtime, imported from memory (what ``metah run`` executes).

:func:`load_application` validates the model, builds its runtime view with the analysis
(:func:`~metah_py.runtime.build.build_application`), renders the package that
``metah gen runtime`` would write and executes its wiring module from the rendered text,
so a run uses exactly the generated code, without writing files.
"""

from __future__ import annotations

import types

from metah_py import codes
from metah_py.runtime.spec import ApplicationSpec

__all__ = ["import_wiring", "load_application", "load_spec"]


def load_spec(path: str, app: str | None = None) -> ApplicationSpec:
    """Validate ``path`` and build the runtime view of its application ``app``.
    Raises :class:`~metah_py.runtime.api.RunError` with the diagnostics."""
    from metah_py.diagnostics import render_text
    from metah_py.runtime.api import RunError
    from metah_py.runtime.build import build_application
    from metah_py.validate.load import load_checked

    loaded = load_checked(path)
    if not loaded.ok or loaded.system is None:
        raise RunError(render_text([d for d in loaded.diagnostics
                                    if d.severity.value == "error"]).rstrip(),
                       codes.SYNTAX.code, 1)
    if not loaded.system.applications:
        raise RunError(f"{path}: the model has no application to run",
                       codes.NO_APPLICATION.code, 1)
    try:
        return build_application(loaded.system, app)
    except KeyError as exc:
        raise RunError(str(exc.args[0]), codes.UNKNOWN_MODE.code, 2) from None


def import_wiring(source: str, package: str) -> ApplicationSpec:
    """Execute generated ``wiring.py`` text; its ``APPLICATION``."""
    module = types.ModuleType(f"{package}.wiring")
    code = compile(source, f"<generated {package}/wiring.py>", "exec")
    exec(code, module.__dict__)
    spec = module.__dict__["APPLICATION"]
    assert isinstance(spec, ApplicationSpec)
    return spec


def load_application(path: str, app: str | None = None) -> ApplicationSpec:
    """The application of model ``path`` as its generated runtime defines it."""
    from metah_py.generate.runtime import package_name, runtime_package

    spec = load_spec(path, app)
    pkg = package_name(spec)
    files = runtime_package(spec, pkg)
    return import_wiring(files[f"{pkg}/wiring.py"], pkg)
