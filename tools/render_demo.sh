#!/usr/bin/env bash
# Records the demo without a display: Xvfb + Godot's Movie Maker with the opengl3 (Mesa
# software) renderer. Writes a video, a screenshot and a contact sheet of the video (twelve
# frames) and prints their paths.
#
#   tools/render_demo.sh [OUT_DIR] [SECONDS] [SCENE] [MODE]      (DEMO_ARGS="--opt=..." adds options)
#
# The main scene is recorded in MODE (default watch: AI against AI, no menu; spar: the scripted
# player of --autoplay drives the blue puppet); the screenshot is the middle frame. SCENE picks another scene (e.g. res://scenes/arena_preview.tscn).
# With a DISPLAY set (a desktop), the same command records on that display instead.
set -euo pipefail
TOP="$(cd "$(dirname "$0")/.." && pwd)"
OUT="$(mkdir -p "${1:-$TOP/out}" && cd "${1:-$TOP/out}" && pwd)"
SECONDS_LONG="${2:-10}"
SCENE="${3:-}"
MODE="${4:-watch}"
EXTRA=()
[ "$MODE" = spar ] && EXTRA=(--autoplay)
# DEMO_ARGS: more of main.gd's options, e.g. DEMO_ARGS=--player-drive=tracked
read -r -a MORE <<< "${DEMO_ARGS:-}"
EXTRA+=("${MORE[@]}")
source "$TOP/tools/godot_env.sh"

XVFB_PID=""
if [ -z "${DISPLAY:-}" ]; then
  command -v Xvfb >/dev/null || { echo "Xvfb missing: run tools/setup.sh --pictures" >&2; exit 1; }
  for n in 99 98 97 96 95; do [ -e "/tmp/.X$n-lock" ] || { DISPLAY_NUM=$n; break; }; done
  Xvfb ":$DISPLAY_NUM" -screen 0 1280x720x24 +extension GLX -nolisten tcp >/dev/null 2>&1 &
  XVFB_PID=$!
  trap '[ -n "$XVFB_PID" ] && kill $XVFB_PID 2>/dev/null || true' EXIT
  export DISPLAY=":$DISPLAY_NUM"
  sleep 1
fi

frames=$((SECONDS_LONG * 30))
echo "[demo] recording ${SECONDS_LONG} s (${frames} frames) with $GODOT_BIN on $DISPLAY" >&2
t0=$(date +%s)
timeout $((SECONDS_LONG * 20 + 60)) "$GODOT_BIN" --path "$TOP/demo_project" --rendering-driver opengl3 --audio-driver Dummy \
  --write-movie "$OUT/demo.avi" --fixed-fps 30 --quit-after "$frames" ${SCENE:+"$SCENE"} \
  -- --mode="$MODE" "${EXTRA[@]}" --screenshot="$OUT/demo.png" --screenshot-frame=$((frames / 2)) > "$OUT/demo.log" 2>&1 || {
  echo "[demo] Godot failed; the last lines of $OUT/demo.log:" >&2; tail -20 "$OUT/demo.log" >&2; exit 1; }
grep -E "ERROR|SCRIPT ERROR" "$OUT/demo.log" >&2 || true
[ -s "$OUT/demo.avi" ] && [ -s "$OUT/demo.png" ] || { echo "[demo] no video or screenshot was written (see $OUT/demo.log)" >&2; exit 1; }
echo "[demo] recorded in $(( $(date +%s) - t0 )) s"
echo "video: $OUT/demo.avi"
echo "screenshot: $OUT/demo.png"
# twelve frames of the video side by side, to see the bout at a glance
if [ -x "$TOP/.venv/bin/python" ]; then
  "$TOP/.venv/bin/python" "$TOP/tools/avi_sheet.py" "$OUT/demo.avi" "$OUT/demo_sheet.png" --frames 12 --width 360
fi
