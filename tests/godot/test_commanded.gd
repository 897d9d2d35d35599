# Headless test of AIPFighter's commanded control mode: an AIPArena with two commanded fighters
# (the commanders of tests/python/commanded_fixture.py, the shipped tracker, the demo's clips)
# runs 300 game ticks and their commanders change their clip players' commands; a commander given
# in policy mode and a commanded fighter without a tracker are refused with the reason.
# Run by tests/python/test_commanded_parity.py:
#   godot --headless --script res://test_commanded.gd -- COMMANDER_DIR ARENA_XML PUPPET_CLIPS TRACKER_ONNX
# Prints PASS/FAIL lines and quits with the number of failures.
extends SceneTree

var failures := 0
var arena: AIPArena
var red: AIPFighter
var blue: AIPFighter
var wrong: AIPFighter
var untracked: AIPFighter


func check(ok: bool, what: String, detail: String = "") -> void:
	print(("PASS " if ok else "FAIL ") + what + (("  (" + detail + ")") if detail != "" else ""))
	if not ok:
		failures += 1


func arena_with(arena_path: String, fighters: Array) -> AIPArena:
	var a := AIPArena.new()
	a.model_path = arena_path
	a.running = false  # stepped by hand below
	a.show_geoms = false
	for f in fighters:
		a.add_child(f)
	root.add_child(a)
	return a


func commanded(name: String, commander: String, clips: String, tracker: String) -> AIPFighter:
	var f := AIPFighter.new()
	f.fighter = name
	f.policy_path = commander
	f.puppet_clips_path = clips
	f.tracker_path = tracker
	f.control_mode = AIPFighter.CONTROL_COMMANDED
	return f


func _initialize() -> void:
	var args := OS.get_cmdline_user_args()
	var dir: String = args[0]
	var arena_path: String = args[1]
	var clips: String = args[2]
	var tracker: String = args[3]
	red = commanded("red", dir.path_join("red_commander.onnx"), clips, tracker)
	blue = commanded("blue", dir.path_join("blue_commander.onnx"), clips, tracker)
	arena = arena_with(arena_path, [red, blue])
	# a commander in policy mode; a commanded fighter without a tracker
	wrong = AIPFighter.new()
	wrong.fighter = "red"
	wrong.policy_path = dir.path_join("red_commander.onnx")
	wrong.control_mode = AIPFighter.CONTROL_POLICY
	untracked = commanded("blue", dir.path_join("blue_commander.onnx"), clips, "")
	arena_with(arena_path, [wrong, untracked])


func run_checks() -> void:
	check(AIPFighter.CONTROL_COMMANDED == 3, "CONTROL_COMMANDED is bound", str(AIPFighter.CONTROL_COMMANDED))
	check(red.get_last_error() == "" and blue.get_last_error() == "", "two commanded fighters load",
		red.get_last_error() + " | " + blue.get_last_error())
	check(red.get_active_mode() == AIPFighter.CONTROL_COMMANDED and blue.get_active_mode() == AIPFighter.CONTROL_COMMANDED,
		"both are commanded", "%d %d" % [red.get_active_mode(), blue.get_active_mode()])
	check(red.get_policy_metadata().get("aip/kind", "") == "commander", "the commander's metadata is the fighter's policy metadata")
	var seen := {"red": {}, "blue": {}}
	var changes := {"red": 0, "blue": 0}
	var last := {"red": red.get_current_command(), "blue": blue.get_current_command()}
	for i in 300:
		arena.step(2)  # one 60 Hz game tick of 120 Hz physics
		for f in [red, blue]:
			var c: String = f.get_current_command()
			seen[f.fighter][c] = true
			if c != last[f.fighter]:
				changes[f.fighter] += 1
			last[f.fighter] = c
	for name in ["red", "blue"]:
		check(changes[name] >= 2 and seen[name].size() >= 2, "the %s commander changes its commands over 300 ticks" % name,
			"%d changes, commands %s" % [changes[name], seen[name].keys()])
	check(red.get_active_mode() == AIPFighter.CONTROL_COMMANDED and blue.get_active_mode() == AIPFighter.CONTROL_COMMANDED,
		"both are still commanded after 300 ticks", red.get_last_error() + " | " + blue.get_last_error())
	check(wrong.get_last_error().contains("it is a commander (aip/kind = commander): load it as the policy of a fighter in commanded control mode"),
		"a commander in policy mode is refused", wrong.get_last_error())
	check(wrong.get_active_mode() == AIPFighter.CONTROL_PASSIVE, "the refused commander leaves the fighter passive")
	check(untracked.get_last_error().contains("is commanded with no tracker: it stays passive"),
		"a commanded fighter without a tracker is refused", untracked.get_last_error())
	check(untracked.get_configuration_warnings().size() > 0, "and the editor warns about the empty tracker_path")


func _process(_delta: float) -> bool:
	run_checks()
	print("RESULT %d failures" % failures)
	quit(failures)
	return true
