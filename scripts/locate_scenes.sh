#!/usr/bin/env bash
# Renders every scene in scenes/ (default seed) and runs `pallet locate` on it as the side its
# name starts with, printing one line per scene: its status and message. Frames go to OUT
# (default out/scenes/<name>/, with locate.json and overlay.png).
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/build.sh >/dev/null
OUT=${OUT:-out/scenes}
for scene in scenes/*.yaml; do
  name=$(basename "$scene" .yaml)
  side=short
  [[ $name == long* ]] && side=long
  build/bin/pallet render "$scene" --out "$OUT/$name" >/dev/null
  result=$(build/bin/pallet locate --rig "$OUT/$name/rig.yaml" --left "$OUT/$name/left.png" \
    --right "$OUT/$name/right.png" --side "$side" --json "$OUT/$name/locate.json" \
    --overlay "$OUT/$name/overlay.png" 2>&1 | head -2 | tr '\n' ' ' || true)
  echo "$name ($side): $result"
done
