# A flash where a scored hit lands: a glowing sphere on the struck body (gold for red's hits,
# cyan for blue's: bright against skin, trunks and canvas alike),
# growing and fading in a quarter of a second, so that hits read at a glance from any camera.
# The main scene connects Bout.hit_scored to flash().
extends Node3D

## Seconds a flash lasts.
@export var duration_s := 0.25
## Radius a flash grows to (m), at a hit of `full_speed_mps` or faster.
@export var radius_m := 0.3
@export var full_speed_mps := 6.0

var arena: AIPArena = null
var _body_index := {}  # "red/head" -> arena body index
var _flashes: Array[Array] = []  # [mesh instance, material, age s, size]


## A flash on `body` (an arena body name such as "blue/head") for a hit by `attacker`.
## Returns the flash's mesh (null when the body is unknown).
func flash(attacker: String, _target: String, body: String, speed: float) -> MeshInstance3D:
	if arena == null:
		return null
	if _body_index.is_empty():
		for i in arena.get_body_count():
			_body_index[arena.get_body_name(i)] = i
	if not _body_index.has(body):
		return null
	var material := StandardMaterial3D.new()
	material.shading_mode = BaseMaterial3D.SHADING_MODE_UNSHADED
	material.transparency = BaseMaterial3D.TRANSPARENCY_ALPHA
	material.albedo_color = Color(1.0, 0.9, 0.35) if attacker == "red" else Color(0.45, 0.95, 1.0)
	material.no_depth_test = true  # visible through the struck boxer's own limbs
	var sphere := SphereMesh.new()
	sphere.radius = 1.0
	sphere.height = 2.0
	sphere.radial_segments = 12
	sphere.rings = 6
	var mesh := MeshInstance3D.new()
	mesh.mesh = sphere
	mesh.material_override = material
	mesh.cast_shadow = GeometryInstance3D.SHADOW_CASTING_SETTING_OFF
	mesh.position = arena.global_transform * arena.get_body_transform(_body_index[body]).origin
	add_child(mesh)
	var size := radius_m * clampf(speed / full_speed_mps, 0.4, 1.0)
	_flashes.append([mesh, material, 0.0, size])
	return mesh


func _process(delta: float) -> void:
	for i in range(_flashes.size() - 1, -1, -1):
		var f: Array = _flashes[i]
		f[2] += delta
		var t: float = f[2] / duration_s
		var mesh: MeshInstance3D = f[0]
		if t >= 1.0:
			mesh.queue_free()
			_flashes.remove_at(i)
			continue
		mesh.scale = Vector3.ONE * (f[3] * (0.35 + 0.65 * t))
		(f[1] as StandardMaterial3D).albedo_color.a = 0.9 * (1.0 - t * t)


## Flashes showing now (tests).
func active_count() -> int:
	return _flashes.size()
