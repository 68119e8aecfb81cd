# Sourced by scripts/run, scripts/test, scripts/rovctl, ...: makes sure .venv exists and
# matches requirements.txt (pinned), then exports the environment the suite needs.
# No system ROS install is used: rclpy and common_interfaces come from the Python package index.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
REQ="$ROOT/requirements.txt"
PYTHON_BIN="${PYTHON:-python3}"
want="$(sha256sum "$REQ" | cut -d' ' -f1)"
have="$(cat "$VENV/.requirements.sha256" 2>/dev/null || true)"
if [ ! -x "$VENV/bin/python" ] || [ "$want" != "$have" ]; then
  echo "[bootstrap] creating $VENV from requirements.txt (one-time, about 30 s) ..." >&2
  "$PYTHON_BIN" -m venv "$VENV"
  "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r "$REQ" 2>&1 \
    | grep -v "is ignored: it is neither a file nor a directory" >&2 || true
  "$VENV/bin/python" -c "import rclpy, numpy, scipy, filterpy, nav_msgs.msg" \
    || { echo "[bootstrap] the environment does not import: see the pip output above" >&2; exit 1; }
  echo "$want" > "$VENV/.requirements.sha256"
  echo "[bootstrap] done" >&2
fi
SRC="$ROOT/ros2_ws/src"
PP=""
for d in "$SRC"/*/; do PP="$PP:${d%/}"; done
export PYTHONPATH="${PP#:}${PYTHONPATH:+:$PYTHONPATH}"
export AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export PY="$VENV/bin/python"
export MPLBACKEND=Agg
