# The demo: two physics-simulated boxers in a ring.
#   watch  AI against AI: the shipped commanded pair (each commander chooses its boxer's clips,
#          the tracker moves it), or with --watch-pair=policy the PD-target pair
#   spar   the player drives the blue boxer as a puppet; the red AI is the shipped commanded spar
#          AI (its commander chooses its clips, the tracker moves it, no help), or with
#          --spar-ai=policy the spar policy with its balance help
# The start menu shows first (a watch bout runs behind it). Command-line options (after `--`):
#   --mode=menu|watch|spar   start there (default: menu)
#   --camera=broadcast|follow|orbit
#   --screenshot=PATH        save a PNG of frame --screenshot-frame (default 150), keep running
#   --autoplay               in spar mode, a scripted player drives the blue boxer through the
#                            same input actions (steps and punches) until a key is pressed
#   --bout-noise=F           joint-velocity noise (std) at each reset so that bouts differ
#                            (default 0.05, the bench's; 0: every bout the same)
#   --bout-seed=N            seed of that noise (default 0: one launch replays the last)
#   --render-scale=F         draw the 3D view at F times the window's resolution (the HUD stays
#                            sharp); software rendering records faster with F below 1
#   --player-drive=physical|tracked|kinematic   how the player's boxer follows its clips in spar
#                            mode (tracked: the motor layer's tracker, a boxer with no help that
#                            can be knocked down: the commanded spar AI's own tracker against it,
#                            else policies/tracker.onnx; default tracked against the commanded
#                            spar AI, physical against the spar policy)
#   --watch-pair=DIR|policy  the watch pair: a commanded pair (docs/trainer.md "Commanded
#                            fighters"), DIR holding red_commander.onnx, blue_commander.onnx and
#                            tracker.onnx, the tracker they were trained with (res:// or a file
#                            path; default res://policies/commanded), or `policy`: the
#                            PD-target pair red.onnx and blue.onnx; spar keeps its own red
#   --spar-ai=PATH|policy    spar mode's red AI: a commander (PATH, res:// or a file path, e.g. an
#                            export's red_commander.onnx; default the shipped
#                            res://policies/commanded/red_commander.onnx) with the tracker.onnx it
#                            was trained with beside it, commanding red's clip player from the
#                            puppet clips, no balance help; or `policy`: the spar policy
extends Node3D

enum Mode { MENU, WATCH, SPAR }
const MODE_NAMES := ["menu", "watch", "spar"]
const Bout := preload("res://scenes/bout.gd")
const AutoPlay := preload("res://scenes/autoplay.gd")
const ImpactFx := preload("res://scenes/impact_fx.gd")
const SoundFx := preload("res://scenes/sound_fx.gd")

## Where the demo starts; the --mode= option overrides it.
@export var start_mode := "menu"
@export var puppet_clips_path := "res://puppet/clips.txt"
## Balance help for the red AI in spar mode (AIPFighter.balance_assist; B toggles it). The spar
## policy was trained with this help (env.partner_assist = 0.6); unhelped it goes down within
## seconds against the player's puppet. The --spar-assist= option sets it.
@export_range(0.0, 1.0, 0.05) var spar_assist := 0.6
var assist_on := true
## Red's policy in spar mode, where the file exists: an actor trained against partners with the
## spar mode's balance help (policies/spar/README.md). Otherwise red keeps its watch policy.
@export_file("*.onnx") var spar_policy_path := "res://policies/spar/red.onnx"
## The motor layer's tracker for the player's boxer on the tracked drive (--player-drive=tracked).
@export_file("*.onnx") var tracker_path := "res://policies/tracker.onnx"
## The player's boxer's drive in spar mode where --player-drive= does not name one: tracked
## against a commanded spar AI (on the AI's own tracker, the one it trained against), otherwise
## this (physical: the shipped tracker does not yet keep the boxer up on the puppet clips).
@export_enum("kinematic", "physical", "tracked") var player_drive := 1
var player_drive_asked := false
## A commanded watch pair (--watch-pair=DIR): a folder with red_commander.onnx,
## blue_commander.onnx and the tracker.onnx they were trained with; each boxer's commander
## chooses what its clip player plays and the tracker moves it (default: the shipped pair,
## docs/decisions.md "Watch mode defaults to the commanded pair"). Empty (--watch-pair=policy), or
## its files missing: the PD-target pair of the boxers' policy_path.
@export_dir var watch_pair_dir := "res://policies/commanded"
var watch_pair_asked := false
## The commanded spar AI (--spar-ai=PATH): red's commander in spar mode, with the tracker.onnx it was
## trained with in the same folder; it chooses what red's clip player (puppet_clips_path) plays and
## the tracker moves red, with no balance help. Empty (--spar-ai=policy), or its files missing: red
## on spar_policy_path.
@export_file("*.onnx") var spar_ai_path := "res://policies/commanded/red_commander.onnx"
var spar_ai_asked := false
var watch_policy_path := ""
var blue_watch_policy_path := ""

