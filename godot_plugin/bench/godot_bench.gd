# The runtime's cost where it is paid: the demo's scene (scenes/main.tscn, watch mode) in headless
# Godot, TICKS physics ticks with both boxers passive (MuJoCo alone), then TICKS with both on the
# controllers the scene gave them (the watch pair's commanders and tracker; a bare arena's
# fighters their policies), as runtime_bench measures the core alone. Run by tools/godot_bench.py (make bench) in a
# copy of the demo project, with --fixed-fps 60 (one physics tick per frame, no waiting):
#   godot --headless --fixed-fps 60 --script res://godot_bench.gd -- TICKS [bare]
# `bare`: an AIPArena with two AIPFighter and nothing else (the addon's minimal scene) instead of
# the demo's scene; its figures are printed as godot_bare_*.
# Per tick it reads the arena's own clocks (AIPArena.get_physics_usec, get_policy_usec: the core's
# tick, MuJoCo and the controllers) and the wall time from one tick to the next (with --fixed-fps
# the frames run back to back: the whole frame, the arena's tick with its mesh and fighter
# transforms and signals, every script, the engine's own work), and prints `name: value`.
extends SceneTree

var ticks := 600
var main: Node3D
var arena: AIPArena
var phase := "warm"
var count := 0
var sums := {}
var last_usec := 0
var prefix := "godot_"
var modes := []  # each fighter's controller as the scene set it up (the demo's watch pair: commanded)


func _initialize() -> void:
	var args := OS.get_cmdline_user_args()
	if args.size() > 0:
		ticks = int(args[0])
	if args.size() > 1 and args[1] == "bare":
		prefix = "godot_bare_"
		arena = AIPArena.new()
		arena.model_path = "res://addons/aip/models/arena.xml"
		for name in ["red", "blue"]:
			var f := AIPFighter.new()
			f.fighter = name
			f.policy_path = "res://policies/%s.onnx" % name
			arena.add_child(f)
		root.add_child(arena)
		return
	main = (load("res://scenes/main.tscn") as PackedScene).instantiate()
	main.start_mode = "watch"
	root.add_child(main)
	arena = main.get_node("Arena")


func fighters() -> Array:
	return arena.get_children().filter(func(c: Node) -> bool: return c is AIPFighter)


func set_mode(mode: int) -> void:
	for f: AIPFighter in fighters():
		f.control_mode = mode
	arena.reset()


func _physics_process(_delta: float) -> bool:
	# This script's tick runs before the scene's: what it reads is the previous tick's.
	count += 1
	if phase == "warm":
		if count == 1:
			# a fighter the scene left passive (the bare arena's) runs its policy in the full phase
			modes = fighters().map(func(f: AIPFighter) -> int:
				return AIPFighter.CONTROL_POLICY if f.get_active_mode() == AIPFighter.CONTROL_PASSIVE else f.get_active_mode())
			set_mode(AIPFighter.CONTROL_PASSIVE)
		if count > 60:
			next("physics")
		return false
	var now := Time.get_ticks_usec()
	add(phase + "_physics", arena.get_physics_usec())
	add(phase + "_policy", arena.get_policy_usec())
	if count > 1:
		add(phase + "_frame", now - last_usec)
	last_usec = now
	if count < ticks:
		return false
	if phase == "physics":
		var all := fighters()
		for i in all.size():  # back to the scene's own controllers
			all[i].control_mode = modes[i]
		arena.reset()
		next("full_warm")
		return false
	if phase == "full_warm":
		next("full")
		return false
	report()
	quit(0)
	return true


func next(p_phase: String) -> void:
	phase = p_phase
	count = 0


func add(key: String, value: float) -> void:
	sums[key] = sums.get(key, 0.0) + value


func report() -> void:
	if sums.get("full_policy", 0.0) <= 0.0:  # a figure of nothing: the controllers never ran
		for f: AIPFighter in fighters():
			printerr("godot_bench: %s ran no controller (mode %d): %s" % [f.fighter, f.get_active_mode(), f.get_last_error()])
		quit(1)
		return
	var fighter: AIPFighter = fighters()[0]
	var hz := float(fighter.get_policy_metadata().get("aip/policy_hz", "30"))
	var calls_per_tick := arena.substeps * arena.get_timestep() * hz * fighters().size()
	var physics: float = sums["physics_physics"] / ticks
	var full: float = (sums["full_physics"] + sums["full_policy"]) / ticks
	print(prefix + "ticks: %d" % ticks)
	print(prefix + "tick_substeps: %d" % arena.substeps)
	print(prefix + "physics_us_per_tick: %.1f" % physics)
	print(prefix + "full_tick_us_per_tick: %.1f" % full)
	print(prefix + "policy_us_per_tick: %.1f" % (sums["full_policy"] / ticks))
	print(prefix + "policy_us_per_call: %.1f" % (sums["full_policy"] / (ticks * calls_per_tick)))
	print(prefix + "full_over_physics: %.2f" % (full / physics))
	print(prefix + "frame_physics_only_us_per_tick: %.1f" % (sums["physics_frame"] / (ticks - 1)))
	print(prefix + "frame_full_us_per_tick: %.1f" % (sums["full_frame"] / (ticks - 1)))
