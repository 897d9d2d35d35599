# The bout's sounds, synthesised at start-up (the project ships no audio files): a thud for
# every scored hit, louder for faster ones and placed at the struck body, and the ring bell
# at the start and end of each round. The main scene connects the Bout's signals.
extends Node3D

const RATE := 22050

## Loudness of a hit at `full_speed_mps` (dB); slower hits are quieter.
@export var hit_volume_db := -7.0
@export var full_speed_mps := 6.0
@export var bell_volume_db := -8.0

var arena: AIPArena = null
var played := {"thud": 0, "bell": 0}  # how often each sound started (tests)
var thud: AudioStreamWAV
var bell: AudioStreamWAV
var _body_index := {}
var _bell_player: AudioStreamPlayer
# Headless runs (tests) have no mixing audio driver: nothing would ever finish playing, so the
# sounds are counted but not started there.
var _mute := DisplayServer.get_name() == "headless"


func _ready() -> void:
	thud = make_thud()
	bell = make_bell()
	_bell_player = AudioStreamPlayer.new()
	_bell_player.stream = bell
	_bell_player.volume_db = bell_volume_db
	add_child(_bell_player)


## A short low thump: noise through a one-pole low-pass under a fast decay, over a falling tone.
static func make_thud(seconds := 0.16) -> AudioStreamWAV:
	var n := int(seconds * RATE)
	var rng := RandomNumberGenerator.new()
	rng.seed = 7
	var samples := PackedFloat32Array()
	samples.resize(n)
	var low := 0.0
	var phase := 0.0
	for i in n:
		var t := float(i) / RATE
		low += 0.12 * (rng.randf_range(-1.0, 1.0) - low)
		phase += TAU * lerpf(140.0, 60.0, t / seconds) / RATE
		samples[i] = (1.6 * low + 0.7 * sin(phase)) * exp(-t * 28.0)
	return _wav(samples)


## The ring bell: inharmonic partials of a struck bell, ringing out over a second.
static func make_bell(seconds := 1.4) -> AudioStreamWAV:
	var n := int(seconds * RATE)
	var partials := [[620.0, 1.0, 2.2], [1250.0, 0.55, 3.0], [1710.0, 0.35, 4.0], [2460.0, 0.2, 5.5]]
	var samples := PackedFloat32Array()
	samples.resize(n)
	for i in n:
		var t := float(i) / RATE
		var v := 0.0
		for p: Array in partials:
			v += p[1] * sin(TAU * p[0] * t) * exp(-t * p[2])
		samples[i] = 0.45 * v * minf(1.0, t * 400.0)
	return _wav(samples)


static func _wav(samples: PackedFloat32Array) -> AudioStreamWAV:
	var bytes := PackedByteArray()
	bytes.resize(samples.size() * 2)
	for i in samples.size():
		bytes.encode_s16(i * 2, int(clampf(samples[i], -1.0, 1.0) * 32767.0))
	var wav := AudioStreamWAV.new()
	wav.format = AudioStreamWAV.FORMAT_16_BITS
	wav.mix_rate = RATE
	wav.stereo = false
	wav.data = bytes
	return wav


## Bout.hit_scored: a thud at the struck body.
func hit(_attacker: String, _target: String, body: String, speed: float) -> void:
	var player := AudioStreamPlayer3D.new()
	player.stream = thud
	player.volume_db = hit_volume_db + 12.0 * log(clampf(speed / full_speed_mps, 0.25, 1.0)) / log(10.0)
	player.pitch_scale = randf_range(0.9, 1.1)
	if arena != null:
		if _body_index.is_empty():
			for i in arena.get_body_count():
				_body_index[arena.get_body_name(i)] = i
		if _body_index.has(body):
			player.position = arena.global_transform * arena.get_body_transform(_body_index[body]).origin
	add_child(player)
	if not _mute:
		player.play()
	# freed after the sound's length (also where no audio device reports it finished)
	get_tree().create_timer(thud.get_length() + 0.3).timeout.connect(player.queue_free)
	played["thud"] += 1


## Bout.round_started and the end of a round: the bell.
func ring_bell(_arg = null) -> void:
	if not _mute:
		_bell_player.play()
	played["bell"] += 1

