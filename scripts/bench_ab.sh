#!/usr/bin/env bash
# Compares the current build's stereo_bench with a saved one, alternating them so that both see
# the same drift of a shared host's speed. Save a build first (bin/ and lib/ of build/):
#   mkdir -p /tmp/base && cp -a build/bin build/lib /tmp/base/
# then change the code and run: scripts/bench_ab.sh /tmp/base [FILTER] [ROUNDS]
# (default filter 'DepthStageLongHD1080/', 3 rounds). Prints each round's median and the mean
# time of each stage, ms.
set -euo pipefail
cd "$(dirname "$0")/.."
base=${1:?usage: scripts/bench_ab.sh SAVED_BUILD_DIR [FILTER] [ROUNDS]}
filter=${2:-DepthStageLongHD1080/}
rounds=${3:-3}
scripts/build.sh >/dev/null
summary() {
  grep '_median' | sed -E 's/min_time:[0-9.]+\/real_time_median//; s/ [a-z_]+_(px|mb)=[^ ]*//g' |
    awk '{printf "%s %s ms ", $1, $2; for (i = 7; i <= NF; i++) { split($i, a, "="); sub(/_ms$/, "", a[1]); printf "%s=%.2f ", a[1], a[2] } print ""}'
}
run() {
  "$@" --benchmark_filter="$filter" --benchmark_repetitions=3 \
    --benchmark_report_aggregates_only=true 2>&1 | summary
}
for _ in $(seq "$rounds"); do
  echo -n "saved:   "
  LD_LIBRARY_PATH="$base/lib" run "$base/bin/stereo_bench"
  echo -n "current: "
  run build/bin/stereo_bench
done
