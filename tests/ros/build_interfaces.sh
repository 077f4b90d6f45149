#!/usr/bin/env bash
# Builds ROS 2 interface packages from their .msg/.action files into a venv that has the
# rclpy wheels and the generator wheels (tests/ros/requirements-build.txt), with no ROS
# installation: usage build_interfaces.sh VENV PACKAGE_DIR... (each a CMakeLists.txt and
# package.xml). The generator wheels' CMake files name the Python and numpy of the machine
# the wheels were built on; they are pointed at the venv's own first.
set -euo pipefail
venv="$(cd "$1" && pwd)"; shift
py="$venv/bin/python"
include="$("$py" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')"
numpy_include="$("$py" -c 'import numpy; print(numpy.get_include())')"
{ grep -rl --include="*.cmake" cp311-cp311 "$venv/share" || true; } | while read -r f; do
  "$py" - "$f" "$include" "$numpy_include" <<'PY'
import re, sys
path, include, numpy_include = sys.argv[1:]
text = open(path).read()
# Any folder of another machine's Python headers or numpy headers: the venv's own.
text = re.sub(r'/[^";\s]*/include/python3\.11[^";\s]*', include, text)
text = re.sub(r'/[^";\s]*numpy/_core/include', numpy_include, text)
text = re.sub(r'/[^";\s]*numpy/core/include', numpy_include, text)
open(path, "w").write(text)
PY
done
export PATH="$venv/bin:$PATH"
for package in "$@"; do
  name="$(basename "$package")"
  build="$venv/build-$name"
  rm -rf "$build"
  cmake -S "$package" -B "$build" -DCMAKE_PREFIX_PATH="$venv" -DCMAKE_INSTALL_PREFIX="$venv" \
    -DPython3_EXECUTABLE="$py" -DBUILD_TESTING=OFF > "$build.log" 2>&1 \
    || { tail -30 "$build.log"; exit 1; }
  make -C "$build" -j2 install >> "$build.log" 2>&1 || { tail -30 "$build.log"; exit 1; }
done
