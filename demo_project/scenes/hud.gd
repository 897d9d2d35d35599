# The heads-up display: scoreboard (hits landed and knockdowns per boxer, round and clock), the
# mode and camera view, a feed of the last hits, the big centre message (knockdown count, round
# breaks, result, pause) and the cost of the policies and the physics per tick.
extends CanvasLayer

const UI := preload("res://scenes/ui.gd")
const Bout := preload("res://scenes/bout.gd")

var bout: Bout = null
var arena: AIPArena = null
var mode_text := ""
var camera_text := ""
var warning := ""  # shown at the bottom (e.g. a missing policy or puppet clips)
var paused := false
var show_messages := true  # off under the start menu

var _red_score: Label
var _blue_score: Label
var _round: Label
var _clock: Label
var _mode: Label
var _camera: Label
var _cost: Label
var _center: Label
var _feed: Label
var _warning: Label
var _feed_lines: Array[String] = []
var _feed_age := 0.0
var _flash := ""  # a short centre message (round start), shown for _flash_left seconds
var _flash_left := 0.0
var _policy_us := 0.0  # per-tick averages (the policies run every other tick at 30 Hz)
var _physics_us := 0.0


func _ready() -> void:
	process_mode = Node.PROCESS_MODE_ALWAYS
	var root := Control.new()
	root.set_anchors_preset(Control.PRESET_FULL_RECT)
	root.mouse_filter = Control.MOUSE_FILTER_IGNORE
	add_child(root)
	move_child(root, 0)  # under the start menu and the controls card

	# Scoreboard, top centre.
	var board := UI.panel()
	board.set_anchors_preset(Control.PRESET_CENTER_TOP)
	board.grow_horizontal = Control.GROW_DIRECTION_BOTH
	board.position.y = 10
	root.add_child(board)
	var row := HBoxContainer.new()
	row.add_theme_constant_override("separation", 28)
	board.add_child(row)
	_red_score = _corner(row, "RED", UI.RED)
	var middle := VBoxContainer.new()
	middle.alignment = BoxContainer.ALIGNMENT_CENTER
	_round = UI.label("ROUND 1/3", 15, UI.DIM)
	_clock = UI.label("1:00", 30)
	for l in [_round, _clock]:
		l.horizontal_alignment = HORIZONTAL_ALIGNMENT_CENTER
		middle.add_child(l)
	row.add_child(middle)
	_blue_score = _corner(row, "BLUE", UI.BLUE)

	# Mode and camera, top left.
	var info := UI.panel(0.55)
	info.position = Vector2(14, 14)
	root.add_child(info)
	var info_box := VBoxContainer.new()
	info.add_child(info_box)
	_mode = UI.label("", 20)
	_camera = UI.label("", 14, UI.DIM)
	info_box.add_child(_mode)
	info_box.add_child(_camera)

	_feed = UI.label("", 15, UI.TEXT)
	_feed.set_anchors_preset(Control.PRESET_CENTER_TOP)
	_feed.grow_horizontal = Control.GROW_DIRECTION_BOTH
	_feed.horizontal_alignment = HORIZONTAL_ALIGNMENT_CENTER
	_feed.position.y = 108
	root.add_child(_feed)

	# The big message sits above the boxers, under the scoreboard.
	_center = UI.label("", 44)
	_center.set_anchors_preset(Control.PRESET_CENTER_TOP)
	_center.grow_horizontal = Control.GROW_DIRECTION_BOTH
	_center.horizontal_alignment = HORIZONTAL_ALIGNMENT_CENTER
	_center.position.y = 150
	root.add_child(_center)

	_cost = UI.label("", 13, UI.DIM)
	_cost.set_anchors_preset(Control.PRESET_BOTTOM_LEFT)
	_cost.grow_vertical = Control.GROW_DIRECTION_BEGIN
	_cost.position += Vector2(14, -10)
	root.add_child(_cost)

	_warning = UI.label("", 14, Color(1.0, 0.75, 0.3))
	_warning.set_anchors_preset(Control.PRESET_CENTER_BOTTOM)
	_warning.grow_horizontal = Control.GROW_DIRECTION_BOTH
	_warning.grow_vertical = Control.GROW_DIRECTION_BEGIN
	_warning.position.y -= 34
	root.add_child(_warning)


func _corner(row: HBoxContainer, title: String, color: Color) -> Label:
	var box := VBoxContainer.new()
	box.custom_minimum_size.x = 150
	var name_label := UI.label(title, 24, color)
	var score := UI.label("", 15)
	for l in [name_label, score]:
		l.horizontal_alignment = HORIZONTAL_ALIGNMENT_CENTER
		box.add_child(l)
	row.add_child(box)
	return score


## Connects to the bout's events (the feed and the flashes come from them).
func watch(p_bout: Bout, p_arena: AIPArena) -> void:
	bout = p_bout
	arena = p_arena
	bout.hit_scored.connect(_on_hit)
	bout.round_started.connect(func(n: int) -> void: flash("ROUND %d" % n, 1.5))


func flash(text: String, seconds: float) -> void:
	_flash = text
	_flash_left = seconds


func _on_hit(attacker: String, _target: String, body: String, speed: float) -> void:
	var part := body.get_slice("/", 1) if body.contains("/") else body
	_feed_lines.push_front("%s lands on the %s  %.1f m/s" % [attacker.to_upper(), part, speed])
	_feed_lines.resize(mini(_feed_lines.size(), 3))
	_feed_age = 0.0


func _process(delta: float) -> void:
	if bout == null:
		return
	_red_score.text = "hits %d   down %d" % [bout.hits["red"], bout.knockdowns["red"]]
	_blue_score.text = "hits %d   down %d" % [bout.hits["blue"], bout.knockdowns["blue"]]
	_round.text = "ROUND %d/%d" % [bout.round_number, bout.rounds]
	_clock.text = UI.clock_text(bout.clock_s) if bout.phase != Bout.Phase.BREAK else "break"
	_mode.text = mode_text
	_camera.text = camera_text

	_feed_age += delta
	_feed.text = "\n".join(_feed_lines) if _feed_age < 3.0 else ""
	_feed.modulate.a = clampf(3.0 - _feed_age, 0.0, 1.0)

	if not paused:
		var k := 1.0 - exp(-3.0 * delta)
		_policy_us = lerpf(_policy_us, arena.get_policy_usec(), k)
		_physics_us = lerpf(_physics_us, arena.get_physics_usec(), k)
	_cost.text = "policy %.0f us   physics %.0f us   per tick (%d substeps)\nbout %d   longest stand %.1f s" % [
		_policy_us, _physics_us, arena.substeps, bout.bouts, bout.longest_stand_s()]
	_warning.text = warning

	_flash_left -= delta
	_center.text = _center_message()


func _center_message() -> String:
	if not show_messages:
		return ""
	if paused:
		return "PAUSED"
	match bout.phase:
		Bout.Phase.OVER:
			return bout.result
		Bout.Phase.COUNT:
			var who := " & ".join(Array(bout.down).map(func(f: String) -> String: return f.to_upper()))
			return "%s DOWN\n%d" % [who, int(ceil(bout.count_s - bout.count_left_s + 0.001))]
		Bout.Phase.BREAK:
			return "END OF ROUND %d" % bout.round_number
	return _flash if _flash_left > 0.0 else ""
