#!/usr/bin/env bash
# Issue 33, item 4: is the walk's closure complete? For each case N:GAMMA:SEEDS (WALK_CASES,
# default "6:0:1000 6:0.1:1000 8:0:100000 8:0.123:100000"): a fresh catalogue holds one
# protocol-1 seed, `jamfam walk` closes from that one packing, the closure is exported; then
# seeds 1 ... SEEDS-1 are enumerated into the same catalogue, and every packing they find must
# be in the closure (scripts/write_walk_readme.py compares network keys and writes
# results/walk/README.md). `jamfam check --sample 200` re-derives 200 packings drawn from the
# catalogue, walk packings among them. Opt-in (N = 8 takes ~10 min per gamma on 2 cores);
# catalogues in results/catalogues/walk-n<N>-g<GAMMA>.sqlite, rebuilt on every run (a walk
# rerun would start from every catalogued packing, not from one).
set -euo pipefail
cd "$(dirname "$0")/.."
[ -x build/jamfam ] || scripts/build.sh
J="${JAMFAM:-build/jamfam}"
CASES=${WALK_CASES:-6:0:1000 6:0.1:1000 8:0:100000 8:0.123:100000}
out=results/walk
mkdir -p results/catalogues "$out"
: > "$out/runs.log"
for c in $CASES; do
  IFS=: read -r N G S <<< "$c"
  tag=n$N-g$G
  cat=results/catalogues/walk-$tag.sqlite
  rm -f "$cat" "$cat-wal" "$cat-shm"
  t0=$SECONDS
  $J enumerate --n "$N" --gamma "$G" --seeds 0:1 -c "$cat" -q
  $J walk "$cat" --gamma "$G" 2> "$out/walk-$tag.log"
  tw=$((SECONDS - t0))
  $J export "$cat" --gamma "$G" --format csv -o "$out/closure-$tag.csv" 2>/dev/null
  t1=$SECONDS
  $J enumerate --n "$N" --gamma "$G" --seeds 1:"$S" -c "$cat" -q
  ts=$((SECONDS - t1))
  $J export "$cat" --gamma "$G" --origin seeds --format csv -o "$out/seeds-$tag.csv" 2>/dev/null
  $J check "$cat" --sample 200 > "$out/check-$tag.log" 2>&1
  $J stats "$cat" --out "$out/stats-$tag" --no-plot 2>/dev/null
  echo "$tag N=$N gamma=$G seeds=$S walk_s=$tw seeding_s=$ts catalogue_bytes=$(stat -c %s "$cat")" | tee -a "$out/runs.log"
done
/usr/bin/python3 scripts/write_walk_readme.py $CASES
