# The boxing ring around the arena: a raised canvas, four corner posts with pads (red corner,
# blue corner, two neutral), three ropes a side, the hall floor and a dim crowd. Built from
# primitive meshes at start-up so that it stays cheap for software rendering. The canvas top is
# at y = 0, where MuJoCo's floor is, so the boxers stand on it.
extends Node3D

## Half the distance between opposite ropes (m).
@export var half_size := 3.0
## Height of the canvas above the hall floor (m).
@export var platform_height := 0.9
@export var rope_heights: PackedFloat32Array = PackedFloat32Array([0.45, 0.85, 1.25])
@export var crowd_rows := 4
@export var canvas_color := Color(0.78, 0.8, 0.84)
@export var apron_color := Color(0.1, 0.12, 0.2)
@export var rope_color := Color(0.92, 0.92, 0.92)
@export var floor_color := Color(0.07, 0.07, 0.09)

const POST_HEIGHT := 1.45
const EDGE := 0.35  # canvas beyond the ropes


func _ready() -> void:
	var s := half_size + EDGE
	# Canvas and platform: one box whose top face is the canvas.
	_box("Canvas", Vector3(2 * s, 0.06, 2 * s), Vector3(0, -0.03, 0), canvas_color, 0.95)
	_box("Platform", Vector3(2 * s + 0.1, platform_height - 0.06, 2 * s + 0.1),
		Vector3(0, -0.06 - (platform_height - 0.06) / 2, 0), apron_color, 0.7)
	_canvas_markings()
	_box("HallFloor", Vector3(40, 0.1, 40), Vector3(0, -platform_height - 0.05, 0), floor_color, 1.0)
	# Posts and pads: red corner behind the red boxer (-x), blue behind the blue one (+x).
	var corners := [Vector3(-1, 0, -1), Vector3(1, 0, 1), Vector3(-1, 0, 1), Vector3(1, 0, -1)]
	var pad_colors := [Color(0.75, 0.08, 0.08), Color(0.1, 0.22, 0.8), Color(0.9, 0.9, 0.9), Color(0.9, 0.9, 0.9)]
	for i in corners.size():
		var c: Vector3 = corners[i] * half_size
		_cylinder("Post%d" % i, 0.06, POST_HEIGHT, c + Vector3(0, POST_HEIGHT / 2, 0), Color(0.55, 0.56, 0.6), 0.4)
		_cylinder("Pad%d" % i, 0.11, 1.0, c + Vector3(0, 0.85, 0), pad_colors[i], 0.8)
	# Ropes: a thin cylinder per side and height, from post to post.
	for h in rope_heights:
		for i in 4:
			var a: Vector3 = [Vector3(-1, 0, -1), Vector3(1, 0, -1), Vector3(1, 0, 1), Vector3(-1, 0, 1)][i] * half_size
			var b: Vector3 = [Vector3(1, 0, -1), Vector3(1, 0, 1), Vector3(-1, 0, 1), Vector3(-1, 0, -1)][i] * half_size
			_rope(a + Vector3(0, h, 0), b + Vector3(0, h, 0))
	#_crowd(s)


func _material(color: Color, roughness: float) -> StandardMaterial3D:
	var m := StandardMaterial3D.new()
	m.albedo_color = color
	m.roughness = roughness
	return m


func _add(node_name: String, mesh: Mesh, where: Transform3D, color: Color, roughness: float) -> MeshInstance3D:
	var mi := MeshInstance3D.new()
	mi.name = node_name
	mi.mesh = mesh
	mi.material_override = _material(color, roughness)
	mi.transform = where
	add_child(mi)
	return mi


func _box(node_name: String, size: Vector3, center: Vector3, color: Color, roughness: float) -> MeshInstance3D:
	var mesh := BoxMesh.new()
	mesh.size = size
	return _add(node_name, mesh, Transform3D(Basis(), center), color, roughness)


func _cylinder(node_name: String, radius: float, height: float, center: Vector3, color: Color,
		roughness: float) -> MeshInstance3D:
	var mesh := CylinderMesh.new()
	mesh.top_radius = radius
	mesh.bottom_radius = radius
	mesh.height = height
	mesh.radial_segments = 12
	mesh.rings = 1
	return _add(node_name, mesh, Transform3D(Basis(), center), color, roughness)


