# Sourced by scripts/run, scripts/test, scripts/rovctl, ...: makes sure .venv exists and
# matches requirements.txt (pinned) and the workspace's packages, then exports the environment
# the suite needs. No system ROS install is used: rclpy and common_interfaces come from the
# Python package index; the packages of ros2_ws/src are installed into .venv in editable mode
# (pip install -e, from their own setup.py), so every script and test imports them as installed
# packages while the code stays in the source tree.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="$ROOT/.venv"
REQ="$ROOT/requirements.txt"
SRC="$ROOT/ros2_ws/src"
PYTHON_BIN="${PYTHON:-python3}"
# what the environment is made from: the pins and each package's setup.py, setup.cfg and package.xml
want="$(cat "$REQ" "$SRC"/*/setup.py "$SRC"/*/setup.cfg "$SRC"/*/package.xml | sha256sum | cut -d' ' -f1)"
have="$(cat "$VENV/.requirements.sha256" 2>/dev/null || true)"
if [ ! -x "$VENV/bin/python" ] || [ "$want" != "$have" ]; then
  echo "[bootstrap] creating $VENV from requirements.txt and ros2_ws/src (one-time, 2-3 min) ..." >&2
  "$PYTHON_BIN" -m venv "$VENV"
  "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check -r "$REQ" 2>&1 \
    | grep -v "is ignored: it is neither a file nor a directory" >&2 || true
  editable=()
  for d in "$SRC"/*/; do [ -f "$d/setup.py" ] && editable+=(-e "${d%/}"); done
  "$VENV/bin/python" -m pip install --quiet --disable-pip-version-check --no-deps \
    --no-build-isolation "${editable[@]}" >&2
  "$VENV/bin/python" -c "import rclpy, numpy, scipy, filterpy, nav_msgs.msg, rov_bringup.suite" \
    || { echo "[bootstrap] the environment does not import: see the pip output above" >&2; exit 1; }
  # compile the numba kernels of the EKF and the control law once now (the disk cache then
  # serves every node process; else the first node to start would compile them, ~10 s)
  "$VENV/bin/python" -c "from rov_dp_controller.laws.adaptive_backstepping import warm_up as a; \
from rov_ekf.ekf import warm_up as b; a(); b()" >&2 || echo "[bootstrap] JIT warm-up failed (the kernels compile on first use)" >&2
  echo "$want" > "$VENV/.requirements.sha256"
  echo "[bootstrap] done" >&2
fi
export AMENT_PREFIX_PATH="$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
# the caller's own discovery range ('' = none): it wins over scripts/run's default (LOCALHOST for
# the sim, SUBNET for --vehicle bridge; --discovery-range wins over both); tools get LOCALHOST
export ROV_USER_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-}"
export ROS_AUTOMATIC_DISCOVERY_RANGE="${ROS_AUTOMATIC_DISCOVERY_RANGE:-LOCALHOST}"
export PY="$VENV/bin/python"
export MPLBACKEND=Agg
