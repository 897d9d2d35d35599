# The boxing ring around the arena: a raised canvas, four corner posts with pads (red corner,
# blue corner, two neutral), three ropes a side, the hall floor, a dim crowd, and a soft shadow
# under each boxer. Built from primitive meshes at start-up and kept cheap for software
# rendering (see _material). The canvas top is at y = 0, where MuJoCo's floor is.
extends Node3D

## Half the distance between opposite ropes (m).
@export var half_size := 3.0
## Height of the canvas above the hall floor (m).
@export var platform_height := 0.9
@export var rope_heights: PackedFloat32Array = PackedFloat32Array([0.45, 0.85, 1.25])
@export var crowd_rows := 4
## Nodes that get a soft shadow on the canvas (the boxers: AIPFighter nodes follow the pelvis).
@export var shadow_casters: Array[NodePath] = [^"../Arena/Red", ^"../Arena/Blue"]
@export var canvas_color := Color(0.66, 0.69, 0.75)
@export var centre_color := Color(0.55, 0.6, 0.7)
@export var apron_color := Color(0.09, 0.11, 0.2)
@export var rope_color := Color(0.92, 0.92, 0.92)
@export var floor_color := Color(0.045, 0.045, 0.055)

const POST_HEIGHT := 1.45
const EDGE := 0.35  # canvas beyond the ropes

var _blobs: Array[Array] = []  # [caster, shadow mesh]


func _ready() -> void:
	var s := half_size + EDGE
	# Canvas and platform: one box whose top face is the canvas.
	_box("Canvas", Vector3(2 * s, 0.06, 2 * s), Vector3(0, -0.03, 0), canvas_color)
	_box("Platform", Vector3(2 * s + 0.1, platform_height - 0.06, 2 * s + 0.1),
		Vector3(0, -0.06 - (platform_height - 0.06) / 2, 0), apron_color)
	_canvas_markings()
	_box("HallFloor", Vector3(40, 0.1, 40), Vector3(0, -platform_height - 0.05, 0), floor_color)
	# Posts and pads: red corner behind the red boxer (-x), blue behind the blue one (+x).
	var corners := [Vector3(-1, 0, -1), Vector3(1, 0, 1), Vector3(-1, 0, 1), Vector3(1, 0, -1)]
	var pad_colors := [Color(0.75, 0.08, 0.08), Color(0.1, 0.22, 0.8), Color(0.9, 0.9, 0.9), Color(0.9, 0.9, 0.9)]
	for i in corners.size():
		var c: Vector3 = corners[i] * half_size
		_cylinder("Post%d" % i, 0.06, POST_HEIGHT, c + Vector3(0, POST_HEIGHT / 2, 0), Color(0.55, 0.56, 0.6))
		_cylinder("Pad%d" % i, 0.11, 1.0, c + Vector3(0, 0.85, 0), pad_colors[i])
	# Ropes: a thin cylinder per side and height, from post to post.
	var ring_corners := [Vector3(-1, 0, -1), Vector3(1, 0, -1), Vector3(1, 0, 1), Vector3(-1, 0, 1)]
	for h in rope_heights:
		for i in 4:
			var a: Vector3 = ring_corners[i] * half_size + Vector3(0, h, 0)
			var b: Vector3 = ring_corners[(i + 1) % 4] * half_size + Vector3(0, h, 0)
			_rope(a, b)
	_crowd(s)
	for path in shadow_casters:
		var caster := get_node_or_null(path) as Node3D
		if caster != null:
			_blobs.append([caster, _blob_shadow()])


func _process(_delta: float) -> void:
	# A shadow lies under its boxer, smaller and fainter as the pelvis rises above the canvas.
	for pair in _blobs:
		var caster: Node3D = pair[0]
		var blob: MeshInstance3D = pair[1]
		var p := caster.global_position
		var lift := clampf(p.y / 0.95, 0.2, 1.5)
		blob.position = Vector3(p.x, 0.01, p.z)  # above the centre circle (top at 0.004)
		blob.scale = Vector3.ONE * (1.15 - 0.2 * lift)


## Big flat surfaces are drawn unshaded in their lit colour (without shadows a flat surface under
## one directional light is one colour anyway, and software rendering pays for every lit pixel);
## posts and ropes are lit per vertex.
func _material(color: Color, lit: bool) -> StandardMaterial3D:
	var m := StandardMaterial3D.new()
	m.albedo_color = color
	m.roughness = 0.8
	m.shading_mode = BaseMaterial3D.SHADING_MODE_PER_VERTEX if lit else BaseMaterial3D.SHADING_MODE_UNSHADED
	return m


func _add(node_name: String, mesh: Mesh, where: Transform3D, color: Color, lit: bool) -> MeshInstance3D:
	var mi := MeshInstance3D.new()
	mi.name = node_name
	mi.mesh = mesh
	mi.material_override = _material(color, lit)
	mi.transform = where
	add_child(mi)
	return mi


func _box(node_name: String, size: Vector3, center: Vector3, color: Color, lit := false) -> MeshInstance3D:
	var mesh := BoxMesh.new()
	mesh.size = size
	return _add(node_name, mesh, Transform3D(Basis(), center), color, lit)


