#!/usr/bin/env bash
# Copyright 2026 softfinger_ros developers
# SPDX-License-Identifier: Apache-2.0
# build_msgs.sh VENV: builds the interface package softfinger_msgs/ (ament_cmake,
# rosidl_generate_interfaces) with colcon from the ROS 2 Jazzy wheels of VENV and installs it
# into VENV itself (lib/, lib/python3.11/site-packages/, share/), next to the wheels' interfaces,
# so that every console script of VENV imports it without further environment. Called by
# setup_env.sh. tf2_msgs is not a wheel: the one message solver_node publishes on /tf,
# tf2_msgs/msg/TFMessage, is built beside it from its wire contract (one field,
# geometry_msgs/TransformStamped[] transforms: the type name and RIHS01 hash of the real package),
# from sources this script writes into VENV's work folder, never a package of the repository
# (on the apt path the system's tf2_msgs is used, package.xml). Skips the build when
# VENV/.softfinger_msgs.sha256 matches the sources, the requirements and this recipe; checks the
# install every time (the generated Python type support loads). Needs cmake (>= 3.8), a C/C++
# compiler and the Python headers. Prints nothing when up to date; one line on success after a
# build; one line 'build_msgs.sh: error: ...' on failure (exit 1).
set -uo pipefail
RECIPE=2
PROG=build_msgs.sh
die() { echo "$PROG: error: $*" >&2; exit 1; }
[ $# -eq 1 ] || die "usage: $PROG VENV"
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
SRC="$ROOT/softfinger_msgs"
VENV="$(cd "$1" 2>/dev/null && pwd)" || die "no venv $1"
PY="$VENV/bin/python"
[ -x "$PY" ] || die "$VENV is not a venv (no bin/python)"
WORK="$VENV/.softfinger_msgs"
LOG="$WORK/build.log"
STAMP="$VENV/.softfinger_msgs.sha256"
TF2="$WORK/tf2_msgs"       # the generated tf2_msgs sources (TFMessage only)
mkdir -p "$WORK" || die "cannot create $WORK"

# tf2_msgs/msg/TFMessage as geometry2's tf2_msgs (Jazzy) declares it; the type hash covers the
# fields and the types they name, not comments, so these sources give the real package's hash
write_tf2_msgs() {
  rm -rf "$TF2" && mkdir -p "$TF2/msg" || return 1
  printf '%s\n' 'geometry_msgs/TransformStamped[] transforms' > "$TF2/msg/TFMessage.msg"
  cat > "$TF2/package.xml" <<'XML'
<?xml version="1.0"?>
<package format="3">
  <name>tf2_msgs</name>
  <version>0.36.4</version>
  <description>tf2_msgs/msg/TFMessage only, for a venv without ROS (softfinger_ros)</description>
  <maintainer email="dev@softfinger.invalid">softfinger_ros developers</maintainer>
  <license>BSD</license>
  <buildtool_depend>ament_cmake</buildtool_depend>
  <buildtool_depend>rosidl_default_generators</buildtool_depend>
  <depend>builtin_interfaces</depend>
  <depend>geometry_msgs</depend>
  <exec_depend>rosidl_default_runtime</exec_depend>
  <member_of_group>rosidl_interface_packages</member_of_group>
  <export><build_type>ament_cmake</build_type></export>
</package>
XML
  cat > "$TF2/CMakeLists.txt" <<'CMAKE'
cmake_minimum_required(VERSION 3.8)
project(tf2_msgs)
find_package(ament_cmake REQUIRED)
find_package(rosidl_default_generators REQUIRED)
find_package(builtin_interfaces REQUIRED)
find_package(geometry_msgs REQUIRED)
rosidl_generate_interfaces(${PROJECT_NAME} "msg/TFMessage.msg"
  DEPENDENCIES builtin_interfaces geometry_msgs)
ament_export_dependencies(rosidl_default_runtime)
ament_package()
CMAKE
}

# Nothing from a sourced ROS install or another workspace: only the wheels of VENV.
clean_env() {
  env -u PYTHONPATH -u CMAKE_PREFIX_PATH -u COLCON_PREFIX_PATH -u AMENT_CURRENT_PREFIX \
      -u ROS_DISTRO -u ROS_VERSION -u _ROS_WHEELS_BOOTSTRAP_COMPLETE -u LD_LIBRARY_PATH \
      PATH="$VENV/bin:$PATH" AMENT_PREFIX_PATH="$VENV" "$@"
}

check() {      # the generated messages import and their C type support loads, as rclpy needs
  clean_env "$PY" -c '
from rclpy.type_support import check_for_type_support
from softfinger_msgs.action import Manipulate
from softfinger_msgs.msg import GraspState, GripperModel
from tf2_msgs.msg import TFMessage
check_for_type_support(Manipulate)
check_for_type_support(GraspState)
check_for_type_support(GripperModel)
check_for_type_support(TFMessage)
TFMessage(transforms=[])
GraspState(status=GraspState.STATUS_OK)
GripperModel(right_sign=GripperModel.SIGN_CLOSES)
Manipulate.Goal(yaw=float("nan"), normal_force=1.0, frame_id="")' 2>&1 | tail -1
  return "${PIPESTATUS[0]}"
}

want="$( {
  echo "recipe $RECIPE $("$PY" -c 'import sys; print(sys.version)')"
  sha256sum "$ROOT/requirements.txt" "${BASH_SOURCE[0]}" | cut -d' ' -f1
  (cd "$SRC" && find . -type f | LC_ALL=C sort | xargs sha256sum)
} | sha256sum | cut -d' ' -f1)"

