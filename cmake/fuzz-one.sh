#!/usr/bin/env bash
# One libFuzzer target of `make fuzz`: fuzz-one.sh <target> <seconds> <libFuzzer seed>.
# Prints the run's summary lines; the whole log is build-asan/fuzz/<target>.log.
set -uo pipefail
target=$1 seconds=$2 seed=$3
dir=build-asan/fuzz
mkdir -p "$dir/corpus/$target" "$dir/crashes/$target"
UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 ASAN_OPTIONS=detect_leaks=1 \
  "build-asan/bin/fuzz_$target" -max_total_time="$seconds" -seed="$seed" -timeout=10 -rss_limit_mb=2048 \
  -max_len=8192 -print_final_stats=1 -artifact_prefix="$dir/crashes/$target/" \
  "$dir/corpus/$target" "tests/fuzz/corpus/$target" >"$dir/$target.log" 2>&1
status=$?
grep -E "^(==|stat::number_of_executed_units|SUMMARY|Done)" "$dir/$target.log" | sed "s/^/fuzz_$target: /"
if [ $status -ne 0 ]; then
  echo "fuzz_$target failed (exit $status): see $dir/$target.log"
  exit 255  # (makes xargs stop starting further targets)
fi
