#!/usr/bin/env bash
# Cross-checks the localizer on frames from an independent renderer: Blender's Cycles path tracer
# with its own wood, rack, lamps and cameras (scripts/blender_crosscheck.py). Not part of CI: it
# installs Blender when missing and takes about an hour for the default 30 frames on one core.
#
# usage: scripts/blender_crosscheck.sh [--frames N] [--seed S] [--samples K]
#                                      [--side short|long|both] [--wood rich|grain]
#                                      [--out DIR] [--no-render]
#   --frames   frames to render (default 30: a third each short side, long side, empty slot)
#   --seed     the scenes' random seed (default 1): the same seed gives the same scenes
#   --samples  Cycles samples per pixel (default 16)
#   --wood     rich (default): rings, fibres, pores, knots, dirt; grain: rings and fibre
#              streaks only, the texture along each board
#   --out      output folder (default /tmp/blender_xcheck), one frame_NNN folder per frame
#   --no-render  locate and tabulate the frames already in --out
# Needs the build (scripts/build.sh); PALLET overrides the program's path. Exits non-zero only
# when something fails to run, never for a detection miss.
set -euo pipefail
cd "$(dirname "$0")/.."

FRAMES=30
SEED=1
SAMPLES=16
SIDE=both
WOOD=rich
OUT=/tmp/blender_xcheck
RENDER=1
PALLET=${PALLET:-build/bin/pallet}

usage() { sed -n '6,15p' "$0" | sed 's/^# \{0,1\}//' >&2; exit "${1:-2}"; }
while [ $# -gt 0 ]; do
  case "$1" in
    --frames) FRAMES=${2:?}; shift 2 ;;
    --seed) SEED=${2:?}; shift 2 ;;
    --samples) SAMPLES=${2:?}; shift 2 ;;
    --side) SIDE=${2:?}; shift 2 ;;
    --wood) WOOD=${2:?}; shift 2 ;;
    --out) OUT=${2:?}; shift 2 ;;
    --no-render) RENDER=0; shift ;;
    -h|--help) usage 0 ;;
    *) echo "blender_crosscheck: unknown argument '$1'" >&2; usage ;;
  esac
done

if [ ! -x "$PALLET" ]; then
  echo "blender_crosscheck: $PALLET not found: build first (scripts/build.sh)" >&2
  exit 1
fi

if [ "$RENDER" -eq 1 ]; then
  if ! command -v blender >/dev/null 2>&1; then
    echo "blender_crosscheck: installing blender"
    SUDO=""
    if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
    $SUDO apt-get update
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y blender
  fi
  mkdir -p "$OUT"
  "$PALLET" model --json > "$OUT/model.json"
  echo "blender_crosscheck: rendering $FRAMES frames into $OUT ($SAMPLES samples; log in" \
       "$OUT/blender.log)"
  : > "$OUT/blender.log"
  # --python-exit-code: a Python error fails Blender (it exits 0 otherwise).
  nice -n 19 blender -b --factory-startup -t 1 --python-exit-code 1 \
      -P scripts/blender_crosscheck.py -- --model "$OUT/model.json" --out "$OUT" \
      --frames "$FRAMES" --seed "$SEED" --side "$SIDE" --samples "$SAMPLES" --wood "$WOOD" \
      > "$OUT/blender.log" 2>&1 &
  blender_pid=$!
  # Follow the per-frame lines while it renders.
  tail -n +1 -f "$OUT/blender.log" --pid "$blender_pid" |
    grep --line-buffered '^blender_crosscheck' || true
  if ! wait "$blender_pid"; then
    echo "blender_crosscheck: blender failed; the end of $OUT/blender.log:" >&2
    tail -n 20 "$OUT/blender.log" >&2
    exit 1
  fi
fi

