"""Registration of the ``.mh`` language with textX (``textx check model.mh``).

textX's own checker reports syntax only; ``metah check`` also validates the model.
"""

from __future__ import annotations

from typing import Any

from textx import LanguageDesc

from metah_py.lang.parser import metamodel


def _metamodel() -> Any:
    return metamodel()


metah_language = LanguageDesc(
    "metah",
    pattern="*.mh",
    description="metah-py architecture description language (MetaH/AADL style)",
    metamodel=_metamodel,
)
