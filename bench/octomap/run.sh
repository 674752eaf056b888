#!/usr/bin/env bash
# doorstep's voxel map against OctoMap (Debian's liboctomap-dev) on the same
# simulator cloud: voxel agreement and insertion time, one thread each.
#
#   bench/octomap/run.sh [SEED] [RESOLUTION_M] [MAX_RANGE_M]
#
# Two clouds of house SEED (default 5001, no suite uses it), seen from the
# front-door hover: the renderer's true depth at every pixel (76,800 points,
# sky as far points that only clear their rays) and the stereo matcher's.
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
root="$(cd "$here/../.." && pwd)"
seed="${1:-5001}"
res="${2:-0.1}"
range="${3:-25}"
out="$root/out/bench-octomap"
mkdir -p "$out"
if [ ! -f /usr/include/octomap/octomap.h ]; then
  apt-get install -y liboctomap-dev
fi
g++ -O2 -std=c++17 "$here/compare.cpp" -o "$out/compare" -loctomap -loctomath
(cd "$root" && cargo build --release -p doorstep)
doorstep="${CARGO_TARGET_DIR:-$root/target}/release/doorstep"
# The two take turns for ROUNDS rounds (default 3), so that a change in the
# machine's load hits both alike. Both are timed by the thread's CPU time
# (OctoMap's harness with CLOCK_THREAD_CPUTIME_ID, doorstep from
# /proc/thread-self/schedstat), the wall clock beside it.
rounds="${ROUNDS:-3}"
for source in truth stereo; do
  for r in $(seq 1 "$rounds"); do
    "$doorstep" stereo --sim-seed "$seed" --max-disp 32 --out "$out/sim-$seed" \
      --cloud-source "$source" --cloud-out "$out/cloud-$source.xyz" \
      --voxels-out "$out/voxels-$source.txt" --voxel-res "$res" --max-range "$range" \
      --repeat 5 --json > "$out/doorstep-$source-$r.json"
    "$out/compare" "$out/cloud-$source.xyz" "$out/voxels-$source.txt" "$res" "$range" 1 \
      > "$out/octomap-$source-$r.json"
  done
  python3 - "$source" "$out" "$rounds" <<'PY'
import json, statistics, sys
source, out, rounds = sys.argv[1], sys.argv[2], int(sys.argv[3])
ours = [json.load(open(f"{out}/doorstep-{source}-{r}.json"))["mapping"] for r in range(1, rounds + 1)]
octo = [json.load(open(f"{out}/octomap-{source}-{r}.json")) for r in range(1, rounds + 1)]
med = statistics.median
o, m = octo[-1], ours[-1]
cpu = [x["insert_cpu_ms"] for x in ours]
wall = [x["insert_ms"] for x in ours]
octo_cpu = [x["octomap_insert_cpu_ms"] for x in octo]
octo_wall = [x["octomap_insert_wall_ms"] for x in octo]
print(f"{source} cloud: {o['points']} points at {o['resolution_m']} m, {o['max_range_m']} m rays, {rounds} rounds")
print(f"  OctoMap insertPointCloud: {med(octo_cpu):.1f} ms CPU ({med(octo_wall):.1f} ms wall), "
      f"{o['octomap_voxels']} voxels known, {o['octomap_occupied']} occupied")
print(f"  doorstep insert_point_cloud: {med(cpu):.1f} ms CPU ({med(wall):.1f} ms wall; each round the mean CPU "
      f"and the median wall time of {len(m['insert_ms_all'])}), {o['doorstep_voxels']} voxels known, {o['doorstep_occupied']} occupied")
print("  speed-up by round, CPU (wall): " + ", ".join(
    f"{a / b:.1f}x ({c / d:.1f}x)" for a, b, c, d in zip(octo_cpu, cpu, octo_wall, wall)))
print(f"  speed-up of the medians {med(octo_cpu) / med(cpu):.1f}x CPU ({med(octo_wall) / med(wall):.1f}x wall); agreement "
      f"{100 * o['agreement_known_union']:.4f} % of the {o['known_union']} voxels either knows, "
      f"{100 * o['agreement_bbox']:.4f} % of the {o['bbox_voxels']:.0f} in the bounding box")
print(f"  disagreements: occupied/free {o['octomap_occupied_doorstep_free']}, "
      f"free/occupied {o['octomap_free_doorstep_occupied']}, known only to OctoMap "
      f"{o['known_only_to_octomap']}, only to doorstep {o['known_only_to_doorstep']}")
PY
done
