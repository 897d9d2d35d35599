# Shows the arena model as MuJoCo steps it: the AIPArena node builds a mesh per geom and moves
# them every physics tick. Command-line options (after `--`):
#   --screenshot=PATH   save a PNG of frame --screenshot-frame (default 150), then keep running
extends Node3D

@onready var arena: AIPArena = $Arena
@onready var camera: Camera3D = $Camera
var screenshot_path := ""
var screenshot_frame := 150
var frame := 0


func _ready() -> void:
	for arg in OS.get_cmdline_user_args():
		if arg.begins_with("--screenshot="):
			screenshot_path = arg.trim_prefix("--screenshot=")
		elif arg.begins_with("--screenshot-frame="):
			screenshot_frame = int(arg.trim_prefix("--screenshot-frame="))
	camera.look_at_from_position(Vector3(0.4, 1.7, 4.4), Vector3(0.0, 0.9, 0.0))
	if not arena.is_loaded():
		push_error("arena_preview: the arena model did not load: " + arena.get_last_error())


func _process(_delta: float) -> void:
	frame += 1
	if screenshot_path != "" and frame == screenshot_frame:
		var image := get_viewport().get_texture().get_image()
		image.save_png(screenshot_path)
		print("screenshot: ", screenshot_path)
