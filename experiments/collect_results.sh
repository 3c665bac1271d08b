#!/usr/bin/env bash
# Copies results directories (curves, summaries, hardest scenarios, specs)
# from SRC to DST without the model and learner files (*.pb), for committing.
# Usage: experiments/collect_results.sh SRC DST
set -euo pipefail
src=${1:?usage: experiments/collect_results.sh SRC DST}
dst=${2:?usage: experiments/collect_results.sh SRC DST}
mkdir -p "$dst"
[ -f "$src/jobs.txt" ] && cp "$src/jobs.txt" "$dst/"
for d in "$src"/*/; do
  name=$(basename "$d")
  [ -s "$d/summary.txt" ] || continue
  mkdir -p "$dst/$name"
  find "$d" -maxdepth 1 -type f ! -name '*.pb' -exec cp {} "$dst/$name/" \;
done
