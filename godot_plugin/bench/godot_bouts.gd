# The demo's bouts as a person sees them, recorded in headless Godot for tools/godot_bouts.py: the
# demo's scene (scenes/main.tscn) in MODE with the demo's own options (after `--`, e.g.
# --autoplay), SECONDS of physics ticks; every policy step (every TICKS_PER_STEP ticks) a line of
# the round's phase and the arena's qpos, and the arena's events as they come:
#   q <tick> <bout phase> <qpos ...>      fell <tick> <fighter>      hit <tick> <attacker>
#   reset <tick>
# Run as: AIP_BOUTS_OUT=FILE AIP_BOUTS_SECONDS=S AIP_BOUTS_MODE=spar \
#   godot --headless --fixed-fps 60 --script res://godot_bouts.gd -- [demo options]
extends SceneTree

const TICKS_PER_STEP := 2  # 60 physics ticks a second, the policies' 30 steps

var main: Node3D
var arena: AIPArena
var out: FileAccess
var ticks := 0
var last_tick := 0


func _initialize() -> void:
	var path := OS.get_environment("AIP_BOUTS_OUT")
	out = FileAccess.open(path, FileAccess.WRITE)
	if out == null:
		push_error("godot_bouts: cannot write AIP_BOUTS_OUT=%s" % path)
		quit(2)
		return
	var seconds := float(OS.get_environment("AIP_BOUTS_SECONDS"))
	last_tick = roundi(maxf(seconds, 1.0) * 60.0)
	main = (load("res://scenes/main.tscn") as PackedScene).instantiate()
	var mode := OS.get_environment("AIP_BOUTS_MODE")
	main.start_mode = mode if mode != "" else "spar"
	root.add_child(main)
	arena = main.get_node("Arena")
	arena.fighter_fell.connect(func(fighter: String) -> void: out.store_line("fell %d %s" % [ticks, fighter]))
	arena.hit_landed.connect(func(attacker: String, _t: String, _b: String, _s: float) -> void:
		out.store_line("hit %d %s" % [ticks, attacker]))
	arena.bout_reset.connect(func() -> void: out.store_line("reset %d" % ticks))
	out.store_line("aip-godot-bouts 1 %s %d" % [main.start_mode, TICKS_PER_STEP])


func _physics_process(_delta: float) -> bool:
	# This script's tick runs before the scene's: the state read is the previous tick's.
	ticks += 1
	if ticks % TICKS_PER_STEP == 0:
		var q: PackedFloat64Array = arena.get_qpos()
		var words := PackedStringArray(["q", str(ticks), str(main.bout.phase)])
		for v in q:
			words.append("%.6f" % v)
		out.store_line(" ".join(words))
	if ticks >= last_tick:
		out.close()
		quit(0)
		return true
	return false
