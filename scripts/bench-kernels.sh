#!/usr/bin/env bash
# Every SIMD kernel family on every path this CPU has, in one run: the Google benchmarks of
# features, matching and stereo (and hull, which has one path), each run with --isa=scalar,
# avx2 and avx512 where the CPU runs them, beside their OpenCV peers measured in the same run
# (OpenCV dispatches on its own: its rows do not change with --isa).
# Writes OUT/<binary>-<isa>.json (Google Benchmark's JSON, whose context names the CPU and the
# path) and prints one table: benchmark, path, real time, and the ratio to the peer.
#
#   scripts/bench-kernels.sh [BUILD_DIR=build] [OUT=build/bench-kernels] [FILTER]
# Build Release first (scripts/build.sh build -DMVR_BUILD_BENCHMARKS=ON).
set -euo pipefail
build=${1:-build}
out=${2:-$build/bench-kernels}
mkdir -p "$out"
isas=(scalar avx2)
grep -qw avx512bw /proc/cpuinfo && isas+=(avx512)
grep -qw avx2 /proc/cpuinfo || isas=(scalar)
# name:filter (kernel families, and the OpenCV peers they are measured against)
families=(
  "bench_stereo:Stereo/method:(0|1)/threads:(1|2)/disp:128/paths:(4|0)/census64:0/stored:0/avx2only:0"
  "bench_features:${FEATURES_FILTER:-BM_OpenCvSift|BM_Sift_OpenCvSettings\$|BM_Sift_ColmapSettings\$|BM_Harris}"
  "bench_matching:${MATCHING_FILTER:-BM_MatchDescriptorsBruteForce|BM_OpenCvBFMatcherKnn}"
  "bench_hull:${HULL_FILTER:-BM_VisualHull256}"
)
for fam in "${families[@]}"; do
  bin=${fam%%:*}
  filter=${fam#*:}
  [ -x "$build/benchmarks/$bin" ] || { echo "no $build/benchmarks/$bin: build with -DMVR_BUILD_BENCHMARKS=ON" >&2; exit 1; }
  run_isas=("${isas[@]}")
  [ "$bin" = bench_hull ] && run_isas=("${isas[-1]}")  # the hull kernels have one (compiler) path
  for isa in "${run_isas[@]}"; do
    echo "[bench-kernels] $bin --isa=$isa" >&2
    "$build/benchmarks/$bin" --isa="$isa" --benchmark_filter="$filter" \
      --benchmark_repetitions="${REPETITIONS:-3}" --benchmark_report_aggregates_only=true \
      --benchmark_format=json --benchmark_out="$out/$bin-$isa.json" > /dev/null
  done
done
python3 - "$out" <<'PY'
import json, sys, glob, os, re
# (ours, peer): the peer measured by the same binary in the same run.
PEERS = [
    (r"^Stereo/method:0/(threads:\d+)/.*", r"^Stereo/method:1/{0}/"),
    (r"^BM_Sift_OpenCvSettings$", r"^BM_OpenCvSift$"),
    (r"^BM_Sift_ColmapSettings$", r"^BM_OpenCvSift$"),
    (r"^BM_MatchDescriptorsBruteForce/2000$", r"^BM_OpenCvBFMatcherKnn/2000$"),
]
times = {}  # (isa, name) -> ms
cpu = None
for f in sorted(glob.glob(os.path.join(sys.argv[1], "*.json"))):
    j = json.load(open(f))
    ctx = j["context"]
    if "mvr_cpu" in ctx:
        cpu = ctx["mvr_cpu"].split(", kernels:")[0]
    isa = ctx.get("mvr_isa", "?")
    for b in j["benchmarks"]:
        if b.get("aggregate_name") != "median":
            continue
        t = b["real_time"] * {"ns": 1e-6, "us": 1e-3, "ms": 1.0, "s": 1e3}[b["time_unit"]]
        times[(isa, b["run_name"])] = t
print(f"CPU: {cpu}; medians of {os.environ.get('REPETITIONS', '3')} repetitions.\n")
print("| benchmark | path | median real time [ms] | peer | peer [ms] | ours / peer |")
print("|---|---|---:|---|---:|---:|")
for (isa, name), t in sorted(times.items(), key=lambda kv: (kv[0][1], kv[0][0])):
    peer, pt = "", None
    for ours, theirs in PEERS:
        m = re.match(ours, name)
        if not m:
            continue
        pat = theirs.format(*m.groups())
        for (i2, n2), t2 in times.items():
            if i2 == isa and re.match(pat, n2):
                peer, pt = n2, t2
    ratio = f"{t / pt:.2f}" if pt else ""
    pts = f"{pt:.3f}" if pt else ""
    print(f"| {name} | {isa} | {t:.3f} | {peer} | {pts} | {ratio} |")
PY
