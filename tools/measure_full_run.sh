#!/usr/bin/env bash
# Measure a full run of a configuration from scratch, as the README's timing table is measured.
#
# Usage (from the repository root, with the package installed in .venv):
#
#     bash tools/measure_full_run.sh OUT_DIR [snakemake arguments…]
#
# Clones the repository's HEAD into OUT_DIR/tree, runs `snakemake --cores 2 …` there under
# /usr/bin/time -v (its CPU with its jobs'), samples every 30 s the machine's load and the
# snakemake process's own CPU time (the scheduler's, jobs not counted) into OUT_DIR/load.txt (a
# quiet machine has nothing else running: check it), and ends with tools/run_summary.py's per-rule
# table, concurrency and critical path in OUT_DIR/summary.txt.
set -euo pipefail
out=$(realpath -m "$1")
shift
repo=$(cd "$(dirname "$0")/.." && pwd)
mkdir -p "$out"
rm -rf "$out/tree"
git clone -q "$repo" "$out/tree"
uptime > "$out/load.txt"
(while sleep 30; do
    pid=$(pgrep -n -f "$repo/.venv/bin/snakemake --cores 2" || true)
    own=$([ -n "$pid" ] && ps -o times= -p "$pid" || echo "-")
    echo "$(uptime)  snakemake own CPU: ${own} s" >> "$out/load.txt"
done) &
sampler=$!
trap 'kill $sampler 2>/dev/null || true' EXIT
cd "$out/tree"
# the jobs import the clone's package, not the editable install's source (which may change)
export PYTHONPATH="$out/tree/src"
/usr/bin/time -v -o "$out/time.txt" "$repo/.venv/bin/snakemake" --cores 2 "$@" > "$out/snakemake.log" 2>&1
"$repo/.venv/bin/python" tools/run_summary.py --benchmarks benchmarks --logs logs \
    --log "$out/snakemake.log" --top 20 > "$out/summary.txt"
grep -E "Elapsed|User time|System time|Maximum resident" "$out/time.txt" >> "$out/summary.txt"
echo "done: $out/summary.txt"
