<?xml version="1.0" encoding="UTF-8" ?>
<class name="AIPFighter" inherits="Node3D" xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance">
	<brief_description>
		One boxer of an [AIPArena] and what drives it: an ONNX policy, the player's puppet, or nothing.
	</brief_description>
	<description>
		Add it as a direct child of an [AIPArena] and name the [member fighter] it drives. In [constant CONTROL_POLICY] mode an ONNX model exported by the trainer runs at its policy rate on the raw MuJoCo state of this boxer and its opponent; the model is refused (with the reason in Godot's error output) when it was exported for another arena, or its inputs do not match, and the fighter falls back to [constant CONTROL_PASSIVE]; a policy trained as one fighter ([code]aip/fighter[/code] in its metadata) is refused for the other. In [constant CONTROL_PUPPET] mode motion clips chosen with [method command] move the boxer, in the way [member puppet_drive] says, so the AI sees the player as a boxer of its world. In [constant CONTROL_COMMANDED] mode the commander of [member policy_path] (an ONNX model of [code]aip/kind = commander[/code]) reads the same raw state every [code]aip/decision_steps[/code] policy steps and picks the next command of the boxer's own clips ([member puppet_clips_path]), which turn toward the opponent, and the tracker of [member tracker_path] moves the boxer along them as [constant PUPPET_DRIVE_TRACKED] does. [constant CONTROL_PASSIVE] holds the stand pose targets.
		Invalid values are refused with a message in Godot's error output and [method get_last_error], and the property keeps its value: a [member control_mode] or [member puppet_drive] outside its enum, a [member balance_assist] outside [code]0[/code]..[code]1[/code]. The node's configuration warnings (the editor's warning triangle, [method get_configuration_warnings]) name what keeps it from driving its boxer: no parent [AIPArena], a fighter the arena lacks, a policy mode without a policy, a commanded mode without its commander, clips or tracker, a refused policy, commander, clips or tracker.
		The node follows the boxer: upright at its pelvis, turned to its heading.
	</description>
	<tutorials>
	</tutorials>
	<methods>
		<method name="command">
			<return type="bool" />
			<param index="0" name="move" type="String" />
			<description>Puppet move: guard, step_forward, step_back, step_left, step_right, jab, cross, hook or dodge (see [method get_commands]). One-shot moves return to guard when they end.</description>
		</method>
		<method name="get_active_mode" qualifiers="const">
			<return type="int" enum="AIPFighter.ControlMode" />
			<description>What drives the boxer now ([constant CONTROL_PASSIVE], [constant CONTROL_POLICY], [constant CONTROL_PUPPET], [constant CONTROL_COMMANDED]), after any fall-back.</description>
		</method>
		<method name="get_commands" qualifiers="const">
			<return type="Array" />
			<description>The puppet moves the clip library holds.</description>
		</method>
		<method name="get_current_command" qualifiers="const">
			<return type="String" />
			<description>The puppet move playing now: the one the player's [method command] or, in [constant CONTROL_COMMANDED] mode, the commander chose last ("guard" once a move has played out).</description>
		</method>
		<method name="face_turn_rate" qualifiers="const">
			<return type="float" />
			<param index="0" name="target" type="Vector3" />
			<description>Auto-face: the turn rate (radians per second, positive to the left) that turns the boxer toward [param target] (world position), 3 times the heading error, at most 2.5 rad/s: the rule the trainer's partners and the command players turn by (trainer/aip/rules.py). Pass it to [method set_turn_rate].</description>
		</method>
		<method name="get_heading" qualifiers="const">
			<return type="float" />
			<description>Yaw of the boxer's forward direction in radians about Godot's +y.</description>
		</method>
		<method name="get_configuration_warnings" qualifiers="const">
			<return type="PackedStringArray" />
			<description>What the editor shows on the node: why it cannot drive its boxer (no parent [AIPArena], a fighter the arena lacks, a policy or puppet mode without its file, a refused policy, clips or tracker). Empty when all is well.</description>
		</method>
		<method name="get_fighter_index" qualifiers="const">
			<return type="int" />
			<description>Index of the fighter in the arena model, or -1 when not attached. ([method Node.get_index] stays the node's index among its siblings.)</description>
		</method>
		<method name="get_last_error" qualifiers="const">
			<return type="String" />
			<description>Why the last policy or puppet was refused, or an empty string.</description>
		</method>
		<method name="get_policy_metadata" qualifiers="const">
			<return type="Dictionary" />
			<description>The metadata of the loaded policy, or in [constant CONTROL_COMMANDED] mode of the commander (run id, arena hash, rates, commands...).</description>
		</method>
		<method name="get_policy_usec" qualifiers="const">
			<return type="float" />
			<description>Microseconds the last policy (or commander) evaluation took.</description>
		</method>
		<method name="get_root_position" qualifiers="const">
			<return type="Vector3" />
			<description>The pelvis position in Godot's frame.</description>
		</method>
		<method name="is_fallen" qualifiers="const">
			<return type="bool" />
			<description>Whether a body other than the feet touches the floor.</description>
		</method>
		<method name="set_control">
			<return type="void" />
			<param index="0" name="mode" type="int" />
			<param index="1" name="policy_path" type="String" />
			<description>Sets [member control_mode] and [member policy_path] together and loads once, as the mode says: a fighter policy for [constant CONTROL_POLICY], a commander for [constant CONTROL_COMMANDED]. Switching a boxer between a policy and a commander property by property would load the new model under the old mode, and be refused, for a moment. A mode out of range is refused as [member control_mode] refuses it, and nothing changes.</description>
		</method>
		<method name="set_turn_rate">
			<return type="void" />
			<param index="0" name="radians_per_second" type="float" />
			<description>Puppet turn while moves play (positive turns left).</description>
		</method>
	</methods>
	<members>
		<member name="balance_assist" type="float" setter="set_balance_assist" getter="get_balance_assist" default="0.0">
			Balance help for a boxer that is not a puppet, from [code]0[/code] (none, the default) to [code]1[/code]. While the boxer leans further than 8 degrees (its centre of mass off the midpoint of its feet), an external torque on its pelvis cancels this fraction of gravity's toppling moment beyond that lean and damps its tipping; within 8 degrees, where it steps and punches, it does nothing, and below [code]1[/code] a boxer pushed far enough still goes down. The demo's spar mode gives the AI [code]0.6[/code], the help its spar policy was trained with (the trainer's [code]env.partner_assist[/code], applied there once per policy step).
		</member>
		<member name="control_mode" type="int" setter="set_control_mode" getter="get_control_mode" enum="AIPFighter.ControlMode" default="0">
			What drives the boxer: [constant CONTROL_PASSIVE], [constant CONTROL_POLICY], [constant CONTROL_PUPPET] or [constant CONTROL_COMMANDED]. Another value is refused with a message and the mode stays.
		</member>
		<member name="fighter" type="String" setter="set_fighter" getter="get_fighter" default="&quot;red&quot;">
			The fighter of the arena model this node drives ("red" or "blue"); in the inspector a choice among the parent arena's fighters once its model loaded.
		</member>
		<member name="policy_path" type="String" setter="set_policy_path" getter="get_policy_path" default="&quot;&quot;">
			ONNX policy exported by export/export_onnx.py, e.g. [code]res://policies/red.onnx[/code]; in [constant CONTROL_COMMANDED] mode a commander ([code]aip/kind = commander[/code], e.g. [code]red_commander.onnx[/code]). A commander in another mode, or a fighter policy or tracker in commanded mode, is refused with the reason.
		</member>
		<member name="puppet_clips_path" type="String" setter="set_puppet_clips_path" getter="get_puppet_clips_path" default="&quot;&quot;">
			Puppet clip library written by [code]python -m aip.motion puppet[/code].
		</member>
		<member name="puppet_drive" type="int" setter="set_puppet_drive" getter="get_puppet_drive" enum="AIPFighter.PuppetDrive" default="1">
			How the puppet moves the boxer. [constant PUPPET_DRIVE_KINEMATIC]: the clip's pose is written into the simulation every physics step, exact but of unbounded strength (an opponent in its way is shoved aside however hard it takes). [constant PUPPET_DRIVE_PHYSICAL] (default): the boxer stays a simulated body of its own mass; its actuators track the clip's joint angles, gravity is cancelled on its bodies and a spring-damper of bounded force ([code]AIPArena[/code]'s core gains: 3 Hz, at most its own weight) pulls its pelvis toward the clip, so it pushes and is pushed like a boxer. [constant PUPPET_DRIVE_TRACKED]: the boxer is a plain simulated body, with no help against gravity and no spring; at every policy step the learned tracker of [member tracker_path] turns its state and the clip's next frames into actuator targets, so it keeps its balance, or falls, by itself (a fall is a knockdown as any other). Without a tracker the drive stays physical and the reason goes to Godot's error output. With every drive that keeps a body, the clip waits for a body held back more than 25 cm. Another value is refused with a message and the drive stays.
		</member>
		<member name="team_color" type="Color" setter="set_team_color" getter="get_team_color" default="Color(0.8, 0.1, 0.1, 1)">
			The team's colour, for HUD elements.
		</member>
		<member name="tracker_path" type="String" setter="set_tracker_path" getter="get_tracker_path" default="&quot;&quot;">
			ONNX tracker (metadata [code]aip/kind = tracker[/code]) for the [code]tracked[/code] [member puppet_drive], e.g. [code]res://policies/tracker.onnx[/code]. Refused, with the reason in Godot's error output, when it was exported for another arena, its inputs do not match, or it is a fighter policy (load that as [member policy_path]); a tracker given as [member policy_path] is refused the same way. [constant CONTROL_COMMANDED] needs it too; a commander trained with another tracker runs, with a warning.
		</member>
	</members>
	<signals>
		<signal name="mode_changed">
			<param index="0" name="mode" type="int" />
			<description>The active mode after a change of mode, policy or clips.</description>
		</signal>
	</signals>
	<constants>
		<constant name="CONTROL_PASSIVE" value="0" enum="ControlMode">
			The boxer holds its stand pose targets; nothing else drives it.
		</constant>
		<constant name="CONTROL_POLICY" value="1" enum="ControlMode">
			The ONNX policy of [member policy_path] drives the boxer.
		</constant>
		<constant name="CONTROL_PUPPET" value="2" enum="ControlMode">
			The player's motion clips ([member puppet_clips_path], [method command]) move the boxer, as [member puppet_drive] says.
		</constant>
		<constant name="CONTROL_COMMANDED" value="3" enum="ControlMode">
			The commander of [member policy_path] chooses the commands of the boxer's clips ([member puppet_clips_path]) from its state and its opponent's (the argmax of its logits), auto-face turns them toward the opponent, and the tracker of [member tracker_path] moves the boxer along them. Without the commander, the clips or the tracker the fighter stays passive and the reason goes to Godot's error output.
		</constant>
		<constant name="PUPPET_DRIVE_KINEMATIC" value="0" enum="PuppetDrive">
			The clip's pose is written into the simulation every physics step.
		</constant>
		<constant name="PUPPET_DRIVE_PHYSICAL" value="1" enum="PuppetDrive">
			A simulated body of its own mass follows the clip: actuators on its joints, gravity cancelled, a bounded spring on its pelvis.
		</constant>
		<constant name="PUPPET_DRIVE_TRACKED" value="2" enum="PuppetDrive">
			The tracker of [member tracker_path] drives a plain simulated body along the clip; it keeps its balance, or falls, by itself.
		</constant>
	</constants>
</class>