var mode := Mode.MENU
var screenshot_path := ""
var screenshot_frame := 150
var frame := 0
var autoplay_requested := false
var autoplay: AutoPlay = null
var impact_fx: ImpactFx = null
var sound_fx: SoundFx = null

@onready var arena: AIPArena = $Arena
@onready var red: AIPFighter = $Arena/Red
@onready var blue: AIPFighter = $Arena/Blue
@onready var bout: Bout = $Bout
@onready var player_input: Node = $PlayerInput
@onready var camera_rig: Node3D = $CameraRig
@onready var hud: CanvasLayer = $HUD
@onready var menu: Control = $HUD/StartMenu
@onready var controls_card: Control = $HUD/ControlsCard


func _ready() -> void:
	process_mode = Node.PROCESS_MODE_ALWAYS  # so that pause can be undone
	var camera_view := ""
	for arg in OS.get_cmdline_user_args():
		if arg.begins_with("--mode="):
			start_mode = arg.trim_prefix("--mode=")
		elif arg.begins_with("--camera="):
			camera_view = arg.trim_prefix("--camera=")
		elif arg.begins_with("--screenshot="):
			screenshot_path = arg.trim_prefix("--screenshot=")
		elif arg.begins_with("--screenshot-frame="):
			screenshot_frame = int(arg.trim_prefix("--screenshot-frame="))
		elif arg.begins_with("--spar-assist="):
			spar_assist = clampf(float(arg.trim_prefix("--spar-assist=")), 0.0, 1.0)
		elif arg == "--autoplay":
			autoplay_requested = true
		elif arg.begins_with("--player-drive="):
			var drive := ["kinematic", "physical", "tracked"].find(arg.trim_prefix("--player-drive="))
			if drive < 0:
				push_warning("demo: unknown %s (expected kinematic, physical or tracked)" % arg)
			else:
				player_drive = drive
				player_drive_asked = true
		elif arg.begins_with("--watch-pair="):
			watch_pair_dir = arg.trim_prefix("--watch-pair=")
			watch_pair_dir = "" if watch_pair_dir == "policy" else watch_pair_dir
			watch_pair_asked = watch_pair_dir != ""
		elif arg.begins_with("--spar-ai="):
			spar_ai_path = arg.trim_prefix("--spar-ai=")
			spar_ai_path = "" if spar_ai_path == "policy" else spar_ai_path
			spar_ai_asked = spar_ai_path != ""
		elif arg.begins_with("--bout-noise="):
			bout.start_qvel_noise = maxf(0.0, float(arg.trim_prefix("--bout-noise=")))
		elif arg.begins_with("--bout-seed="):
			bout.set_noise_seed(int(arg.trim_prefix("--bout-seed=")))
		elif arg.begins_with("--render-scale="):
			get_viewport().scaling_3d_scale = clampf(float(arg.trim_prefix("--render-scale=")), 0.25, 2.0)
	if not arena.is_loaded():
		push_error("demo: the arena model did not load: " + arena.get_last_error())
		return
	# The ring's canvas is the floor: hide the arena's own floor plane.
	var floor_mesh := arena.get_node_or_null("floor")
	if floor_mesh != null:
		floor_mesh.visible = false
	_simplify_geom_meshes()
	watch_policy_path = red.policy_path
	blue_watch_policy_path = blue.policy_path
	autoplay = AutoPlay.new()
	autoplay.name = "AutoPlay"
	autoplay.process_mode = Node.PROCESS_MODE_PAUSABLE
	add_child(autoplay)
	impact_fx = ImpactFx.new()
	impact_fx.name = "ImpactFx"
	impact_fx.arena = arena
	add_child(impact_fx)
	bout.hit_scored.connect(impact_fx.flash)
	sound_fx = SoundFx.new()
	sound_fx.name = "SoundFx"
	sound_fx.arena = arena
	add_child(sound_fx)
	bout.hit_scored.connect(sound_fx.hit)
	bout.round_started.connect(sound_fx.ring_bell)
	bout.round_ended.connect(sound_fx.ring_bell)
	hud.watch(bout, arena)
	menu.chosen.connect(func(m: String) -> void: set_mode(MODE_NAMES.find(m) as Mode))
	if camera_view in camera_rig.VIEW_NAMES:
		camera_rig.set_view(camera_rig.VIEW_NAMES.find(camera_view))
	var wanted := MODE_NAMES.find(start_mode)
	if wanted < 0:
		push_warning("demo: unknown --mode=%s (expected one of %s); showing the menu" % [start_mode, MODE_NAMES])
		wanted = Mode.MENU
	set_mode(wanted as Mode)


