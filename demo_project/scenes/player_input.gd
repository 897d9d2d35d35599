# Spar mode: the player's input drives one boxer as a puppet (AIPFighter.CONTROL_PUPPET).
#   move_* actions   step_forward / step_back / step_left / step_right, relative to the boxer's
#                    facing (the clips carry the step; held keys repeat it)
#   jab, cross, hook, dodge   one-shot moves; steps wait until they have finished
#   turn_left/right, or the mouse with the right button held   set_turn_rate
# With auto_face on (the auto_face action toggles it) the boxer turns towards the opponent
# whenever the player is not turning it by hand.
extends Node

const MOVES := {"move_forward": "step_forward", "move_back": "step_back",
	"move_left": "step_left", "move_right": "step_right"}
const STRIKES := ["jab", "cross", "hook", "dodge"]

## Turn speed of the Q/E keys and a full gamepad stick (rad/s).
@export var turn_speed := 2.5
## Turn per pixel of mouse motion with the right button held (rad).
@export var mouse_turn := 0.004
@export var auto_face := true

var fighter: AIPFighter = null  # the player's boxer (set by the main scene)
var opponent: Node3D = null
var enabled := false

var _mouse_turn_rad := 0.0  # mouse turn gathered since the last tick
var _turning_by_mouse := false


func _ready() -> void:
	# Commands must reach the puppet before the arena steps in the same physics tick.
	process_physics_priority = -10


func _unhandled_input(event: InputEvent) -> void:
	if not enabled:
		return
	if event is InputEventMouseButton and (event as InputEventMouseButton).button_index == MOUSE_BUTTON_RIGHT:
		_turning_by_mouse = (event as InputEventMouseButton).pressed
	elif event is InputEventMouseMotion and _turning_by_mouse:
		_mouse_turn_rad -= (event as InputEventMouseMotion).relative.x * mouse_turn


func _physics_process(delta: float) -> void:
	if not enabled or fighter == null or fighter.get_active_mode() != AIPFighter.CONTROL_PUPPET:
		return
	if Input.is_action_just_pressed("auto_face"):
		auto_face = not auto_face
	var current := fighter.get_current_command()
	for strike: String in STRIKES:
		if Input.is_action_just_pressed(strike):
			fighter.command(strike)
			current = strike
	# Steps: the strongest held direction, started again whenever the last step has ended.
	if not current in STRIKES:
		var move := held_move()
		if move != "" and current != move:
			fighter.command(move)
	fighter.set_turn_rate(_turn_rate(delta))
	_mouse_turn_rad = 0.0


## The puppet command of the most pressed move action, or "" when none is held.
func held_move() -> String:
	var best := ""
	var best_strength := 0.0
	for action: String in MOVES:
		var strength := Input.get_action_strength(action)
		if strength > best_strength:
			best = MOVES[action]
			best_strength = strength
	return best


func _turn_rate(delta: float) -> float:
	var by_hand := (Input.get_action_strength("turn_left") - Input.get_action_strength("turn_right")) * turn_speed
	if delta > 0.0:
		by_hand += _mouse_turn_rad / delta
	if absf(by_hand) > 0.01 or not auto_face or opponent == null:
		return by_hand
	# Turn towards the opponent by the auto-face rule (the trainer's partners turn the same way).
	return fighter.face_turn_rate(opponent.global_position)
