# The on-screen controls card (the toggle_controls action, H, shows and hides it).
extends PanelContainer

const UI := preload("res://scenes/ui.gd")

const ROWS := [
	["", "SPAR (you are blue)"],
	["W A S D  /  left stick", "step forward, left, back, right"],
	["Q  E  /  LB RB, right stick", "turn (or drag with the right mouse button)"],
	["F  /  d-pad right", "auto-face the opponent on / off"],
	["J  /  X", "jab"],
	["K  /  Y", "cross"],
	["L  /  B", "hook"],
	["Space  /  A", "dodge"],
	["B  /  left stick press", "the AI's balance help on / off"],
	["", "ALWAYS"],
	["Tab or M  /  Back", "switch watch / spar"],
	["R  /  d-pad down", "reset the bout"],
	["P  /  Start", "pause"],
	["C  /  d-pad up", "camera: broadcast, follow, orbit"],
	["V", "bodies: skinned / capsules (debug)"],
	["left mouse drag, wheel", "orbit and zoom the camera"],
	["H  /  d-pad left", "this card"],
	["Esc", "start menu"],
]


func _ready() -> void:
	process_mode = Node.PROCESS_MODE_ALWAYS
	var style := StyleBoxFlat.new()
	style.bg_color = Color(0.05, 0.06, 0.09, 0.78)
	style.set_corner_radius_all(8)
	style.set_content_margin_all(12)
	add_theme_stylebox_override("panel", style)
	var grid := GridContainer.new()
	grid.columns = 2
	grid.add_theme_constant_override("h_separation", 16)
	grid.add_theme_constant_override("v_separation", 1)
	add_child(grid)
	for row: Array in ROWS:
		var is_heading: bool = row[0] == ""
		grid.add_child(UI.label(row[0], 13, UI.DIM))
		grid.add_child(UI.label(row[1], 14 if is_heading else 13, UI.BLUE if is_heading else UI.TEXT))
	# Bottom right corner, once the grid has given the card its size.
	grow_horizontal = Control.GROW_DIRECTION_BEGIN
	grow_vertical = Control.GROW_DIRECTION_BEGIN
	set_anchors_and_offsets_preset(Control.PRESET_BOTTOM_RIGHT, Control.PRESET_MODE_MINSIZE, 14)
