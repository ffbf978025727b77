#!/usr/bin/env bash
# Installs ONNX Runtime for the `ort` feature of perception (dynamic loading) from the PyPI wheel and prints
# the absolute path of the shared library, for ORT_DYLIB_PATH:
#
#   export ORT_DYLIB_PATH="$(bash tools/ort/install.sh)"
#   cargo test --release -p perception --features ort --test segmentation_ort
#
# The wheel (onnxruntime==1.32.0, ~17 MB) goes into a virtual environment at $ORT_VENV (default
# target/ort-venv); rerunning reuses it. Needs python3 with venv and access to PyPI.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
venv="${ORT_VENV:-$root/target/ort-venv}"
version="1.32.0"
if [ ! -x "$venv/bin/python" ]; then
  python3 -m venv "$venv" >&2
fi
if ! "$venv/bin/python" -c "import onnxruntime, sys; sys.exit(onnxruntime.__version__ != '$version')" 2>/dev/null; then
  "$venv/bin/pip" install --quiet "onnxruntime==$version" >&2
fi
lib="$("$venv/bin/python" - <<PY
import glob, os, onnxruntime
d = os.path.join(os.path.dirname(onnxruntime.__file__), "capi")
libs = sorted(glob.glob(os.path.join(d, "libonnxruntime.so.*")))
print(os.path.abspath(libs[0]) if libs else "")
PY
)"
if [ -z "$lib" ]; then
  echo "tools/ort/install.sh: no libonnxruntime.so.* in the onnxruntime wheel under $venv" >&2
  exit 1
fi
echo "$lib"
