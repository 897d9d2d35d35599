# Sourced by the project's scripts: finds the Godot binary chosen by tools/setup.sh and keeps
# Godot's own files (settings, caches) in build/godot-home instead of the user's $HOME.
TOP="${TOP:-$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)}"
if [ -n "${GODOT:-}" ]; then
  GODOT_BIN="$GODOT"
elif [ -f "$TOP/.deps/godot/godot_path" ]; then
  GODOT_BIN="$(cat "$TOP/.deps/godot/godot_path")"
else
  echo "no Godot found: run tools/setup.sh (make setup) first" >&2
  exit 1
fi
GODOT_HOME="$TOP/build/godot-home"
mkdir -p "$GODOT_HOME"
export HOME="$GODOT_HOME" XDG_CONFIG_HOME="$GODOT_HOME/.config" XDG_DATA_HOME="$GODOT_HOME/.local/share" XDG_CACHE_HOME="$GODOT_HOME/.cache"
# The extension loads only once the project's extension list names it.
mkdir -p "$TOP/demo_project/.godot"
echo "res://addons/aip/aip.gdextension" > "$TOP/demo_project/.godot/extension_list.cfg"
