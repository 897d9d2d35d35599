# Headless test of the demo's commanded watch pair (--watch-pair=DIR, after `--`): both boxers
# on their commanders and the pair's tracker in watch mode, their clip players changing
# commands; spar mode puts red back on its own policy and blue on the puppet; watch again
# restores the pair. Run by tests/python/test_commanded_parity.py with --fixed-fps 60.
# Prints PASS/FAIL lines and quits with the number of failures.
extends "res://demo_test.gd"

const WATCH_FRAMES := 240

var red: AIPFighter
var blue: AIPFighter
var frames := 0
var phase := "watch"
var commands := {"red": {}, "blue": {}}


func _initialize() -> void:
	start_demo("watch")
	red = main.get_node("Arena/Red")
	blue = main.get_node("Arena/Blue")


func _physics_process(_delta: float) -> bool:
	frames += 1
	if phase == "watch":
		for f: AIPFighter in [red, blue]:
			commands[f.fighter][f.get_current_command()] = true
		if frames == 2:
			for f: AIPFighter in [red, blue]:
				check(f.get_active_mode() == AIPFighter.CONTROL_COMMANDED, "watch: %s is commanded" % f.fighter,
					"mode %d, %s" % [f.get_active_mode(), f.get_last_error()])
				check(f.policy_path.ends_with(f.fighter + "_commander.onnx") and f.tracker_path.ends_with("tracker.onnx"),
					"watch: %s on the pair's commander and tracker" % f.fighter, "%s, %s" % [f.policy_path, f.tracker_path])
			check(main.hud.warning == "", "watch: no warning", main.hud.warning)
		if frames == WATCH_FRAMES:
			for f: AIPFighter in [red, blue]:
				check(commands[f.fighter].size() >= 2, "watch: %s's clip player changed commands" % f.fighter,
					str(commands[f.fighter].keys()))
			main.set_mode(main.Mode.SPAR)
			phase = "spar"
			frames = 0
	elif phase == "spar" and frames == 30:
		check(red.get_active_mode() == AIPFighter.CONTROL_POLICY and not red.policy_path.ends_with("_commander.onnx"),
			"spar: red back on a policy", "mode %d, %s" % [red.get_active_mode(), red.policy_path])
		check(blue.get_active_mode() == AIPFighter.CONTROL_PUPPET, "spar: blue is the player's puppet",
			"mode %d" % blue.get_active_mode())
		main.set_mode(main.Mode.WATCH)
		phase = "watch_again"
		frames = 0
	elif phase == "watch_again" and frames == 30:
		for f: AIPFighter in [red, blue]:
			check(f.get_active_mode() == AIPFighter.CONTROL_COMMANDED, "watch again: %s is commanded" % f.fighter,
				"mode %d, %s" % [f.get_active_mode(), f.get_last_error()])
		print("RESULT %d failures" % failures)
		quit(failures)
		return true
	return false
