#!/usr/bin/env bash
# Ingolstadt's worse seeds with routes held fixed (fkk_static): which advice loses.
# Usage: bash docs/results/issue13-round15/fkk_diagnosis.sh G   (from the repository root)
set -euo pipefail
G=$1
T() { .venv/bin/python scripts/tune_direct.py --scenarios "$G/$1.sumocfg" --end 900 --jobs 2 \
      --seeds 1 --first-seed "$2" "${@:3}" 2>&1 | grep -E "custom cloud|other routes"; }
for seed in 7 21; do
  echo "== fkk_real seed $seed (routes chosen at insertion), all advice"
  T fkk_real $seed --controllers none,cloud
  echo "== fkk_static seed $seed (routes held fixed), all advice"
  T fkk_static $seed --controllers none,cloud
  echo "== fkk_static seed $seed, no advice on approach 116687469 (signal 335525545 from gneJ21)"
  T fkk_static $seed --controllers cloud --withhold 116687469
  echo "== fkk_static seed $seed, no advice at signal gneJ21"
  T fkk_static $seed --controllers cloud --withhold gneJ21/
  echo "== fkk_static seed $seed, CVs follow advisories only downwards (--no-speed-up)"
  T fkk_static $seed --controllers cloud --no-speed-up
  echo "== fkk_static seed $seed, no free_at_limit / lead_at_limit"
  T fkk_static $seed --controllers cloud --params '{"free_at_limit": false, "lead_at_limit": false}'
done
