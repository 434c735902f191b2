#!/usr/bin/env bash
# Builds foton's Python module into python/.venv (made here, with maturin, NumPy, pytest and
# Ray from PyPI): `bash python/setup.sh`, then `python/.venv/bin/python` imports foton.
# `pip install ./python` builds and installs the same package into any other environment.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
if [ ! -x "$here/.venv/bin/python" ]; then
    python3 -m venv "$here/.venv"
fi
"$here/.venv/bin/pip" install --quiet --disable-pip-version-check "maturin>=1.9,<2" numpy pytest "ray>=2.9"
# `maturin develop` installs the package in place (the Python files from python/foton).
VIRTUAL_ENV="$here/.venv" PATH="$here/.venv/bin:$PATH" \
    "$here/.venv/bin/maturin" develop --release --quiet --manifest-path "$here/Cargo.toml"
