# Headless test of the addon's Godot conventions: bound enum constants, the fighter's choice of the
# arena's fighters, configuration warnings, invalid values refused with a message, and
# AIPFighter.get_fighter_index (Node.get_index is Node's own).
# Run by tests/python/test_addon.py:  godot --headless --script res://test_addon_api.gd -- POLICY_DIR
# Prints PASS/FAIL lines and quits with the number of failures.
extends SceneTree

const ARENA := "res://addons/aip/models/arena.xml"

var failures := 0
var policy_dir := ""


func check(ok: bool, what: String, detail: String = "") -> void:
	print(("PASS " if ok else "FAIL ") + what + (("  (" + detail + ")") if detail != "" else ""))
	if not ok:
		failures += 1


func property(object: Object, name: String) -> Dictionary:
	for p in object.get_property_list():
		if p.name == name:
			return p
	return {}


func has_warning(node: Node, text: String) -> bool:
	for w in node.get_configuration_warnings():
		if w.contains(text):
			return true
	return false


func _initialize() -> void:
	policy_dir = OS.get_cmdline_user_args()[0]


func _process(_delta: float) -> bool:
	check_constants()
	check_fighter_choice_and_warnings()
	check_refusals()
	check_file_paths()
	print("RESULT %d failures" % failures)
	quit(failures)
	return true


func check_constants() -> void:
	check(AIPFighter.CONTROL_PASSIVE == 0 and AIPFighter.CONTROL_POLICY == 1 and AIPFighter.CONTROL_PUPPET == 2
		and AIPFighter.CONTROL_COMMANDED == 3,
		"control modes bound as AIPFighter.CONTROL_*")
	check(AIPFighter.PUPPET_DRIVE_KINEMATIC == 0 and AIPFighter.PUPPET_DRIVE_PHYSICAL == 1
		and AIPFighter.PUPPET_DRIVE_TRACKED == 2, "puppet drives bound as AIPFighter.PUPPET_DRIVE_*")
	check(AIPFighter.ControlMode.CONTROL_PUPPET == 2 and AIPFighter.PuppetDrive.PUPPET_DRIVE_TRACKED == 2,
		"the constants form the enums ControlMode and PuppetDrive")
	var f := AIPFighter.new()
	var mode := property(f, "control_mode")
	check(mode.get("class_name", "") == "AIPFighter.ControlMode" and mode.get("hint", -1) == PROPERTY_HINT_ENUM
		and mode.get("hint_string", "") == "Passive,Policy,Puppet,Commanded", "control_mode is an enum property", str(mode))
	var drive := property(f, "puppet_drive")
	check(drive.get("class_name", "") == "AIPFighter.PuppetDrive", "puppet_drive is an enum property", str(drive))
	f.free()


func check_fighter_choice_and_warnings() -> void:
	var lone := AIPFighter.new()
	root.add_child(lone)
	check(has_warning(lone, "child of one"), "a fighter outside an arena is warned about",
		str(lone.get_configuration_warnings()))
	lone.free()

	var arena := AIPArena.new()
	arena.show_geoms = false
	arena.running = false
	check(has_warning(arena, "model_path"), "an arena without a model is warned about",
		str(arena.get_configuration_warnings()))
	arena.model_path = ARENA
	var red := AIPFighter.new()
	red.fighter = "red"
	red.control_mode = AIPFighter.CONTROL_POLICY
	var blue := AIPFighter.new()
	blue.fighter = "blue"
	blue.control_mode = AIPFighter.CONTROL_POLICY
	blue.policy_path = policy_dir.path_join("blue.onnx")
	arena.add_child(red)
	arena.add_child(blue)
	root.add_child(arena)
	check(arena.is_loaded() and arena.get_configuration_warnings().is_empty(), "a loaded arena with fighters has no warning",
		str(arena.get_configuration_warnings()))
	var choice := property(red, "fighter")
	check(choice.get("hint", -1) == PROPERTY_HINT_ENUM and choice.get("hint_string", "") == "red,blue",
		"fighter is a choice among the arena's fighters", str(choice))
	check(has_warning(red, "policy_path is empty"), "policy mode without a policy is warned about",
		str(red.get_configuration_warnings()))
	check(blue.get_configuration_warnings().is_empty() and blue.get_active_mode() == AIPFighter.CONTROL_POLICY,
		"blue on its own policy has no warning", str(blue.get_configuration_warnings()))
	# A role mismatch: red given blue's policy is refused, with the reason, and warned about.
	red.policy_path = policy_dir.path_join("blue.onnx")
	check(red.get_active_mode() == AIPFighter.CONTROL_PASSIVE and red.get_last_error().contains("trained as blue"),
		"red given blue's policy is refused", red.get_last_error())
	check(has_warning(red, "trained as blue"), "the refused policy is warned about", str(red.get_configuration_warnings()))
	red.policy_path = policy_dir.path_join("red.onnx")
	check(red.get_active_mode() == AIPFighter.CONTROL_POLICY and red.get_configuration_warnings().is_empty(),
		"red on its own policy runs, no warning", red.get_last_error())
	red.control_mode = AIPFighter.CONTROL_PUPPET
	red.puppet_drive = AIPFighter.PUPPET_DRIVE_TRACKED
	check(has_warning(red, "puppet_clips_path is empty") and has_warning(red, "tracker_path is empty"),
		"puppet mode without clips or tracker is warned about", str(red.get_configuration_warnings()))
	red.tracker_path = policy_dir.path_join("red.onnx")
	check(has_warning(red, "tracker_path: ") and has_warning(red, "is a fighter policy"),
		"a refused tracker is warned about", str(red.get_configuration_warnings()))
	red.tracker_path = ""
	red.control_mode = AIPFighter.CONTROL_POLICY
	var stranger := AIPFighter.new()
	stranger.fighter = "green"
	arena.add_child(stranger)
	check(has_warning(stranger, "no fighter 'green'"), "a fighter the arena lacks is warned about",
		str(stranger.get_configuration_warnings()))
	check(red.get_fighter_index() == 0 and blue.get_fighter_index() == 1 and blue.get_index() == 1,
		"get_fighter_index is the arena's index; get_index stays Node's",
		"%d %d %d" % [red.get_fighter_index(), blue.get_fighter_index(), blue.get_index()])
	stranger.free()
	arena.free()


