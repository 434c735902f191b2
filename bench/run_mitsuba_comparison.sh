#!/usr/bin/env bash
# Set up Mitsuba 3, build foton (release), and time foton against Mitsuba on the shared scenes.
# Usage: bash bench/run_mitsuba_comparison.sh [--spp 64] [--repeats 3] [--scenes ...]
#                                             [--out bench/out] [--threads N]
# All arguments go to bench/compare_mitsuba.py (see its --help).
set -euo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
ROOT="$(cd "$HERE/.." && pwd)"

bash "$HERE/setup_mitsuba.sh"
(cd "$ROOT" && cargo build --release)
exec "$HERE/.venv/bin/python" "$HERE/compare_mitsuba.py" "$@"
