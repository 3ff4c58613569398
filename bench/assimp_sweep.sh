#!/usr/bin/env bash
# Loads every file of Debian's assimp-testmodels with `insp world info --json` and records
# what happened to each: loaded (with its report), rejected (with the error), or crashed/hung
# (must never happen: the loader isolates the importer). Writes a JSON summary.
#   bash bench/assimp_sweep.sh [build/bin/insp] [out.json] [models dir]
set -u
insp=${1:-build/bin/insp}
out=${2:-assimp_sweep.json}
root=${3:-/usr/share/assimp/models}
[ -x "$insp" ] || { echo "no $insp: build first" >&2; exit 2; }
[ -d "$root" ] || { echo "no $root: install assimp-testmodels (deploy/install-deps.sh)" >&2; exit 2; }
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
loaded=0 rejected=0 failed=0 n=0
echo "[" > "$out"
while IFS= read -r -d '' file; do
  n=$((n + 1))
  start=$(date +%s%N)
  timeout 180 "$insp" world info --json "$file" > "$tmp/out" 2> "$tmp/err"
  rc=$?
  ms=$(( ($(date +%s%N) - start) / 1000000 ))
  secs=$(printf "%d.%03d" $((ms / 1000)) $((ms % 1000)))
  if [ $rc -eq 0 ]; then
    status=loaded; loaded=$((loaded + 1))
    detail=$(grep -m1 '"triangles"' "$tmp/out" | tr -dc '0-9')
  elif [ $rc -eq 1 ] && grep -q "^insp: error: " "$tmp/err"; then
    status=rejected; rejected=$((rejected + 1))
    detail=$(head -c 300 "$tmp/err" | sed 's/^insp: error: //' | tr -d '\n' | sed 's/\\/\\\\/g; s/"/\\"/g')
  else
    status="failed(rc=$rc)"; failed=$((failed + 1))
    detail=$(head -c 300 "$tmp/err" | tr -d '\n' | sed 's/\\/\\\\/g; s/"/\\"/g')
  fi
  [ $n -gt 1 ] && echo "," >> "$out"
  printf '  {"file": "%s", "status": "%s", "seconds": %s, "detail": "%s"}' \
    "${file#$root/}" "$status" "$secs" "$detail" >> "$out"
  printf '%-8s %6.2fs %s\n' "$status" "$secs" "${file#$root/}"
done < <(find "$root" -type f -print0 | sort -z)
echo "" >> "$out"
echo "]" >> "$out"
echo "files: $n, loaded: $loaded, rejected with an error: $rejected, crashed or hung: $failed"
echo "wrote $out"
[ "$n" -gt 0 ] || { echo "no file swept under $root: nothing was checked" >&2; exit 1; }
[ $failed -eq 0 ]
