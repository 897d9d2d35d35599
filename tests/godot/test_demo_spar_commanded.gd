# Headless test of the demo's commanded spar AI (the default, or --spar-ai=PATH and
# --player-drive=tracked after `--`): spar mode puts red on the commander of PATH (default the
# shipped res://policies/commanded/red_commander.onnx) and the tracker.onnx beside it, without balance
# help, its clip player changing commands; blue is the player's puppet on the tracked drive. Watch
# mode puts red back on its watch policy, spar again on the commander; a spar AI whose files are
# missing is named in the HUD's warning and red spars on its policy. Run by
# tests/python/test_commanded_parity.py (on a smoke commander) and test_demo.py (the default) with
# --fixed-fps 60.
# Prints PASS/FAIL lines and quits with the number of failures.
extends "res://demo_test.gd"

const SPAR_FRAMES := 300

var red: AIPFighter
var blue: AIPFighter
var frames := 0
var phase := "spar"
var red_commands := {}


func _initialize() -> void:
	start_demo("spar")
	red = main.get_node("Arena/Red")
	blue = main.get_node("Arena/Blue")


func red_is_commanded(what: String) -> void:
	check(red.get_active_mode() == AIPFighter.CONTROL_COMMANDED, what + ": red is commanded",
		"mode %d, %s" % [red.get_active_mode(), red.get_last_error()])
	var tracker: String = main.spar_ai_path.get_base_dir().path_join("tracker.onnx")
	check(red.policy_path == main.spar_ai_path and red.tracker_path == tracker,
		what + ": red on the spar AI's commander and the tracker beside it", "%s, %s" % [red.policy_path, red.tracker_path])
	check(red.balance_assist == 0.0, what + ": no balance help for the commanded red", str(red.balance_assist))


func _physics_process(_delta: float) -> bool:
	frames += 1
	if phase == "spar":
		red_commands[red.get_current_command()] = true
		if frames == 2:
			check(main.spar_ai_path.ends_with("red_commander.onnx"), "spar: a commander is the spar AI", main.spar_ai_path)
			red_is_commanded("spar")
			check(blue.get_active_mode() == AIPFighter.CONTROL_PUPPET and blue.puppet_drive == AIPFighter.PUPPET_DRIVE_TRACKED,
				"spar: blue is the player's puppet on the tracked drive", "mode %d, drive %d" % [blue.get_active_mode(), blue.puppet_drive])
			check(blue.tracker_path == red.tracker_path, "spar: the player's boxer follows the AI's tracker",
				"%s, %s" % [blue.tracker_path, red.tracker_path])
			check(main.hud.warning == "", "spar: no warning", main.hud.warning)
		if frames == SPAR_FRAMES:
			check(red_commands.size() >= 2, "spar: red's clip player changed commands", str(red_commands.keys()))
			main.set_mode(main.Mode.WATCH)
			phase = "watch"
			frames = 0
	elif phase == "watch" and frames == 30:
		check(red.get_active_mode() == AIPFighter.CONTROL_POLICY and red.policy_path == main.watch_policy_path,
			"watch: red back on its watch policy", "mode %d, %s" % [red.get_active_mode(), red.policy_path])
		check(blue.get_active_mode() == AIPFighter.CONTROL_POLICY, "watch: blue on its policy", "mode %d" % blue.get_active_mode())
		main.set_mode(main.Mode.SPAR)
		phase = "spar_again"
		frames = 0
	elif phase == "spar_again" and frames == 30:
		red_is_commanded("spar again")
		main.spar_ai_path = "res://no_such_folder/red_commander.onnx"
		main.spar_ai_asked = true  # as --spar-ai= does: a missing file asked for is named
		main.set_mode(main.Mode.SPAR)
		phase = "missing"
		frames = 0
	elif phase == "missing" and frames == 30:
		check(red.get_active_mode() == AIPFighter.CONTROL_POLICY and not red.policy_path.ends_with("_commander.onnx"),
			"missing files: red spars on its policy", "mode %d, %s" % [red.get_active_mode(), red.policy_path])
		check("--spar-ai=res://no_such_folder/red_commander.onnx: missing" in main.hud.warning,
			"missing files: the HUD names them", main.hud.warning)
		check(red.balance_assist == main.spar_assist, "missing files: the policy red has its balance help", str(red.balance_assist))
		print("RESULT %d failures" % failures)
		quit(failures)
		return true
	return false
