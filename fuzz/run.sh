#!/usr/bin/env bash
# Builds the libFuzzer targets (preset `fuzz`: clang, ASan + UBSan) and runs each on a copy of
# its seed corpus (fuzz/corpus/TARGET), for a fixed time or a fixed number of inputs:
#   bash fuzz/run.sh [--seconds S | --runs N] [TARGET...]     (default: --seconds 20, all)
# A crash stops with a non-zero status; its input is kept in build-fuzz/findings/TARGET/.
# Each run prints the inputs executed and the corpus it ended with.
set -euo pipefail
cd "$(dirname "$0")/.."
limit=(-max_total_time=20)
targets=()
while [ $# -gt 0 ]; do
  case "$1" in
    --seconds) limit=(-max_total_time="$2"); shift 2 ;;
    --runs) limit=(-runs="$2"); shift 2 ;;
    *) targets+=("$1"); shift ;;
  esac
done
[ ${#targets[@]} -gt 0 ] || targets=(fuzz_request fuzz_mesh fuzz_plan_json)
cmake --preset fuzz >/dev/null
cmake --build --preset fuzz
status=0
for t in "${targets[@]}"; do
  seeds="fuzz/corpus/${t#fuzz_}"
  work=$(mktemp -d)
  findings="build-fuzz/findings/$t"
  mkdir -p "$findings"
  cp -r "$seeds"/. "$work"/
  echo "== $t (${limit[*]}, seeds: $(ls "$seeds" | wc -l))"
  # Leaks are not findings here: the request target keeps its server state for the process.
  if ! ASAN_OPTIONS=detect_leaks=0 "build-fuzz/bin/$t" "${limit[@]}" -timeout=30 \
      -rss_limit_mb=4096 -print_final_stats=1 -artifact_prefix="$findings/" "$work" \
      2>"build-fuzz/$t.log"; then
    status=1
    echo "$t: CRASH — see build-fuzz/$t.log and $findings/"
    tail -40 "build-fuzz/$t.log"
  fi
  grep -E "stat::number_of_executed_units|stat::new_units_added" "build-fuzz/$t.log" | tr '\n' ' '
  echo "corpus: $(ls "$work" | wc -l) inputs"
  rm -rf "$work"
done
exit $status
