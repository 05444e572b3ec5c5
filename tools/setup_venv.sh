#!/usr/bin/env bash
# Builds .venv from nothing: ROS 2 Jazzy wheels, the interface package, this package.
#
# Each step is named; on failure the step is reported and the venv is moved aside
# to .venv.broken, so a half-built venv never looks ready. The stamp file
# .venv/.setup-complete is written last; `make setup` is a no-op while it is newer
# than every input.
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/.." && pwd)"
VENV="$ROOT/.venv"
BUILD="$ROOT/build/msg_defs"
STAMP="$VENV/.setup-complete"
PYTHON="${PYTHON:-python3}"
STEP="start"

fail() {
  echo "make setup: FAILED at step '$STEP' (see the output above)." >&2
  rm -f "$STAMP"
  rm -rf "$VENV.broken"
  [ -d "$VENV" ] && mv "$VENV" "$VENV.broken" && echo "make setup: moved the unfinished venv to .venv.broken" >&2
  exit 1
}
trap fail ERR

step() { STEP="$1"; echo "==> [setup] $1"; }

step "check python (3.11 needed by the ROS 2 Jazzy wheels)"
"$PYTHON" -c 'import sys; assert sys.version_info[:2] == (3, 11), sys.version' || {
  echo "make setup: $PYTHON is not Python 3.11, which the ROS 2 Jazzy wheels need;" \
       "install one and run: make setup PYTHON=python3.11" >&2
  false
}
command -v cmake >/dev/null
command -v c++ >/dev/null

if [ ! -x "$VENV/bin/python" ]; then
  step "create virtualenv .venv"
  "$PYTHON" -m venv "$VENV"
fi
PIP=("$VENV/bin/python" -m pip --disable-pip-version-check)

# pip warns once per package about unreachable local index folders; those lines say nothing.
quiet_pip() { "${PIP[@]}" "$@" 2>&1 | { grep -v 'is ignored: it is neither a file nor a directory' || true; }; }

step "install pinned ROS 2 Jazzy wheels and Python dependencies"
quiet_pip install --quiet -r "$ROOT/requirements.txt" -c "$ROOT/constraints.txt"

step "fix build-machine paths in the wheels' CMake exports"
"$VENV/bin/python" "$ROOT/tools/fix_wheel_cmake_paths.py" "$VENV"

export AMENT_PREFIX_PATH="$VENV" CMAKE_PREFIX_PATH="$VENV" PATH="$VENV/bin:$PATH"

# One ament_cmake interface package: configure, build, install into the venv.
build_interfaces() {
  local source="$1" build="$2"
  mkdir -p "$build"
  cmake -S "$source" -B "$build" -DCMAKE_INSTALL_PREFIX="$VENV" \
    -DPython3_EXECUTABLE="$VENV/bin/python" -DBUILD_TESTING=OFF -DCMAKE_BUILD_TYPE=Release \
    --log-level=WARNING > "$build/configure.log" 2>&1 || { cat "$build/configure.log"; false; }
  cmake --build "$build" -j "$(nproc)" > "$build/build.log" 2>&1 || { tail -50 "$build/build.log"; false; }
  cmake --install "$build" > "$build/install.log" 2>&1 || { tail -50 "$build/install.log"; false; }
}

step "build tf2_msgs (TFMessage) into the venv: the PyPI Jazzy wheels lack it"
build_interfaces "$ROOT/tools/venv_msgs/tf2_msgs" "$ROOT/build/tf2_msgs"

step "build the interface package msg_defs/ (interaction_segmenter_msgs) with CMake"
build_interfaces "$ROOT/msg_defs" "$BUILD"

step "install interaction_segmenter (editable)"
quiet_pip install --quiet --no-deps --no-build-isolation -e "$ROOT"

step "check the installed command and messages"
env -u AMENT_PREFIX_PATH -u CMAKE_PREFIX_PATH "$VENV/bin/interaction-segmenter" --help > /dev/null
env -u AMENT_PREFIX_PATH "$VENV/bin/python" -c 'import rclpy, interaction_segmenter_msgs.msg, tf2_msgs.msg'

step "compile the numba loops of analyze once (machine code cached beside the sources)"
warm=$(mktemp -d)
env -u AMENT_PREFIX_PATH "$VENV/bin/interaction-segmenter" analyze --bag "$ROOT/bags/assembly_demo" \
  --out "$warm/out" --no-plots --no-mcap --processes 1 > /dev/null 2> "$warm/log" \
  || { cat "$warm/log"; rm -rf "$warm"; false; }
rm -rf "$warm"

touch "$STAMP"
trap - ERR
echo "==> [setup] done: $(du -sh "$VENV" | cut -f1) in .venv"