exec 9>"$WORK/lock"
flock -w 1800 9 || die "another build holds $WORK/lock"
if [ "$(cat "$STAMP" 2>/dev/null)" = "$want" ]; then
  out="$(check)" && exit 0
  echo "$PROG: the installed softfinger_msgs does not load ($out): rebuilding" >&2
fi

for tool in cmake cc c++; do
  command -v "$tool" >/dev/null 2>&1 \
    || die "building softfinger_msgs needs cmake and a C/C++ compiler: no '$tool' on PATH"
done
rm -f "$STAMP"

# The rosidl_generator_py wheels' CMake exports name the wheel builder's Python and numpy
# include directories (/opt/python/cp311-cp311/...): point them at this venv's.
fixed="$(clean_env "$PY" - "$VENV" 2>&1 <<'EOF'
import glob, os, re, sys, sysconfig
import numpy
prefix = sys.argv[1]
py_inc = sysconfig.get_paths()['include']
if not os.path.isfile(os.path.join(py_inc, 'Python.h')):
    sys.exit(f'no Python.h in {py_inc}: install the headers of {sys.executable} (python3.11-dev)')
line = re.compile(r'^(\s*INTERFACE_INCLUDE_DIRECTORIES\s+")([^"]*)(")', re.M)


def fix(entry):
    if re.search(r'/include/python3\.\d+$', entry):
        return py_inc
    if re.search(r'/numpy/(_core|core)/include$', entry):
        return numpy.get_include()
    return entry


for path in glob.glob(os.path.join(prefix, 'share', '*', 'cmake',
                                   'export_*__rosidl_generator_pyExport.cmake')):
    text = open(path).read()
    new = line.sub(lambda m: m.group(1) + ';'.join(map(fix, m.group(2).split(';'))) + m.group(3),
                   text)
    if new != text:
        open(path, 'w').write(new)
EOF
)" || die "cannot adapt the wheels' CMake exports: $fixed"

write_tf2_msgs || die "cannot write the tf2_msgs sources into $TF2"
echo "[setup] building softfinger_msgs and tf2_msgs/msg/TFMessage into $VENV (about a minute;" \
     "log $LOG)" >&2
t0=$(date +%s)
( cd "$WORK" && clean_env CMAKE_BUILD_PARALLEL_LEVEL="${BUILD_MSGS_JOBS:-2}" \
    "$VENV/bin/colcon" --log-base "$WORK/log" build --base-paths "$SRC" "$TF2" \
      --build-base "$WORK/build" --install-base "$VENV" --merge-install \
      --event-handlers console_cohesion+ summary+ \
      --cmake-args -DBUILD_TESTING=OFF -DCMAKE_BUILD_TYPE=Release \
                   -DPython3_EXECUTABLE="$VENV/bin/python3" ) >"$LOG" 2>&1 || {
  line="$(grep -m1 -E 'CMake Error|error:|Error:|No module named|Failed' "$LOG" | sed 's/^ *//' \
          | cut -c1-200)"
  die "colcon build of softfinger_msgs or tf2_msgs failed: ${line:-see the log}; see $LOG"
}
out="$(check)" || die "softfinger_msgs was built but does not load: $out; see $LOG"
echo "$want" > "$STAMP"
echo "[setup] softfinger_msgs and tf2_msgs built in $(( $(date +%s) - t0 )) s" >&2
