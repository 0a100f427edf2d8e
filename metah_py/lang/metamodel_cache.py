"""A textX metamodel built once per grammar, then loaded from the per-user cache.

Building the ``.mh`` metamodel (Arpeggio parsing ``metah.tx`` and textX turning it into a
parser and classes) costs 0.07-0.2 s, more than half of what ``metah check`` of a small
model needs; loading the same metamodel from a pickle costs ~0.01 s. textX's metamodel
does not pickle as it is, for three reasons handled here, and only here:

- each grammar rule's class is created at run time inside
  ``TextXMetaModel._new_class`` (a local class; its ``__repr__`` closes over the rule
  name): it is stored as the rule name plus its ``_tx_*`` attributes and re-created on
  load by that same textX method, on a blank metamodel;
- the model parser's class is local to ``textx.model.get_model_parser``: re-created by
  calling that function, the instance's state restored as pickled;
- the metamodel's conversion functions of the base types (``INT``, ``STRING``, ...) are
  lambdas made in ``TextXMetaModel.__init__``: taken from the blank metamodel.

Objects of textX's and Arpeggio's modules (the ``RULE_MATCH`` string textX compares
with ``is``, the base-type rules, ``sys.stdout`` the debug printer holds) are stored by
name and resolved on load, so identity comparisons behave as in a metamodel built in the
process.

The cache key is everything the metamodel depends on (compared whole, not hashed): the
grammar text and the build options, the textX and Arpeggio versions (and their installed
files' sizes and times), the Python version and :data:`FORMAT`. Anything that fails
(pickling an unexpected object, an unreadable or damaged entry, unpickling) falls back
to building: the cache can make a command faster, never wrong or failing. Where the
cache lives and how to turn it off: :mod:`metah_py.cache`; ``docs/architecture.md``.
"""

from __future__ import annotations

import importlib
import io
import os
import pickle
import sys
from collections.abc import Callable, Mapping
from types import ModuleType
from typing import Any

from metah_py import cache

__all__ = ["FORMAT", "cache_key", "dumps", "load_or_build", "loads"]

FORMAT = "textx-metamodel-1"
"""Changes whenever what this module stores changes (part of the key)."""

_STREAMS = ("stdout", "stderr")


def _modules() -> list[ModuleType]:
    """textX's and Arpeggio's imported modules (the objects stored by name live there)."""
    return [m for name, m in sorted(sys.modules.items())
            if m is not None and name.split(".")[0] in ("textx", "arpeggio")]


def cache_key(grammar_text: str, options: Mapping[str, Any]) -> bytes:
    """The key of the metamodel of ``grammar_text`` built with ``options``: every byte
    of what it depends on (the entry stores it whole and it is compared on load)."""
    import arpeggio
    import textx

    parts = [FORMAT, sys.version, sys.implementation.cache_tag or "",
             "textX " + str(getattr(textx, "__version__", "")),
             "Arpeggio " + str(getattr(arpeggio, "__version__", "")),
             repr(sorted(options.items()))]
    for module in (textx, arpeggio):
        # an edited or reinstalled textX of the same version number is another textX
        for name in ("metamodel", "model", "lang", "const", "__init__"):
            path = os.path.join(os.path.dirname(module.__file__ or ""), name + ".py")
            try:
                st = os.stat(path)
            except OSError:
                continue
            parts.append(f"{path}:{st.st_size}:{st.st_mtime_ns}")
    parts.append(grammar_text)
    return "\0".join(parts).encode("utf-8")


def load_or_build(name: str, grammar_text: str, options: Mapping[str, Any],
                  build: Callable[[], Any]) -> Any:
    """The metamodel ``build()`` makes (from ``grammar_text`` with ``options``), loaded
    from the cache entry ``name`` when one exists for the same key; built and stored
    otherwise."""
    if cache.disabled():
        return build()
    key = cache_key(grammar_text, options)
    entry = cache.entry_name(f"metamodel-{name}", key)
    payload = cache.read(entry, key)
    if payload is not None:
        try:
            return loads(payload)
        except Exception:  # a damaged or foreign entry: rebuild it
            pass
    metamodel = build()
    blob = dumps(metamodel)
    if blob is not None:
        cache.write(entry, key, blob)
    return metamodel


# --------------------------------------------------------------------------- pickling

