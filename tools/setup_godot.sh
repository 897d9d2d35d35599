#!/usr/bin/env bash
# Gathers Debian sid's Godot 4.6 and its whole dependency closure into a private root under
# the cache, then makes a patched copy of the binary whose interpreter and rpath point into that
# root (so OS.get_executable_path() is the binary itself, not a loader).
#
#   tools/setup_godot.sh            prints the path of a runnable godot on its last line
#
# If GODOT names an existing Godot 4.5+ binary, that one is used instead and nothing is fetched.
set -euo pipefail

CACHE="${AIP_CACHE:-$HOME/.cache/aip}"
ROOT="$CACHE/godot-sid/root"
APTDIR="$CACHE/godot-sid/apt"
WRAP="$CACHE/godot-sid/bin/godot"
say() { echo "[setup:godot] $*" >&2; }
die() { echo "[setup:godot] ERROR: $*" >&2; exit 1; }

if [ -n "${GODOT:-}" ]; then
  [ -x "$GODOT" ] || die "GODOT=$GODOT is not an executable file"
  ver=$("$GODOT" --headless --version 2>/dev/null | head -1 || true)
  case "$ver" in
    4.[5-9]*|4.[1-9][0-9]*|[5-9].*) say "using GODOT=$GODOT ($ver)"; echo "$GODOT"; exit 0 ;;
    *) die "GODOT=$GODOT reports version '$ver'; Godot 4.5 or newer is needed" ;;
  esac
fi

if [ -x "$WRAP" ] && "$WRAP" --headless --version >/dev/null 2>&1; then
  say "cached: $WRAP ($("$WRAP" --headless --version 2>/dev/null | head -1))"
  echo "$WRAP"; exit 0
fi

command -v patchelf >/dev/null || { say "installing patchelf from Debian"; apt-get install -y -q patchelf >&2 || die "could not install patchelf"; }

say "downloading godot and its dependency closure from Debian sid into $APTDIR"
mkdir -p "$APTDIR/lists/partial" "$APTDIR/archives/partial" "$APTDIR/etc" "$ROOT"
echo "deb http://deb.debian.org/debian sid main" > "$APTDIR/etc/sources.list"
: > "$APTDIR/status"
APT_OPTS=(-o Dir::Etc::SourceList="$APTDIR/etc/sources.list" -o Dir::Etc::SourceParts=/dev/null
  -o Dir::State::Lists="$APTDIR/lists" -o Dir::State::status="$APTDIR/status"
  -o Dir::Cache::Archives="$APTDIR/archives" -o Dir::Cache="$APTDIR/cache"
  -o APT::Architecture=amd64 -o APT::Install-Recommends=false -o Debug::NoLocking=1)
mkdir -p "$APTDIR/cache"
apt-get "${APT_OPTS[@]}" update -q >&2 || die "apt-get update for sid failed (is deb.debian.org reachable?)"
apt-get "${APT_OPTS[@]}" install -y -q --download-only godot >&2 \
  || die "apt-get could not download godot from sid"
n=$(ls "$APTDIR"/archives/*.deb | wc -l)
size=$(du -sh "$APTDIR/archives" | cut -f1)
say "downloaded $n packages ($size); extracting into $ROOT"
for deb in "$APTDIR"/archives/*.deb; do dpkg-deb -x "$deb" "$ROOT"; done

REAL="$ROOT/usr/bin/godot"
[ -f "$REAL" ] || REAL=$(ls "$ROOT"/usr/lib/godot*/godot* 2>/dev/null | head -1)
[ -f "$REAL" ] || die "no godot binary found in the extracted packages"
LIBDIRS="$ROOT/lib/x86_64-linux-gnu:$ROOT/usr/lib/x86_64-linux-gnu:$ROOT/usr/lib/x86_64-linux-gnu/pulseaudio"
mkdir -p "$(dirname "$WRAP")"
cp -f "$REAL" "$WRAP"
patchelf --set-interpreter "$ROOT/usr/lib/x86_64-linux-gnu/ld-linux-x86-64.so.2" --force-rpath --set-rpath "$LIBDIRS" "$WRAP"
# libpulse's own RUNPATH would hide libpulsecommon: give it ours.
for f in "$ROOT"/usr/lib/x86_64-linux-gnu/libpulse.so.0*; do
  [ -f "$f" ] && [ ! -L "$f" ] && patchelf --force-rpath --set-rpath "$LIBDIRS" "$f"
done
# Mesa drivers are found through this variable at run time.
"$WRAP" --headless --version >/dev/null 2>&1 || die "the gathered godot does not run: try '$WRAP --headless --version'"
say "ready: $WRAP ($("$WRAP" --headless --version | head -1))"
echo "$WRAP"