## Switches between the menu (a watch bout behind it), watch and spar; starts a new fight.
func set_mode(p_mode: Mode) -> void:
	mode = p_mode
	var warnings: PackedStringArray = []
	var spar := mode == Mode.SPAR
	if spar and blue.puppet_clips_path == "":
		if FileAccess.file_exists(puppet_clips_path):
			blue.puppet_clips_path = puppet_clips_path
	if spar and blue.puppet_clips_path != "":
		blue.set_control(AIPFighter.CONTROL_PUPPET, blue_watch_policy_path)
	else:
		blue.set_control(AIPFighter.CONTROL_POLICY, blue_watch_policy_path)
	if spar and blue.get_active_mode() != AIPFighter.CONTROL_PUPPET:
		warnings.append("spar needs the puppet clips (%s): run `make data` and " % puppet_clips_path
			+ "`.venv/bin/python -m aip.motion puppet -o demo_project/puppet/clips.txt`")
		mode = Mode.WATCH
	_apply_watch_pair(warnings)
	_apply_player_drive(warnings)
	_apply_assist()
	for f: AIPFighter in [red, blue]:
		if f.get_active_mode() == AIPFighter.CONTROL_PASSIVE:
			warnings.append("%s is passive: %s" % [f.fighter, f.get_last_error()])
	player_input.fighter = blue
	player_input.opponent = red
	player_input.enabled = mode == Mode.SPAR
	autoplay.enabled = autoplay_requested and mode == Mode.SPAR
	camera_rig.player = blue if mode == Mode.SPAR else null
	menu.visible = mode == Mode.MENU
	hud.show_messages = mode != Mode.MENU
	controls_card.visible = mode == Mode.SPAR
	hud.warning = "\n".join(warnings)
	bout.new_fight()
	_set_paused(false)


func _process(_delta: float) -> void:
	frame += 1
	_handle_actions()
	hud.mode_text = ["WATCH  ·  AI vs AI", "WATCH  ·  AI vs AI", "SPAR  ·  you are BLUE"][mode]
	if red.get_active_mode() == AIPFighter.CONTROL_COMMANDED:
		hud.mode_text += "  ·  commanded" if mode != Mode.SPAR else "  ·  commanded AI"
	hud.camera_text = "camera: %s (C)   ·   controls (H)" % camera_rig.view_name()
	if mode == Mode.SPAR:
		hud.camera_text += "\nyou: %s%s" % [blue.get_current_command(), "   auto-face" if player_input.auto_face else ""]
		if red.get_active_mode() == AIPFighter.CONTROL_COMMANDED:
			hud.camera_text += "\nAI balance help: none (commanded AI)"
		else:
			hud.camera_text += "\nAI balance help: %s (B)" % ("%d%%" % roundi(100 * red.balance_assist) if red.balance_assist > 0 else "off")
		if autoplay.enabled:
			hud.camera_text += "   (autoplay: press any key to take over)"
	if screenshot_path != "" and frame == screenshot_frame:
		_save_screenshot()