shopt -s nullglob
frames=("$OUT"/frame_*)
if [ ${#frames[@]} -eq 0 ]; then
  echo "blender_crosscheck: no frame_* folders in $OUT" >&2
  exit 1
fi
for F in "${frames[@]}"; do
  for file in left.png right.png rig.yaml truth.json; do
    if [ ! -f "$F/$file" ]; then echo "blender_crosscheck: $F/$file is missing" >&2; exit 1; fi
  done
  side=$(python3 -c 'import json, sys; print(json.load(open(sys.argv[1]))["side"])' "$F/truth.json")
  rm -f "$F/locate.json"
  rc=0
  "$PALLET" locate --rig "$F/rig.yaml" --left "$F/left.png" --right "$F/right.png" --side "$side" \
      --json "$F/locate.json" > "$F/locate.log" 2>&1 || rc=$?
  # 0 found, 3 another frame result, 1 bad input (still a frame result when the JSON is there).
  if [ "$rc" -eq 2 ] || [ ! -f "$F/locate.json" ]; then
    echo "blender_crosscheck: pallet locate failed on $F (exit $rc):" >&2
    cat "$F/locate.log" >&2
    exit 1
  fi
done

python3 - "$OUT" <<'EOF'
"""The table: truth against `pallet locate` per frame, and a summary."""
import glob
import json
import math
import os
import sys


def yaw_deg(m):
    """Yaw of R = Ry(yaw) Rx(pitch) Rz(roll), as the project computes it."""
    return math.degrees(math.atan2(m[0][2], m[2][2]))


def position_mm(m):
    return [m[r][3] * 1000.0 for r in range(3)]


def rms(values):
    return math.sqrt(sum(v * v for v in values) / len(values)) if values else float("nan")


out = sys.argv[1]
rows = []
for folder in sorted(glob.glob(os.path.join(out, "frame_*"))):
    with open(os.path.join(folder, "truth.json")) as f:
        truth = json.load(f)
    with open(os.path.join(folder, "locate.json")) as f:
        result = json.load(f)
    row = {"frame": os.path.basename(folder), "side": truth["side"],
           "present": truth["pallet_present"], "status": result.get("status", "?"),
           "error": None}
    pallets = result.get("pallets") or []
    if truth["pallet_present"] and pallets:
        true_m, found_m = truth["camera_from_pallet"], pallets[0]["camera_from_pallet"]
        error = [e - t for e, t in zip(position_mm(found_m), position_mm(true_m))]
        row["error"] = error + [yaw_deg(found_m) - yaw_deg(true_m)]
    rows.append(row)

print()
print("%-10s %-5s %-7s %-16s %8s %8s %8s %9s" %
      ("frame", "side", "pallet", "status", "dx mm", "dy mm", "dz mm", "dyaw deg"))
for row in rows:
    line = "%-10s %-5s %-7s %-16s" % (row["frame"], row["side"], "yes" if row["present"] else "no",
                                      row["status"])
    if row["error"]:
        line += " %+8.2f %+8.2f %+8.2f %+9.3f" % tuple(row["error"])
    print(line)

with_pallet = [r for r in rows if r["present"]]
empty = [r for r in rows if not r["present"]]
found = [r for r in with_pallet if r["status"] == "found"]
false_found = [r for r in empty if r["status"] == "found"]
print()
print("found %d / %d frames with a pallet; false found %d / %d empty slots"
      % (len(found), len(with_pallet), len(false_found), len(empty)))
for side in ("short", "long"):
    errors = [r["error"] for r in found if r["side"] == side and r["error"]]
    if not errors:
        continue
    columns = list(zip(*errors))
    print("%-5s side, %2d found: RMS error x %.2f y %.2f z %.2f mm, yaw %.3f deg; "
          "max |error| x %.2f y %.2f z %.2f mm, yaw %.3f deg"
          % ((side, len(errors)) + tuple(rms(c) for c in columns) +
             tuple(max(abs(v) for v in c) for c in columns)))
errors = [r["error"] for r in found if r["error"]]
if errors:
    columns = list(zip(*errors))
    print("all,        %2d found: RMS error x %.2f y %.2f z %.2f mm, yaw %.3f deg"
          % ((len(errors),) + tuple(rms(c) for c in columns)))
EOF
