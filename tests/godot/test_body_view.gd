# Headless test of AIPArena's body view: the skinned boxer's Skeleton3D follows the MuJoCo bodies
# (every bone's global pose is its body's pose), the capsule view still draws and follows the
# geoms, the view switches both ways, and a missing body mesh falls back to capsules.
# Run by tests/python/test_body_view.py:  godot --headless --script res://test_body_view.gd
# Prints PASS/FAIL lines and quits with the number of failures.
extends SceneTree

const ARENA := "res://addons/aip/models/arena.xml"
const TOL := 1e-5

var failures := 0


func check(ok: bool, what: String, detail: String = "") -> void:
	print(("PASS " if ok else "FAIL ") + what + (("  (" + detail + ")") if detail != "" else ""))
	if not ok:
		failures += 1


func _process(_delta: float) -> bool:
	check_skinned_view()
	check_missing_mesh()
	print("RESULT %d failures" % failures)
	quit(failures)
	return true


func make_arena(mesh_path: String = "") -> AIPArena:
	var arena := AIPArena.new()
	arena.running = false
	if mesh_path != "":
		arena.body_mesh_path = mesh_path
	arena.model_path = ARENA
	root.add_child(arena)
	return arena


# Largest difference between the fighter's bone global poses and its MuJoCo body poses.
func pose_error(arena: AIPArena, fighter: String) -> float:
	var skeleton: Skeleton3D = arena.get_body_skeleton(fighter)
	var worst := 0.0
	for b in skeleton.get_bone_count():
		var bone := skeleton.get_bone_global_pose(b)
		var body := arena.get_body_transform(arena.find_body(fighter + "/" + skeleton.get_bone_name(b)))
		worst = max(worst, bone.origin.distance_to(body.origin))
		for k in 3:
			worst = max(worst, (bone.basis[k] - body.basis[k]).length())
	return worst


func geom_node(arena: AIPArena, name: String) -> MeshInstance3D:
	return arena.get_node_or_null(NodePath(name.replace("/", "_"))) as MeshInstance3D


func check_skinned_view() -> void:
	check(AIPArena.BODY_VIEW_SKINNED == 0 and AIPArena.BODY_VIEW_CAPSULES == 1
		and AIPArena.BodyView.BODY_VIEW_CAPSULES == 1, "body views bound as AIPArena.BODY_VIEW_*")
	var arena := make_arena()
	check(arena.is_loaded() and arena.body_view == AIPArena.BODY_VIEW_SKINNED, "the skinned view is the default")
	for fighter in arena.get_fighter_names():
		var skeleton = arena.get_body_skeleton(fighter)
		check(skeleton is Skeleton3D and skeleton.visible, "fighter %s has a visible Skeleton3D" % fighter)
		if not (skeleton is Skeleton3D):
			return
		var names := []
		for b in skeleton.get_bone_count():
			names.append(skeleton.get_bone_name(b))
		check(skeleton.get_bone_count() == 15 and "pelvis" in names and "left_hand" in names,
			"%s: one bone per MuJoCo body" % fighter, str(names))
		var mesh_node := skeleton.get_child(0) as MeshInstance3D
		var mesh: ArrayMesh = mesh_node.mesh as ArrayMesh if mesh_node else null
		var arrays: Array = mesh.surface_get_arrays(0) if mesh else []
		var n: int = (arrays[Mesh.ARRAY_VERTEX] as PackedVector3Array).size() if mesh else 0
		check(n > 1000 and (arrays[Mesh.ARRAY_BONES] as PackedInt32Array).size() == 4 * n
			and (arrays[Mesh.ARRAY_WEIGHTS] as PackedFloat32Array).size() == 4 * n
			and (arrays[Mesh.ARRAY_COLOR] as PackedColorArray).size() == n,
			"%s: a skinned mesh with bones, weights and colours per vertex" % fighter, "%d vertices" % n)
		check(mesh_node.skin != null and mesh_node.skin.get_bind_count() == skeleton.get_bone_count(),
			"%s: a Skin binds every bone" % fighter)
		check(mesh_node.skeleton == NodePath("..") and mesh_node.get_skin_reference() != null,
			"%s: the mesh is deformed by its Skeleton3D" % fighter, str(mesh_node.skeleton))
		check(not geom_node(arena, fighter + "/head").visible and geom_node(arena, "floor").visible,
			"%s: its capsules are hidden, the floor is not" % fighter)
	var red_glove: PackedColorArray = (arena.get_body_skeleton("red").get_child(0).mesh as ArrayMesh).surface_get_arrays(0)[Mesh.ARRAY_COLOR]
	var blue_glove: PackedColorArray = (arena.get_body_skeleton("blue").get_child(0).mesh as ArrayMesh).surface_get_arrays(0)[Mesh.ARRAY_COLOR]
	check(red_glove != blue_glove, "red and blue are coloured differently")

	check(pose_error(arena, "red") < TOL, "bones equal the bodies in the stand pose", "%.9f m" % pose_error(arena, "red"))
	var start: Vector3 = arena.get_body_transform(arena.find_body("red/right_hand")).origin
	for i in 60:
		arena.step(2)
	var moved: float = arena.get_body_transform(arena.find_body("red/right_hand")).origin.distance_to(start)
	var err := maxf(pose_error(arena, "red"), pose_error(arena, "blue"))
	check(moved > 0.01 and err < TOL, "after 120 steps every bone's global pose is its body's pose to 1e-5",
		"hand moved %.3f m, worst %.9f" % [moved, err])

	arena.body_view = AIPArena.BODY_VIEW_CAPSULES
	var head := geom_node(arena, "red/head")
	arena.step(2)
	var body_pose := arena.get_body_transform(arena.find_body("red/head"))
	# The head sphere sits 13.04 cm from its body's origin, unrotated (arena.xml: pos="0.01 0 0.13").
	var geom_pose := absf(head.transform.origin.distance_to(body_pose.origin) - 0.130384)
	for k in 3:
		geom_pose = maxf(geom_pose, (head.transform.basis[k] - body_pose.basis[k]).length())
	check(head.visible and not arena.get_body_skeleton("red").visible, "the capsule view shows the geoms, hides the body")
	check(geom_pose < TOL, "the capsules follow their bodies", "head geom off by %.9f" % geom_pose)
	arena.body_view = 7
	check(arena.body_view == AIPArena.BODY_VIEW_CAPSULES and arena.get_last_error().contains("body_view 7 refused"),
		"an unknown body_view is refused with a message", arena.get_last_error())
	for i in 10:
		arena.step(2)
	arena.body_view = AIPArena.BODY_VIEW_SKINNED
	check(arena.get_body_skeleton("red").visible and not head.visible and pose_error(arena, "red") < TOL,
		"back to the skinned view, the bones catch up at once", "%.9f m" % pose_error(arena, "red"))
	arena.free()


func check_missing_mesh() -> void:
	var arena := make_arena("res://no_such_body.bin")
	check(arena.is_loaded() and arena.get_body_skeleton("red") == null and geom_node(arena, "red/head").visible,
		"a missing body mesh falls back to the capsules")
	arena.free()
