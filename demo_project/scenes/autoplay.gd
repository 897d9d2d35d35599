# Plays spar mode by itself (`--autoplay`): presses the same input actions a player would
# (Input.action_press / action_release), on a looping script of steps and punches, so that the
# puppet goes through PlayerInput exactly as under a keyboard. For recordings of spar mode and
# for watching the red AI react hands-free. Any key or button of the player's stops it.
extends Node

## The script: [action, seconds held (0: one tap), seconds until the next entry starts].
const SCRIPT := [
	["move_forward", 0.7, 0.8],
	["jab", 0.0, 0.5],
	["cross", 0.0, 0.8],
	["move_back", 0.5, 0.6],
	["hook", 0.0, 0.9],
	["move_left", 0.6, 0.7],
	["jab", 0.0, 0.45],
	["jab", 0.0, 0.7],
	["dodge", 0.0, 0.9],
	["move_right", 0.6, 0.7],
	["move_forward", 0.4, 0.5],
	["cross", 0.0, 1.0],
]

## Emitted when an entry starts (tests and the HUD follow the script with it).
signal pressed(action: String)

var enabled := false:
	set(value):
		if enabled and not value:
			_release()
		enabled = value
		_time = 0.0
		_next = 0.5  # let the bout settle first
		_index = 0

var _time := 0.0
var _next := 0.0
var _index := 0
var _held := ""
var _release_at := 0.0


func _ready() -> void:
	# Before PlayerInput (-10) in the same physics tick, so that a tap is "just pressed" there.
	process_physics_priority = -20


func _unhandled_input(event: InputEvent) -> void:
	# A real key, button or stick from the player takes over.
	if enabled and (event is InputEventKey or event is InputEventJoypadButton
			or event is InputEventMouseButton) and event.is_pressed():
		enabled = false


func _physics_process(delta: float) -> void:
	if not enabled:
		return
	_time += delta
	if _held != "" and _time >= _release_at:
		_release()
	if _time < _next:
		return
	var entry: Array = SCRIPT[_index]
	_index = (_index + 1) % SCRIPT.size()
	_release()
	Input.action_press(entry[0])
	_held = entry[0]
	# a tap is released on the next tick; a step is held for its time
	_release_at = _time + maxf(entry[1], delta * 0.5)
	_next = _time + entry[2]
	pressed.emit(entry[0])


func _release() -> void:
	if _held != "":
		Input.action_release(_held)
		_held = ""
