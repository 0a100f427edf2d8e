#!/usr/bin/env bash
# Sets up metah-py on a fresh machine: Graphviz's `dot` and Chromium (Debian packages), a
# virtualenv in .venv and the package with its development dependencies. Idempotent and
# quiet when everything is already there.
set -euo pipefail
cd "$(dirname "$0")"
# System packages: Graphviz (diagrams) and Chromium (the report test opens the HTML).
missing=""
command -v dot >/dev/null 2>&1 || missing="$missing graphviz"
command -v chromium >/dev/null 2>&1 || missing="$missing chromium"
if [ -n "$missing" ]; then
  if command -v apt-get >/dev/null 2>&1; then
    echo "bootstrap: installing$missing with apt-get" >&2
    SUDO=""; [ "$(id -u)" -eq 0 ] || SUDO="sudo"
    $SUDO apt-get update -qq >/dev/null
    # shellcheck disable=SC2086
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq $missing >/dev/null
  else
    echo "bootstrap: warning: no apt-get; missing:$missing (diagrams are then written as" \
         ".dot only, and the report test skips outside CI)" >&2
  fi
fi
PY="${PYTHON:-python3}"
if [ ! -x .venv/bin/python ]; then
  echo "bootstrap: creating .venv" >&2
  "$PY" -m venv .venv
fi
stamp=.venv/.metah-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
  echo "bootstrap: installing metah-py and its dependencies into .venv" >&2
  .venv/bin/python -m pip install -q --disable-pip-version-check --upgrade pip
  .venv/bin/python -m pip install -q --disable-pip-version-check -e '.[dev]'
  touch "$stamp"
fi
