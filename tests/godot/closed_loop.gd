# The runtime's side of the closed-loop bout (trainer/aip/closed_loop.py): an AIPArena and two
# AIPFighter on the given policies, from the stand keyframe at rest, stepped by hand in game ticks
# of 2 physics steps (the demo's substeps at 60 Hz), every body position written after each policy
# step with the hits and first falls of the step.
#   godot --headless --script res://closed_loop.gd -- POLICY_DIR ARENA_XML SECONDS OUT_FILE
# Prints a DONE line (or FAIL lines) and quits with the number of failures.
extends SceneTree

const TICK_SUBSTEPS := 2

var arena: AIPArena
var tick := 0
var decimation := 4
var events: PackedStringArray = []
var fell := {}


func fighter(name: String, policy: String) -> AIPFighter:
	var f := AIPFighter.new()
	f.fighter = name
	f.policy_path = policy
	f.control_mode = AIPFighter.CONTROL_POLICY
	return f


func _initialize() -> void:
	var args := OS.get_cmdline_user_args()
	arena = AIPArena.new()
	arena.model_path = args[1]
	arena.running = false
	arena.show_geoms = false
	arena.substeps = TICK_SUBSTEPS
	arena.reset_after_fall_s = 0.0
	arena.add_child(fighter("red", args[0].path_join("red.onnx")))
	arena.add_child(fighter("blue", args[0].path_join("blue.onnx")))
	arena.hit_landed.connect(func(attacker: String, _target: String, body: String, _speed: float) -> void:
		events.append("hit %d %s %s" % [_step_of_tick(), attacker, body]))
	arena.fighter_fell.connect(func(f: String) -> void:
		events.append("fall %d %s" % [_step_of_tick(), f]))
	root.add_child(arena)


## The policy step a game tick ends in (ticks counted from 0).
func _step_of_tick() -> int:
	return (tick * TICK_SUBSTEPS) / decimation


func _process(_delta: float) -> bool:
	var args := OS.get_cmdline_user_args()
	var failures := 0
	for c in arena.get_children():
		if c is AIPFighter and c.get_active_mode() != AIPFighter.CONTROL_POLICY:
			print("FAIL %s does not run its policy: %s" % [c.fighter, c.get_last_error()])
			failures += 1
	if failures:
		quit(failures)
		return true
	var hz := float(arena.get_children()[0].get_policy_metadata().get("aip/policy_hz", "30"))
	var dt := arena.get_timestep()
	decimation = roundi(1.0 / (dt * hz))
	var steps := roundi(float(args[2]) * hz)
	arena.reset()
	var lines: PackedStringArray = ["aip-bout 1 %d %d" % [steps, arena.get_body_count()]]
	for k in range(steps):
		for t in range(decimation / TICK_SUBSTEPS):
			arena.step(TICK_SUBSTEPS)
			tick += 1
		lines.append("step %d" % k)
		var xpos: PackedFloat64Array = arena.get_body_positions()
		var row: PackedStringArray = []
		for v in xpos:
			row.append("%.12f" % v)
		lines.append(" ".join(row))
		lines.append_array(events)
		events.clear()
	var out := FileAccess.open(args[3], FileAccess.WRITE)
	out.store_string("\n".join(lines) + "\n")
	out.close()
	print("DONE %d policy steps" % steps)
	quit(0)
	return true
