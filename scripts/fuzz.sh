#!/usr/bin/env bash
# Builds the libFuzzer targets of tests/fuzz/ into build-fuzz/ (clang, PALLET_FUZZ=ON: ASan and
# UBSan), prepares a target's seed corpus from the project's own files and runs it.
#
#   scripts/fuzz.sh list                the targets
#   scripts/fuzz.sh TARGET SECONDS      runs TARGET_fuzz for SECONDS (libFuzzer options may follow)
#
# The corpus is build-fuzz/corpus/TARGET/ (seeds, then every input that added coverage, so a later
# run goes on from there). A finding (crash, leak, UB, an undocumented exception, an input slower
# than TIMEOUT seconds (default 2; 8 for localize and frame_input, whose inputs run the whole
# localizer, with up to three depth stages and the window check, under the sanitizers, and for
# volume, whose inputs run the beam's and the volume's depth stages, over up to 160 px of
# disparity), more than
# 2 GB of memory) stops the run with a non-zero exit
# and its input in build-fuzz/findings/TARGET/; replay it (with full stacks) with
# build-fuzz/bin/TARGET_fuzz FILE.
set -euo pipefail
cd "$(dirname "$0")/.."
BUILD_DIR=build-fuzz

targets() {
  for source in tests/fuzz/*_fuzz.cc; do basename "$source" _fuzz.cc; done
}

usage() {
  echo "usage: scripts/fuzz.sh list | TARGET SECONDS [libFuzzer options]" >&2
  echo "targets: $(targets | tr '\n' ' ')" >&2
  exit 2
}

if [ "${1:-}" = "list" ]; then
  targets
  exit 0
fi
[ $# -ge 2 ] || usage
target=$1
seconds=$2
shift 2
targets | grep -x "$target" >/dev/null || usage
[[ $seconds =~ ^[0-9]+$ ]] || usage

scripts/setup.sh >/dev/null
# -O1 -g without NDEBUG: assert() and Eigen's checks stay on. The library is static, so the
# targets carry its instrumentation with them.
cmake -S . -B "$BUILD_DIR" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O1 -g" \
  -DCMAKE_CXX_COMPILER=clang++-14 -DPALLET_FUZZ=ON \
  -DPALLET_BUILD_TESTS=OFF -DBUILD_SHARED_LIBS=OFF >/dev/null
build_targets=("${target}_fuzz")
if [ "$target" = localize ] || [ "$target" = frame_input ]; then
  build_targets+=(pallet_cli fuzz_seeds)  # their seeds are frames that `pallet render` draws
elif [ "$target" = config ]; then
  build_targets+=(pallet_cli)  # its seeds are what `pallet config --defaults` prints
fi
cmake --build "$BUILD_DIR" -j"${JOBS:-2}" --target "${build_targets[@]}"

corpus=$BUILD_DIR/corpus/$target
findings=$BUILD_DIR/findings/$target
mkdir -p "$corpus" "$findings"

# The frame seeds: a few scenes rendered once at 320x180 and 640x360 (the HD720 rig scaled),
# written by fuzz_seeds in the targets' layout (tests/fuzz/frame_files.h).
write_frame_seeds() {
  local frames=$BUILD_DIR/seed_frames
  local scene name width dirs=()
  for width in 320 640; do
    for scene in short_nominal long_nominal short_blocked_left short_empty_slot; do
      name=${scene}_${width}
      dirs+=("$frames/$name")
      [ -f "$frames/$name/right.png" ] && continue
      mkdir -p "$frames/$name"
      cat >"$frames/$name.yaml" <<EOF
base: $PWD/scenes/$scene.yaml
rig: {width: $width, height: $((width * 9 / 16)), focal_px: $((width * 700 / 1280)), baseline_mm: 120}
camera: {supersampling: 1}
EOF
      "$BUILD_DIR/bin/pallet" render "$frames/$name.yaml" --out "$frames/$name" >/dev/null
    done
  done
  "$BUILD_DIR/bin/fuzz_seeds" "$target" "$corpus" "${dirs[@]}"
}

case $target in
  stereo_rig) cp calib/*.yaml "$corpus/" ;;
  zed_conf)
    # The last byte picks the resolution: 0 2K, 1 FHD, 2 HD, 3 VGA.
    for conf in calib/*.conf; do
      for choice in 0 1 2 3; do
        { cat "$conf"; printf "\\x0$choice"; } >"$corpus/seed_$(basename "$conf")_$choice"
      done
    done
    ;;
  scene) cp scenes/*.yaml "$corpus/" ;;
  config)
    # The defaults files of both configurations and a file changing a few options.
    "$BUILD_DIR/bin/pallet" config --defaults >"$corpus/seed_locate.yaml"
    "$BUILD_DIR/bin/pallet" config --defaults --rack >"$corpus/seed_rack.yaml"
    printf 'volume:\n  beam: {hidden_min_zncc: 0.3}\n  right_view_check: false\n' >"$corpus/seed_few.yaml"
    printf 'localizer: {stereo: {disparity: {matcher: block_matching}}}\n' >"$corpus/seed_matcher.yaml" ;;
  suite) cp scenes/suites/*.yaml "$corpus/" ;;
  truck_from_camera)
    cp calib/*.yaml "$corpus/"
    cat >"$corpus/seed_truck_from_camera.yaml" <<'EOF'
%YAML:1.0
# The camera 1.2 m behind the forks' reference point, 0.3 m up, looking along the truck's x.
truck_from_camera: !!opencv-matrix
  rows: 4
  cols: 4
  dt: d
  data: [ 0., 0., 1., -1.2, -1., 0., 0., 0., 0., -1., 0., 0.3, 0., 0., 0., 1. ]
EOF
    cat >"$corpus/seed_truck_from_camera.json" <<'EOF'
{
  "truck_from_camera": {"type_id": "opencv-matrix", "rows": 4, "cols": 4, "dt": "d",
    "data": [0.0, 0.0, 1.0, -1.2, -1.0, 0.0, 0.0, 0.0, 0.0, -1.0, 0.0, 0.3, 0.0, 0.0, 0.0, 1.0]}
}
EOF
    # Refused by name: XML is not read.
    cat >"$corpus/seed_truck_from_camera.xml" <<'EOF'
<?xml version="1.0"?>
<opencv_storage>
<truck_from_camera type_id="opencv-matrix"><rows>4</rows><cols>4</cols><dt>d</dt>
  <data>0. 0. 1. -1.2 -1. 0. 0. 0. 0. -1. 0. 0.3 0. 0. 0. 1.</data></truck_from_camera>
</opencv_storage>
EOF
    ;;
  localize | frame_input) write_frame_seeds ;;
  volume)
    # --volume-mm, --center-mm and --expect-mm, one per line.
    printf '880,400,1200\n0,-150,1500\n0,72,1000\n' >"$corpus/seed_slot"
    printf '500,250,600\n0,0,900\n0,72,-500\n' >"$corpus/seed_behind"
    printf '1e9,1,1\nnan,0,1\n0,72,1000,\n' >"$corpus/seed_bad"
    ;;
esac

# OpenCV's decoders allocate what an image's header claims, up to OPENCV_IO_MAX_IMAGE_PIXELS
# (2^30 by default: 8 GB for 16-bit BGRA), beyond the memory limit below; OpenCV is not this
# project's code, so the run caps it at 4416x2484 pixels (twice a ZED 2K side-by-side frame).
export OPENCV_IO_MAX_IMAGE_PIXELS=${OPENCV_IO_MAX_IMAGE_PIXELS:-10969344}
# ASan keeps every distinct allocation stack it has seen: over millions of inputs that alone
# grows past the memory limit, so the run keeps none (replaying a finding shows them).
export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:malloc_context_size=0}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
echo "== $target: $(find "$corpus" -type f | wc -l) inputs in $corpus, $seconds s"
status=0
default_timeout=2
if [ "$target" = localize ] || [ "$target" = frame_input ] || [ "$target" = volume ]; then
  default_timeout=8
fi
"$BUILD_DIR/bin/${target}_fuzz" -max_total_time="$seconds" -timeout="${TIMEOUT:-$default_timeout}" \
  -rss_limit_mb=2048 -detect_leaks=1 -print_final_stats=1 -artifact_prefix="$findings/" "$@" \
  "$corpus" || status=$?
if [ $status -ne 0 ]; then
  echo "== $target: a finding (exit $status), input in $findings/" >&2
fi
exit $status
