# Headless test of the demo scene in spar mode, driven by scripted input: the blue puppet steps,
# strikes and turns on the player's actions, and the red AI, which sees it, moves differently
# when it steps than when it stands. Each case runs a fresh copy of the scene for TICKS ticks.
# Run by tests/python/test_demo.py:  godot --headless --fixed-fps 60 --script res://test_demo_spar.gd
# Prints PASS/FAIL lines and quits with the number of failures.
extends "res://demo_test.gd"

const TICKS := 60  # one second at 60 Hz: red's reaction before its (tiny) policy falls

var cases := ["stand", "stand_again", "forward", "left", "jab", "turn", "assist"]
var case_index := -1
var arena: AIPArena
var blue: AIPFighter
var red: AIPFighter
var start_position := Vector3.ZERO
var start_heading := 0.0
var red_after := {}  # case -> PackedVector3Array of red's body positions after TICKS ticks
var jab_seen := false


func _initialize() -> void:
	pass  # the first case starts on the first tick, like the others (same timing for all)


func next_case() -> void:
	if main != null:
		main.queue_free()
	case_index += 1
	if case_index >= cases.size():
		return
	start_demo("spar")
	arena = main.get_node("Arena")
	red = main.get_node("Arena/Red")
	blue = main.get_node("Arena/Blue")
	start_position = blue.get_root_position()
	start_heading = blue.get_heading()
	press(cases[case_index])
	if case_index == 0:
		check(blue.get_active_mode() == 2 and red.get_active_mode() == 1,
			"blue is a puppet in spar mode, red keeps its policy",
			"blue %d, red %d %s" % [blue.get_active_mode(), red.get_active_mode(), blue.get_last_error()])
		check(FileAccess.file_exists(main.spar_policy_path) and red.policy_path == main.spar_policy_path
			and red.get_active_mode() == 1,
			"spar mode: red on the spar policy", "%s (%s)" % [red.policy_path, red.get_last_error()])
		check(red.balance_assist > 0 and is_equal_approx(red.balance_assist, main.spar_assist) and blue.balance_assist == 0,
			"the red AI has its balance help in spar mode, the puppet none",
			"red %.2f, blue %.2f" % [red.balance_assist, blue.balance_assist])


func key(code: Key, pressed: bool) -> void:
	var event := InputEventKey.new()
	event.physical_keycode = code
	event.keycode = code
	event.pressed = pressed
	Input.parse_input_event(event)


func _physics_process(_delta: float) -> bool:
	if case_index >= cases.size():
		finish()
		return true
	if main == null:
		next_case()
		return false
	var name: String = cases[case_index]
	var done: int = main.get_node("Bout").ticks  # this script ticks before the scene does
	if name == "jab" and done > 0 and done < 10:
		jab_seen = jab_seen or blue.get_current_command() == "jab"
	if done >= TICKS:
		finish_case(name)
		next_case()
	return false


## The scripted input of a case, from the start of its bout: key events or pressed actions.
func press(name: String) -> void:
	match name:
		"forward":
			key(KEY_W, true)
		"left":
			Input.action_press("move_left")
		"jab":
			key(KEY_J, true)
		"turn":
			main.get_node("PlayerInput").auto_face = false
			Input.action_press("turn_left")
		"assist":
			key(KEY_B, true)


func finish_case(name: String) -> void:
	var moved := blue.get_root_position() - start_position
	moved.y = 0
	var forward := Vector3(cos(start_heading), 0, -sin(start_heading))
	var left := Vector3(cos(start_heading + PI / 2), 0, -sin(start_heading + PI / 2))
	var positions := PackedVector3Array()
	for body in arena.get_body_count():
		if arena.get_body_name(body).begins_with("red/"):
			positions.append(arena.get_body_transform(body).origin)
	red_after[name] = positions
	match name:
		"stand":
			check(moved.length() < 0.1, "a standing puppet stays where it is", "moved %.3f m" % moved.length())
		"forward":
			key(KEY_W, false)
			check(moved.dot(forward) > 0.15 and moved.dot(forward) > 2.0 * absf(moved.dot(left)),
				"move_forward (W key event) steps the puppet towards its facing",
				"%.3f m forward, %.3f m left, heading %.2f rad" % [moved.dot(forward), moved.dot(left), start_heading])
		"left":
			Input.action_release("move_left")
			check(moved.dot(left) > 0.1, "move_left steps the puppet to its left",
				"%.3f m left, %.3f m forward" % [moved.dot(left), moved.dot(forward)])
		"jab":
			key(KEY_J, false)
			check(jab_seen, "the jab key plays the jab", "now: " + blue.get_current_command())
		"turn":
			Input.action_release("turn_left")
			var turned := wrapf(blue.get_heading() - start_heading, -PI, PI)
			check(turned > 0.5, "turn_left turns the puppet left", "%.2f rad in %d ticks" % [turned, TICKS])
		"assist":
			key(KEY_B, false)
			check(red.balance_assist == 0.0, "the B key turns the AI's balance help off",
				"red %.2f; HUD: %s" % [red.balance_assist, main.get_node("HUD").camera_text.replace("\n", " | ")])


func finish() -> void:
	var noise := difference(red_after["stand"], red_after["stand_again"])
	var response := difference(red_after["stand"], red_after["forward"])
	check(noise < 1e-9, "the bout is deterministic (two standing runs agree)", "max |dx| %s m" % String.num_scientific(noise))
	check(response > 1e-3, "the red AI moves differently when the puppet steps",
		"red's bodies differ by up to %.4f m after %d ticks" % [response, TICKS])
	print("RESULT %d failures" % failures)
	quit(failures)


func difference(a: PackedVector3Array, b: PackedVector3Array) -> float:
	var worst := 0.0
	for i in a.size():
		worst = maxf(worst, a[i].distance_to(b[i]))
	return worst
