#!/usr/bin/env bash
# One idempotent set-up step for exo-stack on a bare machine (Debian, Python 3.11):
#   virtual environment (.venv at the repository root) with the pinned wheels of requirements.lock,
#   the CMake path fix of ENV.md, colcon build of ros_ws/. Re-running with nothing changed takes a second or two.
# Afterwards:  . ros_ws/env.sh
set -eo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
WS="$ROOT/ros_ws"
VENV="${EXO_VENV:-$ROOT/.venv}"
PY="${EXO_PYTHON:-python3.11}"
command -v "$PY" >/dev/null 2>&1 || PY=python3
say() { echo "[setup] $*"; }

# one set-up at a time (parallel shells or test sessions share the venv and the build folders)
mkdir -p "$WS/log"
exec 9>"$WS/log/.setup.lock"
flock 9

# 1. virtual environment with the locked wheels (re-installed only when the lock changes)
lock_hash=$(sha256sum "$WS/requirements.lock" | cut -c1-16)
if [ ! -x "$VENV/bin/python" ]; then
  ver=$("$PY" -c 'import sys; print("%d.%d" % sys.version_info[:2])')
  [ "$ver" = "3.11" ] || { echo "[setup] error: ROS 2 Jazzy wheels need Python 3.11, found $PY = $ver" >&2; exit 1; }
  say "creating virtual environment $VENV"
  "$PY" -m venv "$VENV"
fi
if [ "$(cat "$VENV/.exo-lock" 2>/dev/null)" != "$lock_hash" ]; then
  say "installing pinned wheels (first time ~2 min, ~400 MB)"
  "$VENV/bin/python" -m pip install -q --disable-pip-version-check -r "$WS/requirements.lock"
  echo "$lock_hash" > "$VENV/.exo-lock"
  rm -f "$VENV/.exo-cmake-fixed"
fi
touch "$VENV/COLCON_IGNORE"   # colcon must never crawl the venv

# 2. the one CMake path fix (ENV.md): wheel builder paths -> this interpreter's paths. Idempotent.
if [ ! -f "$VENV/.exo-cmake-fixed" ]; then
  inc=$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')
  npinc=$("$VENV/bin/python" -c 'import numpy; print(numpy.get_include())')
  files=$(grep -rlF --include='*.cmake' '/opt/python/cp311-cp311' "$VENV/share" 2>/dev/null || true)
  if [ -n "$files" ]; then
    say "fixing wheel CMake paths in $(echo "$files" | wc -l) files"
    echo "$files" | xargs sed -i \
      -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#$npinc#g" \
      -e "s#/opt/python/cp311-cp311/include/python3.11#$inc#g"
  fi
  touch "$VENV/.exo-cmake-fixed"
fi

# 3. colcon build, skipped when no source file changed since the last successful build
src_hash=$(cd "$ROOT" && find exo_msgs exo_estimation exo_control exo_fes exo_hw_can exo_sim config ros_ws/src/exo_tools \
  -type f \( -name '*.py' -o -name '*.msg' -o -name '*.xml' -o -name '*.txt' -o -name '*.cfg' -o -name '*.yaml' \
  -o -name '*.urdf' -o -name '*.eds' -o -name '*.dcf' -o -path '*/resource/*' \) -not -path '*/__pycache__/*' \
  -not -path '*/test/*' -print0 | sort -z | xargs -0 sha256sum | sha256sum | cut -c1-16)
if [ "$(cat "$WS/install/.exo-src" 2>/dev/null)" != "$src_hash" ] || [ "${EXO_FORCE_BUILD:-0}" = 1 ]; then
  say "colcon build (ros_ws/)"
  (
    cd "$WS"
    export PATH="$VENV/bin:$PATH" VIRTUAL_ENV="$VENV"
    export AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV"
    export PYTHONWARNINGS=ignore
    colcon --log-base log build --base-paths src --build-base build --install-base install \
      --event-handlers console_cohesion- status- summary+ \
      --cmake-args -DBUILD_TESTING=OFF -DPython3_EXECUTABLE="$VENV/bin/python" >"$WS/log/last_build.txt" 2>&1 \
      || { mkdir -p "$WS/log"; tail -50 "$WS/log/last_build.txt" >&2; echo "[setup] colcon build failed (full log: ros_ws/log/last_build.txt)" >&2; exit 1; }
  )
  echo "$src_hash" > "$WS/install/.exo-src"
else
  say "workspace up to date"
fi
