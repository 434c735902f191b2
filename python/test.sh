#!/usr/bin/env bash
# The Python module's tests: builds it (setup.sh) and the CLI it is compared with, then pytest.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
bash "$here/setup.sh"
cargo build --release --quiet --manifest-path "$here/../Cargo.toml"
cd "$here" && .venv/bin/python -m pytest -q tests "$@"
