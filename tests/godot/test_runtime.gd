# Headless runtime test of the AIP extension. Run by tests/python/test_godot_runtime.py, which
# writes the fixtures (MJCF, ONNX models and the values Python's MuJoCo and onnxruntime gave)
# and passes their folder after `--`:  godot --headless --script res://test_runtime.gd -- DIR
# Prints one PASS or FAIL line per check and quits with the number of failures.
extends SceneTree

var failures := 0
var fixtures := ""
var arena_in_tree: Node3D = null
var frames := 0
var tick_time_before := 0.0


func check(ok: bool, what: String, detail: String = "") -> void:
	if ok:
		print("PASS ", what, ("  (" + detail + ")") if detail != "" else "")
	else:
		failures += 1
		print("FAIL ", what, ("  (" + detail + ")") if detail != "" else "")


func read_json(name: String) -> Variant:
	var text := FileAccess.get_file_as_string(fixtures.path_join(name))
	return JSON.parse_string(text)


func _initialize() -> void:
	var args := OS.get_cmdline_user_args()
	if args.is_empty():
		print("FAIL usage: pass the fixture folder after --")
		quit(1)
		return
	fixtures = args[0]

	check(ClassDB.class_exists("AIPArena"), "extension loaded and class registered: AIPArena")
	check(ClassDB.class_exists("AIPPolicyModel"), "class registered: AIPPolicyModel")
	if failures > 0:
		quit(failures)
		return
	check(ClassDB.get_parent_class("AIPArena") == "Node3D", "AIPArena derives from Node3D")
	check_mjcf()
	check_onnx()
	check_bad_inputs()
	check_call_paths()
	# The physics-tick check needs the tree: it runs in _process below.
	arena_in_tree = ClassDB.instantiate("AIPArena")
	arena_in_tree.model_path = fixtures.path_join("chain.xml")
	arena_in_tree.substeps = 3
	root.add_child(arena_in_tree)


func _process(_delta: float) -> bool:
	frames += 1
	if frames == 1:
		tick_time_before = arena_in_tree.get_time()
	if frames < 10:
		return false
	var advanced: float = arena_in_tree.get_time() - tick_time_before
	check(arena_in_tree.is_loaded(), "AIPArena loads model_path in _ready")
	check(advanced > 0.0, "AIPArena steps in _physics_process", "time advanced %.4f s" % advanced)
	var meshes := 0
	for child in arena_in_tree.get_children():
		if child is MeshInstance3D:
			meshes += 1
	check(meshes >= 3, "AIPArena built meshes for its geoms", "%d MeshInstance3D children" % meshes)
	print("RESULT %d failures" % failures)
	quit(failures)
	return true


func check_mjcf() -> void:
	var expected: Dictionary = read_json("chain_expected.json")
	var arena = ClassDB.instantiate("AIPArena")
	var ok: bool = arena.load_model(fixtures.path_join("chain.xml"))
	check(ok, "MJCF loaded", arena.get_last_error())
	if not ok:
		arena.free()
		return
	check(arena.get_body_count() == int(expected["nbody"]), "body count matches Python MuJoCo",
		"%d" % arena.get_body_count())
	var steps: int = int(expected["steps"])
	arena.step(steps)
	var mine: PackedFloat64Array = arena.get_body_positions()
	var theirs: Array = expected["xpos"]
	var err := 0.0
	for i in range(theirs.size()):
		err = max(err, abs(mine[i] - float(theirs[i])))
	check(mine.size() == theirs.size() and err <= 1e-9,
		"MJCF stepped %d steps matches Python MuJoCo to 1e-9" % steps, "max |dx| = %s m" % String.num_scientific(err))
	var qpos: PackedFloat64Array = arena.get_qpos()
	var qerr := 0.0
	var theirs_q: Array = expected["qpos"]
	for i in range(theirs_q.size()):
		qerr = max(qerr, abs(qpos[i] - float(theirs_q[i])))
	check(qpos.size() == theirs_q.size() and qerr <= 1e-9, "qpos matches Python MuJoCo to 1e-9",
		"max |dq| = %s" % String.num_scientific(qerr))
	var tip: int = arena.find_body("tip")
	var xf: Transform3D = arena.get_body_transform(tip)
	# z-up MuJoCo to y-up Godot: Godot (x, y, z) = MuJoCo (x, z, -y).
	var p := Vector3(mine[3 * tip], mine[3 * tip + 2], -mine[3 * tip + 1])
	check(xf.origin.distance_to(p) < 1e-5, "body transform converted to y-up", str(xf.origin))
	arena.free()


