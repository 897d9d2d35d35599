# AIP boxers: every target sets up what it needs first (tools/setup.sh is idempotent).
#   make demo    set up, build, run the Godot demo (no display: record watch and spar videos
#                + screenshots)
#   make test    set up, build, run every test (Python, C++ core, headless Godot)
#   make setup | build | bench | data | train | export | ship | assets | addon | lint | clean
#   make train [CONFIG=trainer/configs/<name>.toml] [ARGS="--set key=value --init-from ..."]
#   make train ARGS="--resume runs/<run>"          (CONFIG is not passed with --resume)
#   make export CHECKPOINT=runs/<run>/checkpoint.pt [ARGS="-o DIR"]   (default: runs/<run>/export/)
#   make ship CHECKPOINT=runs/<run>/checkpoint.pt   (replaces demo_project/policies' fighter pair)
#   make ship-tracker CHECKPOINT=runs/<tracker run>/checkpoint.pt   (the motor layer's tracker)
#   make ship-commanded CHECKPOINT=runs/<commanded run>/checkpoint.pt   (a commanded watch pair: policies/commanded/)
SHELL := /bin/bash
PY := .venv/bin/python
TARGET ?= template_debug
CONFIG ?= trainer/configs/shadowbox.toml
JOBS ?= 2

.PHONY: demo test setup setup-pictures build bench data train export ship ship-tracker ship-commanded lint clean assets puppet addon

setup:
	@tools/setup.sh

setup-pictures:
	@tools/setup.sh --pictures

# TARGET in full (extension, core tests, benches), and the other flavour's extension alone: the
# addon ships both (docs/addon.md).
OTHER_TARGET := $(if $(filter template_release,$(TARGET)),template_debug,template_release)
build: setup
	@.venv/bin/scons -Q -j$(JOBS) target=$(TARGET)
	@.venv/bin/scons -Q -j$(JOBS) target=$(OTHER_TARGET) extension

# The Godot addon as a versioned zip in the Asset Library's layout: dist/aip-addon-<version>.zip.
addon: build
	@$(PY) tools/package_addon.py -o dist

# The player's puppet clips come from the motion datasets (~/.cache/aip/data, rebuilt when its inputs change).
puppet: setup
	@$(PY) -m aip.motion build --no-sheets --if-stale
	@$(PY) -m aip.motion puppet -o demo_project/puppet/clips.txt

demo: setup-pictures build puppet
	@if [ -n "$$DISPLAY" ] && [ -z "$$CI" ]; then \
	  source tools/godot_env.sh && "$$GODOT_BIN" --path demo_project; \
	else \
	  tools/render_demo.sh out 10 && tools/render_demo.sh out/spar 10 "" spar && \
	  DEMO_ARGS=--spar-ai=policy tools/render_demo.sh out/spar_policy 10 "" spar && \
	  DEMO_ARGS=--watch-pair=policy tools/render_demo.sh out/watch_policy 10; \
	fi

test: setup-pictures build puppet
	@$(PY) -m pytest tests/python -q

bench: build puppet
	@$(PY) trainer/bench.py
	@$(PY) trainer/bench.py --config trainer/configs/tracker.toml
	@$(PY) trainer/bench.py --backend warp
	@$(PY) export/export_bench.py
	@build/$(TARGET)/runtime_bench trainer/aip/assets/arena.xml demo_project/policies
	@$(PY) tools/godot_bench.py
	@$(PY) tools/godot_bouts.py --seconds 1200
	@$(PY) tools/godot_bouts.py --mode watch --seconds 1200
	@build/$(TARGET)/spar_bench trainer/aip/assets/arena.xml demo_project/policies demo_project/puppet/clips.txt 60 4 --assist 0.3,0.6,0.9 --spar-red demo_project/policies/spar/red.onnx $(if $(wildcard demo_project/policies/tracker.onnx),--tracker demo_project/policies/tracker.onnx)
	@if [ -f trainer/weights/tracker/policy.pt ]; then $(PY) trainer/evaluate.py trainer/weights/tracker --out out/bench/tracker; fi
	@# the player's boxer of spar mode's default: the commanded spar AI's tracker, alone and unhit per player
	@if [ -f demo_project/policies/commanded/tracker.onnx ]; then for p in script random:1 pressing; do \
	  build/$(TARGET)/spar_bench trainer/aip/assets/arena.xml demo_project/policies demo_project/puppet/clips.txt 60 4 \
	    --tracker demo_project/policies/commanded/tracker.onnx --player-only $$([ $$p = script ] || echo --player $$p) \
	  | sed -n -e "s/^tracked_player_falls_per_min: /spar_mode_player_falls_per_min_$${p%%:*}: /p"; done; fi
	@$(PY) trainer/bout_bench.py
	@$(PY) trainer/bout_bench.py --spar-only --spar-commander policy | sed -n -e "s/^spar_ai_/policy_spar_ai_/p"
	@$(PY) trainer/bout_bench.py --commanders policy --watch-only | sed -n -e "s/^watch_/policy_watch_/p"
	@$(PY) trainer/ddp_check.py

data: setup
	@$(PY) -m aip.motion build

train: setup
	@$(PY) trainer/train.py $(if $(findstring --resume,$(ARGS)),,--config $(CONFIG)) $(ARGS)

export: setup
	@test -n "$(CHECKPOINT)" || { echo "make export: give CHECKPOINT=runs/<run>/checkpoint.pt" >&2; exit 2; }
	@$(PY) export/export_onnx.py $(CHECKPOINT) $(ARGS)

# Replaces the shipped watch-mode pair (demo_project/policies/{red,blue}.onnx, parity/,
# evaluation.json, README.md) with a run's snapshot, exported, checked and evaluated.
ship: setup
	@test -n "$(CHECKPOINT)" || { echo "make ship: give CHECKPOINT=runs/<run>/checkpoint.pt" >&2; exit 2; }
	@$(PY) export/ship.py $(CHECKPOINT) $(ARGS)

# Ships a tracker run: demo_project/policies/tracker.onnx (+ parity fixtures, evaluation) and
# the weights to continue it, trainer/weights/tracker/ (export/ship_tracker.py).
ship-tracker: setup
	@test -n "$(CHECKPOINT)" || { echo "make ship-tracker: give CHECKPOINT=runs/<tracker run>/checkpoint.pt" >&2; exit 2; }
	@$(PY) export/ship_tracker.py $(CHECKPOINT) $(ARGS)

# Ships a commanded run: demo_project/policies/commanded/ (both commanders, the tracker they were
# trained with, parity, the watch figures) and the weights to continue it, trainer/weights/commanded/.
ship-commanded: setup
	@test -n "$(CHECKPOINT)" || { echo "make ship-commanded: give CHECKPOINT=runs/<commanded run>/checkpoint.pt" >&2; exit 2; }
	@$(PY) export/ship_commanded.py $(CHECKPOINT) $(ARGS)

# Regenerates the MJCF from aip.character and ships the arena with the Godot addon.
assets: setup
	@$(PY) -m aip.character && cp trainer/aip/assets/arena.xml demo_project/addons/aip/models/arena.xml

lint: setup
	@.venv/bin/ruff check trainer export tests

clean:
	rm -rf build demo_project/addons/aip/bin/*.so* out dist
