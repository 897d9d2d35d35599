# The camera: three views that keep both boxers in frame, cycled with the cycle_camera action.
#   BROADCAST  a fixed ringside camera that pans and zooms to follow the pair, as on television
#   FOLLOW     side-on to the line between the boxers (turns with them); in spar mode, behind the
#              player's boxer, looking past its shoulder at the opponent
#   ORBIT      around the pair: drag with the left mouse button to turn, the wheel to zoom
# Dragging in any view switches to ORBIT from where the camera is. Runs while the game is paused.
extends Node3D

enum View { BROADCAST, FOLLOW, ORBIT }
const VIEW_NAMES := ["broadcast", "follow", "orbit"]

@export var red_path: NodePath = ^"../Arena/Red"
@export var blue_path: NodePath = ^"../Arena/Blue"
@export var broadcast_position := Vector3(0.0, 2.5, 4.4)
## How quickly the camera catches up with its target (1/s).
@export var smoothing := 4.0
@export var orbit_sensitivity := 0.006
## Half the distance between the ropes: the follow camera stays inside them.
@export var ring_half_size := 2.85

var view := View.BROADCAST
## Set by the main scene in spar mode: FOLLOW sits behind this boxer.
var player: Node3D = null
var orbit_yaw := 0.0
var orbit_pitch := 0.35
var orbit_distance := 4.5

var _focus := Vector3(0, 1.0, 0)  # smoothed point between the boxers
var _dragging := false

@onready var red: Node3D = get_node(red_path)
@onready var blue: Node3D = get_node(blue_path)
@onready var camera: Camera3D = $Camera


func _ready() -> void:
	process_mode = Node.PROCESS_MODE_ALWAYS
	_focus = _pair_center()
	_place(1.0)


func view_name() -> String:
	return VIEW_NAMES[view]


func cycle() -> void:
	set_view(((view + 1) % VIEW_NAMES.size()) as View)


func set_view(p_view: View) -> void:
	if p_view == View.ORBIT and view != View.ORBIT:
		_orbit_from_camera()
	view = p_view


func _unhandled_input(event: InputEvent) -> void:
	if event is InputEventMouseButton:
		var mb := event as InputEventMouseButton
		if mb.button_index == MOUSE_BUTTON_LEFT:
			_dragging = mb.pressed
		elif mb.pressed and mb.button_index == MOUSE_BUTTON_WHEEL_UP:
			orbit_distance = maxf(1.5, orbit_distance * 0.9)
		elif mb.pressed and mb.button_index == MOUSE_BUTTON_WHEEL_DOWN:
			orbit_distance = minf(12.0, orbit_distance * 1.1)
	elif event is InputEventMouseMotion and _dragging:
		var mm := event as InputEventMouseMotion
		set_view(View.ORBIT)
		orbit_yaw -= mm.relative.x * orbit_sensitivity
		orbit_pitch = clampf(orbit_pitch + mm.relative.y * orbit_sensitivity, -0.05, 1.3)


func _process(delta: float) -> void:
	_place(1.0 - exp(-smoothing * delta))


func _pair_center() -> Vector3:
	var c := (red.global_position + blue.global_position) / 2
	# a boxer down does not pull the view onto the canvas (the other one's head stays in frame)
	return Vector3(c.x, clampf(c.y, 0.85, 1.2), c.z)


## The vertical field of view (degrees) that keeps both boxers in frame from `eye`: their full
## height and their separation plus a margin, at their distance from the camera (so the view
## widens when they come close to the camera, not only when they part).
func _broadcast_fov(eye: Vector3, separation: float) -> float:
	var d := maxf(eye.distance_to(_focus), 1.0)
	var aspect := 16.0 / 9.0
	var viewport := get_viewport()
	if viewport != null and viewport.get_visible_rect().size.y > 0:
		var size := viewport.get_visible_rect().size
		aspect = size.x / size.y
	var half_height := 1.25  # head to feet of a standing boxer about the focus, with a margin
	var half_width := separation * 0.5 + 0.9
	var tan_half := maxf(half_height / d, half_width / (aspect * d))
	return clampf(rad_to_deg(2.0 * atan(tan_half)), 30.0, 70.0)


## Moves the camera a fraction `blend` of the way to where the current view wants it.
func _place(blend: float) -> void:
	_focus = _focus.lerp(_pair_center(), blend)
	var separation := Vector2(red.global_position.x - blue.global_position.x,
		red.global_position.z - blue.global_position.z).length()
	var eye: Vector3
	var look := _focus
	match view:
		View.BROADCAST:
			# dolly with the pair toward and away from the camera side (and half of their sideways
			# moves), so that a bout near the ropes does not fill the picture
			eye = broadcast_position + Vector3(_focus.x * 0.5, 0.0, _focus.z)
			camera.fov = lerpf(camera.fov, _broadcast_fov(eye, separation), blend)
		View.FOLLOW:
			camera.fov = lerpf(camera.fov, 55.0, blend)
			if player != null:
				var opponent := red if player == blue else blue
				var away := player.global_position - opponent.global_position
				away.y = 0
				away = away.normalized() if away.length() > 0.05 else Vector3.RIGHT
				var side := away.cross(Vector3.UP)
				eye = player.global_position + away * 3.0 + side * 1.2 + Vector3.UP * 0.9
				# Stay inside the ropes so that they do not cross the picture.
				eye.x = clampf(eye.x, -ring_half_size, ring_half_size)
				eye.z = clampf(eye.z, -ring_half_size, ring_half_size)
				look = opponent.global_position.lerp(player.global_position, 0.4)
			else:
				var line := red.global_position - blue.global_position
				line.y = 0
				var across := Vector3.UP.cross(line.normalized()) if line.length() > 0.05 else Vector3.BACK
				if across.z < 0:
					across = -across  # keep to the broadcast side so the view does not flip
				eye = _focus + across * maxf(3.2, separation * 1.6 + 2.0) + Vector3.UP * 0.6
		View.ORBIT:
			camera.fov = lerpf(camera.fov, 50.0, blend)
			var offset := Vector3(sin(orbit_yaw) * cos(orbit_pitch), sin(orbit_pitch), cos(orbit_yaw) * cos(orbit_pitch))
			eye = _focus + offset * orbit_distance
			blend = 1.0  # the mouse drives it directly
	camera.global_position = camera.global_position.lerp(eye, blend)
	if not camera.global_position.is_equal_approx(look):
		camera.look_at(look, Vector3.UP)


## Seeds the orbit angles from where the camera is now, so switching to ORBIT does not jump.
func _orbit_from_camera() -> void:
	var offset := camera.global_position - _focus
	orbit_distance = clampf(offset.length(), 1.5, 12.0)
	orbit_yaw = atan2(offset.x, offset.z)
	orbit_pitch = clampf(asin(offset.y / maxf(offset.length(), 0.001)), -0.05, 1.3)
