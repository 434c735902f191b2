#!/usr/bin/env bash
# Installs Embree 4 (the embreex wheel) with NumPy into bench/.venv-embree, for
# bench/embree_rays.py. Idempotent: bash bench/setup_embree.sh
set -euo pipefail
HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
if [ ! -x "$HERE/.venv-embree/bin/python" ]; then
    python3 -m venv "$HERE/.venv-embree"
fi
"$HERE/.venv-embree/bin/pip" install --quiet --disable-pip-version-check embreex numpy
