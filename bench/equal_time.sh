#!/usr/bin/env bash
# Equal-time comparison: foton `photonmapper` (default settings) against foton `path`, each
# given the same wall-clock budget (photon tracing included) on both cores, RMSE against the
# scene's Mitsuba 3 reference. Prints a Markdown table.
#
#   bash bench/equal_time.sh                # 30 s and 120 s on the three scenes
#   TIMES="10" bash bench/equal_time.sh     # a quick run
set -euo pipefail
cd "$(dirname "$0")/.."
cargo build --release -q
foton=./target/release/foton
out=bench/out/equal_time
mkdir -p "$out"
times="${TIMES:-30 120}"
scenes="${SCENES:-cornell-spheres caustic-point-floor mirror-caustic}"
echo "| scene | budget s | path spp | path RMSE | photonmapper spp | photonmapper RMSE | RMSE path / photonmapper |"
echo "|---|---:|---:|---:|---:|---:|---:|"
for scene in $scenes; do
    for t in $times; do
        row="| $scene | $t |"
        declare -A rmse
        for integrator in path photonmapper; do
            img="$out/$scene-$integrator-$t.exr"
            log=$("$foton" render "tests/scenes/$scene/scene.xml" --integrator "$integrator" --spp 1000000 \
                --time-limit "$t" -o "$img" -o "${img%.exr}.png" 2>&1)
            spp=$(echo "$log" | sed -n 's/^rendered \([0-9]*\) spp.*/\1/p')
            rmse[$integrator]=$("$foton" compare "$img" "tests/scenes/$scene/ref.exr" | awk '/^rmse/ {print $2}')
            row="$row $spp | ${rmse[$integrator]} |"
        done
        ratio=$(awk -v a="${rmse[path]}" -v b="${rmse[photonmapper]}" 'BEGIN {printf "%.2f", a / b}')
        echo "$row $ratio |"
    done
done
