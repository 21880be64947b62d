#!/usr/bin/env bash
# Set-up, build, and the main job on the built-in default scene: render the short side of a EUR
# pallet at 950 mm (scenes/short_nominal.yaml) into out/demo/, locate the pallet, print the
# estimate next to the ground truth and write the overlay picture.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/setup.sh
scripts/build.sh >/dev/null
OUT=${OUT:-out/demo}
SCENE=${SCENE:-scenes/short_nominal.yaml}
SIDE=${SIDE:-short}
build/bin/pallet render "$SCENE" --out "$OUT" >/dev/null
echo "== pallet locate on $SCENE (rendered into $OUT)"
status=0
build/bin/pallet locate --rig "$OUT/rig.yaml" --left "$OUT/left.png" --right "$OUT/right.png" \
  --side "$SIDE" --json "$OUT/locate.json" --overlay "$OUT/overlay.png" || status=$?
echo
echo "== estimate against the ground truth (camera frame, mm and degrees)"
python3 - "$OUT/locate.json" "$OUT/truth.json" <<'PY'
import json, math, sys
est, truth = (json.load(open(p)) for p in sys.argv[1:3])
m = truth["camera_from_pallet"]
t = [m[i][3] * 1000 for i in range(3)]
yaw = math.degrees(math.atan2(m[0][2], m[2][2]))
print("truth:    x %8.2f  y %8.2f  z %8.2f  yaw %+7.3f" % (t[0], t[1], t[2], yaw))
if not est["pallets"]:
    print("estimate: none (%s: %s)" % (est["status"], est["message"]))
    sys.exit(0)
p = est["pallets"][0]
e = p["position_mm"]
print("estimate: x %8.2f  y %8.2f  z %8.2f  yaw %+7.3f  (%s)" % (e[0], e[1], e[2], p["yaw_deg"], est["status"]))
print("error:    x %+8.2f  y %+8.2f  z %+8.2f  yaw %+7.3f" % (e[0] - t[0], e[1] - t[1], e[2] - t[2], p["yaw_deg"] - yaw))
s = p["sigma"]
print("1 sigma:  x %8.2f  y %8.2f  z %8.2f  yaw %7.3f" % (s["x_mm"], s["y_mm"], s["z_mm"], s["yaw_deg"]))
PY
echo
echo "overlay: $OUT/overlay.png, JSON: $OUT/locate.json, images: $OUT/left.png $OUT/right.png"
exit $status