func check_onnx() -> void:
	var expected: Dictionary = read_json("tiny_expected.json")
	var model = ClassDB.instantiate("AIPPolicyModel")
	var ok: bool = model.load(fixtures.path_join("tiny.onnx"), {"obs": [1, 4]}, {"act": [1, 3]})
	check(ok, "ONNX model loaded with its signature checked", model.get_last_error())
	if not ok:
		return
	check(model.get_metadata().get("purpose", "") == "test", "ONNX metadata read", str(model.get_metadata()))
	var worst := 0.0
	for case in expected["cases"]:
		var out: Dictionary = model.run({"obs": PackedFloat32Array(case["obs"])})
		var act: PackedFloat32Array = out.get("act", PackedFloat32Array())
		if act.size() != case["act"].size():
			worst = INF
			break
		for i in range(act.size()):
			worst = max(worst, abs(act[i] - float(case["act"][i])))
	check(worst <= 1e-6, "ONNX output matches onnxruntime in Python to 1e-6", "max |da| = %s" % String.num_scientific(worst))


func check_bad_inputs() -> void:
	var arena = ClassDB.instantiate("AIPArena")
	check(not arena.load_model(fixtures.path_join("missing.xml")) and arena.get_last_error().contains("missing.xml")
		and not arena.is_loaded(), "missing MJCF refused, node inert", arena.get_last_error())
	check(not arena.load_model(fixtures.path_join("malformed.xml")) and arena.get_last_error() != ""
		and not arena.is_loaded(), "malformed MJCF refused, node inert", arena.get_last_error())
	check(not arena.step(1), "stepping an inert arena does nothing")
	arena.free()

	var model = ClassDB.instantiate("AIPPolicyModel")
	check(not model.load(fixtures.path_join("missing.onnx"), {}, {}) and not model.is_loaded(),
		"missing ONNX refused", model.get_last_error())
	check(not model.load(fixtures.path_join("garbage.onnx"), {}, {}) and not model.is_loaded(),
		"malformed ONNX refused", model.get_last_error())
	check(not model.load(fixtures.path_join("tiny.onnx"), {"obs": [1, 8]}, {"act": [1, 3]})
		and model.get_last_error().contains("shape") and not model.is_loaded(),
		"ONNX with the wrong input shape refused", model.get_last_error())
	check(not model.load(fixtures.path_join("tiny.onnx"), {"state": [1, 4]}, {"act": [1, 3]})
		and model.get_last_error().contains("state"), "ONNX with the wrong input name refused",
		model.get_last_error())
	check(model.run({}).is_empty(), "running an unloaded model returns nothing")


func check_call_paths() -> void:
	# Object.call goes through call_func (Variant arguments); typed calls through ptrcall.
	var arena = ClassDB.instantiate("AIPArena")
	arena.call("set_substeps", 5)
	check(arena.call("get_substeps") == 5, "call() path sets and gets a property")
	var typed: AIPArena = arena
	typed.substeps = 7
	check(typed.get_substeps() == 7, "ptrcall path sets and gets a property")
	var props := []
	for p in arena.get_property_list():
		props.append(p["name"])
	check("model_path" in props and "substeps" in props, "properties visible to the inspector")
	check(arena.has_signal("simulation_diverged"), "signal registered")
	arena.free()
