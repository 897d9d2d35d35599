<?xml version="1.0" encoding="UTF-8" ?>
<class name="AIPArena" inherits="Node3D" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance">
	<brief_description>
		A MuJoCo world in the scene: the boxing arena, stepped inside the physics tick.
	</brief_description>
	<description>
		Loads an MJCF model ([member model_path]), steps it [member substeps] times per physics tick and shows its geoms as [MeshInstance3D] children. When the model is the AIP arena (it names its fighters in MuJoCo custom text fields), each [AIPFighter] child drives one boxer with an ONNX policy, a puppet or nothing. A model that cannot be loaded is reported through Godot's error output and the node stays inert; MuJoCo never exits the game, and a diverging simulation resets the bout and is counted. Invalid values are refused with a message in Godot's error output and [method get_last_error] (a [member substeps] below 1, [method step] of fewer than 1 step, a negative [member hit_speed] or [member reset_after_fall_s], a body index the model lacks), and the node's configuration warnings ([method get_configuration_warnings]) say when it has no model, a refused one, or no [AIPFighter] child.
		Each boxer is drawn as one continuous skinned body ([member body_view]): a [Skeleton3D] child per fighter ([method get_body_skeleton]), one bone per MuJoCo body, whose bone poses are set every frame so that each bone's global pose is its body's pose, and a [MeshInstance3D] below it with the mesh of [member body_mesh_path], coloured from the fighter's MuJoCo materials (gloves, trunks, boots, skin). [constant BODY_VIEW_CAPSULES] shows MuJoCo's geoms instead, one mesh each.
		Positions returned as [Transform3D] are in Godot's frame (y up); [method get_body_positions] and [method get_qpos] are in MuJoCo's frame (z up, metres, double precision).
	</description>
	<tutorials>
	</tutorials>
	<methods>
		<method name="find_body" qualifiers="const">
			<return type="int" />
			<param index="0" name="name" type="String" />
			<description>Id of the MuJoCo body called [param name] (e.g. "red/head"), or -1.</description>
		</method>
		<method name="get_body_count" qualifiers="const">
			<return type="int" />
			<description>Number of bodies in the model, the world body included.</description>
		</method>
		<method name="get_body_name" qualifiers="const">
			<return type="String" />
			<param index="0" name="body" type="int" />
			<description>Name of body [param body]; an index the model lacks is refused with a message and gives an empty string.</description>
		</method>
		<method name="get_body_positions" qualifiers="const">
			<return type="PackedFloat64Array" />
			<description>World positions of all bodies, MuJoCo frame, three numbers per body.</description>
		</method>
		<method name="get_body_skeleton" qualifiers="const">
			<return type="Variant" />
			<param index="0" name="fighter" type="String" />
			<description>The [Skeleton3D] that draws fighter [param fighter]'s skinned body (its bones named after the fighter's bodies without the prefix, e.g. "right_hand"), or [code]null[/code] when it has none (no such fighter, [member show_geoms] off, or the body mesh refused).</description>
		</method>
		<method name="get_body_transform" qualifiers="const">
			<return type="Transform3D" />
			<param index="0" name="body" type="int" />
			<description>Pose of body [param body] in Godot's frame; an index the model lacks is refused with a message and gives the identity.</description>
		</method>
		<method name="get_bout_count" qualifiers="const">
			<return type="int" />
			<description>Bouts started since the model loaded (resets, knockdown resets and divergences).</description>
		</method>
		<method name="get_configuration_warnings" qualifiers="const">
			<return type="PackedStringArray" />
			<description>What the editor shows on the node: no [member model_path], a model that was refused (with the reason), or no [AIPFighter] child for the model's fighters. Empty when all is well.</description>
		</method>
		<method name="get_divergence_count" qualifiers="const">
			<return type="int" />
			<description>How often the simulation diverged and was reset.</description>
		</method>
		<method name="get_fighter_names" qualifiers="const">
			<return type="Array" />
			<description>The fighters the model holds, e.g. ["red", "blue"].</description>
		</method>
		<method name="get_last_error" qualifiers="const">
			<return type="String" />
			<description>The last problem reported by this node, or an empty string.</description>
		</method>
		<method name="get_model_sha256" qualifiers="const">
			<return type="String" />
			<description>SHA-256 of the loaded MJCF file; exported policies carry the hash of the arena they were trained on.</description>
		</method>
		<method name="get_physics_usec" qualifiers="const">
			<return type="float" />
			<description>Microseconds the last tick spent in MuJoCo (without the policies).</description>
		</method>
		<method name="get_policy_usec" qualifiers="const">
			<return type="float" />
			<description>Microseconds the last tick spent running policies.</description>
		</method>
		<method name="get_qpos" qualifiers="const">
			<return type="PackedFloat64Array" />
			<description>MuJoCo's generalized positions of the whole model.</description>
		</method>
		<method name="get_qvel" qualifiers="const">
			<return type="PackedFloat64Array" />
			<description>MuJoCo's generalized velocities of the whole model.</description>
		</method>
		<method name="get_time" qualifiers="const">
			<return type="float" />
			<description>Simulated time in seconds.</description>
		</method>
		<method name="get_timestep" qualifiers="const">
			<return type="float" />
			<description>MuJoCo's physics step in seconds.</description>
		</method>
		<method name="is_loaded" qualifiers="const">
			<return type="bool" />
			<description>Whether a model is loaded.</description>
		</method>
		<method name="load_model">
			<return type="bool" />
			<param index="0" name="path" type="String" />
			<description>Loads an MJCF file (res:// paths work), builds the meshes and attaches the [AIPFighter] children. Returns [code]false[/code] and reports the reason when the file cannot be used.</description>
		</method>
		<method name="reset">
			<return type="void" />
			<description>Starts a new bout from the model's stand keyframe and emits [signal bout_reset].</description>
		</method>
		<method name="set_qpos">
			<return type="bool" />
			<param index="0" name="qpos" type="PackedFloat64Array" />
			<description>Writes the model's generalized positions (nq values) and updates body poses.</description>
		</method>
		<method name="set_qvel">
			<return type="bool" />
			<param index="0" name="qvel" type="PackedFloat64Array" />
			<description>Writes the model's generalized velocities (nv values).</description>
		</method>
		<method name="step">
			<return type="bool" />
			<param index="0" name="substeps" type="int" />
			<description>Advances [param substeps] physics steps now, with the fighters' controllers. Returns [code]false[/code] when the simulation diverged (the bout was reset), and refuses (with a message, stepping nothing) fewer than 1 step.</description>
		</method>
	</methods>
	<members>
		<member name="body_mesh_path" type="String" setter="set_body_mesh_path" getter="get_body_mesh_path" default="&quot;res://addons/aip/models/boxer_body.bin&quot;">
			The skinned body mesh, generated from the arena's geoms by [code]tools/boxer_mesh.py[/code] ([code]make build[/code] writes it). Read when the model loads; a missing or refused file (one made for another character) is reported with the reason in Godot's warnings, and the boxers are drawn as capsules.
		</member>
		<member name="body_view" type="int" setter="set_body_view" getter="get_body_view" enum="AIPArena.BodyView" default="0">
			How the boxers are drawn: [constant BODY_VIEW_SKINNED] (default) or [constant BODY_VIEW_CAPSULES]. It can change at any time; another value is refused with a message and the view stays.
		</member>
		<member name="hit_speed" type="float" setter="set_hit_speed" getter="get_hit_speed" default="2.0">
			Glove speed relative to the struck body (m/s) above which a touch of the opponent's head or torso counts as a hit; a negative speed is refused.
		</member>
		<member name="model_path" type="String" setter="set_model_path" getter="get_model_path" default="&quot;&quot;">
			The MJCF file loaded in [method Node._ready], e.g. [code]res://addons/aip/models/arena.xml[/code].
		</member>
		<member name="reset_after_fall_s" type="float" setter="set_reset_after_fall_s" getter="get_reset_after_fall_s" default="2.0">
			Seconds after a knockdown before the bout resets by itself; 0 never resets; a negative value is refused.
		</member>
		<member name="running" type="bool" setter="set_running" getter="is_running" default="true">
			Whether the physics tick steps the world (not in the editor).
		</member>
		<member name="show_geoms" type="bool" setter="set_show_geoms" getter="get_show_geoms" default="true">
			Whether the model's geoms are shown as meshes (set before the model loads).
		</member>
		<member name="substeps" type="int" setter="set_substeps" getter="get_substeps" default="2">
			Physics steps per Godot physics tick: 2 runs the 120 Hz arena in real time at 60 ticks per second. Below 1 is refused with a message and the value stays.
		</member>
	</members>
	<signals>
		<signal name="bout_reset">
			<description>A new bout started.</description>
		</signal>
		<signal name="fighter_fell">
			<param index="0" name="fighter" type="String" />
			<description>A body of [param fighter] other than its feet reached the floor: a knockdown. Emitted once per bout: a boxer whose body bounces off the canvas and lands again is not knocked down again until the bout resets.</description>
		</signal>
		<signal name="hit_landed">
			<param index="0" name="attacker" type="String" />
			<param index="1" name="target" type="String" />
			<param index="2" name="body" type="String" />
			<param index="3" name="speed" type="float" />
			<description>A glove of [param attacker] struck [param body] of [param target] at [param speed] m/s.</description>
		</signal>
		<signal name="model_loaded">
			<description>A model was loaded.</description>
		</signal>
		<signal name="simulation_diverged">
			<param index="0" name="reason" type="String" />
			<description>The simulation diverged; the bout was reset.</description>
		</signal>
	</signals>
	<constants>
		<constant name="BODY_VIEW_SKINNED" value="0" enum="BodyView">
			Each boxer is one continuous skinned mesh whose skeleton follows its MuJoCo bodies.
		</constant>
		<constant name="BODY_VIEW_CAPSULES" value="1" enum="BodyView">
			Each boxer is drawn as MuJoCo's geoms, one capsule, sphere or box mesh each (a debug view).
		</constant>
	</constants>
</class>
