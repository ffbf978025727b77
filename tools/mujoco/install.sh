#!/usr/bin/env bash
# Installs the MuJoCo C library for the `mujoco` feature of sim from the PyPI wheel and prints the absolute
# folder holding `libmujoco.so` (a symlink to the versioned library), for MUJOCO_DYNAMIC_LINK_DIR:
#
#   export MUJOCO_DYNAMIC_LINK_DIR="$(bash tools/mujoco/install.sh)"
#   export LD_LIBRARY_PATH="$MUJOCO_DYNAMIC_LINK_DIR${LD_LIBRARY_PATH:+:$LD_LIBRARY_PATH}"
#   cargo test --release -p sim --features mujoco --test mujoco_crosscheck
#
# The wheel (mujoco==3.17.0, ~26 MB; the version mujoco-rs 7.0.0 checks for at run time) is fetched with
# `pip download` into $MUJOCO_DIR (default target/mujoco) and only its shared library is unpacked; rerunning
# reuses it. Needs python3 with pip and access to PyPI; exits non-zero with a message otherwise.
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)"
dir="${MUJOCO_DIR:-$root/target/mujoco}"
version="3.17.0"
lib_dir="$dir/lib"
so="$lib_dir/libmujoco.so.$version"
if [ ! -f "$so" ]; then
  mkdir -p "$dir/wheel" "$lib_dir"
  if ! python3 -m pip download --quiet --no-deps --only-binary=:all: --dest "$dir/wheel" "mujoco==$version" >&2; then
    echo "tools/mujoco/install.sh: could not download mujoco==$version from PyPI" >&2
    exit 1
  fi
  wheel="$(ls "$dir"/wheel/mujoco-"$version"-*.whl 2>/dev/null | head -n 1)"
  if [ -z "$wheel" ]; then
    echo "tools/mujoco/install.sh: no mujoco-$version wheel in $dir/wheel" >&2
    exit 1
  fi
  # A wheel is a zip; take only the C library out of it.
  python3 - "$wheel" "$so" "$version" <<'PY'
import shutil, sys, zipfile
wheel, dest, version = sys.argv[1:]
with zipfile.ZipFile(wheel) as z:
    names = [n for n in z.namelist() if n.endswith("libmujoco.so." + version)]
    if not names:
        sys.exit(f"tools/mujoco/install.sh: no libmujoco.so.{version} in {wheel}")
    with z.open(names[0]) as src, open(dest + ".part", "wb") as dst:
        shutil.copyfileobj(src, dst)
shutil.move(dest + ".part", dest)
PY
fi
ln -sf "libmujoco.so.$version" "$lib_dir/libmujoco.so"
echo "$lib_dir"
