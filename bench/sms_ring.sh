#!/usr/bin/env bash
# sms-ring (../shared/scenes/sms-ring/ring_mi3.xml: a gold ring's caustic on a plane, from
# Zeltner et al. 2020) at half resolution (360 × 270): a Mitsuba 3 `path` reference of two
# halves (REF_SPP each, seeds 7 and 1000007), then foton `path` and `photonmapper` and Mitsuba 3
# `path` at about the same wall time, RMSE against the reference. Prints a Markdown table.
#
#   bash bench/sms_ring.sh                     # 30 s, reference 2 × 8192 spp
#   TIME=10 REF_SPP=1024 bash bench/sms_ring.sh
set -euo pipefail
cd "$(dirname "$0")/.."
scene_dir=../shared/scenes/sms-ring
[ -f "$scene_dir/ring_mi3.xml" ] || { echo "SKIPPED: $scene_dir is absent"; exit 0; }
t="${TIME:-30}"
ref_spp="${REF_SPP:-8192}"
out=bench/out/sms_ring
mkdir -p "$out"
# The scene at half resolution, beside nothing it needs (it names no files).
sed 's/name="width" value="720"/name="width" value="360"/; s/name="height" value="540"/name="height" value="270"/' \
    "$scene_dir/ring_mi3.xml" > "$out/ring_half.xml"
[ -x bench/.venv/bin/python ] || bash bench/setup_mitsuba.sh
source bench/mitsuba_env.sh
mi() { bench/.venv/bin/python bench/mitsuba_render.py "$out/ring_half.xml" "$@"; }
if [ ! -f "$out/ref_$ref_spp.exr" ]; then
    [ -f "$out/ref_a.exr" ] || mi --spp "$ref_spp" --seed 7 -o "$out/ref_a.exr" > /dev/null
    [ -f "$out/ref_b.exr" ] || mi --spp "$ref_spp" --seed 1000007 -o "$out/ref_b.exr" > /dev/null
    bench/.venv/bin/python - "$out" "$ref_spp" <<'PY'
import sys, numpy as np, mitsuba as mi
mi.set_variant("scalar_rgb")
out, spp = sys.argv[1], sys.argv[2]
rd = lambda p: np.array(mi.Bitmap(p), dtype=np.float32)[..., :3]
a, b = rd(f"{out}/ref_a.exr"), rd(f"{out}/ref_b.exr")
mi.Bitmap((a + b) / 2).write(f"{out}/ref_{spp}.exr")
print(f"reference: 2 x {spp} spp, rmse between halves {np.sqrt(np.mean((a - b) ** 2)):.4f}", file=sys.stderr)
PY
fi
ref="$out/ref_$ref_spp.exr"
cargo build --release -q
echo "| renderer | spp | wall s | RMSE |"
echo "|---|---:|---:|---:|"
for integrator in path photonmapper; do
    img="$out/foton-$integrator-$t.exr"
    log=$(./target/release/foton render "$out/ring_half.xml" --integrator "$integrator" --spp 1000000 --time-limit "$t" -o "$img" 2>&1)
    spp=$(echo "$log" | sed -n 's/^rendered \([0-9]*\) spp in \([0-9.]*\) s.*/\1/p')
    secs=$(echo "$log" | sed -n 's/^rendered \([0-9]*\) spp in \([0-9.]*\) s.*/\2/p')
    echo "| foton \`$integrator\` (independent) | $spp | $secs | $(./target/release/foton compare "$img" "$ref" | awk '/^rmse/ {print $2}') |"
done
# Mitsuba 3 at the spp that its first 8 spp say fits the same time.
per=$(mi --spp 8 --seed 3 -o "$out/mi-probe.exr" | sed -n 's/.*"s_per_spp_first": \([0-9.e-]*\).*/\1/p')
mspp=$(awk -v t="$t" -v p="$per" 'BEGIN {printf "%d", t / p}')
line=$(mi --spp "$mspp" --seed 5 -o "$out/mi-path-$t.exr")
msecs=$(echo "$line" | sed -n 's/.*"render_s": \([0-9.]*\).*/\1/p')
echo "| Mitsuba 3 \`path\` (independent) | $mspp | $msecs | $(./target/release/foton compare "$out/mi-path-$t.exr" "$ref" | awk '/^rmse/ {print $2}') |"
