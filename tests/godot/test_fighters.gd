# Headless test of AIPArena + AIPFighter with policies exported by export/export_onnx.py.
# Run by tests/python/test_export.py:  godot --headless --script res://test_fighters.gd -- EXPORT_DIR ARENA_XML
# Prints PASS/FAIL lines and quits with the number of failures.
extends SceneTree

var failures := 0
var export_dir := ""
var arena_path := ""
var arena: AIPArena
var red: AIPFighter
var blue: AIPFighter
var bad_arena: AIPArena
var hit_arena: AIPArena
var hits: Array = []
var frames := 0
var time_at_start := 0.0


func check(ok: bool, what: String, detail: String = "") -> void:
	print(("PASS " if ok else "FAIL ") + what + (("  (" + detail + ")") if detail != "" else ""))
	if not ok:
		failures += 1


func fighter(name: String, mode: int, policy: String) -> AIPFighter:
	var f := AIPFighter.new()
	f.fighter = name
	f.policy_path = policy
	f.control_mode = mode
	return f


func _initialize() -> void:
	var args := OS.get_cmdline_user_args()
	export_dir = args[0]
	arena_path = args[1]
	arena = AIPArena.new()
	arena.model_path = arena_path
	arena.running = false  # stepped by hand below, tick by tick as the exporter's rollout
	arena.show_geoms = false
	red = fighter("red", 1, export_dir.path_join("red.onnx"))
	blue = fighter("blue", 1, export_dir.path_join("blue.onnx"))
	arena.add_child(red)
	arena.add_child(blue)
	root.add_child(arena)

	# A second arena full of mistakes: each is refused with a reason and the game goes on.
	bad_arena = AIPArena.new()
	bad_arena.model_path = arena_path
	bad_arena.add_child(fighter("red", 1, export_dir.path_join("bad/other_arena.onnx")))
	bad_arena.add_child(fighter("blue", 1, ""))
	bad_arena.add_child(fighter("green", 0, ""))
	root.add_child(bad_arena)

	# A third arena, passive boxers, for a hit thrown by hand.
	hit_arena = AIPArena.new()
	hit_arena.model_path = arena_path
	hit_arena.running = false
	hit_arena.show_geoms = false
	hit_arena.hit_landed.connect(func(a, t, body, speed): hits.append([a, t, body, speed]))
	# Its red fighter's policy loads (right names, shapes, metadata, red's role) but answers NaN.
	hit_arena.add_child(fighter("red", 1, export_dir.path_join("bad/nan_ctrl.onnx")))
	root.add_child(hit_arena)


func _process(_delta: float) -> bool:
	frames += 1
	if frames == 1:
		check_parity()
		check_refusals()
		check_hit()
		check_fall_counts_once()
		time_at_start = bad_arena.get_time()
		return false
	if frames < 30:
		return false
	var advanced: float = bad_arena.get_time() - time_at_start
	check(advanced > 0.1, "the arena with refused fighters keeps running", "%.3f s simulated" % advanced)
	print("RESULT %d failures" % failures)
	quit(failures)
	return true


func check_parity() -> void:
	check(arena.is_loaded(), "arena model loaded", arena.get_last_error())
	check(red.get_active_mode() == 1 and blue.get_active_mode() == 1, "both fighters run their policies",
		red.get_last_error() + blue.get_last_error())
	check(red.get_policy_metadata().get("aip/fighter", "") == "red", "policy metadata visible",
		str(red.get_policy_metadata().get("aip/run_id", "")))
	var lines := FileAccess.get_file_as_string(export_dir.path_join("parity/rollout.txt")).strip_edges().split("\n")
	var head := lines[0].split(" ")
	var steps := int(head[2])
	var substeps := int(head[3])
	arena.reset()
	var worst := 0.0
	for s in range(steps):
		arena.step(substeps)
		var mine: PackedFloat64Array = arena.get_body_positions()
		var theirs := lines[s + 1].split_floats(" ")
		for i in range(theirs.size()):
			worst = max(worst, abs(mine[i] - theirs[i]))
	check(worst <= 1e-3, "closed-loop bout of %d policy steps matches the exporter to 1e-3 m" % steps,
		"max |dx| = %s m" % String.num_scientific(worst))
	check(red.get_policy_usec() > 0.0, "policy cost measured", "%.1f us" % red.get_policy_usec())