func _handle_actions() -> void:
	if mode == Mode.MENU:
		if Input.is_action_just_pressed("start_watch"):
			set_mode(Mode.WATCH)
		elif Input.is_action_just_pressed("start_spar"):
			set_mode(Mode.SPAR)
		return
	if Input.is_action_just_pressed("menu"):
		set_mode(Mode.MENU)
	elif Input.is_action_just_pressed("switch_mode"):
		set_mode(Mode.SPAR if mode == Mode.WATCH else Mode.WATCH)
	elif Input.is_action_just_pressed("reset_bout"):
		arena.reset()
	elif Input.is_action_just_pressed("pause"):
		_set_paused(not get_tree().paused)
	if Input.is_action_just_pressed("toggle_controls"):
		controls_card.visible = not controls_card.visible
	if Input.is_action_just_pressed("toggle_body_view"):  # the debug view: MuJoCo's geoms
		var skinned := arena.body_view == AIPArena.BODY_VIEW_SKINNED
		arena.body_view = AIPArena.BODY_VIEW_CAPSULES if skinned else AIPArena.BODY_VIEW_SKINNED
	if Input.is_action_just_pressed("cycle_camera"):
		camera_rig.cycle()
	if Input.is_action_just_pressed("toggle_assist") and mode == Mode.SPAR:
		assist_on = not assist_on
		_apply_assist()


## Red's spar policy in spar mode (where there is one), its watch policy otherwise.
func _apply_red_policy() -> void:
	var wanted := watch_policy_path
	if mode == Mode.SPAR and spar_policy_path != "" and FileAccess.file_exists(spar_policy_path):
		wanted = spar_policy_path
	if red.policy_path != wanted:
		red.policy_path = wanted


## Outside spar mode, both boxers on the commanded pair of watch_pair_dir where it is complete; in
## spar mode red on the commanded spar AI where there is one (_apply_spar_ai); otherwise red on
## _apply_red_policy's policy.
func _apply_watch_pair(r_warnings: PackedStringArray) -> void:
	var commanded := watch_pair_dir != "" and mode != Mode.SPAR
	if commanded:
		var missing: PackedStringArray = []
		for path in [_pair_file("red_commander.onnx"), _pair_file("blue_commander.onnx"), _pair_file("tracker.onnx"), puppet_clips_path]:
			if not FileAccess.file_exists(path):
				missing.append(path)
		if not missing.is_empty():
			if watch_pair_asked:
				r_warnings.append("--watch-pair=%s: missing %s; watching the policy pair" % [watch_pair_dir, ", ".join(missing)])
			commanded = false
	if commanded:
		for f: AIPFighter in [red, blue]:
			f.puppet_clips_path = puppet_clips_path
			f.tracker_path = _pair_file("tracker.onnx")
			f.set_control(AIPFighter.CONTROL_COMMANDED, _pair_file(f.fighter + "_commander.onnx"))
	elif not _apply_spar_ai(r_warnings):
		if red.control_mode == AIPFighter.CONTROL_COMMANDED:  # set_mode set blue's
			red.set_control(AIPFighter.CONTROL_POLICY, watch_policy_path)
		_apply_red_policy()


func _pair_file(file_name: String) -> String:
	return watch_pair_dir.path_join(file_name)