func check_refusals() -> void:
	var arena := AIPArena.new()
	arena.show_geoms = false
	arena.running = false
	arena.model_path = ARENA
	var f := AIPFighter.new()
	f.fighter = "red"
	arena.add_child(f)
	root.add_child(arena)
	f.control_mode = 7
	check(f.control_mode == AIPFighter.CONTROL_PASSIVE and f.get_last_error().contains("control_mode 7 refused"),
		"control_mode = 7 refused with a message", f.get_last_error())
	f.puppet_drive = -1
	check(f.puppet_drive == AIPFighter.PUPPET_DRIVE_PHYSICAL and f.get_last_error().contains("puppet_drive -1 refused"),
		"puppet_drive = -1 refused with a message", f.get_last_error())
	f.balance_assist = 1.5
	check(f.balance_assist == 0.0 and f.get_last_error().contains("balance_assist 1.5 refused"),
		"balance_assist = 1.5 refused with a message", f.get_last_error())
	arena.substeps = 0
	check(arena.substeps == 2 and arena.get_last_error().contains("substeps 0 refused"),
		"substeps = 0 refused with a message", arena.get_last_error())
	var before := arena.get_time()
	check(not arena.step(-5) and arena.get_time() == before and arena.get_last_error().contains("step(-5) refused"),
		"step(-5) refused with a message", arena.get_last_error())
	arena.hit_speed = -1.0
	check(arena.hit_speed == 2.0 and arena.get_last_error().contains("hit_speed -1 refused"),
		"hit_speed = -1 refused with a message", arena.get_last_error())
	var n := arena.get_body_count()
	check(arena.get_body_name(n) == "" and arena.get_body_name(1) != "", "get_body_name out of range gives \"\"",
		"%d bodies" % n)
	check(arena.step(2) and arena.get_time() > before, "the arena still steps after the refusals")
	arena.free()


# Every file is read through Godot's FileAccess: user:// works, and a missing file is named by the
# path it was given (res://), not by a file system path.
func check_file_paths() -> void:
	var user_policy := "user://red_copy.onnx"
	var out := FileAccess.open(user_policy, FileAccess.WRITE)
	out.store_buffer(FileAccess.get_file_as_bytes(policy_dir.path_join("red.onnx")))
	out.close()
	var missing := AIPArena.new()
	missing.show_geoms = false
	missing.running = false
	missing.model_path = "res://no_such_arena.xml"
	root.add_child(missing)
	check(not missing.is_loaded() and missing.get_last_error().contains("cannot load MJCF 'res://no_such_arena.xml': file not found"),
		"a missing arena is named by its res:// path", missing.get_last_error())
	missing.free()
	var arena := AIPArena.new()
	arena.show_geoms = false
	arena.running = false
	arena.model_path = ARENA
	var f := AIPFighter.new()
	f.fighter = "red"
	f.control_mode = AIPFighter.CONTROL_POLICY
	arena.add_child(f)
	root.add_child(arena)
	f.policy_path = user_policy
	check(f.get_active_mode() == AIPFighter.CONTROL_POLICY, "a policy loads from user://", f.get_last_error())
	f.policy_path = "res://no_such_policy.onnx"
	check(f.get_last_error().contains("cannot load ONNX model 'res://no_such_policy.onnx': file not found"),
		"a missing policy is named by its res:// path", f.get_last_error())
	f.puppet_clips_path = "res://no_such_clips.txt"
	check(f.get_last_error().contains("res://no_such_clips.txt: cannot open the puppet clip library: file not found"),
		"a missing clip library is named by its res:// path", f.get_last_error())
	# a clip with a hinge far outside its range is refused where it is loaded (docs/rules.md)
	var row := "0 0 1 1 0 0 0" + " 0".repeat(28)
	var bad_row := "0 0 1 1 0 0 0 9.0" + " 0".repeat(27)
	var bad_clips := FileAccess.open("user://bad_clips.txt", FileAccess.WRITE)
	bad_clips.store_string("aip-puppet-clips 1\nclip bad guard 30 2 35 1\n%s\n%s\n" % [row, bad_row])
	bad_clips.close()
	f.puppet_clips_path = "user://bad_clips.txt"
	check(f.get_last_error().contains("user://bad_clips.txt:4: clip 'bad' frame 1: hinge abdomen_z = 9.000 rad is outside its range"),
		"a clip library with a hinge out of range is refused, naming file, line and frame", f.get_last_error())
	var model := AIPPolicyModel.new()
	check(not model.load("res://no_such_model.onnx", {}, {})
		and model.get_last_error().contains("cannot load ONNX model 'res://no_such_model.onnx': file not found"),
		"AIPPolicyModel names a missing file by its res:// path", model.get_last_error())
	check(model.load(user_policy, {}, {}), "AIPPolicyModel loads from user://", model.get_last_error())
	arena.free()