func _cylinder(node_name: String, radius: float, height: float, center: Vector3, color: Color) -> MeshInstance3D:
	var mesh := CylinderMesh.new()
	mesh.top_radius = radius
	mesh.bottom_radius = radius
	mesh.height = height
	mesh.radial_segments = 12
	mesh.rings = 1
	return _add(node_name, mesh, Transform3D(Basis(), center), color, true)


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
	var mi := _add("Rope", mesh, Transform3D(basis, (a + b) / 2), rope_color, true)
	mi.cast_shadow = GeometryInstance3D.SHADOW_CASTING_SETTING_OFF


## A centre circle and the project's name on the canvas and the apron.
func _canvas_markings() -> void:
	var disc := CylinderMesh.new()
	disc.top_radius = 1.3
	disc.bottom_radius = 1.3
	disc.height = 0.004
	disc.radial_segments = 48
	disc.rings = 1
	var mi := _add("CentreCircle", disc, Transform3D(Basis(), Vector3(0, 0.002, 0)), centre_color, false)
	mi.cast_shadow = GeometryInstance3D.SHADOW_CASTING_SETTING_OFF
	# Lying flat on the canvas by the far ropes, readable from the broadcast side (+z).
	var flat := Basis(Vector3.RIGHT, -PI / 2)
	_label("AIP BOXERS", 110, Color(0.36, 0.4, 0.56), Transform3D(flat, Vector3(0, 0.006, -(half_size - 0.6))))
	# The name on the apron, facing the broadcast camera (+z).
	_label("AIP  BOXERS", 120, Color(0.85, 0.86, 0.9),
		Transform3D(Basis(), Vector3(0, -platform_height / 2, half_size + EDGE + 0.055)))


func _label(text: String, size: int, color: Color, where: Transform3D) -> void:
	var label := Label3D.new()
	label.text = text
	label.font_size = size
	label.pixel_size = 0.004
	label.modulate = color
	label.outline_size = 0
	label.shaded = false
	label.double_sided = false
	label.transform = where
	add_child(label)


## Soft round shadow: an unshaded quad with a radial gradient, darkest at the centre.
func _blob_shadow() -> MeshInstance3D:
	var gradient := Gradient.new()
	gradient.set_color(0, Color(0, 0, 0, 0.55))
	gradient.set_color(1, Color(0, 0, 0, 0))
	var texture := GradientTexture2D.new()
	texture.gradient = gradient
	texture.fill = GradientTexture2D.FILL_RADIAL
	texture.fill_from = Vector2(0.5, 0.5)
	texture.fill_to = Vector2(0.5, 0.0)
	texture.width = 64
	texture.height = 64
	var quad := PlaneMesh.new()
	quad.size = Vector2(1.1, 1.1)
	var material := StandardMaterial3D.new()
	material.shading_mode = BaseMaterial3D.SHADING_MODE_UNSHADED
	material.transparency = BaseMaterial3D.TRANSPARENCY_ALPHA
	material.albedo_texture = texture
	var blob := MeshInstance3D.new()
	blob.name = "Shadow"
	blob.mesh = quad
	blob.material_override = material
	blob.cast_shadow = GeometryInstance3D.SHADOW_CASTING_SETTING_OFF
	add_child(blob)
	return blob


## Rows of spectators around the hall: one MultiMesh (one draw call) of unshaded capsules in
## dim colours, rising row by row.
func _crowd(ring_edge: float) -> void:
	var mesh := CapsuleMesh.new()
	mesh.radius = 0.2
	mesh.height = 1.0
	mesh.radial_segments = 8
	mesh.rings = 2
	var mm := MultiMesh.new()
	mm.transform_format = MultiMesh.TRANSFORM_3D
	mm.use_colors = true
	mm.mesh = mesh
	var spots: Array[Transform3D] = []
	var rng := RandomNumberGenerator.new()
	rng.seed = 7
	for row in crowd_rows:
		var d := ring_edge + 3.2 + row * 0.8
		var y := -platform_height + 0.5 + row * 0.4
		var n := int(2 * d / 0.55)
		for side in 4:
			var facing := Basis(Vector3.UP, side * PI / 2)
			for k in n:
				var t := -d + (k + 0.5) * (2 * d / n) + rng.randf_range(-0.1, 0.1)
				var p := Vector3(t, y + rng.randf_range(-0.08, 0.12), d)
				spots.append(Transform3D(facing.scaled(Vector3.ONE * rng.randf_range(0.85, 1.1)), facing * p))
	mm.instance_count = spots.size()
	for i in spots.size():
		mm.set_instance_transform(i, spots[i])
		var shade := rng.randf_range(0.05, 0.13)
		mm.set_instance_color(i, Color(shade * rng.randf_range(0.8, 1.4), shade, shade * rng.randf_range(0.9, 1.5)))
	var mmi := MultiMeshInstance3D.new()
	mmi.name = "Crowd"
	mmi.multimesh = mm
	var material := StandardMaterial3D.new()
	material.vertex_color_use_as_albedo = true
	material.shading_mode = BaseMaterial3D.SHADING_MODE_UNSHADED
	mmi.material_override = material
	mmi.cast_shadow = GeometryInstance3D.SHADOW_CASTING_SETTING_OFF
	add_child(mmi)