func _rope(a: Vector3, b: Vector3) -> void:
	var mesh := CylinderMesh.new()
	mesh.top_radius = 0.022
	mesh.bottom_radius = 0.022
	mesh.height = a.distance_to(b)
	mesh.radial_segments = 6
	mesh.rings = 1
	# A cylinder runs along its local y: turn y onto the rope's direction.
	var dir := (b - a).normalized()
	var side := dir.cross(Vector3.UP).normalized()
	var basis := Basis(side, dir, side.cross(dir))
	var mi := _add("Rope", mesh, Transform3D(basis, (a + b) / 2), rope_color, 0.6)
	mi.cast_shadow = GeometryInstance3D.SHADOW_CASTING_SETTING_OFF


## A centre circle and the project's name on the canvas, a few millimetres above it.
func _canvas_markings() -> void:
	var disc := CylinderMesh.new()
	disc.top_radius = 1.3
	disc.bottom_radius = 1.3
	disc.height = 0.004
	disc.radial_segments = 48
	disc.rings = 1
	var mi := _add("CentreCircle", disc, Transform3D(Basis(), Vector3(0, 0.002, 0)), Color(0.62, 0.66, 0.74), 0.95)
	mi.cast_shadow = GeometryInstance3D.SHADOW_CASTING_SETTING_OFF
	for side in [-1.0, 1.0]:
		var label := Label3D.new()
		label.text = "AIP BOXERS"
		label.font_size = 160
		label.pixel_size = 0.004
		label.modulate = Color(0.3, 0.34, 0.5, 0.9)
		label.outline_size = 0
		label.shaded = true
		# Lying flat on the canvas, readable from the side it faces.
		label.transform = Transform3D(Basis(Vector3.RIGHT, -PI / 2).rotated(Vector3.UP, 0.0 if side > 0 else PI),
			Vector3(0, 0.005, side * (half_size - 0.8)))
		add_child(label)
	# The name on the apron, facing the broadcast camera (+z).
	var apron := Label3D.new()
	apron.text = "AIP  BOXERS"
	apron.font_size = 120
	apron.pixel_size = 0.004
	apron.modulate = Color(0.85, 0.86, 0.9)
	apron.outline_size = 0
	apron.transform = Transform3D(Basis(), Vector3(0, -platform_height / 2, half_size + EDGE + 0.055))
	add_child(apron)


## Rows of spectators as one MultiMesh of boxes (one draw call), dimly coloured, on four sides.
func _crowd(ring_edge: float) -> void:
	var mesh := BoxMesh.new()
	mesh.size = Vector3(0.42, 1.1, 0.3)
	var mm := MultiMesh.new()
	mm.transform_format = MultiMesh.TRANSFORM_3D
	mm.use_colors = true
	mm.mesh = mesh
	var spots: Array[Transform3D] = []
	var rng := RandomNumberGenerator.new()
	rng.seed = 7
	for row in crowd_rows:
		var d := ring_edge + 2.2 + row * 0.9
		var y := -platform_height + 0.55 + row * 0.35
		var n := int(2 * d / 0.6)
		for side in 4:
			for k in n:
				var t := -d + (k + 0.5) * (2 * d / n) + rng.randf_range(-0.08, 0.08)
				var p := Vector3(t, y + rng.randf_range(-0.06, 0.1), d)
				var facing := Basis(Vector3.UP, side * PI / 2)
				spots.append(Transform3D(facing, facing * p))
	mm.instance_count = spots.size()
	for i in spots.size():
		mm.set_instance_transform(i, spots[i])
		var shade := rng.randf_range(0.12, 0.32)
		mm.set_instance_color(i, Color(shade * rng.randf_range(0.8, 1.3), shade, shade * rng.randf_range(0.8, 1.4)))
	var mmi := MultiMeshInstance3D.new()
	mmi.name = "Crowd"
	mmi.multimesh = mm
	var mat := StandardMaterial3D.new()
	mat.vertex_color_use_as_albedo = true
	mat.roughness = 1.0
	mmi.material_override = mat
	mmi.cast_shadow = GeometryInstance3D.SHADOW_CASTING_SETTING_OFF
	add_child(mmi)