class _Pickler(pickle.Pickler):
    def __init__(self, file: io.BytesIO, metamodel: Any) -> None:
        super().__init__(file, protocol=pickle.HIGHEST_PROTOCOL)
        from textx.metamodel import TextXMetaClass

        self._metaclass = TextXMetaClass
        self._parser_class = type(metamodel._parser_blueprint)
        # persistent ids are single strings: a tuple's items would be pickled (and looked
        # up here) in turn, and a module-level string may equal one of them
        self._named: dict[int, str] = {}
        for module in _modules():
            for attr, value in vars(module).items():
                if attr.startswith("__") or isinstance(
                        value, (ModuleType, bool, int, float, type(None))):
                    continue
                self._named.setdefault(id(value), f"global:{module.__name__}:{attr}")
        for stream in _STREAMS:
            self._named[id(getattr(sys, stream))] = f"sys:{stream}"
        for base, fn in metamodel._default_obj_processors.items():
            self._named[id(fn)] = f"processor:{base}"

    def persistent_id(self, obj: Any) -> Any:
        return self._named.get(id(obj))

    def reducer_override(self, obj: Any) -> Any:
        if type(obj) is self._metaclass and "<locals>" in obj.__qualname__:
            state = {k: v for k, v in vars(obj).items() if k.startswith("_tx_")}
            return (_rule_class, (obj.__name__,), state, None, None, _set_class_state)
        if type(obj) is self._parser_class:
            return (_model_parser, (), dict(vars(obj)))
        return NotImplemented


class _Blank:
    """What re-creates the local classes and lambdas on load: a blank metamodel."""

    def __init__(self) -> None:
        from textx import model as tx_model
        from textx.metamodel import TextXMetaModel

        self.metamodel = TextXMetaModel()
        self.parser_class = type(tx_model.get_model_parser(None, None))


_blank: list[_Blank] = []


def _rule_class(name: str) -> Any:
    # textX's own code makes the class (same metaclass, qualname and __repr__); the
    # attributes it sets are replaced by the pickled ones (_set_class_state)
    return _blank[-1].metamodel._new_class(name, None, 0)


def _set_class_state(cls: Any, state: dict[str, Any]) -> None:
    for k, v in state.items():
        setattr(cls, k, v)


def _model_parser() -> Any:
    return object.__new__(_blank[-1].parser_class)


class _Unpickler(pickle.Unpickler):
    def persistent_load(self, pid: Any) -> Any:
        kind, _, rest = str(pid).partition(":")
        if kind == "global":
            module, _, attr = rest.partition(":")
            return getattr(importlib.import_module(module), attr)
        if kind == "sys" and rest in _STREAMS:
            return getattr(sys, rest)
        if kind == "processor":
            return _blank[-1].metamodel._default_obj_processors[rest]
        raise pickle.UnpicklingError(f"unknown persistent id {pid!r}")

    def find_class(self, module: str, name: str) -> Any:
        # textX's and Arpeggio's objects come as persistent ids: anything else that is
        # not one of ours or a builtin is not what this module wrote
        if module not in (__name__, "builtins", "copyreg", "collections", "re", "_codecs"):
            raise pickle.UnpicklingError(f"unexpected class {module}.{name} in a metamodel")
        return super().find_class(module, name)


def _deep(fn: Callable[[], Any]) -> Any:
    # the parser expressions nest as deeply as the grammar
    limit = sys.getrecursionlimit()
    sys.setrecursionlimit(max(limit, 20000))
    try:
        return fn()
    finally:
        sys.setrecursionlimit(limit)


def dumps(metamodel: Any) -> bytes | None:
    """The pickle of a textX metamodel, or ``None`` when it holds something this module
    does not know how to store (then it is not cached)."""
    buf = io.BytesIO()
    try:
        _deep(lambda: _Pickler(buf, metamodel).dump(metamodel))
    except Exception:  # e.g. an object processor textX cannot pickle
        return None
    return buf.getvalue()


def loads(payload: bytes) -> Any:
    """The metamodel :func:`dumps` stored."""
    import textx.metamodel  # noqa: F401 - every module the pickle names by their objects

    _blank.append(_Blank())
    try:
        return _deep(lambda: _Unpickler(io.BytesIO(payload)).load())
    finally:
        _blank.pop()
