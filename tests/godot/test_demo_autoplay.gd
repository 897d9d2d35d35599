# Headless test of the demo's --autoplay: in spar mode the scripted player presses the input
# actions itself, the blue puppet plays every move of the script, and a key of the player's
# stops it. Run by tests/python/test_demo.py:
#   godot --headless --fixed-fps 60 --script res://test_demo_autoplay.gd
# Prints PASS/FAIL lines and quits with the number of failures.
extends "res://demo_test.gd"

const TICKS := 60 * 12  # the script loops in about 8.5 s

var blue: AIPFighter
var ticks := 0
var pressed: Array[String] = []
var played := {}  # puppet commands seen as blue's current command
var start := Vector3.ZERO
var farthest := 0.0
var flash: MeshInstance3D = null


func _physics_process(_delta: float) -> bool:
	if main == null:
		main = (load("res://scenes/main.tscn") as PackedScene).instantiate()
		main.start_mode = "spar"
		main.autoplay_requested = true
		root.add_child(main)
		blue = main.get_node("Arena/Blue")
		main.autoplay.pressed.connect(func(action: String) -> void: pressed.append(action))
		start = blue.get_root_position()
		return false
	ticks += 1
	played[blue.get_current_command()] = true
	farthest = maxf(farthest, (blue.get_root_position() - start).length())
	if ticks == TICKS:
		finish_script()
	if ticks == TICKS + 10:
		check(not main.autoplay.enabled, "a key of the player's stops the autoplay")
		var before: int = main.impact_fx.active_count()
		flash = main.impact_fx.flash("blue", "red", "red/head", 5.0)
		check(flash != null and main.impact_fx.active_count() == before + 1,
			"a scored hit flashes on the struck body")
		var sounds: Node = main.sound_fx
		check(sounds.thud.data.size() > 4000 and sounds.bell.data.size() > 40000,
			"the thud and the bell are synthesised", "%d and %d bytes" % [sounds.thud.data.size(), sounds.bell.data.size()])
		check(sounds.played["bell"] >= 1, "the bell rang at the start of the round", str(sounds.played))
		var thuds: int = sounds.played["thud"]
		main.bout.hit_scored.emit("blue", "red", "red/head", 5.0)
		check(sounds.played["thud"] == thuds + 1, "a scored hit plays a thud", str(sounds.played))
	if ticks == TICKS + 40:  # half a second later
		check(not is_instance_valid(flash), "the flash fades out")
		print("RESULT %d failures" % failures)
		quit(failures)
		return true
	return false


func finish_script() -> void:
	check(main.autoplay.enabled and blue.get_active_mode() == 2,
		"autoplay drives the blue puppet in spar mode", "active mode %d" % blue.get_active_mode())
	var wanted := ["step_forward", "step_back", "step_left", "step_right", "jab", "cross", "hook", "dodge"]
	var missing := wanted.filter(func(c: String) -> bool: return not played.has(c))
	check(missing.is_empty(), "the puppet played every move of the script",
		"missing %s; pressed %s" % [missing, pressed])
	check(farthest > 0.2, "the puppet moved about the ring", "at most %.2f m from its mark" % farthest)
	var event := InputEventKey.new()
	event.physical_keycode = KEY_SPACE
	event.keycode = KEY_SPACE
	event.pressed = true
	Input.parse_input_event(event)
