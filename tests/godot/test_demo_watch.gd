# Headless test of the demo scene in watch mode: 600 physics frames of AI against AI with the
# shipped policies, the bout logic (knockdowns reset the bout, the round clock runs), and the
# reset and pause actions. Run by tests/python/test_demo.py with --fixed-fps 60 (one physics
# frame per frame):  godot --headless --fixed-fps 60 --script res://test_demo_watch.gd
# Prints PASS/FAIL lines, a STAND line (how long both boxers stayed up) and quits with the number
# of failures.
extends "res://demo_test.gd"

const FRAMES := 600

var arena: AIPArena
var bout: Node
var physics_frames := 0
var falls := 0
var resets := 0
var late_resets := 0  # knockdowns not followed by a reset within the count
var down_since := -1
var phase := "watch"
var phase_frames := 0
var time_before := 0.0
var bouts_before := 0
var start_qvels: Array[PackedFloat64Array] = []  # qvel at each bout's start, after the bout's noise


func _initialize() -> void:
	start_demo("watch")
	arena = main.get_node("Arena")
	bout = main.get_node("Bout")
	arena.fighter_fell.connect(func(_f: String) -> void:
		falls += 1
		if down_since < 0:
			down_since = physics_frames)
	# deferred: after the bout's own handler has given the start its noise, before the next tick
	arena.bout_reset.connect(func() -> void: start_qvels.append(arena.get_qvel()), CONNECT_DEFERRED)
	arena.bout_reset.connect(func() -> void:
		resets += 1
		down_since = -1)


func _physics_process(_delta: float) -> bool:
	physics_frames += 1
	phase_frames += 1
	if phase == "watch":
		if physics_frames == 1:
			check_start()
		# A count of count_s seconds, then the reset (a tick of slack for the order of nodes).
		if down_since >= 0 and physics_frames - down_since > int(bout.count_s * 60.0) + 2:
			late_resets += 1
			down_since = -1
		# This script's tick runs before the scene's: the scene has done FRAMES ticks at FRAMES + 1.
		if physics_frames > FRAMES:
			check_watch()
			next_phase("reset")
			Input.action_press("reset_bout")
	elif phase == "reset" and phase_frames == 3:
		Input.action_release("reset_bout")
		check(bout.bouts == bouts_before + 1, "the reset_bout action resets the bout",
			"bouts %d -> %d" % [bouts_before, bout.bouts])
		check_start_noise()
		next_phase("pause")
		Input.action_press("pause")
	elif phase == "pause" and phase_frames == 3:
		Input.action_release("pause")
		time_before = arena.get_time()
	elif phase == "pause" and phase_frames == 20:
		check(paused and arena.get_time() == time_before, "the pause action stops the simulation",
			"paused %s, t %.3f -> %.3f" % [paused, time_before, arena.get_time()])
		Input.action_press("pause")
		next_phase("unpause")
	elif phase == "unpause" and phase_frames == 3:
		Input.action_release("pause")
		time_before = arena.get_time()
	elif phase == "unpause" and phase_frames == 20:
		check(not paused and arena.get_time() > time_before, "pausing again resumes it",
			"t %.3f -> %.3f" % [time_before, arena.get_time()])
		print("RESULT %d failures" % failures)
		quit(failures)
		return true
	return false


## Each bout starts with its own joint-velocity noise of about bout.start_qvel_noise (so bouts
## differ), not the last bout's.
func check_start_noise() -> void:
	var first := start_qvels[0]
	var last := start_qvels[start_qvels.size() - 1]
	var sq := 0.0
	var apart := 0.0
	for i in last.size():
		sq += last[i] * last[i]
		apart = maxf(apart, absf(last[i] - first[i]))
	var std := sqrt(sq / last.size())
	check(start_qvels.size() >= 2 and apart > 0.0 and std > 0.5 * bout.start_qvel_noise and std < 2.0 * bout.start_qvel_noise,
		"each bout starts with its own joint-velocity noise",
		"%d starts, std %.4f (noise %.3f), max difference from the first %.4f" % [start_qvels.size(), std, bout.start_qvel_noise, apart])


func next_phase(p_phase: String) -> void:
	phase = p_phase
	phase_frames = 0
	bouts_before = bout.bouts


func check_start() -> void:
	check(arena.is_loaded(), "arena model loaded", arena.get_last_error())
	for f: AIPFighter in [main.get_node("Arena/Red"), main.get_node("Arena/Blue")]:
		check(f.get_active_mode() == 1, "%s runs its shipped policy" % f.fighter, f.get_last_error())
	var red: AIPFighter = main.get_node("Arena/Red")
	check(red.policy_path == "res://policies/red.onnx" and red.balance_assist == 0.0,
		"watch mode: red on the watch pair's policy, without balance help",
		"%s, assist %.2f" % [red.policy_path, red.balance_assist])
	check(not main.get_node("HUD/StartMenu").visible, "--mode=watch starts without the menu")
	check(not arena.get_node("floor").visible, "the arena's floor plane is hidden under the ring canvas")


func check_watch() -> void:
	check(bout.ticks == FRAMES, "watch mode ran %d physics frames" % FRAMES,
		"bout saw %d ticks" % bout.ticks)
	# The clock runs through knockdown counts: 600 ticks are 10 s of a 60 s round.
	var expected: float = bout.round_length_s - FRAMES / 60.0
	check(absf(bout.clock_s - expected) < 0.05, "round clock counts down in real time",
		"%.2f s left, expected %.2f" % [bout.clock_s, expected])
	var hud_clock: String = main.get_node("HUD")._clock.text
	check(hud_clock in ["0:50", "0:51"], "HUD shows the round clock", hud_clock)
	check(late_resets == 0, "every knockdown is followed by a reset after the count",
		"%d falls, %d resets, %d late" % [falls, resets, late_resets])
	var knockdowns: int = bout.knockdowns["red"] + bout.knockdowns["blue"]
	check(knockdowns == falls, "knockdowns counted per fall", "%d knockdowns, %d falls" % [knockdowns, falls])
	var finite := true
	for v in arena.get_body_positions():
		finite = finite and is_finite(v)
	check(finite and arena.get_divergence_count() == 0, "simulation stayed finite",
		"%d divergences" % arena.get_divergence_count())
	check(arena.get_physics_usec() > 0.0, "physics cost per tick measured", "%.0f us" % arena.get_physics_usec())
	var times: Array = bout.stand_times
	print("STAND bouts=%d falls=%d longest_s=%.2f times_s=%s hits=%s knockdowns=%s" % [
		bout.bouts, falls, bout.longest_stand_s(), str(times.map(func(t: float) -> String: return "%.2f" % t)),
		str(bout.hits), str(bout.knockdowns)])
