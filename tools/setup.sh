#!/usr/bin/env bash
# Sets up everything the project needs, idempotently; a second run reuses what is there.
#
#   tools/setup.sh [--pictures]
#
#   .venv/                  Python environment (requirements.txt, pinned) + the `aip` package
#   .deps/mujoco/           MuJoCo C library and headers (from the mujoco-core wheel)
#   .deps/onnxruntime/      libonnxruntime.so.1 (onnxruntime wheel) + C API headers (Debian)
#   .deps/godot/            the Godot binary in use, extension_api.json, gdextension_interface.h
#   ~/.cache/aip/           downloads (wheels/, Debian packages, the gathered Godot); warp/ holds
#                           the kernels MuJoCo Warp compiles at its first use (aip.warp_env)
#
# --pictures also installs Xvfb (Debian) for screenshots and videos without a display.
set -euo pipefail
cd "$(dirname "$0")/.."
TOP=$PWD
CACHE="${AIP_CACHE:-$HOME/.cache/aip}"
DEPS="$TOP/.deps"
PY=python3
say() { echo "[setup] $*" >&2; }
die() { echo "[setup] ERROR: $*" >&2; exit 1; }
mkdir -p "$CACHE" "$DEPS"

apt_install() {  # apt_install PKG... : installs Debian packages that are missing
  local missing=()
  for p in "$@"; do dpkg -s "$p" >/dev/null 2>&1 || missing+=("$p"); done
  [ ${#missing[@]} -eq 0 ] && return 0
  say "installing Debian packages: ${missing[*]}"
  if [ ! -f "$CACHE/.apt-updated" ] || [ -n "$(find "$CACHE/.apt-updated" -mmin +720)" ]; then
    apt-get update -q >&2 && touch "$CACHE/.apt-updated"
  fi
  DEBIAN_FRONTEND=noninteractive apt-get install -y -q --no-install-recommends "${missing[@]}" >&2 \
    || die "apt-get install ${missing[*]} failed"
}

# --- system packages -----------------------------------------------------------------------
apt_install patchelf libgtest-dev g++ zstd
# Pictures: Xvfb and Debian 12's Mesa (llvmpipe) for the opengl3 renderer.
if [ "${1:-}" = "--pictures" ]; then apt_install xvfb xauth libgl1 libglx-mesa0 libgl1-mesa-dri libegl-mesa0; fi

# --- Python environment --------------------------------------------------------------------
req_hash=$(cat requirements.txt pyproject.toml | sha256sum | cut -c1-16)
if [ ! -x .venv/bin/python ] || [ "$(cat .venv/.aip-requirements 2>/dev/null)" != "$req_hash" ]; then
  # Wheels are kept in the cache (the registry's responses are not cached by pip itself), so a
  # fresh clone installs from disk: torch alone is about 3 GB the first time.
  WHEELS="$CACHE/wheels"
  mkdir -p "$WHEELS"
  say "creating .venv from requirements.txt (wheels cached in $WHEELS)"
  [ -x .venv/bin/python ] || "$PY" -m venv .venv || die "python3 -m venv failed"
  t0=$SECONDS
  if ! .venv/bin/pip install -q --no-index --find-links "$WHEELS" -r requirements.txt >/dev/null 2>&1; then
    say "downloading the pinned wheels into $WHEELS"
    .venv/bin/pip download -q -d "$WHEELS" -r requirements.txt >&2 || die "pip download -r requirements.txt failed"
    .venv/bin/pip install -q --no-index --find-links "$WHEELS" -r requirements.txt >&2 \
      || die "pip install -r requirements.txt (from $WHEELS) failed"
  fi
  .venv/bin/pip install -q --no-deps -e . >&2 || die "pip install -e . failed"
  echo "$req_hash" > .venv/.aip-requirements
  say "Python environment ready in $((SECONDS - t0)) s ($(du -sh .venv | cut -f1))"
else
  say "cached: .venv ($req_hash)"
fi
SITE=$(.venv/bin/python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')

# --- MuJoCo C library and headers (from the installed mujoco-core wheel) -------------------
if [ ! -f "$DEPS/mujoco/lib/libmujoco.so.4.0.1" ]; then
  [ -f "$SITE/mujoco/libmujoco.so.4.0.1" ] || die "libmujoco.so.4.0.1 not found in $SITE/mujoco (mujoco-core==4.0.1 wheel)"
  rm -rf "$DEPS/mujoco"; mkdir -p "$DEPS/mujoco/lib"
  cp "$SITE/mujoco/libmujoco.so.4.0.1" "$DEPS/mujoco/lib/"
  cp -r "$SITE/mujoco/include" "$DEPS/mujoco/include"
  say "MuJoCo 4.0.1 C library and headers -> .deps/mujoco"
fi

# --- ONNX Runtime: library from the wheel, headers from Debian's libonnxruntime-dev --------
ORT_DEB_DIR="$CACHE/debs"
if [ ! -f "$DEPS/onnxruntime/lib/libonnxruntime.so.1" ] || [ ! -f "$DEPS/onnxruntime/include/onnxruntime_c_api.h" ]; then
  lib=$(ls "$SITE"/onnxruntime/capi/libonnxruntime.so.1.* 2>/dev/null | head -1)
  [ -n "$lib" ] || die "libonnxruntime.so.1.* not found in the onnxruntime wheel at $SITE/onnxruntime/capi"
  rm -rf "$DEPS/onnxruntime"; mkdir -p "$DEPS/onnxruntime/lib" "$DEPS/onnxruntime/include" "$ORT_DEB_DIR"
  cp "$lib" "$DEPS/onnxruntime/lib/libonnxruntime.so.1"
  deb=$(ls "$ORT_DEB_DIR"/libonnxruntime-dev_*.deb 2>/dev/null | head -1 || true)
  if [ -z "$deb" ]; then
    say "downloading ONNX Runtime headers (Debian sid libonnxruntime-dev) into $ORT_DEB_DIR"
    A="$CACHE/apt-sid"; mkdir -p "$A/lists/partial" "$A/cache/archives/partial"
    echo "deb http://deb.debian.org/debian sid main" > "$A/sources.list"; : > "$A/status"
    O=(-o Dir::Etc::SourceList="$A/sources.list" -o Dir::Etc::SourceParts=/dev/null
       -o Dir::State::Lists="$A/lists" -o Dir::State::status="$A/status" -o Dir::Cache="$A/cache"
       -o Debug::NoLocking=1)
    apt-get "${O[@]}" update -q >&2 || die "apt-get update (sid) failed"
    (cd "$ORT_DEB_DIR" && apt-get "${O[@]}" download libonnxruntime-dev >&2) || die "apt-get download libonnxruntime-dev failed"
    deb=$(ls "$ORT_DEB_DIR"/libonnxruntime-dev_*.deb | head -1)
  fi
  tmp=$(mktemp -d); dpkg-deb -x "$deb" "$tmp"
  cp "$tmp"/usr/include/onnxruntime/onnxruntime_c_api.h "$tmp"/usr/include/onnxruntime/onnxruntime_float16.h \
     "$tmp"/usr/include/onnxruntime/onnxruntime_ep_c_api.h "$DEPS/onnxruntime/include/" 2>/dev/null \
     || cp "$tmp"/usr/include/onnxruntime/*.h "$DEPS/onnxruntime/include/"
  rm -rf "$tmp"
  say "ONNX Runtime $(basename "$lib" | sed 's/libonnxruntime.so.//') library + $(basename "$deb") headers -> .deps/onnxruntime"
fi

# --- Godot: $GODOT or Debian sid's godot gathered into the cache ---------------------------
GODOT_BIN=$(tools/setup_godot.sh) || die "no runnable Godot (see above)"
mkdir -p "$DEPS/godot"
if [ "$(cat "$DEPS/godot/godot_path" 2>/dev/null)" != "$GODOT_BIN" ] || [ ! -f "$DEPS/godot/extension_api.json" ]; then
  say "dumping extension_api.json and gdextension_interface.h from $GODOT_BIN"
  home=$(mktemp -d)
  (cd "$DEPS/godot" && HOME="$home" XDG_CONFIG_HOME="$home" XDG_DATA_HOME="$home" XDG_CACHE_HOME="$home" \
    timeout 120 "$GODOT_BIN" --headless --dump-extension-api --dump-gdextension-interface >/dev/null 2>&1) \
    || die "godot --dump-extension-api failed"
  rm -rf "$home"
  [ -s "$DEPS/godot/gdextension_interface.h" ] || die "godot did not write gdextension_interface.h"
  echo "$GODOT_BIN" > "$DEPS/godot/godot_path"
fi
say "ready: python .venv, mujoco + onnxruntime in .deps, godot $GODOT_BIN"
