#!/usr/bin/env bash
# Runs one libFuzzer target for a bounded time and prints one line of what it did:
#   run_fuzzer.sh BINARY SEED_DIR WORK_DIR SECONDS MAX_LEN RSS_LIMIT_MB MALLOC_LIMIT_MB
# New inputs are kept in WORK_DIR/corpus/NAME (a later run starts from them), the log is
# WORK_DIR/NAME.log, and a crashing input is written to WORK_DIR/crashes/NAME-crash-<sha1>.
# Exits non-zero when the target crashed (a sanitizer report, an uncaught exception, a leak, a
# timeout of one input, an allocation over the limit).
set -uo pipefail
bin=$1 seeds=$2 work=$3 seconds=$4 max_len=$5 rss=$6 malloc=$7
name=$(basename "$bin")
name=${name#fuzz_}
mkdir -p "$work/corpus/$name" "$work/crashes"
log="$work/$name.log"
t0=$(date +%s)
ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1} UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1} \
  "$bin" -max_total_time="$seconds" -max_len="$max_len" -rss_limit_mb="$rss" \
  -malloc_limit_mb="$malloc" -timeout=10 -print_final_stats=1 \
  -artifact_prefix="$work/crashes/$name-" "$work/corpus/$name" "$seeds" >"$log" 2>&1 &
pid=$!
wait $pid
rc=$?
# The target's scratch folder (fuzz_support.h), which a crash leaves behind.
rm -rf "/dev/shm/mvr-fuzz-$pid" "/tmp/mvr-fuzz-$pid"
elapsed=$(( $(date +%s) - t0 ))
execs=$(grep -ao 'stat::number_of_executed_units: [0-9]*' "$log" | tail -1 | awk '{print $2}')
status=$(grep -aE '^#[0-9]+' "$log" | grep -a ' cov: ' | tail -1)
cov=$(sed -n 's/.* cov: \([0-9]*\).*/\1/p' <<<"$status")
ft=$(sed -n 's/.* ft: \([0-9]*\).*/\1/p' <<<"$status")
corp=$(sed -n 's/.* corp: \([0-9]*\/[0-9]*[a-zA-Z]*\).*/\1/p' <<<"$status")
if [ -z "$execs" ]; then execs=$(sed -n 's/^#\([0-9]*\).*/\1/p' <<<"$status"); fi
crashes=0
artifact=""
if [ $rc -ne 0 ]; then
  crashes=1
  artifact=$(grep -ao "Test unit written to .*" "$log" | tail -1 | sed 's/Test unit written to //')
fi
summary=$(printf 'fuzz %-14s %9s execs in %ss  cov %-6s ft %-6s corpus %-12s crashes %s%s\n' "$name" \
  "${execs:-?}" "$elapsed" "${cov:-?}" "${ft:-?}" "${corp:-?}" "$crashes" \
  "${artifact:+ ($artifact)}")
echo "$summary" | tee "$work/$name.summary"
if [ $rc -ne 0 ]; then
  echo "--- $log (the finding):"
  grep -aE -A40 '==ERROR|ERROR: libFuzzer|runtime error|^fuzz: |terminate called|Assertion' "$log" | head -60
fi
exit $rc
