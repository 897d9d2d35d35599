# Rounds, clock, score and knockdowns of a fight between the arena's two boxers.
#
# A hit is the arena's `hit_landed` signal (a new touch of a glove on the opponent's head or torso,
# closing at the arena's `hit_speed` or faster: the rule the policies trained with, docs/rules.md);
# a knockdown is `fighter_fell`, followed by a count after which the bout is
# reset (both boxers back on their marks). The round clock keeps running during a count, as in a
# real fight. After the last round the result is shown and a new fight starts.
extends Node

signal hit_scored(attacker: String, target: String, body: String, speed: float)
signal knocked_down(fighter: String)
signal round_started(round_number: int)
signal round_ended(round_number: int)
signal fight_over(result: String)

enum Phase { FIGHT, COUNT, BREAK, OVER }

@export var arena_path: NodePath = ^"../Arena"
@export var rounds := 3
@export var round_length_s := 60.0
@export var break_length_s := 4.0
## Seconds a knocked-down boxer is counted before the bout resets.
@export var count_s := 3.0
## Seconds the result stays up before the next fight starts.
@export var result_s := 6.0
## Joint-velocity noise (standard deviation, in the model's qvel units) given to both boxers at each
## reset, so that bouts differ as the bench's do (the trainer's reset_to_keyframe, 0.05); with 0
## every bout starts at rest and, the physics and policies being deterministic, repeats the last.
@export var start_qvel_noise := 0.05
## Seed of that noise: one seed, one sequence of bouts (a recording replays exactly).
@export var noise_seed := 0

var phase := Phase.FIGHT
var round_number := 1
var clock_s := 0.0  # seconds left in the round
var count_left_s := 0.0  # knockdown count (COUNT), break (BREAK) or result (OVER) time left
var down := PackedStringArray()  # who is down in this bout
var hits := {"red": 0, "blue": 0}  # hits landed, by attacker
var knockdowns := {"red": 0, "blue": 0}  # times knocked down, by boxer
var result := ""
var ticks := 0  # physics ticks since the scene started (not paused)
var bouts := 0  # bouts started in this fight (each reset starts one)
var standing_s := 0.0  # how long both boxers have been up in this bout
var stand_times: Array[float] = []  # per finished bout: seconds until the first fall
var _silent_reset_s := -1.0  # a fall outside the fight (break, result) resets without a count
var _rng := RandomNumberGenerator.new()

@onready var arena: AIPArena = get_node(arena_path)


func _ready() -> void:
	_rng.seed = noise_seed
	arena.reset_after_fall_s = 0.0  # the count below decides when to reset
	arena.hit_landed.connect(_on_hit_landed)
	arena.fighter_fell.connect(_on_fighter_fell)
	arena.bout_reset.connect(_on_bout_reset)
	new_fight()


## Zero score and clock, round 1, boxers on their marks.
func new_fight() -> void:
	hits = {"red": 0, "blue": 0}
	knockdowns = {"red": 0, "blue": 0}
	result = ""
	round_number = 1
	bouts = 0  # the HUD's "bout N" counts the bouts of this fight
	_start_round()


## The longest time both boxers stayed up in one bout so far (the current one included).
func longest_stand_s() -> float:
	var best := standing_s
	for t in stand_times:
		best = maxf(best, t)
	return best


func _start_round() -> void:
	phase = Phase.FIGHT
	clock_s = round_length_s
	arena.reset()
	round_started.emit(round_number)


func _physics_process(delta: float) -> void:
	ticks += 1
	if down.is_empty():
		standing_s += delta
	if _silent_reset_s >= 0.0:
		_silent_reset_s -= delta
		if _silent_reset_s < 0.0:
			arena.reset()
	match phase:
		Phase.FIGHT, Phase.COUNT:
			clock_s = maxf(0.0, clock_s - delta)
			if phase == Phase.COUNT:
				count_left_s -= delta
				if count_left_s <= 0.0:
					arena.reset()  # -> _on_bout_reset: back to FIGHT
			if clock_s <= 0.0:
				_end_round()
		Phase.BREAK:
			count_left_s -= delta
			if count_left_s <= 0.0:
				round_number += 1
				_start_round()
		Phase.OVER:
			count_left_s -= delta
			if count_left_s <= 0.0:
				new_fight()


func _end_round() -> void:
	round_ended.emit(round_number)
	if round_number < rounds:
		phase = Phase.BREAK
		count_left_s = break_length_s
		return
	phase = Phase.OVER
	count_left_s = result_s
	result = _decision()
	fight_over.emit(result)


## Fewer knockdowns wins; then more hits; else a draw.
func _decision() -> String:
	var r_score: int = knockdowns["blue"] * 1000 + hits["red"]
	var b_score: int = knockdowns["red"] * 1000 + hits["blue"]
	if r_score == b_score:
		return "DRAW"
	return "RED WINS" if r_score > b_score else "BLUE WINS"


func _on_hit_landed(attacker: String, target: String, body: String, speed: float) -> void:
	if phase != Phase.FIGHT or not down.is_empty():
		return  # no scoring on a boxer who is down, or outside the round
	hits[attacker] = hits.get(attacker, 0) + 1
	hit_scored.emit(attacker, target, body, speed)


func _on_fighter_fell(fighter: String) -> void:
	if down.is_empty():
		stand_times.append(standing_s)
	down.append(fighter)
	if phase == Phase.FIGHT or phase == Phase.COUNT:
		knockdowns[fighter] = knockdowns.get(fighter, 0) + 1
		knocked_down.emit(fighter)
		if phase == Phase.FIGHT:
			phase = Phase.COUNT
			count_left_s = count_s
	elif _silent_reset_s < 0.0:
		_silent_reset_s = 1.0


## Restarts the sequence of start noises from p_seed (the bouts that follow replay exactly).
func set_noise_seed(p_seed: int) -> void:
	noise_seed = p_seed
	_rng.seed = p_seed


func _on_bout_reset() -> void:
	if start_qvel_noise > 0.0:
		var qvel := arena.get_qvel()
		for i in qvel.size():
			qvel[i] = _rng.randfn(0.0, start_qvel_noise)
		arena.set_qvel(qvel)
	bouts += 1
	standing_s = 0.0
	down.clear()
	_silent_reset_s = -1.0
	if phase == Phase.COUNT:
		phase = Phase.FIGHT
