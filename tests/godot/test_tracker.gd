# Headless test of AIPFighter's tracker_path and the tracked puppet drive, with the tracker models
# of tests/python/tracker_fixture.py. Run by tests/python/test_godot_tracker.py:
#   godot --headless --script res://test_tracker.gd -- FIXTURE_DIR ARENA_XML PUPPET_CLIPS
# Prints PASS/FAIL lines and quits with the number of failures.
extends SceneTree

const PUPPET := 2  # AIPFighter.control_mode
const TRACKED := 2  # AIPFighter.puppet_drive

var failures := 0
var arena: AIPArena
var red: AIPFighter
var blue: AIPFighter
var red2: AIPFighter


func check(ok: bool, what: String, detail: String = "") -> void:
	print(("PASS " if ok else "FAIL ") + what + (("  (" + detail + ")") if detail != "" else ""))
	if not ok:
		failures += 1


func arena_with(arena_path: String, fighters: Array) -> AIPArena:
	var arena := AIPArena.new()
	arena.model_path = arena_path
	arena.running = false  # stepped by hand below
	arena.show_geoms = false
	for f in fighters:
		arena.add_child(f)
	root.add_child(arena)
	return arena


func tracked(name: String, clips: String, tracker: String) -> AIPFighter:
	var f := AIPFighter.new()
	f.fighter = name
	f.puppet_clips_path = clips
	f.tracker_path = tracker
	f.puppet_drive = TRACKED
	f.control_mode = PUPPET
	return f


func _initialize() -> void:
	var args := OS.get_cmdline_user_args()
	var dir: String = args[0]
	var arena_path: String = args[1]
	var clips: String = args[2]

	# Blue tracked by the zero-residual tracker, red given the tracker as its policy; in a second
	# arena red given a fighter policy as its tracker.
	blue = tracked("blue", clips, dir.path_join("tracker_zero.onnx"))
	red = AIPFighter.new()
	red.fighter = "red"
	red.policy_path = dir.path_join("tracker_zero.onnx")
	red.control_mode = 1
	arena = arena_with(arena_path, [red, blue])
	red2 = tracked("red", clips, dir.path_join("fighter.onnx"))
	arena_with(arena_path, [red2])


func run_checks() -> void:
	check(blue.get_last_error() == "", "a tracker loads as tracker_path", blue.get_last_error())
	check(red.get_last_error().contains("is a tracker (aip/kind = tracker): load it as the fighter's tracker, not its policy"),
		"a tracker given as policy_path is refused", red.get_last_error())
	check(red.get_active_mode() == 0, "the refused policy leaves red passive")
	var start_blue := blue.get_root_position()
	for i in 60:
		arena.step(2)  # 1 s of 120 Hz physics
	check(blue.get_active_mode() == PUPPET and not blue.is_fallen(), "the tracked boxer is up after 1 s",
		"mode %d, pelvis %s" % [blue.get_active_mode(), blue.get_root_position()])
	check(blue.get_root_position().distance_to(start_blue) > 0.001, "the tracked boxer is simulated")

	# A fighter policy given as tracker_path: refused, the drive stays physical.
	check(red2.get_last_error().contains("is a fighter policy (aip/kind = fighter): load it as the fighter's policy, not its tracker"),
		"a fighter policy given as tracker_path is refused", red2.get_last_error())
	check(red2.get_last_error().contains("has no tracker: its puppet drive stays physical"),
		"the tracked drive without a tracker falls back to physical", red2.get_last_error())
	check(red2.get_active_mode() == PUPPET, "the puppet still plays")


func _process(_delta: float) -> bool:
	run_checks()
	print("RESULT %d failures" % failures)
	quit(failures)
	return true
