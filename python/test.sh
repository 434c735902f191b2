#!/usr/bin/env bash
# The Python module's tests: builds it (setup.sh) and the CLI it is compared with (the binary
# `cargo test --release` builds, so that after it nothing is built twice), then pytest.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
bash "$here/setup.sh"
cargo test --release --no-run --quiet --manifest-path "$here/../Cargo.toml"
cd "$here" && .venv/bin/python -m pytest -q tests "$@"