func check_refusals() -> void:
	var kids := {}
	for c in bad_arena.get_children():
		if c is AIPFighter:
			kids[c.fighter] = c
	var r: AIPFighter = kids["red"]
	check(r.get_active_mode() == 0 and r.get_last_error().contains("another arena"),
		"policy exported for another arena refused, fighter passive", r.get_last_error())
	var b: AIPFighter = kids["blue"]
	check(b.get_active_mode() == 0 and b.get_last_error().contains("no policy"),
		"policy mode without a policy falls back to passive", b.get_last_error())
	check(bad_arena.get_last_error().contains("green"), "unknown fighter name reported", bad_arena.get_last_error())
	# Switching at run time: a corrupt file is refused too.
	r.policy_path = export_dir.path_join("bad/corrupt.onnx")
	check(r.get_active_mode() == 0 and r.get_last_error() != "", "corrupt policy refused at run time", r.get_last_error())
	# A policy runs only as the fighter it was trained as (aip/fighter).
	b.policy_path = export_dir.path_join("red.onnx")
	check(b.get_active_mode() == 0 and b.get_last_error().contains("trained as red"),
		"red's policy refused for blue", b.get_last_error())


func check_hit() -> void:
	# Red thrown at blue at 5 m/s from x = -0.6: the boxers collide, and a glove meets the other's
	# head or torso faster than hit_speed.
	var nan_fighter: AIPFighter = hit_arena.get_child(hit_arena.get_child_count() - 1)
	var loaded_as_policy := nan_fighter.get_active_mode() == 1
	hit_arena.step(4)
	check(loaded_as_policy and nan_fighter.get_active_mode() == 0 and nan_fighter.get_last_error().contains("non-finite"),
		"a policy failing at run time is reported and its fighter goes passive", nan_fighter.get_last_error())
	hit_arena.reset()
	var qpos: PackedFloat64Array = hit_arena.get_qpos()
	var qvel: PackedFloat64Array = hit_arena.get_qvel()
	qpos[0] = -0.6
	qvel[0] = 5.0
	check(hit_arena.set_qpos(qpos) and hit_arena.set_qvel(qvel), "qpos and qvel written")
	for i in range(60):
		hit_arena.step(1)
		if not hits.is_empty():
			break
	var ok: bool = not hits.is_empty() and hits[0][0] != hits[0][1] and float(hits[0][3]) > 2.0
	check(ok, "hit_landed emitted for a glove on the opponent's head or torso", str(hits))
	check(not hit_arena.set_qvel(PackedFloat64Array([1.0])) and hit_arena.get_last_error().contains("nv"),
		"set_qvel with the wrong size refused", hit_arena.get_last_error())


## Red laid on the canvas, lifted and laid again within one bout: one fighter_fell; after a
## reset, laid again: a second one.
func check_fall_counts_once() -> void:
	var falls: Array = []
	hit_arena.fighter_fell.connect(func(f: String) -> void: falls.append(f))
	hit_arena.reset_after_fall_s = 60.0  # no automatic reset during the check
	hit_arena.reset()
	var standing: PackedFloat64Array = hit_arena.get_qpos()
	var lying := standing.duplicate()
	lying[2] = 0.12  # red's pelvis near the floor, turned onto its back (90 degrees about y)
	lying[3] = cos(PI / 4)
	lying[4] = 0.0
	lying[5] = sin(PI / 4)
	lying[6] = 0.0
	var zero := PackedFloat64Array()
	zero.resize(hit_arena.get_qvel().size())
	for pose: PackedFloat64Array in [lying, standing, lying]:
		hit_arena.set_qpos(pose)
		hit_arena.set_qvel(zero)
		hit_arena.step(1)
	var in_one_bout := falls.size()
	hit_arena.reset()
	hit_arena.set_qpos(lying)
	hit_arena.set_qvel(zero)
	hit_arena.step(1)
	check(in_one_bout == 1 and falls.size() == 2 and falls[0] == "red",
		"a boxer bouncing on the canvas is knocked down once per bout", str(falls))