## In spar mode, red commanded by spar_ai_path, the tracker.onnx beside it and the puppet clips,
## where all are there and load; true if red is commanded so. Otherwise the caller puts red back
## on its policy, and a missing or refused file asked for is named in r_warnings.
func _apply_spar_ai(r_warnings: PackedStringArray) -> bool:
	if mode != Mode.SPAR or spar_ai_path == "":
		return false
	var tracker := spar_ai_path.get_base_dir().path_join("tracker.onnx")
	var missing: PackedStringArray = []
	for path in [spar_ai_path, tracker, puppet_clips_path]:
		if not FileAccess.file_exists(path):
			missing.append(path)
	if not missing.is_empty():
		if spar_ai_asked:
			r_warnings.append("--spar-ai=%s: missing %s; red keeps its spar policy" % [spar_ai_path, ", ".join(missing)])
		return false
	red.puppet_clips_path = puppet_clips_path
	red.tracker_path = tracker
	red.set_control(AIPFighter.CONTROL_COMMANDED, spar_ai_path)
	if red.get_active_mode() == AIPFighter.CONTROL_COMMANDED:
		return true
	r_warnings.append("--spar-ai=%s: %s; red keeps its spar policy" % [spar_ai_path, red.get_last_error()])
	return false


## The player's boxer on the drive of --player-drive (tracked only where the tracker is shipped).
## Against a commanded spar AI it follows the AI's own tracker, the one the AI trained against.
func _apply_player_drive(r_warnings: PackedStringArray) -> void:
	var against_commander := mode == Mode.SPAR and red.get_active_mode() == AIPFighter.CONTROL_COMMANDED
	var drive := player_drive
	if not player_drive_asked and against_commander:
		drive = AIPFighter.PUPPET_DRIVE_TRACKED
	if drive == AIPFighter.PUPPET_DRIVE_TRACKED:
		var tracker := tracker_path
		if against_commander:
			tracker = red.tracker_path
		if not FileAccess.file_exists(tracker):
			r_warnings.append("--player-drive=tracked needs %s (make ship-tracker); the drive stays physical" % tracker)
			blue.puppet_drive = AIPFighter.PUPPET_DRIVE_PHYSICAL
			return
		blue.tracker_path = tracker
	blue.puppet_drive = drive


## The red AI gets its balance help in spar mode only (watch mode is the pair as trained), and
## none when commanded (it was trained on the tracked drive, which has none).
func _apply_assist() -> void:
	var helped := mode == Mode.SPAR and assist_on and red.get_active_mode() != AIPFighter.CONTROL_COMMANDED
	red.balance_assist = spar_assist if helped else 0.0
	blue.balance_assist = 0.0


func _set_paused(p_paused: bool) -> void:
	get_tree().paused = p_paused
	hud.paused = p_paused


## The arena draws its geoms with Godot's default primitive meshes (64 segments a circle);
## a quarter of that looks the same at this distance and keeps software rendering fast.
func _simplify_geom_meshes() -> void:
	for child in arena.get_children():
		var mesh_instance := child as MeshInstance3D
		if mesh_instance == null:
			continue
		var mesh := mesh_instance.mesh
		if mesh is CapsuleMesh:
			(mesh as CapsuleMesh).radial_segments = 16
			(mesh as CapsuleMesh).rings = 4
		elif mesh is SphereMesh:
			(mesh as SphereMesh).radial_segments = 16
			(mesh as SphereMesh).rings = 8


func _save_screenshot() -> void:
	var image := get_viewport().get_texture().get_image()
	if image == null or image.is_empty():
		push_warning("demo: no rendered image to save (headless?)")
		return
	var error := image.save_png(screenshot_path)
	if error != OK:
		push_error("demo: cannot write the screenshot %s (error %d)" % [screenshot_path, error])
		return
	print("screenshot: ", screenshot_path)
	# Where each boxer is in the picture (pixel rectangle of its bodies), for checks of the image.
	var camera := get_viewport().get_camera_3d()
	for f: AIPFighter in [red, blue]:
		var points: Array[Vector2] = []
		for body in arena.get_body_count():
			if arena.get_body_name(body).begins_with(f.fighter + "/"):
				points.append(camera.unproject_position(arena.get_body_transform(body).origin))
		var rect := Rect2(points[0], Vector2.ZERO)
		for p in points:
			rect = rect.expand(p)
		print("screenshot-boxer %s %d %d %d %d" % [f.fighter, rect.position.x, rect.position.y, rect.end.x, rect.end.y])
