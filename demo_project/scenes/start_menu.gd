# The start menu: the game's name, the two modes and how to pick them. The watch bout runs
# behind it. Emits `chosen` with "watch" or "spar" (its buttons: mouse, or arrows / d-pad and
# Enter / gamepad A; the 1 and 2 keys are the start_watch / start_spar actions of the main scene).
extends Control

signal chosen(mode: String)

const UI := preload("res://scenes/ui.gd")


func _ready() -> void:
	process_mode = Node.PROCESS_MODE_ALWAYS
	set_anchors_and_offsets_preset(Control.PRESET_FULL_RECT)
	var dim := ColorRect.new()
	dim.color = Color(0, 0, 0, 0.35)
	dim.set_anchors_preset(Control.PRESET_FULL_RECT)
	add_child(dim)

	var center := CenterContainer.new()
	center.name = "Center"
	center.set_anchors_preset(Control.PRESET_FULL_RECT)
	add_child(center)
	var card := UI.panel(0.82)
	card.name = "Card"
	center.add_child(card)
	var box := VBoxContainer.new()
	box.name = "Box"
	box.add_theme_constant_override("separation", 14)
	card.add_child(box)

	var title := UI.label("AIP BOXERS", 52)
	var sub := UI.label("Physics-simulated boxers trained with Adversarial Interaction Priors,\n"
		+ "simulated by MuJoCo inside Godot", 16, UI.DIM)
	for l in [title, sub]:
		l.horizontal_alignment = HORIZONTAL_ALIGNMENT_CENTER
		box.add_child(l)
	box.add_child(_button("1   WATCH     two AI boxers, red against blue", "watch", "Watch"))
	box.add_child(_button("2   SPAR      you are BLUE, the red AI answers", "spar", "Spar"))
	var hint := UI.label("H shows the controls   ·   Tab switches modes in the ring   ·   Esc comes back here", 14, UI.DIM)
	hint.horizontal_alignment = HORIZONTAL_ALIGNMENT_CENTER
	box.add_child(hint)
	visibility_changed.connect(_focus_first)
	_focus_first.call_deferred()


func _focus_first() -> void:
	if is_visible_in_tree():
		($Center/Card/Box/Watch as Button).grab_focus()


func _button(text: String, mode: String, node_name: String) -> Button:
	var b := Button.new()
	b.name = node_name
	b.text = text
	b.alignment = HORIZONTAL_ALIGNMENT_LEFT
	b.add_theme_font_size_override("font_size", 22)
	b.custom_minimum_size = Vector2(560, 52)
	b.pressed.connect(func() -> void: chosen.emit(mode))
	return b
