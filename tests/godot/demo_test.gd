# What the demo's headless tests share (tests/python/test_demo.py's demo_project copies it beside
# them): PASS/FAIL lines counted in `failures`, and the demo's main scene started in a mode.
extends SceneTree

var failures := 0
var main: Node3D


func check(ok: bool, what: String, detail: String = "") -> void:
	print(("PASS " if ok else "FAIL ") + what + (("  (" + detail + ")") if detail != "" else ""))
	if not ok:
		failures += 1


## The demo's main scene in p_mode ("watch" or "spar"), added to the tree, as `main`.
func start_demo(p_mode: String) -> Node3D:
	main = (load("res://scenes/main.tscn") as PackedScene).instantiate()
	main.start_mode = p_mode
	root.add_child(main)
	return main
