# Sourced by the results' build_nets.sh scripts (run from the repo root, DIR as their $1):
# enters DIR and sets ROOT, PATH (the venv's SUMO binaries), RT (randomTrips.py) and TRIPS.
set -euo pipefail
ROOT=$(pwd)
DIR=${1:-.}
mkdir -p "$DIR" && cd "$DIR"
export PATH="$ROOT/.venv/bin:$PATH"
SUMO_HOME=$("$ROOT/.venv/bin/python" -c "import sumo; print(sumo.SUMO_HOME)")
RT="$ROOT/.venv/bin/python $SUMO_HOME/tools/randomTrips.py"
TRIPS=(--validate --trip-attributes 'departLane="best" departSpeed="max"')
